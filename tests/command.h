// Running a command line from a test (the real `pcso` binary, mostly): its exit status and what
// it printed.
#pragma once

#include <cstdio>
#include <string>

#include <sys/wait.h>

namespace pcso::test {

// Runs `command` through the shell and returns its exit status (-1 when it could not be
// started or did not exit normally); `output` receives its stdout and stderr, interleaved.
inline int run_command(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) output->append(buffer, n);
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace pcso::test
