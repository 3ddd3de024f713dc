// Streaming XXH64 for the reader: the records checksum is taken over [0, records_size) with
// its own eight bytes read as zero, which the one-shot imp_checksum64 cannot express without
// copying the records. Gives the same value as imp_checksum64 over the concatenated input.
#pragma once

#include <cstddef>
#include <cstdint>

namespace impostor::detail {

class Xxh64Stream {
 public:
  explicit Xxh64Stream(uint64_t seed);
  void update(const void* data, size_t size);
  uint64_t digest() const;

 private:
  uint64_t v_[4];
  uint64_t total_ = 0;
  unsigned char buffer_[32];
  size_t buffered_ = 0;
  uint64_t seed_;
};

}  // namespace impostor::detail
