// The shaft query against one impostor, and the asset query entry points.
//
// Hot path: no allocation, no virtual call, no validation (the asset was validated at open,
// the shaft's invariants are the constructors'), one pass over the planes. Everything is in
// float: inputs are float, and the answer is an estimate good to about 1e-2 anyway.
#include <cmath>
#include <cstring>

#include "error.h"
#include "query.h"
#include "sampling.h"

namespace impostor::detail {
namespace {

constexpr float kPi = 3.14159265358979f;

constexpr uint32_t kBit[32] = {1u << 0,  1u << 1,  1u << 2,  1u << 3,  1u << 4,  1u << 5,  1u << 6,
                               1u << 7,  1u << 8,  1u << 9,  1u << 10, 1u << 11, 1u << 12, 1u << 13,
                               1u << 14, 1u << 15, 1u << 16, 1u << 17, 1u << 18, 1u << 19, 1u << 20,
                               1u << 21, 1u << 22, 1u << 23, 1u << 24, 1u << 25, 1u << 26, 1u << 27,
                               1u << 28, 1u << 29, 1u << 30, 1u << 31};

// Index of the lowest set bit of a non-zero mask.
inline uint32_t lowest_bit(uint32_t mask) {
#if defined(__GNUC__)
  return static_cast<uint32_t>(__builtin_ctz(mask));
#else
  uint32_t i = 0;
  while (!(mask & 1u)) {
    mask >>= 1;
    ++i;
  }
  return i;
#endif
}

// Step 1: the Minkowski cull, plus the regime flags that depend on the box. Returns false
// when the centre line misses the grown box within [t0, t1].
inline bool cull_and_classify(const imp_asset& a, const imp_shaft& s, uint32_t& flags) {
  float lo[3], hi[3];
  if (!grown_box_hit(a.bbox_min, a.bbox_max, a.bbox_center, s, lo, hi)) return false;
  bool inside0 = true, inside1 = true;
  for (int i = 0; i < 3; ++i) {
    const float p0 = s.origin[i] + s.t0 * s.dir[i], p1 = s.origin[i] + s.t1 * s.dir[i];
    inside0 = inside0 && p0 >= lo[i] && p0 <= hi[i];
    inside1 = inside1 && p1 >= lo[i] && p1 <= hi[i];
  }
  if (inside0 || inside1) flags |= IMP_FLAG_ENDPOINT_INSIDE;
  if (s.t1 - s.t0 < a.diagonal) flags |= IMP_FLAG_SHORT_SHAFT;
  return true;
}

// Step 3, the pyramid part: coverage at plane coordinates (u, v) for a shaft of `width`.
inline float pyramid_coverage(const imp_asset& a, const Plane& plane, float u, float v, float width,
                              const QueryParams& q, uint32_t& flags) {
  const Level* levels = &a.levels[plane.first_level];
  const uint32_t count = a.level_count;
  if (!(width > 0.0f)) return sample_bilinear(levels[0], u, v);
  if (width > plane.wide_radius) {
    // Wider than the pyramid. The top level alone would stop the value at a blur of R_top
    // and over-estimate occlusion for ever wider shafts; the shaft's disc covers the whole
    // silhouette in the limit, so occlusion tends to A / (pi w^2). With q = R_top / w:
    //   c = q^4 c_top + (1 - q^2) min(1, A / (pi w^2))
    // is c_top at w = R_top, within [0, 1] (q^4 <= q^2), and its q^4 term vanishes faster
    // than the limit, so c / limit -> 1.
    flags |= IMP_FLAG_WIDER_THAN_PYRAMID;
    const float top = sample_bilinear(levels[count - 1], u, v);
    if (q.wide_clamp_top) return top;
    const float ratio = plane.wide_radius / width;
    const float q2 = ratio * ratio;
    const float area_ratio = plane.covered_area / (kPi * width * width);
    const float limit = area_ratio < 1.0f ? area_ratio : 1.0f;
    return q2 * q2 * top + (1.0f - q2) * limit;
  }
  // The two levels whose blur radii bracket the width: radii are non-decreasing (equal
  // neighbours are stepped over, so the division below is by a positive number). Under the
  // kernel rule R_l = 2^(l-1) R_1, so the exponent of width / R_1 guesses l; the loops only
  // correct it (for radii that are not exact powers of two) and normally run zero times.
  uint32_t l = 0;
  const float ratio = width * plane.inv_radius1;
  if (ratio >= 1.0f) {
    const int32_t exponent = static_cast<int32_t>((float_to_bits(ratio) >> 23) & 0xffu) - 127;
    l = static_cast<uint32_t>(exponent) + 1u < count ? static_cast<uint32_t>(exponent) + 1u
                                                     : count - 1;
  }
  while (l > 0 && levels[l].radius > width) --l;
  while (l + 1 < count && levels[l + 1].radius <= width) ++l;
  if (l + 1 >= count) return sample_bilinear(levels[count - 1], u, v);
  const float r_lo = levels[l].radius, r_hi = levels[l + 1].radius;
  const float f = (width - r_lo) / (r_hi - r_lo);
  const float c_lo = sample_bilinear(levels[l], u, v);
  if (f <= 0.0f) return c_lo;
  const float c_hi = sample_bilinear(levels[l + 1], u, v);
  return c_lo + f * (c_hi - c_lo);
}

// Step 3: one plane's coverage c_j. `dn` = dot(d, n_j), `oc` = origin - centre.
inline float plane_coverage(const imp_asset& a, const QueryParams& q, const imp_shaft& s,
                            uint32_t j, float dn, const float oc[3], uint32_t& flags) {
  const Plane& plane = a.planes[j];
  if (std::fabs(dn) < 1e-8f) return 0.0f;  // centre line parallel to the plane
  const float t =
      -(oc[0] * plane.normal[0] + oc[1] * plane.normal[1] + oc[2] * plane.normal[2]) / dn;
  if (!(t >= s.t0 && t <= s.t1)) return 0.0f;
  const float x = oc[0] + t * s.dir[0], y = oc[1] + t * s.dir[1], z = oc[2] + t * s.dir[2];
  const float u = x * plane.axis_u[0] + y * plane.axis_u[1] + z * plane.axis_u[2];
  const float v = x * plane.axis_v[0] + y * plane.axis_v[1] + z * plane.axis_v[2];
  float width;
  if (q.level_by_envelope) {
    width = s.r0 + s.k * t;
  } else {
    const float w2 = s.c0 + t * (s.c1 + t * s.c2);
    width = w2 > 0.0f ? std::sqrt(w2) : 0.0f;
  }
  return pyramid_coverage(a, plane, u, v, width, q, flags);
}

}  // namespace

imp_result resolve_query_config(const imp_query_config* config, QueryParams& params) {
  imp_query_config c = imp_query_config_default();
  if (config != nullptr) {
    if (config->struct_size < 2 * sizeof(uint32_t)) return IMP_ERROR_INVALID_ARGUMENT;
    std::memcpy(&c, config, config->struct_size < sizeof c ? config->struct_size : sizeof c);
  }
  if (!(c.similarity_threshold >= 0.0f && c.similarity_threshold <= 1.0f) ||
      c.level_selection > IMP_LEVEL_BY_ENVELOPE || c.fallback > IMP_FALLBACK_UNOCCLUDED ||
      c.fallback_plane_count < 1 || c.fallback_plane_count > kMaxFallbackPlanes ||
      c.wide_rule > IMP_WIDE_CLAMP_TOP) {
    return IMP_ERROR_INVALID_ARGUMENT;
  }
  params.threshold = c.similarity_threshold;
  params.level_by_envelope = c.level_selection == IMP_LEVEL_BY_ENVELOPE;
  params.fallback_unoccluded = c.fallback == IMP_FALLBACK_UNOCCLUDED;
  params.fallback_plane_count = c.fallback_plane_count;
  params.wide_clamp_top = c.wide_rule == IMP_WIDE_CLAMP_TOP;
  return IMP_OK;
}

float occlusion(const imp_asset& a, const QueryParams& q, const imp_shaft& s, uint32_t& flags) {
  if (!cull_and_classify(a, s, flags)) {
    flags |= IMP_FLAG_CULLED;
    return 0.0f;
  }
  const float oc[3] = {s.origin[0] - a.center[0], s.origin[1] - a.center[1],
                       s.origin[2] - a.center[2]};
  const float dx = s.dir[0], dy = s.dir[1], dz = s.dir[2];
  const float* nx = a.normal_x.data();
  const float* ny = a.normal_y.data();
  const float* nz = a.normal_z.data();
  const uint32_t count = a.plane_count;

  // Steps 2 and 4: occlusion = sum(s_j c_j) / sum(s_j) over the candidates. Candidates are
  // gathered without a branch (which plane passes is unpredictable, and a mispredicted branch
  // per plane costs more than the dot product), a chunk of planes at a time.
  float weighted = 0.0f, weight_sum = 0.0f;
  // Normals are stored SoA and zero-padded to a multiple of 8, so the dot products vectorise
  // without a scalar tail.
  constexpr uint32_t kChunk = 32, kBlock = 8;
  for (uint32_t first = 0; first < count; first += kChunk) {
    const uint32_t n = count - first < kChunk ? count - first : kChunk;
    float dn[kChunk] = {};  // (only [0, end - first) is read; GCC cannot tell)
    uint32_t mask = 0;
    const uint32_t end = first + (n + kBlock - 1) / kBlock * kBlock;
    for (uint32_t j = first; j < end; ++j) dn[j - first] = dx * nx[j] + dy * ny[j] + dz * nz[j];
    for (uint32_t j = 0; j < end - first; ++j) {  // a select and an OR reduction: vectorises
      mask |= std::fabs(dn[j]) >= q.threshold ? kBit[j] : 0u;
    }
    if (n < kChunk) mask &= (1u << n) - 1u;  // the zero padding passes a threshold of 0
    while (mask != 0) {
      const uint32_t j = lowest_bit(mask);
      mask &= mask - 1;
      const float sim = std::fabs(dn[j]);
      weight_sum += sim;
      weighted += sim * plane_coverage(a, q, s, first + j, dn[j], oc, flags);
    }
  }
  if (weight_sum > 0.0f) return clamp01(weighted / weight_sum);

  // No plane reaches the threshold (a direction in a gap of the plane set): the most similar
  // planes, same weighting, and a flag so the caller can choose rays instead.
  flags |= IMP_FLAG_NO_CANDIDATE;
  if (q.fallback_unoccluded) return 0.0f;
  float best_sim[kMaxFallbackPlanes];
  float best_dn[kMaxFallbackPlanes];
  uint32_t best_index[kMaxFallbackPlanes];
  uint32_t best_count = 0;
  const uint32_t k = q.fallback_plane_count;
  for (uint32_t j = 0; j < count; ++j) {
    const float dn = dx * nx[j] + dy * ny[j] + dz * nz[j];
    const float sim = std::fabs(dn);
    if (best_count == k && !(sim > best_sim[k - 1])) continue;
    uint32_t pos = best_count < k ? best_count++ : k - 1;
    while (pos > 0 && best_sim[pos - 1] < sim) {  // insertion, most similar first
      best_sim[pos] = best_sim[pos - 1];
      best_dn[pos] = best_dn[pos - 1];
      best_index[pos] = best_index[pos - 1];
      --pos;
    }
    best_sim[pos] = sim;
    best_dn[pos] = dn;
    best_index[pos] = j;
  }
  for (uint32_t i = 0; i < best_count; ++i) {
    weight_sum += best_sim[i];
    weighted += best_sim[i] * plane_coverage(a, q, s, best_index[i], best_dn[i], oc, flags);
  }
  return weight_sum > 0.0f ? clamp01(weighted / weight_sum) : 0.0f;
}

}  // namespace impostor::detail

using impostor::detail::clamp01;
using impostor::detail::QueryParams;

extern "C" imp_result imp_asset_query(const imp_asset* asset, const imp_query_config* config,
                                      const imp_shaft* shaft, float* visibility, uint32_t* flags) {
  if (asset == nullptr || shaft == nullptr || visibility == nullptr)
    return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    uint32_t f = 0;
    *visibility = clamp01(1.0f - impostor::detail::occlusion(*asset, q, *shaft, f));
    if (flags != nullptr) *flags = f;
    return IMP_OK;
  });
}

extern "C" imp_result imp_asset_query_batch(const imp_asset* asset, const imp_query_config* config,
                                            const imp_shaft* shafts, size_t count,
                                            float* visibility, uint32_t* flags) {
  if (asset == nullptr || (count > 0 && (shafts == nullptr || visibility == nullptr)))
    return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    for (size_t i = 0; i < count; ++i) {
      uint32_t f = 0;
      visibility[i] = clamp01(1.0f - impostor::detail::occlusion(*asset, q, shafts[i], f));
      if (flags != nullptr) flags[i] = f;
    }
    return IMP_OK;
  });
}
