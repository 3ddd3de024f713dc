// Crash-safe file output: write a temporary file beside the target, fsync it, rename it over
// the target, fsync the directory. A crash at any moment leaves either the old file or the
// new one under the final name, never a half-written one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcso {

// Throws std::runtime_error naming the path and the OS error; on failure the temporary file
// is removed and the target is untouched.
void write_file_atomic(const std::string& path, const void* data, size_t size);

inline void write_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file_atomic(path, bytes.data(), bytes.size());
}

// Reads a whole file; throws std::runtime_error naming the path on failure.
std::vector<uint8_t> read_file(const std::string& path);

}  // namespace pcso
