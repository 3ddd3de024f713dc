// MappedFile: POSIX mmap where available, otherwise read the file into memory (correct but
// without the mapping's lazy paging).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>

#include "platform.h"

#if defined(__unix__) || defined(__APPLE__)
#define PCSO_INTERNAL_HAVE_MMAP 1
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#endif

namespace impostor::detail {

#if PCSO_INTERNAL_HAVE_MMAP

void MappedFile::reset() {
  if (data_ != nullptr) {
    ::munmap(const_cast<unsigned char*>(data_), static_cast<size_t>(size_));
  }
  data_ = nullptr;
  size_ = 0;
}

bool MappedFile::open(const char* path, std::string& error) {
  reset();
  int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    error = std::string("cannot open '") + path + "': " + std::strerror(errno);
    return false;
  }
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    error = std::string("cannot stat '") + path + "': " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    error = std::string("'") + path + "' is not a regular file";
    ::close(fd);
    return false;
  }
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > std::numeric_limits<size_t>::max()) {
    error = std::string("'") + path + "' is too large to map on this platform";
    ::close(fd);
    return false;
  }
  if (size == 0) {  // mmap refuses length 0; the validator reports the empty file
    ::close(fd);
    return true;
  }
  void* p = ::mmap(nullptr, static_cast<size_t>(size), PROT_READ, MAP_PRIVATE, fd, 0);
  const int map_errno = errno;
  ::close(fd);  // the mapping keeps its own reference to the file
  if (p == MAP_FAILED) {
    error = std::string("cannot map '") + path + "': " + std::strerror(map_errno);
    return false;
  }
  data_ = static_cast<const unsigned char*>(p);
  size_ = size;
  return true;
}

#else  // no mmap: read the file

void MappedFile::reset() {
  if (heap_) delete[] data_;
  data_ = nullptr;
  size_ = 0;
  heap_ = false;
}

bool MappedFile::open(const char* path, std::string& error) {
  reset();
  std::FILE* f = std::fopen(path, "rb");
  if (f == nullptr) {
    error = std::string("cannot open '") + path + "': " + std::strerror(errno);
    return false;
  }
  std::string bytes;
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) bytes.append(buffer, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) {
    error = std::string("cannot read '") + path + "'";
    return false;
  }
  if (bytes.empty()) return true;
  unsigned char* copy = new unsigned char[bytes.size()];
  std::memcpy(copy, bytes.data(), bytes.size());
  data_ = copy;
  size_ = bytes.size();
  heap_ = true;
  return true;
}

#endif

}  // namespace impostor::detail

#undef PCSO_INTERNAL_HAVE_MMAP
