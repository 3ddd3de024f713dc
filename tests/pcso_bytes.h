// Editing .pcso images in tests: typed reads and writes at byte offsets, and resealing the
// records checksum after a deliberate edit, so that the edit itself is what a reader sees.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "impostor/impostor.h"
#include "pcso_format.h"

namespace pcso::test {

template <class T>
T read_at(const std::vector<uint8_t>& bytes, uint64_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof value);
  return value;
}

template <class T>
void write_at(std::vector<uint8_t>& bytes, uint64_t offset, const T& value) {
  std::memcpy(bytes.data() + offset, &value, sizeof value);
}

// Recomputes the records checksum (over as much of [0, records_size) as the image holds).
inline void reseal(std::vector<uint8_t>& bytes) {
  pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  h.records_checksum = 0;
  write_at(bytes, 0, h);
  h.records_checksum =
      imp_checksum64(bytes.data(), size_t(std::min<uint64_t>(h.records_size, bytes.size())), 0);
  write_at(bytes, 0, h);
}

}  // namespace pcso::test
