#include "sample_assets.h"

#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <stdexcept>
#include <string>

extern char** environ;

namespace pcso::samples {

std::filesystem::path ensure_sample_assets(const std::filesystem::path& dir) {
#ifdef PCSO_MAKE_SAMPLES_PATH
  if (std::filesystem::exists(dir / "tree.obj")) return dir;
  std::filesystem::create_directories(dir);
  std::string program = PCSO_MAKE_SAMPLES_PATH, out = dir.string();
  char* argv[] = {program.data(), out.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, program.c_str(), nullptr, nullptr, argv, environ) != 0) {
    throw std::runtime_error("cannot run " + program);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(program + " failed");
  }
  std::printf("generated the sample assets into %s\n", out.c_str());
  return dir;
#else
  (void)dir;
  throw std::runtime_error("pcso-make-samples is not built");
#endif
}

}  // namespace pcso::samples
