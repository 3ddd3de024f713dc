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

// Level record `index` of a 1.x, 2.0 or 2.1 image in the 2.0 form (a 2.1 record leaves plane,
// level and node 0: its position says them), and the edit of one written back in the image's
// own layout.
// Bytes of the level record layout an image of this header's version holds.
inline uint64_t level_record_layout_size(const pcso_file_header& h) {
  if (h.version_major < 2) return sizeof(pcso_level_record);
  return h.version_minor == 0 ? sizeof(pcso_level_record2) : sizeof(pcso_level_record2_1);
}

inline pcso_level_record2 level_record_at(const std::vector<uint8_t>& bytes, uint64_t index) {
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  const uint64_t at = h.levels_offset + index * h.level_record_size;
  pcso_level_record2 r{};
  if (h.version_major < 2) {
    r.base = read_at<pcso_level_record>(bytes, at);
  } else if (h.version_minor == 0) {
    r = read_at<pcso_level_record2>(bytes, at);
  } else {
    const pcso_level_record2_1 p = read_at<pcso_level_record2_1>(bytes, at);
    r.base = pcso_level_record_unpack(&p, 0, 0);
  }
  return r;
}

inline void set_level_record_at(std::vector<uint8_t>& bytes, uint64_t index,
                                const pcso_level_record2& r) {
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  const uint64_t at = h.levels_offset + index * h.level_record_size;
  if (h.version_major < 2) {
    write_at(bytes, at, r.base);
  } else if (h.version_minor == 0) {
    write_at(bytes, at, r);
  } else {
    write_at(bytes, at, pcso_level_record_pack(&r.base));
  }
}

}  // namespace pcso::test
