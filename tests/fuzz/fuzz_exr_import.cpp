// Fuzz harness of the EXR importer (pcso_from_exr, tools/exr/exr_layers.h), which takes a
// path: each input is written to an anonymous in-memory file (memfd) and read back through
// /proc/self/fd, so no disk is touched. An input is either refused with an ExrError or gives
// the bytes of a .pcso that libimpostor opens with full payload verification.
//
// OpenEXR comes from the distribution, without the fuzzer's coverage instrumentation: the
// fuzzer steers by pcso's own code, and ASan sees OpenEXR's heap through its allocator only.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "exr_layers.h"
#include "fuzz_targets.h"

namespace pcso::fuzz {

int exr_import(const uint8_t* data, size_t size) {
  const int fd = ::memfd_create("fuzz.exr", MFD_CLOEXEC);
  check(fd >= 0, "memfd_create");
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    check(n > 0, "write to the memfd");
    done += size_t(n);
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  std::vector<uint8_t> bytes;
  bool imported = false;
  try {
    bytes = pcso_from_exr(path);
    imported = true;
  } catch (const ExrError& e) {
    check(std::string_view(e.what()).substr(0, path.size()) == path, "an ExrError names the file");
  }
  ::close(fd);
  if (imported) check_opens_verified(bytes, "imported");
  return 0;
}

}  // namespace pcso::fuzz
