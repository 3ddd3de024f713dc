#include "bc4_encoder.h"

#include <squish.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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
// (returning a value >= bound) as soon as the sum reaches `bound`. Where SSE2 is, the search
// uses TexelLanes instead.
[[maybe_unused]] uint32_t palette_error(const Histogram& h, const uint8_t palette[8],
                                        uint32_t bound) {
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

#if defined(__SSE2__)
// The block's texels in one register, with 0xff on the texels of the mask: the error of a
// palette over all texels at once, without branches on the data (the same sum palette_error
// reaches, each texel on its nearest entry).
struct TexelLanes {
  __m128i q, inside;
  explicit TexelLanes(const Bc4Texels& t) {
    alignas(16) uint8_t m[16];
    for (uint32_t i = 0; i < 16; ++i) m[i] = (t.mask >> i & 1u) ? 0xff : 0;
    q = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.q));
    inside = _mm_load_si128(reinterpret_cast<const __m128i*>(m));
  }
  uint32_t error(const uint8_t palette[8]) const {
    // Entry c in all 16 bytes: bytes doubled, then words doubled, then one dword spread.
    const __m128i bytes = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(palette));
    const __m128i pairs = _mm_unpacklo_epi8(bytes, bytes);
    const __m128i quads[2] = {_mm_unpacklo_epi16(pairs, pairs), _mm_unpackhi_epi16(pairs, pairs)};
    const auto distance = [this](__m128i e) {
      return _mm_or_si128(_mm_subs_epu8(q, e), _mm_subs_epu8(e, q));
    };
    __m128i nearest = _mm_set1_epi8(-1);
    for (const __m128i& x : quads) {
      nearest = _mm_min_epu8(nearest, distance(_mm_shuffle_epi32(x, 0x00)));
      nearest = _mm_min_epu8(nearest, distance(_mm_shuffle_epi32(x, 0x55)));
      nearest = _mm_min_epu8(nearest, distance(_mm_shuffle_epi32(x, 0xaa)));
      nearest = _mm_min_epu8(nearest, distance(_mm_shuffle_epi32(x, 0xff)));
    }
    nearest = _mm_and_si128(nearest, inside);
    const __m128i zero = _mm_setzero_si128();
    const __m128i lo = _mm_unpacklo_epi8(nearest, zero), hi = _mm_unpackhi_epi8(nearest, zero);
    __m128i sum = _mm_add_epi32(_mm_madd_epi16(lo, lo), _mm_madd_epi16(hi, hi));
    sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(1, 0, 3, 2)));
    sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(2, 3, 0, 1)));
    return static_cast<uint32_t>(_mm_cvtsi128_si32(sum));
  }
};
#endif

// The palette of every endpoint pair, ascending, per mode (0: e0 = hi > e1 = lo, 1: e0 = lo <=
// e1 = hi) at 256 lo + hi, the order the search visits them in: it visits many pairs for every
// block, so they are computed once (1 MiB). With it, for each mode
// (0: e0 > e1, 1: e0 <= e1) and each gap g, the least endpoint distance d = |e0 - e1| from
// which every pair of distance d or more has its entries between the endpoints at least g apart.
struct PaletteTables {
  std::array<std::vector<std::array<uint8_t, 8>>, 2> sorted;
  std::array<std::array<uint16_t, 257>, 2> wide_from;
};

const PaletteTables& palette_tables() {
  static const PaletteTables tables = [] {
    PaletteTables t;
    for (auto& s : t.sorted) s.resize(65536);
    std::array<std::array<int, 256>, 2> min_gap;  // over the pairs of each distance
    for (auto& m : min_gap) m.fill(256);
    for (uint32_t e0 = 0; e0 < 256; ++e0) {
      for (uint32_t e1 = 0; e1 < 256; ++e1) {
        // e0 > e1: e1, p7 .. p2, e0; otherwise 0, e0, p2 .. p5, e1, 255.
        static const uint32_t seven[8] = {1, 7, 6, 5, 4, 3, 2, 0};
        static const uint32_t five[8] = {6, 0, 2, 3, 4, 5, 1, 7};
        const bool mode = e0 <= e1;
        const uint32_t* order = mode ? five : seven;
        std::array<uint8_t, 8>& p = mode ? t.sorted[1][e0 * 256 + e1] : t.sorted[0][e1 * 256 + e0];
        for (int i = 0; i < 8; ++i) {
          p[size_t(i)] = static_cast<uint8_t>(pcso_bc4_palette(e0, e1, order[i]));
        }
        const size_t first = mode ? 1 : 0, last = mode ? 6 : 7;  // not 0 and 255 of mode 1
        int gap = 256;
        for (size_t i = first; i < last; ++i) gap = std::min(gap, p[i + 1] - p[i]);
        int& m = min_gap[mode][mode ? e1 - e0 : e0 - e1];
        m = std::min(m, gap);
      }
    }
    for (size_t mode = 0; mode < 2; ++mode) {
      int suffix = 256;  // least gap over the distances from d up
      std::array<int, 256> from{};
      for (int d = 255; d >= 0; --d)
        from[size_t(d)] = suffix = std::min(suffix, min_gap[mode][size_t(d)]);
      for (int g = 0; g <= 256; ++g) {
        int d = 256;
        while (d > 0 && from[size_t(d - 1)] >= g) --d;
        t.wide_from[mode][size_t(g)] = static_cast<uint16_t>(d);
      }
    }
    return t;
  }();
  return tables;
}

// Lower bounds on the error of the values against any k points: bound[k - 1], k = 1..8, from
// the optimal k-means of the histogram (its clusters are runs of consecutive values), less a
// margin for rounding so that each is below the exact one.
std::array<double, 8> cluster_bounds(const Histogram& h) {
  double w[17] = {}, s1[17] = {}, s2[17] = {};
  for (int k = 0; k < h.n; ++k) {
    w[k + 1] = w[k] + h.count[k];
    s1[k + 1] = s1[k] + double(h.count[k]) * h.value[k];
    s2[k + 1] = s2[k] + double(h.count[k]) * h.value[k] * h.value[k];
  }
  const auto cost = [&](int i, int j) {  // values i .. j - 1 on their mean
    const double s = s1[j] - s1[i];
    return std::max(0.0, s2[j] - s2[i] - s * s / (w[j] - w[i]));
  };
  std::array<double, 17> dp{};  // dp[j]: values 0 .. j - 1 on k points
  for (int j = 1; j <= h.n; ++j) dp[size_t(j)] = cost(0, j);
  std::array<double, 8> bound{};
  bound[0] = dp[size_t(h.n)];
  for (size_t k = 1; k < 8; ++k) {
    for (int j = h.n; j >= 1; --j) {  // in place: dp[i] for i < j is still k - 1 points
      double best = dp[size_t(j)];
      for (int i = 1; i < j; ++i) best = std::min(best, dp[size_t(i)] + cost(i, j));
      dp[size_t(j)] = best;
    }
    bound[k] = dp[size_t(h.n)];
  }
  for (double& b : bound) b = b - 1e-6 * (b + 1.0);
  return bound;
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
#if defined(__SSE2__)
  const TexelLanes lanes(t);
#endif
  const PaletteTables& tables = palette_tables();
  const std::array<double, 8> clusters = cluster_bounds(h);
  const int vmin = h.n > 0 ? h.value[0] : 0, vmax = h.n > 0 ? h.value[h.n - 1] : 0;
  const int span = vmax - vmin;
  uint32_t best = bound, best_e0 = 0, best_e1 = 0;
  bool found = false;
  // A palette's entries nearest to some value are those inside [vmin, vmax] and at most one
  // each side. When the entries between the endpoints are at least g > 0 apart, at most
  // span / g + 1 of them lie inside, plus 0 and 255 of the e0 <= e1 mode when they are values
  // themselves: if k such points cannot reach `best` (clusters[k - 1] >= best), neither can
  // the pair. The least endpoint distance so ruled out, for the current best:
  const auto wide_from = [&](size_t mode) {
    int k = 0;  // most points that cannot reach best
    while (k < 8 && clusters[size_t(k)] >= double(best)) ++k;
    const int extremes = mode == 1 ? int(vmin == 0) + int(vmax == 255) : 0;
    const int inside = k - 3 - extremes;  // most entries inside [vmin, vmax]: inside + 1
    if (inside < 0) return 256;
    return int(tables.wide_from[mode][size_t(span / (inside + 1) + 1)]);
  };
  if (clusters[7] >= double(best)) return false;  // not even 8 free points reach it
  // Palettes in [lo, hi]: e0 > e1 spans [e1, e0]; e0 <= e1 spans [e0, e1] plus 0 and 255.
  // The bounds only grow as lo rises and as hi falls, so each loop stops at the first pair
  // they rule out.
  for (const bool five : {false, true}) {
    const size_t mode = five ? 1 : 0;
    int wide = wide_from(mode);
    uint32_t above[256];
    for (int hi = 0; hi < 256; ++hi) above[hi] = above_bound(h, hi, five);
    for (int lo = 0; lo < 256; ++lo) {
      const uint32_t below = below_bound(h, lo, five);
      if (below >= best) break;
      const std::array<uint8_t, 8>* row = tables.sorted[mode].data() + lo * 256;
      for (int hi = std::min(255, lo + wide - 1); hi >= (five ? lo : lo + 1); --hi) {
        if (below + above[hi] >= best) break;
#if defined(__SSE2__)
        const uint32_t error = lanes.error(row[hi].data());
#else
        const uint32_t error = palette_error(h, row[hi].data(), best);
#endif
        if (error < best) {
          best = error;
          best_e0 = static_cast<uint32_t>(five ? lo : hi);
          best_e1 = static_cast<uint32_t>(five ? hi : lo);
          found = true;
          wide = wide_from(mode);
          hi = std::min(hi, lo + wide);  // the loop's --hi: distances below `wide` only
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
  nearly_uniform += o.nearly_uniform;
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
  bool all_zero = true, all_full = true, exact = true;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!(t.mask >> i & 1u)) continue;
    all_zero = all_zero && t.q[i] <= kBc4UniformSteps;
    all_full = all_full && t.q[i] >= 255 - kBc4UniformSteps;
    exact = exact && (t.q[i] == 0 || t.q[i] == 255);
  }
  ++stats->blocks;
  if (all_zero || all_full) {
    ++(all_zero ? stats->empty : stats->full);
    stats->nearly_uniform += !exact;
    return all_zero ? kEmpty : kFull;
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
  // A level of uniform blocks only stores none (and memcpy's source may not be null).
  if (!stored.empty()) {
    std::memcpy(out->data() + base + groups * sizeof(pcso_bc4_group), stored.data(),
                stored.size() * PCSO_BC4_BLOCK_SIZE);
  }
}

}  // namespace pcso
