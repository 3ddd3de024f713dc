#include "coherent_order.h"

#include <array>

namespace impostor::detail {
namespace {

constexpr uint32_t kBitsPerAxis = 10;
constexpr uint32_t kCells = 1u << kBitsPerAxis;
constexpr uint32_t kRadixBits = 10;  // three passes over the 30-bit codes
constexpr uint32_t kBuckets = 1u << kRadixBits;

// The 10 bits of v spread to every third bit.
uint32_t spread3(uint32_t v) {
  v &= 0x3ffu;
  v = (v | (v << 16)) & 0x030000ffu;
  v = (v | (v << 8)) & 0x0300f00fu;
  v = (v | (v << 4)) & 0x030c30c3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

// The cell of x along an axis starting at lo with `scale` cells per unit; NaN and values
// below lo give 0.
uint32_t cell(float x, float lo, float scale) {
  const float f = (x - lo) * scale;
  return f > 0.0f ? (f < float(kCells - 1) ? static_cast<uint32_t>(f) : kCells - 1) : 0u;
}

}  // namespace

std::vector<uint32_t> morton_order(const imp_shaft* shafts, uint32_t count, const float lo[3],
                                   const float hi[3]) {
  float scale[3];
  for (int a = 0; a < 3; ++a) {
    const float extent = hi[a] - lo[a];
    scale[a] = extent > 0.0f ? float(kCells) / extent : 0.0f;
  }
  std::vector<uint32_t> keys(count), order(count), next_keys(count), next_order(count);
  for (uint32_t i = 0; i < count; ++i) {
    const float* o = shafts[i].origin;
    keys[i] = spread3(cell(o[0], lo[0], scale[0])) | spread3(cell(o[1], lo[1], scale[1])) << 1 |
              spread3(cell(o[2], lo[2], scale[2])) << 2;
    order[i] = i;
  }
  // Least significant digit first; each pass is stable, so equal codes keep index order.
  for (uint32_t shift = 0; shift < 3 * kBitsPerAxis; shift += kRadixBits) {
    std::array<uint32_t, kBuckets> start{};
    for (uint32_t i = 0; i < count; ++i) ++start[keys[i] >> shift & (kBuckets - 1)];
    uint32_t sum = 0;
    for (uint32_t& s : start) {
      const uint32_t n = s;
      s = sum;
      sum += n;
    }
    for (uint32_t i = 0; i < count; ++i) {
      const uint32_t at = start[keys[i] >> shift & (kBuckets - 1)]++;
      next_keys[at] = keys[i];
      next_order[at] = order[i];
    }
    keys.swap(next_keys);
    order.swap(next_order);
  }
  return order;
}

}  // namespace impostor::detail
