// The BC4 level encoding (PCSO_ENCODING_BC4, format/SPEC.md): coverage quantised to 8 bits,
// 4 x 4 blocks encoded by libsquish and by an exhaustive endpoint search (the better kept),
// all-empty and all-full blocks elided behind the block map.
#pragma once

#include <cstdint>
#include <vector>

namespace pcso {

// One block's values: q (0..255) of texel t (row-major) where bit t of `mask` is set; the
// other texels lie past the level's edge (don't care).
struct Bc4Texels {
  uint8_t q[16];
  uint32_t mask;
};

// Squared error, over the texels of `mask`, of a block (8 bytes as a little-endian word)
// against the values.
uint32_t bc4_block_error(uint64_t block, const Bc4Texels& texels);

// libsquish's block (squish::CompressMasked, kBc4).
uint64_t bc4_squish_block(const Bc4Texels& texels);

// A block of least squared error over every endpoint pair of both palette modes (e0 > e1:
// six interpolants; e0 <= e1: four, 0 and 255), each texel on its nearest palette entry.
// Pairs that provably cannot beat `bound` (an error already reached) are skipped; returns
// false and leaves *block alone when none beats it.
bool bc4_exhaustive_block(const Bc4Texels& texels, uint32_t bound, uint64_t* block);

// A block whose texels all lie within this many 8-bit steps of 0 (of 255) is elided as empty
// (full): its largest error, 2 / 255, is below the RMS error of the blocks the encoder stores
// (2.6-4.0 steps on the testdata meshes), and such blocks are the faint tails of the blurred
// levels, about 4-6 % of the stored blocks of a default bake.
constexpr int kBc4UniformSteps = 2;

// What the encoder did, summed over the levels it encoded.
struct Bc4Stats {
  uint64_t blocks = 0, empty = 0, full = 0;  // empty + full: elided
  uint64_t nearly_uniform = 0;               // of those, not exactly 0 or 255 everywhere
  uint64_t exhaustive_better = 0;            // stored blocks where the search beat libsquish
  uint64_t ties = 0;                         // stored blocks where it did not (libsquish kept)
  uint64_t texels = 0;                       // inside the grid, in stored blocks
  double squish_squared_error = 0;           // sums over stored blocks' texels, in q units
  double chosen_squared_error = 0;
  uint32_t squish_max_error = 0;  // largest |q - decoded| of a texel, libsquish's blocks
  uint32_t chosen_max_error = 0;  // and the blocks kept
  void add(const Bc4Stats& o);
};

// Appends the BC4 payload of a width x height level (coverage in [0, 1], row-major, each
// value quantised as unorm8 is) to `out`; adds what it did to *stats when non-null.
// Deterministic whatever the thread count (blocks are independent).
void encode_bc4(const std::vector<float>& texels, uint32_t width, uint32_t height,
                std::vector<uint8_t>* out, Bc4Stats* stats = nullptr);

}  // namespace pcso
