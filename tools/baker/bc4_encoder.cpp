#include "bc4_encoder.h"

#include <squish.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "pcso_format.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

uint32_t block_code(uint64_t block, uint32_t texel) {
  return static_cast<uint32_t>(block >> (16 + 3 * texel)) & 7u;
}

uint32_t block_value(uint64_t block, uint32_t texel) {
  return pcso_bc4_palette(static_cast<uint32_t>(block & 0xff),
                          static_cast<uint32_t>((block >> 8) & 0xff), block_code(block, texel));
}

// The distinct values of a block's texels, ascending, with their counts.
struct Histogram {
  int value[16] = {}, count[16] = {};
  int n = 0;
  explicit Histogram(const Bc4Texels& t) {
    int sorted[16], m = 0;
    for (uint32_t i = 0; i < 16; ++i) {
      if (t.mask >> i & 1u) sorted[m++] = t.q[i];
    }
    std::sort(sorted, sorted + m);
    for (int i = 0; i < m; ++i) {
      if (n == 0 || value[n - 1] != sorted[i]) value[n++] = sorted[i];
    }
    for (int i = 0, k = 0; i < m; ++i) {
      while (value[k] != sorted[i]) ++k;
      ++count[k];
    }
  }
};

// Squared error of the values against an ascending palette, each on its nearest entry; stops
// (returning a value >= bound) as soon as the sum reaches `bound`.
uint32_t palette_error(const Histogram& h, const int palette[8], uint32_t bound) {
  uint32_t error = 0;
  int j = 0;
  for (int k = 0; k < h.n; ++k) {
    const int v = h.value[k];
    while (j < 7 && std::abs(palette[j + 1] - v) <= std::abs(palette[j] - v)) ++j;
    const int d = v - palette[j];
    error += static_cast<uint32_t>(h.count[k] * d * d);
    if (error >= bound) return error;
  }
  return error;
}

// The palette of (e0, e1) in ascending order.
void sorted_palette(uint32_t e0, uint32_t e1, int out[8]) {
  int p[8];
  for (uint32_t c = 0; c < 8; ++c) p[c] = static_cast<int>(pcso_bc4_palette(e0, e1, c));
  if (e0 > e1) {  // e1, p7 .. p2, e0
    const int order[8] = {1, 7, 6, 5, 4, 3, 2, 0};
    for (int i = 0; i < 8; ++i) out[i] = p[order[i]];
  } else {  // 0, e0, p2 .. p5, e1, 255
    const int order[8] = {6, 0, 2, 3, 4, 5, 1, 7};
    for (int i = 0; i < 8; ++i) out[i] = p[order[i]];
  }
}

// The block of endpoints (e0, e1) with each texel on its nearest palette entry.
uint64_t block_with_endpoints(const Bc4Texels& t, uint32_t e0, uint32_t e1) {
  uint64_t indices = 0;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!(t.mask >> i & 1u)) continue;  // past the edge: code 0
    uint32_t best_code = 0, best = 1u << 20;
    for (uint32_t c = 0; c < 8; ++c) {
      const int d = static_cast<int>(t.q[i]) - static_cast<int>(pcso_bc4_palette(e0, e1, c));
      const uint32_t e = static_cast<uint32_t>(d * d);
      if (e < best) {
        best = e;
        best_code = c;
      }
    }
    indices |= uint64_t{best_code} << (3 * i);
  }
  return uint64_t{e0} | uint64_t{e1} << 8 | indices << 16;
}

// Lower bounds on the error of any palette inside [lo, hi] (plus 0 and 255 when
// `with_extremes`), from the values below lo and above hi: the error of those values alone
// against the nearest point of that set.
uint32_t below_bound(const Histogram& h, int lo, bool with_extremes) {
  uint32_t sum = 0;
  for (int k = 0; k < h.n && h.value[k] < lo; ++k) {
    const int d = with_extremes ? std::min(h.value[k], lo - h.value[k]) : lo - h.value[k];
    sum += static_cast<uint32_t>(h.count[k] * d * d);
  }
  return sum;
}

uint32_t above_bound(const Histogram& h, int hi, bool with_extremes) {
  uint32_t sum = 0;
  for (int k = h.n - 1; k >= 0 && h.value[k] > hi; --k) {
    const int d = with_extremes ? std::min(h.value[k] - hi, 255 - h.value[k]) : h.value[k] - hi;
    sum += static_cast<uint32_t>(h.count[k] * d * d);
  }
  return sum;
}

// Stored blocks: kind 2; elided: 0 (empty) and 1 (full).
enum BlockKind : uint8_t { kEmpty = 0, kFull = 1, kStored = 2 };

}  // namespace

uint32_t bc4_block_error(uint64_t block, const Bc4Texels& t) {
  uint32_t error = 0;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!(t.mask >> i & 1u)) continue;
    const int d = static_cast<int>(t.q[i]) - static_cast<int>(block_value(block, i));
    error += static_cast<uint32_t>(d * d);
  }
  return error;
}

uint64_t bc4_squish_block(const Bc4Texels& t) {
  squish::u8 rgba[64];
  for (uint32_t i = 0; i < 16; ++i) std::memset(rgba + 4 * i, t.q[i], 4);
  squish::u8 bytes[8];
  squish::CompressMasked(rgba, static_cast<int>(t.mask), bytes, squish::kBc4);
  uint64_t block;
  std::memcpy(&block, bytes, 8);
  return block;
}

bool bc4_exhaustive_block(const Bc4Texels& t, uint32_t bound, uint64_t* block) {
  const Histogram h(t);
  uint32_t best = bound, best_e0 = 0, best_e1 = 0;
  bool found = false;
  int palette[8];
  // Palettes in [lo, hi]: e0 > e1 spans [e1, e0]; e0 <= e1 spans [e0, e1] plus 0 and 255.
  // The bounds only grow as lo rises and as hi falls, so each loop stops at the first pair
  // they rule out.
  for (const bool five : {false, true}) {
    for (int lo = 0; lo < 256; ++lo) {
      const uint32_t below = below_bound(h, lo, five);
      if (below >= best) break;
      for (int hi = 255; hi >= (five ? lo : lo + 1); --hi) {
        if (below + above_bound(h, hi, five) >= best) break;
        const uint32_t e0 = static_cast<uint32_t>(five ? lo : hi);
        const uint32_t e1 = static_cast<uint32_t>(five ? hi : lo);
        sorted_palette(e0, e1, palette);
        const uint32_t error = palette_error(h, palette, best);
        if (error < best) {
          best = error;
          best_e0 = e0;
          best_e1 = e1;
          found = true;
        }
      }
    }
  }
  if (found) *block = block_with_endpoints(t, best_e0, best_e1);
  return found;
}

void Bc4Stats::add(const Bc4Stats& o) {
  blocks += o.blocks;
  empty += o.empty;
  full += o.full;
  exhaustive_better += o.exhaustive_better;
  ties += o.ties;
  texels += o.texels;
  squish_squared_error += o.squish_squared_error;
  chosen_squared_error += o.chosen_squared_error;
  squish_max_error = std::max(squish_max_error, o.squish_max_error);
  chosen_max_error = std::max(chosen_max_error, o.chosen_max_error);
}

namespace {

uint32_t max_texel_error(uint64_t block, const Bc4Texels& t) {
  uint32_t worst = 0;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!(t.mask >> i & 1u)) continue;
    const int d = static_cast<int>(t.q[i]) - static_cast<int>(block_value(block, i));
    worst = std::max(worst, static_cast<uint32_t>(std::abs(d)));
  }
  return worst;
}

// One block of the level: its kind, its bytes when stored, and what it adds to the stats.
BlockKind encode_block(const Bc4Texels& t, uint64_t* block, Bc4Stats* stats) {
  bool all_zero = true, all_full = true;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!(t.mask >> i & 1u)) continue;
    all_zero = all_zero && t.q[i] == 0;
    all_full = all_full && t.q[i] == 255;
  }
  ++stats->blocks;
  if (all_zero) {
    ++stats->empty;
    return kEmpty;
  }
  if (all_full) {
    ++stats->full;
    return kFull;
  }
  const uint64_t squish_block = bc4_squish_block(t);
  const uint32_t squish_error = bc4_block_error(squish_block, t);
  *block = squish_block;
  if (squish_error > 0 && bc4_exhaustive_block(t, squish_error, block)) {
    ++stats->exhaustive_better;
  } else {
    ++stats->ties;
  }
  stats->texels += static_cast<uint64_t>(__builtin_popcount(t.mask));
  stats->squish_squared_error += squish_error;
  stats->chosen_squared_error += bc4_block_error(*block, t);
  stats->squish_max_error = std::max(stats->squish_max_error, max_texel_error(squish_block, t));
  stats->chosen_max_error = std::max(stats->chosen_max_error, max_texel_error(*block, t));
  return kStored;
}

}  // namespace

void encode_bc4(const std::vector<float>& texels, uint32_t width, uint32_t height,
                std::vector<uint8_t>* out, Bc4Stats* stats) {
  const uint32_t blocks_x = (width + 3) / 4, blocks_y = (height + 3) / 4;
  const size_t count = size_t(blocks_x) * blocks_y;
  std::vector<uint64_t> words(count, 0);
  std::vector<uint8_t> kinds(count, kEmpty);
  std::vector<Bc4Stats> row_stats(blocks_y);
  tbb::parallel_for(uint32_t(0), blocks_y, [&](uint32_t by) {
    for (uint32_t bx = 0; bx < blocks_x; ++bx) {
      Bc4Texels t{};
      for (uint32_t i = 0; i < 16; ++i) {
        const uint32_t x = bx * 4 + i % 4, y = by * 4 + i / 4;
        if (x >= width || y >= height) continue;
        t.q[i] = quantize_unorm8(texels[size_t(y) * width + x]);
        t.mask |= 1u << i;
      }
      const size_t b = size_t(by) * blocks_x + bx;
      kinds[b] = encode_block(t, &words[b], &row_stats[by]);
    }
  });
  if (stats != nullptr) {
    for (const Bc4Stats& s : row_stats) stats->add(s);  // in row order: deterministic sums
  }

  const size_t groups = (count + PCSO_BC4_GROUP_BLOCKS - 1) / PCSO_BC4_GROUP_BLOCKS;
  std::vector<pcso_bc4_group> map(groups);
  std::vector<uint64_t> stored;
  for (size_t b = 0; b < count; ++b) {
    pcso_bc4_group& g = map[b / PCSO_BC4_GROUP_BLOCKS];
    if (b % PCSO_BC4_GROUP_BLOCKS == 0) g.stored_before = static_cast<uint32_t>(stored.size());
    const uint64_t bit = uint64_t{1} << (b % PCSO_BC4_GROUP_BLOCKS);
    if (kinds[b] == kStored) {
      g.stored |= bit;
      stored.push_back(words[b]);
    } else if (kinds[b] == kFull) {
      g.full |= bit;
    }
  }
  const size_t base = out->size();
  out->resize(base + groups * sizeof(pcso_bc4_group) + stored.size() * PCSO_BC4_BLOCK_SIZE);
  std::memcpy(out->data() + base, map.data(), groups * sizeof(pcso_bc4_group));
  std::memcpy(out->data() + base + groups * sizeof(pcso_bc4_group), stored.data(),
              stored.size() * PCSO_BC4_BLOCK_SIZE);
}

}  // namespace pcso
