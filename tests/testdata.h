// Locating ../shared/testdata from a test. The folder is beside the repository in our
// checkouts and CI, never inside it, and a user's clone does not have it: tests that need
// it call PCSO_REQUIRE_TESTDATA() and are skipped cleanly when it is absent.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

namespace pcso::test {

inline std::filesystem::path testdata_dir() {
  if (const char* env = std::getenv("PCSO_TESTDATA"); env && *env) return env;
  return PCSO_TESTDATA_DEFAULT;
}

inline bool have_testdata() {
  return std::filesystem::is_directory(testdata_dir());
}

inline std::filesystem::path testdata(const std::string& relative) {
  return testdata_dir() / relative;
}

// A fresh, empty directory for one test's output files.
inline std::filesystem::path scratch_dir(const std::string& name) {
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              ("pcso-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace pcso::test

#define PCSO_REQUIRE_TESTDATA()                                                \
  do {                                                                         \
    if (!::pcso::test::have_testdata())                                        \
      GTEST_SKIP() << "testdata not found at " << ::pcso::test::testdata_dir() \
                   << " (set PCSO_TESTDATA)";                                  \
  } while (0)
