#include "run_tool.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

extern char** environ;

namespace pcso::test {

std::vector<std::string> environment_without(const std::vector<std::string>& drop,
                                             const std::vector<std::string>& add) {
  std::vector<std::string> out;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string var = *e;
    bool keep = true;
    for (const std::string& prefix : drop) keep = keep && var.rfind(prefix, 0) != 0;
    if (keep) out.push_back(var);
  }
  out.insert(out.end(), add.begin(), add.end());
  return out;
}

pid_t spawn_pcso(const std::vector<std::string>& args, const ToolIo& io,
                 const std::vector<std::string>* env) {
  std::vector<std::string> strings = {PCSO_BINARY};
  strings.insert(strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : strings) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings = env ? *env : std::vector<std::string>{};
  std::vector<char*> envp;
  for (std::string& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);

  const std::string out = io.out.empty() ? "/dev/null" : io.out.string();
  const std::string err = io.err.string(), in = io.in.string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (err.empty()) {
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  } else {
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  if (!in.empty())
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, in.c_str(), O_RDONLY, 0);
  pid_t pid = -1;
  const int rc =
      posix_spawn(&pid, PCSO_BINARY, &actions, nullptr, argv.data(), env ? envp.data() : environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    ADD_FAILURE() << "posix_spawn " << PCSO_BINARY << ": " << std::strerror(rc);
    return -1;
  }
  return pid;
}

ToolExit wait_tool(pid_t pid) {
  ToolExit exit;
  if (pid <= 0) return exit;
  int status = 0;
  struct rusage usage {};
  if (::wait4(pid, &status, 0, &usage) != pid) {
    ADD_FAILURE() << "wait4: " << std::strerror(errno);
    return exit;
  }
  exit.code =
      WIFSIGNALED(status) ? 128 + WTERMSIG(status) : (WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  exit.peak_kb = uint64_t(usage.ru_maxrss);
  return exit;
}

ToolExit run_pcso(const std::vector<std::string>& args, const ToolIo& io,
                  const std::vector<std::string>* env) {
  return wait_tool(spawn_pcso(args, io, env));
}

int run_pcso_output(const std::vector<std::string>& args, std::string* output) {
  char name[] = "/tmp/pcso-test-output-XXXXXX";
  const int fd = ::mkstemp(name);
  if (fd < 0) {
    ADD_FAILURE() << "mkstemp: " << std::strerror(errno);
    return -1;
  }
  ::close(fd);
  const ToolExit exit = run_pcso(args, ToolIo{name, {}, {}});
  *output = file_text(name);
  ::unlink(name);
  return exit.code;
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace pcso::test
