// The little the runtime needs from the OS: map a whole file read-only. One implementation
// per platform family (platform_posix.cpp; a portable read-into-memory fallback elsewhere).
#pragma once

#include <cstdint>
#include <string>
#include <utility>

namespace impostor::detail {

// A read-only view of a whole file. Move-only; unmaps on destruction.
class MappedFile {
 public:
  MappedFile() = default;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile(MappedFile&& other) noexcept { swap(other); }
  MappedFile& operator=(MappedFile&& other) noexcept {
    if (this != &other) {
      reset();
      swap(other);
    }
    return *this;
  }
  ~MappedFile() { reset(); }

  const unsigned char* data() const { return data_; }
  uint64_t size() const { return size_; }
  void reset();

  // Maps `path`. On failure returns false and sets `error` to a message naming the path and
  // the OS error. An empty file succeeds with data() == nullptr and size() == 0.
  bool open(const char* path, std::string& error);

 private:
  void swap(MappedFile& other) noexcept {
    std::swap(data_, other.data_);
    std::swap(size_, other.size_);
    std::swap(heap_, other.heap_);
  }
  const unsigned char* data_ = nullptr;
  uint64_t size_ = 0;
  bool heap_ = false;  // the fallback read the file into new[] memory
};

}  // namespace impostor::detail
