// The predicted error of an answer (impostor.h, imp_asset_query_sigma): sigma, an estimate of
// the RMS error of the visibility V against exact ray-traced visibility, from what the query
// knows. Computed after the answer, from the shaft, the asset's box and the answer's value and
// flags, so the answers themselves never change and callers that do not ask pay nothing.
//
// The model (one formula, nine coefficients):
//   sigma = (V (1 - V) + floor^2)^p_kind * exp(c_kind + c_width ln(w / D + 0.01)
//                                            + c_near / (1 + 4 e / D) + c_unreliable [flagged])
// - V (1 - V): an answer strictly between 0 and 1 says the shaft straddles an edge of the
//   silhouette, where the cross-sections are least sure (for a ray, whose true answer is 0 or
//   1, p = 1/2 would be the RMS error of a calibrated coin); p_kind: rays or cones;
// - c_kind: ray, cone from a point, frustum between two balls;
// - w / D: the footprint radius at the box's centre over the box diagonal (cones only): wide
//   footprints average over more of the silhouette and err less;
// - e / D: the nearer end's distance (its ball's surface) to the box over the diagonal: near
//   ends see the orthographic cross-sections' missing perspective;
// - flagged: any bit of IMP_FLAG_UNRELIABLE_MASK.
// A culled shaft (visibility exactly 1, the shaft misses the box) has sigma 0; sigma is at
// most 1.
#pragma once

#include <cmath>
#include <cstdint>

#include "asset.h"

namespace impostor::detail {

// Fitted by scripts/fit_sigma.py on the queries.csv of `pcso eval` runs (default bake, seed 1)
// on lsys_tree.obj, spot.obj and stanford-bunny.obj of the project's test data
// (docs/results.md, "Calibrated error", has the commands): the Gaussian likelihood of the
// errors, one offset each for rays and cones so that every regime keeps 93.5 % of its errors
// within 2 sigma, then a coordinate search on the per-regime shares within 1 and 2 sigma.
struct SigmaModel {
  float floor;                                // keeps sigma > 0 at V = 0 or 1
  float kind_ray, kind_point, kind_clusters;  // c_kind: p2p, p2c, c2c shafts
  float width;                                // c_width
  float near;                                 // c_near
  float unreliable;                           // c_unreliable
  float power_ray, power_cones;               // p_kind
};
constexpr SigmaModel kSigmaModel = {0.070f, -0.105f, -3.963f, -3.697f, -0.673f,
                                    0.257f, 0.808f,  0.320f,  0.374f};

// Distance from p to the box (0 inside).
inline float distance_to_box(const Box4& box, const float p[3]) {
  float d2 = 0.0f;
  for (int i = 0; i < 3; ++i) {
    const float below = box.lo[i] - p[i], above = p[i] - box.hi[i];
    const float out = below > 0.0f ? below : (above > 0.0f ? above : 0.0f);
    d2 += out * out;
  }
  return std::sqrt(d2);
}

// sigma of the answer `visibility` with `flags` to shaft `s` (object space) against the asset
// whose node 0 has box `box` and diagonal `diagonal`. Finite and >= 0 for any finite input.
inline float answer_sigma(const Box4& box, float diagonal, const imp_shaft& s, float visibility,
                          uint32_t flags) {
  if ((flags & IMP_FLAG_CULLED) != 0 || !(diagonal > 0.0f)) return 0.0f;
  const SigmaModel& m = kSigmaModel;
  const bool ray = s.r0 == 0.0f && s.k == 0.0f && s.c0 == 0.0f && s.c1 == 0.0f && s.c2 == 0.0f;
  float exponent = ray ? m.kind_ray : (s.r0 == 0.0f ? m.kind_point : m.kind_clusters);
  if (!ray) {
    float t = (box.center[0] - s.origin[0]) * s.dir[0] + (box.center[1] - s.origin[1]) * s.dir[1] +
              (box.center[2] - s.origin[2]) * s.dir[2];
    t = t > s.t0 ? (t < s.t1 ? t : s.t1) : s.t0;
    const float w2 = s.c0 + t * (s.c1 + t * s.c2);
    const float w = w2 > 0.0f ? std::sqrt(w2) : 0.0f;
    exponent += m.width * std::log(w / diagonal + 0.01f);
  }
  float nearest = INFINITY;
  for (const float t : {s.t0, s.t1}) {
    const float p[3] = {s.origin[0] + t * s.dir[0], s.origin[1] + t * s.dir[1],
                        s.origin[2] + t * s.dir[2]};
    const float r = s.r0 + s.k * t;
    const float e = distance_to_box(box, p) - (r > 0.0f ? r : 0.0f);
    nearest = e < nearest ? e : nearest;
  }
  nearest = nearest > 0.0f ? nearest : 0.0f;
  exponent += m.near / (1.0f + 4.0f * nearest / diagonal);
  if ((flags & IMP_FLAG_UNRELIABLE_MASK) != 0) exponent += m.unreliable;
  const float v = visibility > 0.0f ? (visibility < 1.0f ? visibility : 1.0f) : 0.0f;
  const float power = ray ? m.power_ray : m.power_cones;
  const float sigma = std::exp(exponent + power * std::log(v * (1.0f - v) + m.floor * m.floor));
  // An RMS error of a value in [0, 1] is at most 1.
  return std::isfinite(sigma) ? (sigma < 1.0f ? sigma : 1.0f) : 0.0f;
}

// The sigma of an asset query's answer (node 0's box).
inline float answer_sigma(const imp_asset& a, const imp_shaft& s, float visibility,
                          uint32_t flags) {
  return answer_sigma(a.box, a.diagonal, s, visibility, flags);
}

// A product of visibilities V = prod V_i with independent errors: after one more factor v
// with sigma sv, var(V v) = var(V) v^2 + V^2 sv^2 (to first order). `visibility` is the
// product before the factor.
inline float product_variance(float variance, float visibility, float v, float sv) {
  return variance * v * v + visibility * visibility * sv * sv;
}

}  // namespace impostor::detail
