// The predicted error of an answer (impostor.h, imp_asset_query_sigma): sigma, an estimate of
// the RMS error of the visibility V against exact ray-traced visibility, from what the query
// knows. Computed beside the answer, from the shaft, node 0's box and planes and the answer's
// value and flags, so the answers themselves never change and callers that do not ask pay
// nothing.
//
// The model (one formula, SigmaModel's coefficients):
//   sigma = (V (1 - V) + floor^2)^p_kind * (spread + spread_floor)^p_spread
//           * exp(c_kind + c_width ln(w / D + 0.01) + c_near / (1 + 4 e / D)
//                 + c_angle (1 - s_best) / (1 - T) + c_contact [contact] + c_partial [partial]
//                 + c_unreliable [flagged])
// - V (1 - V): an answer strictly between 0 and 1 says the shaft straddles an edge of the
//   silhouette, where the cross-sections are least sure; p_kind: rays or cones;
// - spread: the standard deviation of the candidate planes' coverages under the query's
//   weights (CandidateSpread, query.h). Planes that agree on the answer see the same
//   silhouette from their several directions, and the blend of them is likely right; planes
//   that disagree say the answer depends on the direction, which the blend only averages;
// - c_kind: ray, cone from a point, frustum between two balls;
// - w / D: the footprint radius at the box's centre over the box diagonal (cones only): wide
//   footprints average over more of the silhouette and err less;
// - e / D: the nearer end's distance (its ball's surface) to the box over the diagonal: near
//   ends see the orthographic cross-sections' missing perspective;
// - s_best: the largest similarity |dot(d, n)| of a candidate, T the threshold: the angle of
//   the shaft to its nearest plane, 0 on a plane and 1 at the threshold;
// - contact: an end's ball reaches into the box of a one-node asset (grown by its contact
//   margin), answered or not: an end in the box but off the mesh's polytope is answered
//   (IMP_FLAG_ENDPOINT_INSIDE is not set) but near the mesh, and the coefficients were fitted
//   with this term on every such end; for a tree of impostors, IMP_FLAG_ENDPOINT_INSIDE;
//   flagged: any other bit of IMP_FLAG_UNRELIABLE_MASK;
// - partial: the box centre's projection onto the centre line lies outside [t0, t1], so the
//   planes (through the centre) cross the centre line beyond an end: a shaft from inside or
//   beside the object that leaves the box's centre behind it. Such an answer leaves out or
//   misplaces the occluders the planes hold on the wrong side of the end, and errs most: in
//   the eval runs the in-box and contact answers with this term were a third of those
//   regimes' answers and carried two thirds of their errors beyond 2 sigma. Symmetric in the
//   ends, like the answer.
// A culled shaft (visibility exactly 1, the shaft misses the box) has sigma 0; sigma is at
// most 1.
#pragma once

#include <cmath>
#include <cstdint>

#include "asset.h"
#include "query.h"

namespace impostor::detail {

// Fitted by scripts/fit_sigma.py on the queries.csv of `pcso eval` runs (default bake, seed 1)
// on lsys_tree.obj, spot.obj, stanford-bunny.obj and teapot.obj of the project's test data,
// checked on suzanne.ply, fuze.obj and igea_binary.ply (docs/results.md, "Calibrated error",
// has the commands):
//   scripts/fit_sigma.py runs/lsys_tree runs/spot runs/stanford-bunny runs/teapot
// The Gaussian likelihood of the errors, then a coordinate search on the per-regime shares
// within 1 and 2 sigma. c_partial came later, with the other coefficients held: the smallest
// of 0, 0.5, ..., 2.5 that brings every regime of the fitted meshes to 93 % within 2 sigma
// (`scripts/fit_sigma.py --partial-only`).
struct SigmaModel {
  float floor;                                // keeps sigma > 0 at V = 0 or 1
  float kind_ray, kind_point, kind_clusters;  // c_kind: p2p, p2c, c2c shafts
  float width;                                // c_width
  float near;                                 // c_near
  float unreliable;                           // c_unreliable
  float power_ray, power_cones;               // p_kind
  float spread_floor, power_spread;           // the candidates' disagreement
  float angle;                                // c_angle
  float contact;                              // c_contact
  float partial;                              // c_partial
};
constexpr SigmaModel kSigmaModel = {0.066f, 0.882f, -2.449f, -2.607f, -0.453f, 0.314f, 0.103f,
                                    0.413f, 0.472f, 0.047f,  0.225f,  0.321f,  0.937f, 2.0f};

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

// What sigma is computed from besides the answer (imp_sigma_terms, impostor.h, is its public
// view).
struct SigmaTerms {
  uint32_t kind;       // 0: ray, 1: cone from a point, 2: frustum between two balls
  float footprint;     // w / D (0 for rays)
  float end_distance;  // e / D, >= 0
  bool end_in_box;     // a one-node asset's contact term (above)
  bool partial;        // the box centre projects outside [t0, t1] (above)
  float threshold;     // T, the similarity threshold the query used
  CandidateSpread candidates;
};

// The terms of shaft `s` (object space) against asset `a` under the query's params `q`.
inline SigmaTerms sigma_terms(const imp_asset& a, const QueryParams& q, const imp_shaft& s) {
  SigmaTerms t{};
  const Box4& box = a.box;
  const float diagonal = a.diagonal > 0.0f ? a.diagonal : 1.0f;
  const bool ray = s.r0 == 0.0f && s.k == 0.0f && s.c0 == 0.0f && s.c1 == 0.0f && s.c2 == 0.0f;
  t.kind = ray ? 0u : (s.r0 == 0.0f ? 1u : 2u);
  float c = (box.center[0] - s.origin[0]) * s.dir[0] + (box.center[1] - s.origin[1]) * s.dir[1] +
            (box.center[2] - s.origin[2]) * s.dir[2];
  t.partial = c < s.t0 || c > s.t1;
  if (!ray) {
    c = c > s.t0 ? (c < s.t1 ? c : s.t1) : s.t0;
    const float w2 = s.c0 + c * (s.c1 + c * s.c2);
    t.footprint = (w2 > 0.0f ? std::sqrt(w2) : 0.0f) / diagonal;
  }
  float nearest = INFINITY;
  for (const float u : {s.t0, s.t1}) {
    const float p[3] = {s.origin[0] + u * s.dir[0], s.origin[1] + u * s.dir[1],
                        s.origin[2] + u * s.dir[2]};
    const float r = s.r0 + s.k * u;
    const float e = distance_to_box(box, p) - (r > 0.0f ? r : 0.0f);
    nearest = e < nearest ? e : nearest;
  }
  t.end_distance = nearest > 0.0f ? nearest / diagonal : 0.0f;
  t.end_in_box = a.nodes.size() == 1 && endpoint_inside(box, s, a.contact_margin);
  t.threshold = similarity_threshold(a, q);
  t.candidates = candidate_spread(a, q, s);
  return t;
}

// sigma of the answer `visibility` with `flags` from its terms. Finite and >= 0 for any
// finite input, at most 1.
inline float sigma_from_terms(const SigmaTerms& t, float visibility, uint32_t flags) {
  const SigmaModel& m = kSigmaModel;
  const bool ray = t.kind == 0;
  float exponent = ray ? m.kind_ray : (t.kind == 1 ? m.kind_point : m.kind_clusters);
  if (!ray) exponent += m.width * std::log(t.footprint + 0.01f);
  exponent += m.near / (1.0f + 4.0f * t.end_distance);
  if (t.candidates.count > 0 && t.threshold < 1.0f) {
    exponent += m.angle * (1.0f - t.candidates.best_similarity) / (1.0f - t.threshold);
  }
  if (t.end_in_box || (flags & IMP_FLAG_ENDPOINT_INSIDE) != 0) exponent += m.contact;
  if (t.partial) exponent += m.partial;
  if ((flags & IMP_FLAG_UNRELIABLE_MASK & ~IMP_FLAG_ENDPOINT_INSIDE) != 0) exponent += m.unreliable;
  const float v = visibility > 0.0f ? (visibility < 1.0f ? visibility : 1.0f) : 0.0f;
  const float power = ray ? m.power_ray : m.power_cones;
  exponent += power * std::log(v * (1.0f - v) + m.floor * m.floor);
  exponent += m.power_spread * std::log(t.candidates.spread + m.spread_floor);
  const float sigma = std::exp(exponent);
  // An RMS error of a value in [0, 1] is at most 1.
  return std::isfinite(sigma) ? (sigma < 1.0f ? sigma : 1.0f) : 0.0f;
}

// sigma of the answer `visibility` with `flags` to shaft `s` (object space) against asset
// `a`, queried with params `q`.
inline float answer_sigma(const imp_asset& a, const QueryParams& q, const imp_shaft& s,
                          float visibility, uint32_t flags) {
  if ((flags & IMP_FLAG_CULLED) != 0 || !(a.diagonal > 0.0f)) return 0.0f;
  return sigma_from_terms(sigma_terms(a, q, s), visibility, flags);
}

// A product of visibilities V = prod V_i with independent errors: after one more factor v
// with sigma sv, var(V v) = var(V) v^2 + V^2 sv^2 (to first order). `visibility` is the
// product before the factor.
inline float product_variance(float variance, float visibility, float v, float sv) {
  return variance * v * v + visibility * visibility * sv * sv;
}

}  // namespace impostor::detail
