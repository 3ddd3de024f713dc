// Running the real `pcso` binary from a test: one spawn, no shell (so paths need no quoting),
// with its standard streams redirected to files, and its exit status and peak memory.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pcso::test {

// Where the child's standard streams go. An empty `out` is /dev/null; an empty `err` shares
// `out`; an empty `in` keeps this process's standard input.
struct ToolIo {
  std::filesystem::path out;
  std::filesystem::path err;
  std::filesystem::path in;
};

struct ToolExit {
  int code = -1;         // exit status, 128 + the signal that ended it, or -1 (did not run)
  uint64_t peak_kb = 0;  // ru_maxrss: the child's peak resident set, KiB
};

// This process's environment without the variables whose "NAME=" starts with one of
// `drop`, followed by `add` ("NAME=value" each).
std::vector<std::string> environment_without(const std::vector<std::string>& drop,
                                             const std::vector<std::string>& add = {});

// Starts `pcso args...`; `env`, when given, replaces the inherited environment. Returns the
// child's pid, or -1 after recording a test failure.
pid_t spawn_pcso(const std::vector<std::string>& args, const ToolIo& io,
                 const std::vector<std::string>* env = nullptr);

// Waits for a child of spawn_pcso (-1: returns code -1).
ToolExit wait_tool(pid_t pid);

// spawn_pcso then wait_tool.
ToolExit run_pcso(const std::vector<std::string>& args, const ToolIo& io,
                  const std::vector<std::string>* env = nullptr);

// run_pcso with stdout and stderr, interleaved, captured into `output` (through a file in the
// system's temporary directory, removed afterwards). Returns the exit status.
int run_pcso_output(const std::vector<std::string>& args, std::string* output);

// The whole file as bytes ("" when it cannot be read).
std::string file_text(const std::filesystem::path& path);

}  // namespace pcso::test
