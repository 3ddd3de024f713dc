// BC4 levels (PCSO_ENCODING_BC4, format/SPEC.md): the block map, the 8-byte BC4 blocks and
// the fetch of one texel. The payload was validated at open (asset_validate.cpp): every map
// count agrees with the payload size, so a fetch inside the grid needs no checks.
#pragma once

#include <cstdint>
#include <cstring>

#include "pcso_format.h"

namespace impostor::detail {

inline uint64_t load_u64(const unsigned char* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

inline uint32_t popcount64(uint64_t x) {
#if defined(__GNUC__) && defined(__POPCNT__)
  return static_cast<uint32_t>(__builtin_popcountll(x));
#else
  // Without the instruction, __builtin_popcountll is a library call: count by halves.
  x -= (x >> 1) & 0x5555555555555555ull;
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return static_cast<uint32_t>((x * 0x0101010101010101ull) >> 56);
#endif
}

// The stand-ins of elided blocks: e0 = e1 = 0 (every index picks e0 = 0), and e0 = e1 = 255.
constexpr uint64_t kBc4EmptyBlock = 0;
constexpr uint64_t kBc4FullBlock = 0xffff;

// Block `block`'s 8 bytes as a little-endian word (a uniform block's stand-in when elided).
// `map` is the level's pcso_bc4_group array, `blocks` the stored blocks after it.
inline uint64_t bc4_block(const unsigned char* map, const unsigned char* blocks, uint64_t block) {
  const unsigned char* group = map + (block / PCSO_BC4_GROUP_BLOCKS) * sizeof(pcso_bc4_group);
  const uint64_t stored = load_u64(group + offsetof(pcso_bc4_group, stored));
  const uint64_t bit = uint64_t{1} << (block % PCSO_BC4_GROUP_BLOCKS);
  if (stored & bit) {
    uint32_t before;
    std::memcpy(&before, group + offsetof(pcso_bc4_group, stored_before), 4);
    const uint64_t index = uint64_t{before} + popcount64(stored & (bit - 1));
    return load_u64(blocks + index * PCSO_BC4_BLOCK_SIZE);
  }
  const uint64_t full = load_u64(group + offsetof(pcso_bc4_group, full));
  return (full & bit) ? kBc4FullBlock : kBc4EmptyBlock;
}

// The palette value q (0..255) of texel `texel` (0..15, row-major in the block) of a block:
// integer interpolation with truncating division, as libsquish decodes BC4.
inline uint32_t bc4_value(uint64_t block, uint32_t texel) {
  return pcso_bc4_palette(static_cast<uint32_t>(block & 0xff),
                          static_cast<uint32_t>((block >> 8) & 0xff),
                          static_cast<uint32_t>(block >> (16 + 3 * texel)) & 7u);
}

// All 16 palette values of a block, row-major (what squish::Decompress gives for kBc4).
inline void bc4_decode_block(uint64_t block, uint8_t out[16]) {
  for (uint32_t t = 0; t < 16; ++t) out[t] = static_cast<uint8_t>(bc4_value(block, t));
}

// A BC4 level's addressing: map, blocks and blocks per row.
struct Bc4Grid {
  const unsigned char* map;
  const unsigned char* blocks;
  uint64_t blocks_x;
};

// q (0..255) of texel (x, y), inside the grid.
inline uint32_t bc4_texel(const Bc4Grid& g, uint32_t x, uint32_t y) {
  const uint64_t block = uint64_t{y / 4} * g.blocks_x + x / 4;
  return bc4_value(bc4_block(g.map, g.blocks, block), (y % 4) * 4 + x % 4);
}

}  // namespace impostor::detail
