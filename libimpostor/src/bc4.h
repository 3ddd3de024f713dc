// BC4 levels (PCSO_ENCODING_BC4, format/SPEC.md): the block map, the 8-byte BC4 blocks and
// the fetch of one texel. The payload was validated at open (asset_validate.cpp): every map
// count agrees with the payload size, so a fetch inside the grid needs no checks.
#pragma once

#include <cstdint>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "compiler.h"
#include "pcso_format.h"

namespace impostor::detail {

inline uint64_t load_u64(const unsigned char* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

PCSO_INTERNAL_ALWAYS_INLINE uint32_t popcount64(uint64_t x) {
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

// The stand-ins of elided blocks, as block bytes: e0 = e1 = 0 (every index picks e0 = 0),
// then e0 = e1 = 255.
alignas(16) constexpr unsigned char kBc4UniformBlocks[16] = {0,   0,   0, 0, 0, 0, 0, 0,
                                                             255, 255, 0, 0, 0, 0, 0, 0};

// popcount64 by the POPCNT instruction where the caller is compiled for it (kHardware: the
// AVX2 lanes, which run only on CPUs that have it; the function must then be inlined into
// such code), else by halves.
template <bool kHardware>
PCSO_INTERNAL_ALWAYS_INLINE uint32_t popcount64_as(uint64_t x) {
#if defined(__GNUC__)
  if constexpr (kHardware) return static_cast<uint32_t>(__builtin_popcountll(x));
#endif
  return popcount64(x);
}

// The address of a block of a group, as bc4_block reads it: `stored_at` (the stored block
// the group's counts give) where bit k of `stored` is set, else the uniform stand-in bit k of
// `full` names. A select by mask: written as a conditional, compilers emit a branch (along a
// silhouette the kind of block is unpredictable). An elided block's `stored_at` may be one
// past the last stored block: only the selected address is ever read.
PCSO_INTERNAL_ALWAYS_INLINE uint64_t bc4_select_block(uint64_t stored, uint64_t full, uint32_t k,
                                                      const unsigned char* stored_at) {
  const uintptr_t uniform_at =
      reinterpret_cast<uintptr_t>(kBc4UniformBlocks) + ((full >> k) & 1u) * PCSO_BC4_BLOCK_SIZE;
  const uintptr_t take_stored = uintptr_t{0} - static_cast<uintptr_t>((stored >> k) & 1u);
  const uintptr_t address =
      uniform_at + ((reinterpret_cast<uintptr_t>(stored_at) - uniform_at) & take_stored);
  return load_u64(reinterpret_cast<const unsigned char*>(address));
}

// Block `block`'s 8 bytes as a little-endian word (a uniform block's stand-in when elided).
// `map` is the level's pcso_bc4_group array, `blocks` the stored blocks after it. Without a
// branch on the kind of block. Always inlined: a lookup makes up to four fetches, and a call
// each costs more than the fetch (inlining is otherwise the compiler's choice per translation
// unit, and the linker keeps one of them).
template <bool kHardware = false>
PCSO_INTERNAL_ALWAYS_INLINE uint64_t bc4_block(const unsigned char* map,
                                               const unsigned char* blocks, uint64_t block) {
  const unsigned char* group = map + (block / PCSO_BC4_GROUP_BLOCKS) * sizeof(pcso_bc4_group);
  const uint64_t stored = load_u64(group + offsetof(pcso_bc4_group, stored));
  const uint64_t full = load_u64(group + offsetof(pcso_bc4_group, full));
  uint32_t before;
  std::memcpy(&before, group + offsetof(pcso_bc4_group, stored_before), 4);
  const uint32_t k = static_cast<uint32_t>(block % PCSO_BC4_GROUP_BLOCKS);
  const uint64_t below = stored & ((uint64_t{1} << k) - 1);
  return bc4_select_block(
      stored, full, k,
      blocks + (uint64_t{before} + popcount64_as<kHardware>(below)) * PCSO_BC4_BLOCK_SIZE);
}

// The blocks of the four taps c00, c10, c01, c11 of an interior bilinear lookup whose first
// tap is texel (ix, iy) (so that (ix + 1, iy + 1) is inside the grid too) of a level of
// `blocks_x` blocks a row, as bc4_block gives them, into out[0], out[stride], out[2 stride]
// and out[3 stride]. Taps that share a block (all four in 9 of 16 positions) share its fetch:
// a branch per direction in which the taps leave the block costs fewer instructions than
// fetching every block that they might reach, and measured no slower.
template <bool kHardware>
PCSO_INTERNAL_ALWAYS_INLINE void bc4_tap_blocks(const unsigned char* map,
                                                const unsigned char* blocks, uint64_t blocks_x,
                                                uint32_t ix, uint32_t iy, uint64_t* out,
                                                size_t stride) {
  const bool right = ix % 4 == 3, down = iy % 4 == 3;
  const uint64_t b = uint64_t{iy / 4} * blocks_x + ix / 4;
  const uint64_t w00 = bc4_block<kHardware>(map, blocks, b);
  const uint64_t w10 = right ? bc4_block<kHardware>(map, blocks, b + 1) : w00;
  const uint64_t w01 = down ? bc4_block<kHardware>(map, blocks, b + blocks_x) : w00;
  out[0] = w00;
  out[stride] = w10;
  out[2 * stride] = w01;
  out[3 * stride] =
      right ? (down ? bc4_block<kHardware>(map, blocks, b + blocks_x + 1) : w10) : w01;
}

// The palette value q (0..255) of texel `texel` (0..15, row-major in the block) of a block:
// integer interpolation with truncating division, as libsquish decodes BC4 (pcso_bc4_palette,
// which the tests hold this to). In arithmetic only, without a branch (along a silhouette
// the mode and the code are unpredictable, and compilers turn conditionals into branches):
// a code is a weight of e1 out of 7 or 5 steps, the division a multiply (exact for
// numerators up to 7 x 255), and codes 6 and 7 of the second mode are 0 and 255.
inline uint32_t bc4_value(uint64_t block, uint32_t texel) {
  const uint32_t e0 = static_cast<uint32_t>(block & 0xff);
  const uint32_t e1 = static_cast<uint32_t>((block >> 8) & 0xff);
  const uint32_t code = static_cast<uint32_t>(block >> (16 + 3 * texel)) & 7u;
  const uint32_t seven = static_cast<uint32_t>(e0 > e1);  // 1: six interpolants
  const uint32_t steps = 5u + 2u * seven;
  // Weight of e1: code 0 -> 0, 1 -> steps, c >= 2 -> c - 1; clamped to steps (code 7 of the
  // second mode, whose interpolation is not used).
  const uint32_t weight =
      code - 1u + static_cast<uint32_t>(code == 0) + static_cast<uint32_t>(code == 1) * steps;
  const uint32_t j = weight - static_cast<uint32_t>(weight > steps);
  const uint32_t numerator = (steps - j) * e0 + j * e1;
  const uint32_t interpolated = (numerator * (13108u - seven * (13108u - 9363u))) >> 16;
  const uint32_t extreme = uint32_t{0} - ((1u - seven) & static_cast<uint32_t>(code >= 6));
  return (interpolated & ~extreme) | ((code & 1u) * 255u & extreme);
}

#if defined(__SSE2__)
// bc4_value's terms per mode (0: e0 <= e1, five interpolants, codes 6 and 7 for 0 and 255;
// 1: e0 > e1, seven interpolants) and code (16-bit lane c): the weights of e0 and of e1 out of
// the mode's steps, a constant, and the reciprocal of the steps. An entry is
// (w0 e0 + w1 e1 + constant) x reciprocal >> 16: the interpolation of bc4_value, and for the
// first mode's codes 6 and 7 weights 0 with constants 0 and 1275 (1275 x 13108 >> 16 = 255).
alignas(16) constexpr uint16_t kBc4PaletteTerms[2][4][8] = {
    {{5, 0, 4, 3, 2, 1, 0, 0},
     {0, 5, 1, 2, 3, 4, 0, 0},
     {0, 0, 0, 0, 0, 0, 0, 1275},
     {13108, 13108, 13108, 13108, 13108, 13108, 13108, 13108}},
    {{7, 0, 6, 5, 4, 3, 2, 1},
     {0, 7, 1, 2, 3, 4, 5, 6},
     {0, 0, 0, 0, 0, 0, 0, 0},
     {9363, 9363, 9363, 9363, 9363, 9363, 9363, 9363}}};

// kBc4PaletteTerms' weights of e0 and e1 per mode and code as one word w0 | w1 << 16, for
// the lanes' decoder (lanes_bc4.h: a multiply-add of 16-bit pairs).
constexpr int32_t bc4_lane_weight(int mode, int code) {
  return kBc4PaletteTerms[mode][0][code] | static_cast<int32_t>(kBc4PaletteTerms[mode][1][code])
                                               << 16;
}
alignas(32) constexpr int32_t kBc4LaneWeights[2][8] = {
    {bc4_lane_weight(0, 0), bc4_lane_weight(0, 1), bc4_lane_weight(0, 2), bc4_lane_weight(0, 3),
     bc4_lane_weight(0, 4), bc4_lane_weight(0, 5), bc4_lane_weight(0, 6), bc4_lane_weight(0, 7)},
    {bc4_lane_weight(1, 0), bc4_lane_weight(1, 1), bc4_lane_weight(1, 2), bc4_lane_weight(1, 3),
     bc4_lane_weight(1, 4), bc4_lane_weight(1, 5), bc4_lane_weight(1, 6), bc4_lane_weight(1, 7)}};

// The 8 palette values of a block at once (entry c in 16-bit lane c), the values of
// bc4_value: for lookups that read several texels of one block. The mode picks its terms by
// a load, without a branch.
PCSO_INTERNAL_ALWAYS_INLINE __m128i bc4_palette(uint64_t block) {
  const int e0 = static_cast<int>(block & 0xff), e1 = static_cast<int>((block >> 8) & 0xff);
  const __m128i* terms = reinterpret_cast<const __m128i*>(kBc4PaletteTerms[e0 > e1]);
  const __m128i numerator = _mm_add_epi16(  // <= 7 x 255
      _mm_add_epi16(_mm_mullo_epi16(_mm_load_si128(terms), _mm_set1_epi16(short(e0))),
                    _mm_mullo_epi16(_mm_load_si128(terms + 1), _mm_set1_epi16(short(e1)))),
      _mm_load_si128(terms + 2));
  return _mm_mulhi_epu16(numerator, _mm_load_si128(terms + 3));  // (n x r) >> 16
}

// Palette entries as a table to index by code.
struct Bc4Palette {
  alignas(16) uint16_t q[8];
  PCSO_INTERNAL_ALWAYS_INLINE explicit Bc4Palette(uint64_t block) {
    _mm_store_si128(reinterpret_cast<__m128i*>(q), bc4_palette(block));
  }
  uint32_t at(uint64_t block, uint32_t texel) const { return of(block >> (16 + 3 * texel)); }
  // The entry of the code in the low 3 bits of `codes`.
  uint32_t of(uint64_t codes) const { return q[codes & 7u]; }
};
#endif

// All 16 palette values of a block, row-major (what libsquish decodes).
inline void bc4_decode_block(uint64_t block, uint8_t out[16]) {
#if defined(__SSE2__)
  const Bc4Palette palette(block);
  for (uint32_t t = 0; t < 16; ++t) out[t] = static_cast<uint8_t>(palette.at(block, t));
#else
  for (uint32_t t = 0; t < 16; ++t) out[t] = static_cast<uint8_t>(bc4_value(block, t));
#endif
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
