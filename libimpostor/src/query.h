// The shaft query against one impostor in its object space (cull, candidate planes, one
// trilinear lookup per candidate, weighted mean; docs/guide.md and format/SPEC.md describe
// the method), shared by asset and scene queries.
#pragma once

#include <cmath>
#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "asset.h"
#include "compiler.h"

namespace impostor::detail {

// imp_query_config, checked and resolved once per call (or per batch).
struct QueryParams {
  float threshold;      // when !auto_threshold
  bool auto_threshold;  // IMP_SIMILARITY_AUTO: each asset's own imp_asset::auto_threshold
  bool level_by_envelope;
  bool fallback_unoccluded;
  uint32_t fallback_plane_count;  // 1 .. kMaxFallbackPlanes
  bool wide_clamp_top;
  bool similarity_weights;  // IMP_WEIGHT_SIMILARITY
  // Scene queries only.
  uint32_t instance_mask;
  uint32_t skip_instance;
  float min_visibility;  // in [0, 1]; 0: no early stop
  uint32_t simd;         // imp_simd, resolved (resolve_simd): never IMP_SIMD_AUTO
};

constexpr uint32_t kMaxFallbackPlanes = 8;

// What IMP_SIMILARITY_AUTO means for an asset whose planes cover every direction with
// similarity `covering` (impostor.h): the plane set's own covering, less a margin for the
// baker's sampled estimate of it (100,000 directions, within about 1e-3 of the true
// minimum), and never below the paper's 0.85.
constexpr float kAutoThresholdFloor = 0.85f;
constexpr float kAutoThresholdMargin = 0.002f;
inline float auto_similarity_threshold(float covering) {
  const float t = covering - kAutoThresholdMargin;
  return t > kAutoThresholdFloor ? (t < 1.0f ? t : 1.0f) : kAutoThresholdFloor;
}

inline float similarity_threshold(const imp_asset& a, const QueryParams& q) {
  return q.auto_threshold ? a.auto_threshold : q.threshold;
}

// A candidate's weight is its similarity less this (imp_weighting): the threshold by
// default, so that a plane enters and leaves the candidate set with weight 0 and the
// estimate is continuous in the direction; 0 for the paper's weights.
inline float weight_offset(const QueryParams& q, float threshold) {
  return q.similarity_weights ? 0.0f : threshold;
}

// IMP_OK, or IMP_ERROR_INVALID_ARGUMENT for a config outside its documented ranges.
imp_result resolve_query_config(const imp_query_config* config, QueryParams& params);

// Occlusion in [0, 1] of `shaft` (object space, invariants of imp_shaft assumed) by `asset`;
// ORs the reliability flags of this impostor into `flags`. A hierarchical asset is descended
// from its root: a node answers a shaft whose footprint radius at it reaches its cut-over
// radius and neither of whose ends reaches its box; otherwise its children that the shaft
// meets answer, and their visibilities multiply (blended across the cut-over band).
float occlusion(const imp_asset& asset, const QueryParams& params, const imp_shaft& shaft,
                uint32_t& flags);

// The candidate step of a query once more, for its predicted error (sigma.h): at node 0, the
// same candidates, weights and coverages as the query's (through the scalar sampler, which
// gives the same bits), kept apart instead of summed. Only the sigma entry points call it, so
// plain queries neither change nor pay for it.
struct CandidateSpread {
  uint32_t count;         // candidates (0: no plane reached the threshold)
  float spread;           // standard deviation of their coverages under the query's weights
  float best_similarity;  // the largest |dot(d, n)| among them (0 without candidates)
};
CandidateSpread candidate_spread(const imp_asset& asset, const QueryParams& params,
                                 const imp_shaft& shaft);

// The outcome of the cull.
enum CullResult : uint32_t {
  kCulled = 0,
  kMet = 1,  // the centre line meets the grown box within [t0, t1]
};

// Does the centre line of `s`, within [t0, t1], meet `box` grown on every side by
// max(2 r(t_c), r(t_w))? r(t) = r0 + k t is the envelope radius, t_c the projection of the box
// centre onto the centre line and t_w that of the box's widest corner (the corner farthest
// along d where the envelope widens with t, nearest where it narrows), both clamped to
// [t0, t1].
// - r is linear in t, so r(t_w) is the largest envelope radius over the box's projections.
//   Every point of the envelope lies within r(t) of the centre line's point at its own
//   projection t, so a shaft culled here cannot reach the box: a culled shaft's visibility 1
//   is exact.
// - 2 r(t_c) is the paper's Minkowski cull. It keeps answers continuous at the cull's edge,
//   where the blurred cross-sections still reach past the silhouette. Alone it is not
//   conservative: a shaft that starts at or beside the box and widens across it has r(t_c)
//   far below its radius on the box's far side.
//
// The corner of axis i: hi[i] where d[i] > 0 and the envelope does not narrow (k >= 0), or
// d[i] <= 0 and it narrows; lo[i] elsewhere. (The same test for any input, NaN included, as
// the SSE and lane forms: (d[i] > 0) xor (k < 0).)
inline float widest_corner(const Box4& box, const imp_shaft& s, int i) {
  return (s.dir[i] > 0.0f) != (s.k < 0.0f) ? box.hi[i] : box.lo[i];
}

// The envelope radius at the clamped projection of point p onto the centre line.
inline float radius_at(const imp_shaft& s, const float p[3]) {
  const float* o = s.origin;
  const float* d = s.dir;
  float t = (p[0] - o[0]) * d[0] + (p[1] - o[1]) * d[1] + (p[2] - o[2]) * d[2];
  t = t > s.t0 ? t : s.t0;
  t = t < s.t1 ? t : s.t1;
  return s.r0 + s.k * t;
}

// The portable form, and the SSE path's fallback for directions with a zero component
// (whose axis has no slab: it passes when the origin lies within [lo, hi] on it).
inline CullResult cull_box_portable(const Box4& box, const imp_shaft& s) {
  const float* o = s.origin;
  const float* d = s.dir;
  const float wide[3] = {widest_corner(box, s, 0), widest_corner(box, s, 1),
                         widest_corner(box, s, 2)};
  const float r_center = radius_at(s, box.center), r_wide = radius_at(s, wide);
  // max(max(r_wide, 2 r_center), 0) with maxps's operand order: a > b ? a : b.
  float grow = r_center + r_center;
  grow = r_wide > grow ? r_wide : grow;
  grow = grow > 0.0f ? grow : 0.0f;
  float enter = -INFINITY, exit = INFINITY;
  for (int i = 0; i < 3; ++i) {
    const float lo = box.lo[i] - grow, hi = box.hi[i] + grow;
    if (d[i] != 0.0f) {
      const float inv = 1.0f / d[i];
      const float ta = (lo - o[i]) * inv, tb = (hi - o[i]) * inv;
      const float t_min = ta < tb ? ta : tb, t_max = tb > ta ? tb : ta;
      enter = t_min > enter ? t_min : enter;
      exit = t_max < exit ? t_max : exit;
    } else if (o[i] < lo || o[i] > hi) {
      return kCulled;
    }
  }
  const float t_near = enter > s.t0 ? enter : s.t0, t_far = exit < s.t1 ? exit : s.t1;
  return t_near <= t_far ? kMet : kCulled;
}

PCSO_INTERNAL_NOINLINE inline CullResult cull_box_parallel(const Box4& box, const imp_shaft& s) {
  return cull_box_portable(box, s);
}

// The same with the three slabs in one SSE register, lane for lane the same arithmetic.
inline CullResult cull_box(const Box4& box, const imp_shaft& s) {
  static_assert(sizeof(imp_shaft) == 16 * sizeof(float), "imp_shaft is 16 packed floats");
#if defined(__SSE2__)
  // Four-float loads from the shaft: origin[0..2] + dir[0], and dir[0..2] + t0 (the fourth
  // lane is never used). Both stay inside the 64-byte struct.
  const __m128 o = _mm_loadu_ps(s.origin);
  const __m128 d = _mm_loadu_ps(s.dir);
  if ((_mm_movemask_ps(_mm_cmpeq_ps(d, _mm_setzero_ps())) & 7) != 0)
    return cull_box_parallel(box, s);  // an axis without a slab: rare
  // The widest corner (widest_corner): hi where (d > 0) xor (k < 0), lo elsewhere.
  const __m128 lo_box = _mm_load_ps(box.lo), hi_box = _mm_load_ps(box.hi);
  const __m128 take_hi = _mm_xor_ps(_mm_cmpgt_ps(d, _mm_setzero_ps()),
                                    _mm_cmplt_ps(_mm_set1_ps(s.k), _mm_setzero_ps()));
  const __m128 corner = _mm_or_ps(_mm_and_ps(take_hi, hi_box), _mm_andnot_ps(take_hi, lo_box));
  // radius_at of the centre and of the corner: ((x + y) + z), the order of the portable
  // path; then the clamp to [t0, t1].
  auto radius = [&](__m128 point) {
    const __m128 p = _mm_mul_ps(_mm_sub_ps(point, o), d);
    __m128 t = _mm_add_ss(_mm_add_ss(p, _mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1))),
                          _mm_movehl_ps(p, p));
    t = _mm_min_ss(_mm_max_ss(t, _mm_load_ss(&s.t0)), _mm_load_ss(&s.t1));
    return _mm_add_ss(_mm_load_ss(&s.r0), _mm_mul_ss(_mm_load_ss(&s.k), t));
  };
  const __m128 r_center = radius(_mm_load_ps(box.center)), r_wide = radius(corner);
  const __m128 grow1 =
      _mm_max_ss(_mm_max_ss(r_wide, _mm_add_ss(r_center, r_center)), _mm_setzero_ps());
  const __m128 grow = _mm_shuffle_ps(grow1, grow1, _MM_SHUFFLE(0, 0, 0, 0));
  const __m128 lo = _mm_sub_ps(lo_box, grow);
  const __m128 hi = _mm_add_ps(hi_box, grow);
  const __m128 inv = _mm_div_ps(_mm_set1_ps(1.0f), d);
  const __m128 ta = _mm_mul_ps(_mm_sub_ps(lo, o), inv);
  const __m128 tb = _mm_mul_ps(_mm_sub_ps(hi, o), inv);
  // min_ps(a, b) is a < b ? a : b and max_ps(b, a) is b > a ? b : a, the portable selects.
  const __m128 t_min = _mm_min_ps(ta, tb), t_max = _mm_max_ps(tb, ta);
  const __m128 enter =
      _mm_max_ss(_mm_max_ss(t_min, _mm_shuffle_ps(t_min, t_min, _MM_SHUFFLE(1, 1, 1, 1))),
                 _mm_movehl_ps(t_min, t_min));
  const __m128 exit =
      _mm_min_ss(_mm_min_ss(t_max, _mm_shuffle_ps(t_max, t_max, _MM_SHUFFLE(1, 1, 1, 1))),
                 _mm_movehl_ps(t_max, t_max));
  const float t_enter = _mm_cvtss_f32(enter), t_exit = _mm_cvtss_f32(exit);
  const float t_near = t_enter > s.t0 ? t_enter : s.t0, t_far = t_exit < s.t1 ? t_exit : s.t1;
  return t_near <= t_far ? kMet : kCulled;
#else
  return cull_box_portable(box, s);
#endif
}

// IMP_FLAG_ENDPOINT_INSIDE: does an end of the shaft, the ball of radius r(t) about
// o + t d for t = t0 and t = t1, reach into `box` grown by `margin`? (Contact and self
// shadow: the end is on or in the object.) The margin catches points a renderer has offset
// off a surface; the grown box of the cull would also flag the far ends of wide cones.
inline bool endpoint_inside(const Box4& box, const imp_shaft& s, float margin) {
#if defined(__SSE2__)
  // x, y, z in the lanes of one register (the loads of cull_box), both ends at once; lane
  // for lane the portable arithmetic, and an end is inside when its first three lanes are.
  const __m128 o = _mm_loadu_ps(s.origin), d = _mm_loadu_ps(s.dir);
  const __m128 lo = _mm_load_ps(box.lo), hi = _mm_load_ps(box.hi);
  // (r0 + k t0, r0 + k t1) in lanes 0 and 1, then max(r, 0) + margin: r > 0 ? r : 0 (maxps
  // returns its second operand, 0, for a NaN r).
  const __m128 t01 = _mm_unpacklo_ps(_mm_set_ss(s.t0), _mm_set_ss(s.t1));
  const __m128 r = _mm_add_ps(_mm_set1_ps(s.r0), _mm_mul_ps(_mm_set1_ps(s.k), t01));
  const __m128 grow = _mm_add_ps(_mm_max_ps(r, _mm_setzero_ps()), _mm_set1_ps(margin));
  const __m128 grow0 = _mm_shuffle_ps(grow, grow, _MM_SHUFFLE(0, 0, 0, 0));
  const __m128 grow1 = _mm_shuffle_ps(grow, grow, _MM_SHUFFLE(1, 1, 1, 1));
  const __m128 x0 = _mm_add_ps(o, _mm_mul_ps(_mm_shuffle_ps(t01, t01, _MM_SHUFFLE(0, 0, 0, 0)), d));
  const __m128 x1 = _mm_add_ps(o, _mm_mul_ps(_mm_shuffle_ps(t01, t01, _MM_SHUFFLE(1, 1, 1, 1)), d));
  const __m128 in0 =
      _mm_and_ps(_mm_cmpge_ps(x0, _mm_sub_ps(lo, grow0)), _mm_cmple_ps(x0, _mm_add_ps(hi, grow0)));
  const __m128 in1 =
      _mm_and_ps(_mm_cmpge_ps(x1, _mm_sub_ps(lo, grow1)), _mm_cmple_ps(x1, _mm_add_ps(hi, grow1)));
  const int mask0 = _mm_movemask_ps(in0), mask1 = _mm_movemask_ps(in1);
  return ((mask0 & 7) == 7) | ((mask1 & 7) == 7);
#else
  for (const float t : {s.t0, s.t1}) {
    const float r = s.r0 + s.k * t;
    const float grow = (r > 0.0f ? r : 0.0f) + margin;
    bool inside = true;
    for (int i = 0; i < 3; ++i) {
      const float x = s.origin[i] + t * s.dir[i];
      inside = inside && x >= box.lo[i] - grow && x <= box.hi[i] + grow;
    }
    if (inside) return true;
  }
  return false;
#endif
}

// For a shaft with an end in the box of node `node` (endpoint_inside): does an end (its ball,
// grown by the node's contact margin) also reach into the polytope that bounds the node's
// mesh (object_bound.h)? An end outside it has the whole mesh on the far side of a plane
// through it, so the centre line meets the mesh only on one side of the end, as an end
// outside the box does: the cross-sections answer it. True where no polytope is known
// (degenerate, out of memory). The same out-of-line code for every path, so that scalar and
// SIMD batches flag the same shafts.
bool end_in_mesh_bound(const imp_asset& a, uint32_t node, const imp_shaft& s);

// Step 1: the Minkowski cull, plus the regime flags that depend on the box. Returns false
// when the centre line misses the grown box within [t0, t1].
PCSO_INTERNAL_ALWAYS_INLINE bool cull_and_classify(const imp_asset& a, const imp_shaft& s,
                                                   uint32_t& flags) {
  if (cull_box(a.box, s) == kCulled) return false;
  if (endpoint_inside(a.box, s, a.contact_margin) && end_in_mesh_bound(a, 0, s))
    flags |= IMP_FLAG_ENDPOINT_INSIDE;
  if (s.t1 - s.t0 < a.diagonal) flags |= IMP_FLAG_SHORT_SHAFT;
  return true;
}

// The cell of face `face` at continuous cell coordinates (fu, fv): clamped before the
// conversion, NaN to 0, so that a zero direction finds a cell too.
inline uint32_t table_cell(const CandidateTable& t, uint32_t face, float fu, float fv) {
  fu = fu > 0.0f ? (fu < t.last ? fu : t.last) : 0.0f;
  fv = fv > 0.0f ? (fv < t.last ? fv : t.last) : 0.0f;
  return (face * t.side + static_cast<uint32_t>(fv)) * t.side + static_cast<uint32_t>(fu);
}

// The planes a query tests: through the candidate table (asset.h), the list of the cell of
// the shaft's direction; every plane (kEveryPlane) where the full scan answers (no table, an
// explicit threshold, or a direction longer than the table allows). Only the automatic
// threshold uses the table: an explicit one, even the same value, scans every plane, which
// is what the tests compare the table against.
constexpr uint32_t kEveryPlane = 0xffffffffu;
inline uint32_t candidate_cell(const imp_asset& a, const QueryParams& q, const imp_shaft& s) {
  const CandidateTable& t = a.candidates;
  if (!q.auto_threshold || t.side == 0) return kEveryPlane;
  const float x = s.dir[0], y = s.dir[1], z = s.dir[2];
  // Longer than the table's bound. (NaN goes on: it finds no candidate either way.)
  if (x * x + y * y + z * z > kCandidateMaxLength2) return kEveryPlane;
  const float ax = std::fabs(x), ay = std::fabs(y), az = std::fabs(z);
  // The face of the largest component, and the other two in cyclic order (asset.h); the
  // division by the signed major component folds d and -d onto the same cell.
  // Selected without a branch (the face of a random direction is unpredictable): face 0 when
  // x is the largest, else 1 when y is at least z, else 2.
  const bool x_major = (ax >= ay) & (ax >= az);
  const uint32_t face = static_cast<uint32_t>(!x_major) * (1u + static_cast<uint32_t>(!(ay >= az)));
  const uint32_t face1 = (face + 1) % 3, face2 = (face + 2) % 3;
  const float major = s.dir[face], a1 = s.dir[face1], a2 = s.dir[face2];
  const float inv = 1.0f / major;
  const float fu = (a1 * inv + 1.0f) * t.half_side, fv = (a2 * inv + 1.0f) * t.half_side;
  return table_cell(t, face, fu, fv);
}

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

// Index of the highest set bit of a non-zero mask.
inline uint32_t highest_bit(uint32_t mask) {
#if defined(__GNUC__)
  return 31u - static_cast<uint32_t>(__builtin_clz(mask));
#else
  uint32_t i = 31;
  while (!(mask & 0x80000000u)) {
    mask <<= 1;
    --i;
  }
  return i;
#endif
}

// The shaft's selecting width at t along its centre line: the envelope radius r(t) or the
// spread sqrt(w^2(t)) (imp_level_selection); what picks a pyramid level, and what decides
// whether a node of a hierarchical asset answers or its children do.
inline float selecting_width(const QueryParams& q, const imp_shaft& s, float t) {
  if (q.level_by_envelope) return s.r0 + s.k * t;
  const float w2 = s.c0 + t * (s.c1 + t * s.c2);
  return w2 > 0.0f ? std::sqrt(w2) : 0.0f;
}

// A hierarchical asset blends a node's answer with its children's product across footprint
// radii [kCutoverBand c, c] of the node's cut-over radius c (the node alone above, the
// children alone below), so that answers are continuous in the shaft's width. The baker
// keeps every node's levels down to kCutoverBand c.
constexpr float kCutoverBand = static_cast<float>(PCSO_CUTOVER_BAND);  // pcso_format.h

// The weight of a node's own answer for footprint radius `width`: 0 at and below
// kCutoverBand c, 1 at and above c, linear between (a node with c = 0 always answers).
inline float cutover_weight(float width, float cutover) {
  if (!(width < cutover)) return 1.0f;
  const float low = kCutoverBand * cutover;
  return width > low ? (width - low) / (cutover - low) : 0.0f;
}

// [0, 1], NaN -> 0: the last line of defence for hand-made shafts and odd payloads. The SSE
// form is min(max(x, 0), 1) with maxss's NaN rule (its second operand, 0): the same values
// without a branch.
inline float clamp01(float x) {
#if defined(__SSE2__)
  return _mm_cvtss_f32(_mm_min_ss(_mm_max_ss(_mm_set_ss(x), _mm_setzero_ps()), _mm_set_ss(1.0f)));
#else
  return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f;
#endif
}

}  // namespace impostor::detail
