// The shaft query against one impostor, and the asset query entry points.
//
// Hot path: no allocation, no virtual call, no validation (the asset was validated at open,
// the shaft's invariants are the constructors'), one pass over the planes, and no switch on
// the encoding below the per-query (or per-batch) dispatch: the whole query is instantiated
// per encoding. Everything is in float: inputs are float, and the answer is an estimate good
// to about 1e-2 anyway. The SSE2 paths (every x86-64 build) and the portable ones compute
// the same values; the SSE2 ones keep x, y, z (or t, u, v) in the lanes of one register.
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "asset_validate.h"
#include "error.h"
#include "lanes.h"
#include "query.h"
#include "query_lanes.h"
#include "sampling.h"
#include "sigma.h"

namespace impostor::detail {
namespace {

constexpr float kPi = 3.14159265358979f;

// What every plane of one node's query needs from the shaft: oc = origin - centre (the
// node's, where its planes pass), the direction d, and t_near = -dot(oc, d), where the
// centre line passes nearest the centre (hit_plane), once per node.
struct ShaftFrame {
  float ocx, ocy, ocz, t_near;
#if defined(__SSE2__)
  __m128 oc, d;  // (x, y, z, 0)
#else
  float d[3];
#endif
  ShaftFrame(const Node& n, const imp_shaft& s)
      : ocx(s.origin[0] - n.center[0]),
        ocy(s.origin[1] - n.center[1]),
        ocz(s.origin[2] - n.center[2]),
        t_near(-(ocx * s.dir[0] + ocy * s.dir[1] + ocz * s.dir[2])) {
#if defined(__SSE2__)
    oc = _mm_setr_ps(ocx, ocy, ocz, 0.0f);
    d = _mm_setr_ps(s.dir[0], s.dir[1], s.dir[2], 0.0f);
#else
    for (int k = 0; k < 3; ++k) d[k] = s.dir[k];
#endif
  }
};

// Step 2 for the planes a query tests: their normals structure-of-arrays, readable 4 at a
// time past the last (imp_asset's zero-padded arrays, or a candidate table list followed by
// more lists or the table's padding), and the plane index of entry i.
struct PlaneSet {
  const float *nx, *ny, *nz;
  const uint16_t* index;  // index[i]; null: entry i is plane i
  uint32_t count;
};

// dn[i] = dot(d, n_i) for entries [0, n), n <= kChunk, of normals (nx, ny, nz), and the bit
// set of candidates (|dn| >= threshold), 4 entries per step; the lanes past n are masked
// off. The SSE2 path and the portable one compute the same products in the same order.
constexpr uint32_t kChunk = 32;

PCSO_INTERNAL_ALWAYS_INLINE uint32_t similarities(const float* nx, const float* ny, const float* nz,
                                                  uint32_t n, const imp_shaft& s, float threshold,
                                                  float* dn) {
  uint32_t mask = 0;
#if defined(__SSE2__)
  const __m128 dx = _mm_set1_ps(s.dir[0]), dy = _mm_set1_ps(s.dir[1]), dz = _mm_set1_ps(s.dir[2]);
  const __m128 vt = _mm_set1_ps(threshold);
  const __m128 magnitude = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  for (uint32_t k = 0; k < n; k += 4) {
    const __m128 d = _mm_add_ps(
        _mm_add_ps(_mm_mul_ps(dx, _mm_loadu_ps(nx + k)), _mm_mul_ps(dy, _mm_loadu_ps(ny + k))),
        _mm_mul_ps(dz, _mm_loadu_ps(nz + k)));
    _mm_storeu_ps(dn + k, d);
    // movemask: one bit per lane, the candidate set without a branch per plane (which plane
    // passes is unpredictable).
    mask |= static_cast<uint32_t>(_mm_movemask_ps(_mm_cmpge_ps(_mm_and_ps(d, magnitude), vt))) << k;
  }
#else
  for (uint32_t j = 0; j < (n + 3) / 4 * 4; ++j) {
    dn[j] = s.dir[0] * nx[j] + s.dir[1] * ny[j] + s.dir[2] * nz[j];
    mask |= std::fabs(dn[j]) >= threshold ? 1u << j : 0u;
  }
#endif
  return n < kChunk ? mask & ((1u << n) - 1u) : mask;
}

// Every plane, for the full scan.
inline PlaneSet all_planes(const imp_asset& a) {
  return {a.normal_x.data(), a.normal_y.data(), a.normal_z.data(), nullptr, a.plane_count};
}

// The planes of a candidate table cell (candidate_cell, query.h), or every plane.
inline PlaneSet planes_of_cell(const imp_asset& a, uint32_t cell) {
  if (cell == kEveryPlane) return all_planes(a);
  const CandidateTable& t = a.candidates;
  const uint32_t begin = t.first[cell];
  return {t.normal_x.data() + begin, t.normal_y.data() + begin, t.normal_z.data() + begin,
          t.planes.data() + begin, t.first[cell + 1] - begin};
}

inline PlaneSet candidate_planes(const imp_asset& a, const QueryParams& q, const imp_shaft& s) {
  return planes_of_cell(a, candidate_cell(a, q, s));
}

// Steps 2 and 3's loop, the one candidate loop of every query: visit(plane, dn) for each
// candidate of `set` (|dn| = |dot(d, n)| >= threshold), in increasing plane order (the
// table's lists are sorted), a chunk of entries at a time. What a candidate is turned into
// is the visitor's business: summed at once (the direct query) or recorded for later (the
// batch's pipeline).
template <class Visit>
PCSO_INTERNAL_ALWAYS_INLINE void for_each_candidate(const Plane* planes, const PlaneSet& set,
                                                    const imp_shaft& s, float threshold,
                                                    Visit&& visit) {
  for (uint32_t first = 0; first < set.count; first += kChunk) {
    const uint32_t n = set.count - first < kChunk ? set.count - first : kChunk;
    float dn[kChunk];  // [0, n) written by similarities()
    uint32_t mask =
        similarities(set.nx + first, set.ny + first, set.nz + first, n, s, threshold, dn);
    while (mask != 0) {
      const uint32_t i = lowest_bit(mask);
      mask &= mask - 1;
      const uint32_t j = set.index != nullptr ? set.index[first + i] : first + i;
      visit(planes[j], dn[i]);
    }
  }
}

// Whether the centre line meets plane j (dn = dot(d, n_j) != 0) inside the shaft: at
// t = -dot(oc, n) / dn, the crossing, in [t0, t1] (else the plane contributes nothing; with
// depth, depth_step decides); and
// where the plane is read: the plane coordinates u = dot(x, axis_u), v = dot(x, axis_v) of
// x = oc + t_near d, the centre line's point nearest the node's centre. A plane holds the
// occluders projected along its normal, so every candidate reads the same point of the line,
// each along its own normal, and the read is exact for occluders in the plane through the
// centre across the shaft. Read at its crossing instead, a candidate would see an occluder at
// distance z off it z tan(angle) away from where the shaft meets it, in a direction that
// differs from candidate to candidate; a solid's silhouette read there shrinks by the cosine
// of the angle (a bright bias; docs/results.md, "Where a plane is read"). A file with depth
// starts its parallax step (depth_step) from the crossing, inside [t0, t1] or not, and moves
// to the occluders' depth; that point decides whether the plane counts.
// The plane's frame (columns of the rows n, axis_u, axis_v) times a vector gives the three dot
// products at once. Both paths evaluate the formulas in the same order (that of the scalar
// code before the SSE one), so they give the same bits.
// The plane coordinates of the centre line's point at t.
inline PlanePoint plane_point(const ShaftFrame& f, const Plane& plane, float t) {
#if defined(__SSE2__)
  const __m128 c0 = _mm_load_ps(plane.frame[0]), c1 = _mm_load_ps(plane.frame[1]),
               c2 = _mm_load_ps(plane.frame[2]);
  const __m128 x = _mm_add_ps(f.oc, _mm_mul_ps(_mm_set1_ps(t), f.d));
  return _mm_add_ps(_mm_add_ps(_mm_mul_ps(c0, _mm_shuffle_ps(x, x, _MM_SHUFFLE(0, 0, 0, 0))),
                               _mm_mul_ps(c1, _mm_shuffle_ps(x, x, _MM_SHUFFLE(1, 1, 1, 1)))),
                    _mm_mul_ps(c2, _mm_shuffle_ps(x, x, _MM_SHUFFLE(2, 2, 2, 2))));  // (., u, v, 0)
#else
  const float x[3] = {f.ocx + t * f.d[0], f.ocy + t * f.d[1], f.ocz + t * f.d[2]};
  PlanePoint p;
  p.u = x[0] * plane.frame[0][1] + x[1] * plane.frame[1][1] + x[2] * plane.frame[2][1];
  p.v = x[0] * plane.frame[0][2] + x[1] * plane.frame[1][2] + x[2] * plane.frame[2][2];
  return p;
#endif
}

inline bool hit_plane(const ShaftFrame& f, const Plane& plane, float dn, const imp_shaft& s,
                      float& t, PlanePoint& p) {
  const float on =
      plane.frame[0][0] * f.ocx + plane.frame[1][0] * f.ocy + plane.frame[2][0] * f.ocz;
  t = -on / dn;
  if (!(t >= s.t0 && t <= s.t1) && plane.depth == nullptr) return false;
  p = plane_point(f, plane, plane.depth != nullptr ? t : f.t_near);
  return true;
}

// The highest level in [lowest, top] whose blur radius is at most `width` (lowest when none
// is): radii are non-decreasing, so it is where a walk up from `lowest` stops. Under the
// kernel rule R_l = 2^(l-1) R_1, so the exponent of width / R_1 gives l without a loop or a
// branch (a select); the loops only correct it for radii that are not exact powers of two,
// and normally run zero times. NaN gives lowest.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t level_at(const Plane& plane, uint32_t lowest, uint32_t top,
                                              float width) {
  const Level* levels = plane.levels;
  const float ratio = width * plane.inv_radius1;
  const uint32_t guess = (float_to_bits(ratio) >> 23) - 126u;  // exponent + 1 when ratio >= 1
  uint32_t l = ratio >= 1.0f ? (guess < top ? guess : top) : 0u;
  l = l > lowest ? l : lowest;
  while (l > lowest && levels[l].radius > width) --l;
  while (l < top && levels[l + 1].radius <= width) ++l;
  return l;
}

// The depth channel's mean occluder depth along the normal at p, from levels[l] and, with
// weight blend > 0, levels[l + 1]: the premultiplied depth d and the coverage c, each blended,
// give z = h (2 d - c) / c (SPEC.md), the coverage-weighted mean of the texels' depths;
// below kDepthMinCoverage the divisor stays there, so z falls to 0 (no move) continuously
// where nothing is covered. Within [-h, h] (quantisation may leave d a little above c).
// `coverage`, when given, receives c. depth_of: z from the blended d and c.
constexpr float kDepthMinCoverage = 1.0f / 256.0f;

inline float depth_of(const Plane& plane, float d, float c) {
  const float h = plane.depth_range;
  const float z = h * (d + d - c) / (c > kDepthMinCoverage ? c : kDepthMinCoverage);
  return z > -h ? (z < h ? z : h) : -h;
}

template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float depth_at(const Plane& plane, uint32_t l, float blend,
                                           PlanePoint p, float* coverage = nullptr) {
  float d, c;
  lookup_two<Encoding>(plane.depth[l], plane.levels[l], p, d, c);
  if (blend > 0.0f) {
    float d1, c1;
    lookup_two<Encoding>(plane.depth[l + 1], plane.levels[l + 1], p, d1, c1);
    d += blend * (d1 - d);
    c += blend * (c1 - c);
  }
  if (coverage != nullptr) *coverage = c;
  return depth_of(plane, d, c);
}

// The parallax step of a file with depth: from the plane crossing (t, p), move along the
// centre line to where it meets the occluders at the texel's mean depth z (t + z / dn),
// twice. The first read is coarse: between the two depth levels whose blur radii bracket the
// plane's largest parallax (half the node's diagonal times the tangent of the angle between
// the centre line and the normal), so that it finds an occluder the crossing point misses
// and moves continuously with the direction; the second at the finest depth level. t stays
// in [t0, t1]. Returns whether the plane counts: where the second step's point, before the
// clamp, lies in [t0, t1], so that the occluders read are between the shaft's ends. (The
// crossing, which may lie outside [t0, t1] here, is where the plane through the centre is,
// not where a card, a post or the near part of a long object is: from a point beside them a
// shaft can pass through them with its crossing behind its start.) Where the first read finds
// no coverage at all there is no occluder to move to: the read stays at the crossing, the
// crossing decides, and the second read is skipped. `coverage` receives the second read's
// coverage (0 when skipped), the footprint's test of whether anything is covered near the
// point (anisotropic_coverage).
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE bool depth_step_in(const Node& n, const imp_shaft& s,
                                               const ShaftFrame& f, const Plane& plane, float dn,
                                               float& t, PlanePoint& p, float& coverage) {
  const uint32_t top = n.level_end - n.level_begin - 1, first = plane.depth_first;
  const Level* levels = plane.levels;
  const float sine2 = 1.0f - dn * dn;
  const float parallax =
      0.5f * n.diagonal * (sine2 > 0.0f ? std::sqrt(sine2) : 0.0f) / std::fabs(dn);
  const uint32_t l = level_at(plane, first, top, parallax);
  const float r_lo = levels[l].radius;
  const float blend =
      l < top && parallax > r_lo ? (parallax - r_lo) / (levels[l + 1].radius - r_lo) : 0.0f;
  const float t_plane = t;
  for (int step = 0; step < 2; ++step) {
    const float z = step == 0 ? depth_at<Encoding>(plane, l, blend, p, &coverage)
                              : depth_at<Encoding>(plane, first, 0.0f, p, &coverage);
    if (step == 0 && !(coverage > 0.0f)) {
      coverage = 0.0f;
      return t_plane >= s.t0 && t_plane <= s.t1;
    }
    const float moved = t_plane + z / dn;
    if (step == 1 && !(moved >= s.t0 && moved <= s.t1)) return false;
    const float clamped = moved > s.t0 ? moved : s.t0;  // (NaN to t0)
    t = clamped < s.t1 ? clamped : s.t1;
    p = plane_point(f, plane, t);
  }
  return true;
}

// A shaft wider than the pyramid. The top level alone would stop the value at a blur of R_top
// and over-estimate occlusion for ever wider shafts; the shaft's disc covers the whole
// silhouette in the limit, so occlusion tends to A / (pi w^2). With q = R_top / w:
//   c = q^4 c_top + (1 - q^2) min(1, A / (pi w^2))
// is c_top at w = R_top, within [0, 1] (q^4 <= q^2), and its q^4 term vanishes faster than
// the limit, so c / limit -> 1. Out of line: rare, and it keeps the common path short.
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float wide_coverage(const Plane& plane, uint32_t count, PlanePoint p,
                                           float width, const QueryParams& q, uint32_t& flags) {
  flags |= IMP_FLAG_WIDER_THAN_PYRAMID;
  const float top = lookup<Encoding>(plane.levels[count - 1], p);
  if (q.wide_clamp_top) return top;
  const float ratio = plane.wide_radius / width;
  const float q2 = ratio * ratio;
  const float area_ratio = plane.covered_area / (kPi * width * width);
  const float limit = area_ratio < 1.0f ? area_ratio : 1.0f;
  return q2 * q2 * top + (1.0f - q2) * limit;
}

template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float lookup_blend(const Level& lo, const Level& hi, PlanePoint p,
                                               float blend) {
  const float c_lo = lookup<Encoding>(lo, p);
  const float c_hi = lookup<Encoding>(hi, p);
  return c_lo + blend * (c_hi - c_lo);
}

template <uint32_t Encoding>
struct DirectSink {
  float c;
  void value(float v) { c = v; }
  void one(const Level& level, PlanePoint p) { c = lookup<Encoding>(level, p); }
  void two(const Level& lo, const Level& hi, PlanePoint p, float blend) {
    c = lookup_blend<Encoding>(lo, hi, p, blend);
  }
};

// DirectSink with its lookups always inlined: for the depth steps' POPCNT copies (below),
// whose BC4 block fetches count by the instruction only in code compiled into them.
template <uint32_t Encoding>
struct InlineSink : DirectSink<Encoding> {
  PCSO_INTERNAL_ALWAYS_INLINE void one(const Level& level, PlanePoint p) {
    this->c = lookup<Encoding>(level, p);
  }
  PCSO_INTERNAL_ALWAYS_INLINE void two(const Level& lo, const Level& hi, PlanePoint p,
                                       float blend) {
    this->c = lookup_blend<Encoding>(lo, hi, p, blend);
  }
};

// Step 3's level choice: the coverage of a footprint of radius `width` > 0 at p, as the
// lookups that make it (the sink's, below).
template <uint32_t Encoding, class Sink>
PCSO_INTERNAL_ALWAYS_INLINE void footprint_coverage(const Node& n, const QueryParams& q,
                                                    const Plane& plane, PlanePoint p, float width,
                                                    uint32_t& flags, Sink& sink) {
  const Level* levels = plane.levels;
  const uint32_t count = n.level_end - n.level_begin;
  if (width > plane.wide_radius)
    return sink.value(wide_coverage<Encoding>(plane, count, p, width, q, flags));
  // The two levels whose blur radii bracket the width (level_at: equal neighbours are
  // stepped over, so the division below is by a positive number).
  const uint32_t top = count - 1;
  const uint32_t l = level_at(plane, 0, top, width);
  if (l >= top) return sink.one(levels[top], p);
  const float r_lo = levels[l].radius, r_hi = levels[l + 1].radius;
  const float blend = (width - r_lo) / (r_hi - r_lo);
  if (blend <= 0.0f) return sink.one(levels[l], p);
  sink.two(levels[l], levels[l + 1], p, blend);
}

// The anisotropic footprint of a file with depth. Locally the occluders at p are the
// surface w = z(u, v) of the depth channel (w along the normal), of gradient g; a point q of
// the plane (relative to p) lies on the surface at X = (g . q, q), and the shaft's disc of
// radius r perpendicular to d reaches it when |X|^2 - (d . X)^2 <= r^2: the ellipse
// q^T M q <= r^2 with M = I + g g^T - w w^T, w = dn g + (du, dv) (d = (dn, du, dv) in the
// plane's frame). Coverage over that ellipse is the disc's (an affine map carries one onto
// the other): a card seen edge-on by the shaft but not by the plane is a wide strip in the
// plane, and the footprint stretched across it covers as little of it as the disc does of
// the card. Its semi-axes are r / sqrt(eigenvalues of M), their ratio clamped to
// kMaxAnisotropy, the slope to kMaxDepthSlope. Sampled as anisotropic texture filtering
// does: the level from the minor axis, pairs of taps along the major axis whose spread
// matches the ellipse's Gaussian (the kernel's sigma is half the blur radius), summed pair
// by pair so that d and -d give the same bits. g is the central difference of the depth at
// the first depth level, one texel each way (lookup_cross: the four reads of each channel
// share their texel blocks); where one of those four reads is less than
// kGradientMinCoverage covered (a silhouette: the depth there is mostly the fall to 0 of
// z at no coverage) or almost nothing is covered near p (`covered`: the depth step's last
// coverage read, at the first depth level one move before p; then the depth is not read),
// the footprint stays the disc, and so it does where the axes' ratio is under kIsotropic
// (one read instead of a pair of taps an eighth of the minor axis either side; at 1.1, a
// quarter, wide cones lost 3-4 % of their accuracy).
constexpr float kMaxAnisotropy = 16.0f;
constexpr float kMaxDepthSlope = 16.0f;
constexpr float kFootprintMinCoverage = 1.0f / 64.0f;
constexpr float kGradientMinCoverage = 0.15f;
constexpr uint32_t kMaxTapPairs = 16;
constexpr float kIsotropic = 1.03f;

template <uint32_t Encoding, class Sink>
PCSO_INTERNAL_ALWAYS_INLINE float anisotropic_coverage_in(const Node& n, const QueryParams& q,
                                                          const imp_shaft& s, const Plane& plane,
                                                          float dn, PlanePoint p, float width,
                                                          float covered, uint32_t& flags) {
  Sink sink;
  const uint32_t first = plane.depth_first;
  const float h = plane.depth[first].texel_size;
  float z[4], c[4];
  bool reliable = covered > kFootprintMinCoverage;
  if (reliable) {
    // The same points in both channels (one grid).
    const CrossPoints cross = cross_points<Encoding>(plane.levels[first], p, h);
    lookup_cross<Encoding>(plane.levels[first], cross, c);
    reliable = c[0] > kGradientMinCoverage && c[1] > kGradientMinCoverage &&
               c[2] > kGradientMinCoverage && c[3] > kGradientMinCoverage;
    if (reliable) {
      lookup_cross<Encoding>(plane.depth[first], cross, z);
      for (int k = 0; k < 4; ++k) z[k] = depth_of(plane, z[k], c[k]);
    }
  }
  if (!reliable) {
    footprint_coverage<Encoding>(n, q, plane, p, width, flags, sink);
    return sink.c;
  }
  const auto slope = [](float g) {
    return g > -kMaxDepthSlope ? (g < kMaxDepthSlope ? g : kMaxDepthSlope) : -kMaxDepthSlope;
  };
  const float gu = slope((z[0] - z[1]) / (h + h)), gv = slope((z[2] - z[3]) / (h + h));
  const float du =
      plane.frame[0][1] * s.dir[0] + plane.frame[1][1] * s.dir[1] + plane.frame[2][1] * s.dir[2];
  const float dv =
      plane.frame[0][2] * s.dir[0] + plane.frame[1][2] * s.dir[1] + plane.frame[2][2] * s.dir[2];
  const float wu = dn * gu + du, wv = dn * gv + dv;
  const float m00 = 1.0f + gu * gu - wu * wu, m11 = 1.0f + gv * gv - wv * wv;
  const float m01 = gu * gv - wu * wv;
  const float half_trace = 0.5f * (m00 + m11), diff = 0.5f * (m00 - m11);
  const float root = std::sqrt(diff * diff + m01 * m01);
  const float floor_l = 1.0f / (kMaxAnisotropy * kMaxAnisotropy);
  // (Selects, not std::fmax and std::fmin: the same values here, without a call each.)
  const float l_small = half_trace - root > floor_l ? half_trace - root : floor_l;
  const float l_large = half_trace + root > floor_l ? half_trace + root : floor_l;
  const float major_axis = width / std::sqrt(l_small);
  const float major = major_axis < kMaxAnisotropy * width ? major_axis : kMaxAnisotropy * width;
  const float minor_axis = width / std::sqrt(l_large);
  const float minor_capped = minor_axis < major ? minor_axis : major;
  const float minor = minor_capped > major / kMaxAnisotropy ? minor_capped : major / kMaxAnisotropy;
  if (major < kIsotropic * minor) {  // near a disc: its one read, not a pair of taps
    footprint_coverage<Encoding>(n, q, plane, p, width, flags, sink);
    return sink.c;
  }
  // The major axis, the eigenvector of l_small: from the row of M - l_small I that is the
  // longer, (m01, l_small - m00) or (l_small - m11, m01).
  float ax = diff < 0.0f ? l_small - m11 : m01, ay = diff < 0.0f ? m01 : l_small - m00;
  const float norm = std::sqrt(ax * ax + ay * ay);
  ax = norm > 1e-12f ? ax / norm : 1.0f;
  ay = norm > 1e-12f ? ay / norm : 0.0f;
  const float excess = std::ceil(major / minor - 1.0f);
  // (A NaN excess, from a degenerate footprint, takes one pair: no float-to-integer
  // conversion of a NaN.)
  const uint32_t pairs = !(excess >= 1.0f) ? 1u
                                           : (excess > static_cast<float>(kMaxTapPairs)
                                                  ? kMaxTapPairs
                                                  : static_cast<uint32_t>(excess));
  // Taps at +-spacing (j + 1/2), j < P: variance spacing^2 (4 P^2 - 1) / 12, which the
  // kernel's (minor / 2)^2 completes to (major / 2)^2.
  const float spacing =
      std::sqrt(3.0f * (major * major - minor * minor) / static_cast<float>(4 * pairs * pairs - 1));
  float sum = 0.0f;
  for (uint32_t j = 0; j < pairs; ++j) {
    const float o = spacing * (static_cast<float>(j) + 0.5f);
    footprint_coverage<Encoding>(n, q, plane, point_plus(p, o * ax, o * ay), minor, flags, sink);
    const float plus = sink.c;
    footprint_coverage<Encoding>(n, q, plane, point_plus(p, -o * ax, -o * ay), minor, flags, sink);
    sum += plus + sink.c;
  }
  return sum / static_cast<float>(2 * pairs);
}

// A file with depth's two steps out of line, each in two copies: the baseline code, and for
// BC4 on CPUs of the AVX2 path a copy compiled for POPCNT (its block fetches count a block's
// stored predecessors with the instruction: the same counts, so the same answers).
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE bool depth_step(const Node& n, const imp_shaft& s, const ShaftFrame& f,
                                       const Plane& plane, float dn, float& t, PlanePoint& p,
                                       float& coverage) {
  return depth_step_in<Encoding>(n, s, f, plane, dn, t, p, coverage);
}

template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float anisotropic_coverage(const Node& n, const QueryParams& q,
                                                  const imp_shaft& s, const Plane& plane, float dn,
                                                  PlanePoint p, float width, float covered,
                                                  uint32_t& flags) {
  return anisotropic_coverage_in<Encoding, DirectSink<Encoding>>(n, q, s, plane, dn, p, width,
                                                                 covered, flags);
}

#if defined(PCSO_INTERNAL_HAVE_LANES)
PCSO_INTERNAL_NOINLINE PCSO_INTERNAL_POPCNT_FUNCTION bool depth_step_popcnt(
    const Node& n, const imp_shaft& s, const ShaftFrame& f, const Plane& plane, float dn, float& t,
    PlanePoint& p, float& coverage) {
  return depth_step_in<PCSO_ENCODING_BC4>(n, s, f, plane, dn, t, p, coverage);
}

PCSO_INTERNAL_NOINLINE PCSO_INTERNAL_POPCNT_FUNCTION float anisotropic_coverage_popcnt(
    const Node& n, const QueryParams& q, const imp_shaft& s, const Plane& plane, float dn,
    PlanePoint p, float width, float covered, uint32_t& flags) {
  return anisotropic_coverage_in<PCSO_ENCODING_BC4, InlineSink<PCSO_ENCODING_BC4>>(
      n, q, s, plane, dn, p, width, covered, flags);
}
#endif

// Whether the depth steps take their POPCNT copies.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE bool depth_by_popcnt(const QueryParams& q) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  return Encoding == PCSO_ENCODING_BC4 && q.simd == IMP_SIMD_AVX2;
#else
  (void)q;
  return false;
#endif
}

// Step 3: one candidate plane's coverage c_j (dn = dot(d, n_j)), handed to `sink` as the
// lookups that make it: sink.value(c) for a coverage known without a lookup, sink.one(L, p)
// for the bilinear value of level L at p, sink.two(L, L + 1, p, b) for the blend
// (1 - b) L + b (L + 1). DirectSink evaluates at once; the batch's DeferredSink records the
// lookups to load their texels later. kRay: the shaft's selecting width is 0 everywhere,
// so level 0 answers.
template <uint32_t Encoding, bool kRay, class Sink>
PCSO_INTERNAL_ALWAYS_INLINE void plane_coverage(const Node& n, const QueryParams& q,
                                                const imp_shaft& s, const ShaftFrame& f,
                                                const Plane& plane, float dn, uint32_t& flags,
                                                Sink& sink) {
  float t;
  PlanePoint p;
  // (A centre line parallel to the plane contributes nothing.)
  if (std::fabs(dn) < 1e-8f || !hit_plane(f, plane, dn, s, t, p)) return sink.value(0.0f);
  float covered = 0.0f;  // with depth: the coverage near p (depth_step)
  if (plane.depth != nullptr) {
    bool reached;
#if defined(PCSO_INTERNAL_HAVE_LANES)
    if (depth_by_popcnt<Encoding>(q))
      reached = depth_step_popcnt(n, s, f, plane, dn, t, p, covered);
    else
#endif
      reached = depth_step<Encoding>(n, s, f, plane, dn, t, p, covered);
    if (!reached) return sink.value(0.0f);
  }
  if constexpr (kRay) return sink.one(plane.levels[0], p);
  const float width = selecting_width(q, s, t);
  if (!(width > 0.0f)) return sink.one(plane.levels[0], p);
  if (plane.depth != nullptr) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
    if (depth_by_popcnt<Encoding>(q))
      return sink.value(anisotropic_coverage_popcnt(n, q, s, plane, dn, p, width, covered, flags));
#endif
    return sink.value(anisotropic_coverage<Encoding>(n, q, s, plane, dn, p, width, covered, flags));
  }
  footprint_coverage<Encoding>(n, q, plane, p, width, flags, sink);
}

template <uint32_t Encoding, bool kRay>
PCSO_INTERNAL_ALWAYS_INLINE float plane_coverage(const Node& n, const QueryParams& q,
                                                 const imp_shaft& s, const ShaftFrame& f,
                                                 const Plane& plane, float dn, uint32_t& flags) {
  DirectSink<Encoding> sink;
  plane_coverage<Encoding, kRay>(n, q, s, f, plane, dn, flags, sink);
  return sink.c;
}

// No plane reaches the threshold (a direction in a gap of the plane set): the most similar
// planes, weighted by their similarity s_j itself (s_j - T would be negative here), and a
// flag so the caller can choose rays instead. Out of line: it only runs for directions the
// plane set does not cover.
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float fallback_occlusion(const imp_asset& a, const Node& n,
                                                const QueryParams& q, const imp_shaft& s,
                                                const ShaftFrame& frame, uint32_t& flags) {
  flags |= IMP_FLAG_NO_CANDIDATE;
  if (q.fallback_unoccluded) return 0.0f;
  const float dx = s.dir[0], dy = s.dir[1], dz = s.dir[2];
  const float* nx = a.normal_x.data();
  const float* ny = a.normal_y.data();
  const float* nz = a.normal_z.data();
  float best_sim[kMaxFallbackPlanes];
  float best_dn[kMaxFallbackPlanes];
  uint32_t best_index[kMaxFallbackPlanes];
  uint32_t best_count = 0;
  const uint32_t k = q.fallback_plane_count;
  for (uint32_t j = 0; j < a.plane_count; ++j) {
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
  float weighted = 0.0f, weight_sum = 0.0f;
  for (uint32_t i = 0; i < best_count; ++i) {
    weight_sum += best_sim[i];
    weighted += best_sim[i] *
                plane_coverage<Encoding, false>(
                    n, q, s, frame, a.planes[n.first_plane + best_index[i]], best_dn[i], flags);
  }
  return weight_sum > 0.0f ? clamp01(weighted / weight_sum) : 0.0f;
}

// A shaft whose selecting width is 0 everywhere (a ray: every point-to-point shaft) reads
// level 0 at every plane, so its candidates can skip the width and the level choice. Exact:
// the general path computes width 0 for it too.
inline bool is_ray(const QueryParams& q, const imp_shaft& s) {
  return q.level_by_envelope ? (s.r0 == 0.0f && s.k == 0.0f)
                             : (s.c0 == 0.0f && s.c1 == 0.0f && s.c2 == 0.0f);
}

// Steps 2 to 4 over the candidates, summed at once: adds w_j c_j to `weighted` and w_j to
// `weight_sum` for each candidate j, in plane order, with the weight w_j = s_j - offset
// (s_j - T by default, s_j for the paper's weights: weight_offset).
template <uint32_t Encoding, bool kRay>
PCSO_INTERNAL_ALWAYS_INLINE void accumulate_candidates(const imp_asset& a, const Node& n,
                                                       const QueryParams& q, const imp_shaft& s,
                                                       const ShaftFrame& frame, const PlaneSet& set,
                                                       float& weighted, float& weight_sum,
                                                       uint32_t& flags) {
  const float threshold = similarity_threshold(a, q);
  const float offset = weight_offset(q, threshold);
  for_each_candidate(
      &a.planes[n.first_plane], set, s, threshold, [&](const Plane& plane, float dn) {
        const float w = std::fabs(dn) - offset;
        weight_sum += w;
        weighted += w * plane_coverage<Encoding, kRay>(n, q, s, frame, plane, dn, flags);
      });
}

// Steps 2 to 4 against node n's impostor, for a shaft the cull let through, over its
// candidate_planes `set`.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float occlusion_met(const imp_asset& a, const Node& n,
                                                const QueryParams& q, const imp_shaft& s,
                                                const PlaneSet& set, uint32_t& flags) {
  const ShaftFrame frame(n, s);
  float weighted = 0.0f, weight_sum = 0.0f;
  if (is_ray(q, s)) {
    accumulate_candidates<Encoding, true>(a, n, q, s, frame, set, weighted, weight_sum, flags);
  } else {
    accumulate_candidates<Encoding, false>(a, n, q, s, frame, set, weighted, weight_sum, flags);
  }
  if (weight_sum > 0.0f) return clamp01(weighted / weight_sum);
  return fallback_occlusion<Encoding>(a, n, q, s, frame, flags);
}

// One function per encoding for single queries (the scene's too), each with steps 2 to 4
// inlined into it.
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float occlusion_met_one(const imp_asset& a, const Node& n,
                                               const QueryParams& q, const imp_shaft& s,
                                               uint32_t& flags) {
  return occlusion_met<Encoding>(a, n, q, s, candidate_planes(a, q, s), flags);
}

// Where the centre line of `s` passes nearest the centre of `box` (unclamped).
inline float t_nearest_center(const imp_shaft& s, const Box4& box) {
  return (box.center[0] - s.origin[0]) * s.dir[0] + (box.center[1] - s.origin[1]) * s.dir[1] +
         (box.center[2] - s.origin[2]) * s.dir[2];
}

// The footprint radius of `s` at a node: its selecting width where the centre line passes
// nearest the centre of the node's box (t* of the cull, clamped to [t0, t1]).
inline float footprint_at(const QueryParams& q, const imp_shaft& s, const Box4& box) {
  float t = t_nearest_center(s, box);
  t = t > s.t0 ? t : s.t0;
  t = t < s.t1 ? t : s.t1;
  return selecting_width(q, s, t);
}

// What the descent of one shaft through a hierarchical asset shares between its nodes: the
// candidate planes, computed once (they depend on the shaft's direction alone, and every node
// has the file's plane directions), the flags of the nodes visited, and whether an opacity cut
// stopped it (then its answer is partial).
struct Descent {
  const imp_asset& a;
  const QueryParams& q;
  const imp_shaft& s;
  PlaneSet planes;
  uint32_t flags;
  bool stopped;
};

// Visits node n's children that the shaft meets, nearer first when the opacity cut may
// stop the product early (a pair: the order of two factors is the same bits either way).
// visit(c, last) returns false to stop; last: c is the last child in the order.
template <class Visit>
PCSO_INTERNAL_ALWAYS_INLINE void for_each_met_child(const Descent& d, const Node& n,
                                                    bool near_first, Visit&& visit) {
  uint32_t first = n.first_child, second = first + 1;
  if (near_first && n.child_count == 2 &&
      t_nearest_center(d.s, d.a.nodes[second].box) < t_nearest_center(d.s, d.a.nodes[first].box)) {
    first = second;
    second = n.first_child;
  }
  for (uint32_t i = 0; i < n.child_count; ++i) {
    const uint32_t c = n.child_count == 2 ? (i == 0 ? first : second) : n.first_child + i;
    if (cull_box(d.a.nodes[c].box, d.s) == kCulled) continue;
    if (!visit(c, i + 1 == n.child_count)) return;
  }
}

// Occlusion by the subtree of node `index` of a hierarchical asset, for a shaft that meets
// its box: the node's own answer, its children's (1 - product of their visibilities), or
// the blend of both across the cut-over band. A child the shaft misses sees visibility 1.
// cut > 0: the descent may stop once the subtree's visibility falls below it (d.stopped; the
// answer is then the partial one). Recursion is bounded by the tree's depth (validated at
// open).
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float subtree_occlusion(Descent& d, uint32_t index, float cut) {
  const Node& n = d.a.nodes[index];
  const bool end_inside =
      endpoint_inside(n.box, d.s, n.contact_margin) && end_in_mesh_bound(d.a, index, d.s);
  float own_weight = 0.0f;
  if (n.child_count == 0) {
    if (end_inside) d.flags |= IMP_FLAG_ENDPOINT_INSIDE;
    own_weight = 1.0f;
  } else if (!end_inside) {
    own_weight = cutover_weight(footprint_at(d.q, d.s, n.box), n.cutover_radius);
  }
  float own = 0.0f;
  if (own_weight > 0.0f) {
    if (d.s.t1 - d.s.t0 < n.diagonal) d.flags |= IMP_FLAG_SHORT_SHAFT;
    own = occlusion_met<Encoding>(d.a, n, d.q, d.s, d.planes, d.flags);
    if (own_weight == 1.0f) return own;
  }
  // The visibility below which the children's product takes the node's below the cut: the
  // node's is about (1 - w) product + w (1 - own) across the band.
  const float children_cut =
      own_weight > 0.0f ? (cut - own_weight * (1.0f - own)) / (1.0f - own_weight) : cut;
  float visible = 1.0f;
  for_each_met_child(d, n, children_cut > 0.0f, [&](uint32_t c, bool last) {
    visible *= 1.0f - subtree_occlusion<Encoding>(
                          d, c, children_cut > 0.0f ? children_cut / visible : 0.0f);
    if (d.stopped) return false;  // its answer is partial, so is this one
    if (!last && visible < children_cut) d.stopped = true;
    return !d.stopped;
  });
  const float below = 1.0f - visible;
  return below + own_weight * (own - below);
}

// How far below the cut a stopped descent's answer must be to stand: more than the rounding
// of the products and blends it left out could move it (answers at or above the cut are the
// full descent's, bit for bit).
constexpr float kStopMargin = 1.0f / 65536.0f;

// A hierarchical asset's query: the root's cull (as a single impostor's), then the descent,
// with q.min_visibility as its opacity cut.
template <uint32_t Encoding>
float tree_occlusion(const imp_asset& a, const QueryParams& q, const imp_shaft& s,
                     uint32_t& flags) {
  if (cull_box(a.box, s) == kCulled) {
    flags |= IMP_FLAG_CULLED;
    return 0.0f;
  }
  Descent d{a, q, s, candidate_planes(a, q, s), 0u, false};
  float occ = subtree_occlusion<Encoding>(d, 0, q.min_visibility);
  if (d.stopped && !(clamp01(1.0f - occ) + kStopMargin < q.min_visibility)) {
    // Too near the cut to be sure the full answer is below it: the full descent.
    d.flags = 0;
    d.stopped = false;
    occ = subtree_occlusion<Encoding>(d, 0, 0.0f);
  }
  flags |= d.flags;
  return occ;
}

#if defined(__SSE2__)
// The batch's software pipeline. A random shaft's texels are mostly not in cache (an asset
// holds megabytes of them), and a query cannot load them before its own arithmetic has
// found them. So the batch runs each query in two halves: the first (cull, candidates,
// plane hits, levels, texel addresses, and a prefetch of every texel row) one shaft ahead
// of the second (loads and blends), which finds its texels on their way. Both halves do the
// arithmetic of the direct query in the same order, so the answers are the same bit for bit.
struct PendingCandidate {
  float weight;      // s_j - T by default (weight_offset)
  float blend;       // lookups == 2: c = first + blend (second - first)
  float value;       // lookups == 0: c itself
  uint32_t lookups;  // 0, 1 or 2, in slots 2i and 2i + 1
};

struct PendingQuery {
  uint32_t flags;
  bool done;  // `occlusion` is the answer (culled, no candidate, or more than a chunk)
  float occlusion;
  float weight_sum;
  uint32_t count;
  PendingCandidate candidates[kChunk];
  PendingLookup lookups[2 * kChunk];
};

template <uint32_t Encoding>
struct DeferredSink {
  PendingCandidate& c;
  PendingLookup* slots;
  void value(float v) {
    c.value = v;
    c.lookups = 0;
  }
  void one(const Level& level, PlanePoint p) {
    start_lookup<Encoding>(level, p, slots[0]);
    c.lookups = 1;
  }
  void two(const Level& lo, const Level& hi, PlanePoint p, float blend) {
    start_lookup<Encoding>(lo, p, slots[0]);
    start_lookup<Encoding>(hi, p, slots[1]);
    c.blend = blend;
    c.lookups = 2;
  }
};

// The candidates of `set` (at most kChunk entries), recorded: the deferred twin of
// accumulate_candidates.
template <uint32_t Encoding, bool kRay>
PCSO_INTERNAL_ALWAYS_INLINE void start_candidates(const imp_asset& a, const Node& n,
                                                  const QueryParams& q, const imp_shaft& s,
                                                  const ShaftFrame& frame, const PlaneSet& set,
                                                  PendingQuery& out) {
  const float threshold = similarity_threshold(a, q);
  const float offset = weight_offset(q, threshold);
  float weight_sum = 0.0f;
  uint32_t count = 0;
  for_each_candidate(&a.planes[n.first_plane], set, s, threshold,
                     [&](const Plane& plane, float dn) {
                       PendingCandidate& c = out.candidates[count];
                       c.weight = std::fabs(dn) - offset;
                       weight_sum += c.weight;
                       DeferredSink<Encoding> sink{c, &out.lookups[2 * count]};
                       plane_coverage<Encoding, kRay>(n, q, s, frame, plane, dn, out.flags, sink);
                       ++count;
                     });
  out.weight_sum = weight_sum;
  out.count = count;
}

// Can the pipeline take every shaft of a batch: a plane set of one chunk, or a candidate
// table whose lists all fit one (a shaft the table does not serve is answered directly).
inline bool pipeline_fits(const imp_asset& a, const QueryParams& q) {
  return a.plane_count <= kChunk ||
         (q.auto_threshold && a.candidates.side != 0 && a.candidates.max_list <= kChunk);
}

// First half, for a shaft that the batch's first step (ShaftClassifier) has culled or let
// through with `flags` and its candidate_cell. Precondition: pipeline_fits(a, q), and `a`
// is one node.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE void start_query(const imp_asset& a, const QueryParams& q,
                                             const imp_shaft& s, bool met, uint32_t flags,
                                             uint32_t cell, PendingQuery& out) {
  const Node& root = a.nodes[0];
  out.flags = flags;
  out.done = true;
  out.occlusion = 0.0f;
  if (!met) return;
  const PlaneSet set = planes_of_cell(a, cell);
  if (set.count > kChunk) {
    // A direction the table does not serve (rare): the direct query's answer, out of line.
    out.occlusion = occlusion_met_one<Encoding>(a, root, q, s, out.flags);
    return;
  }
  const ShaftFrame frame(root, s);
  start_candidates<Encoding, false>(a, root, q, s, frame, set, out);
  if (out.weight_sum > 0.0f) {
    out.done = false;
  } else {
    out.occlusion = fallback_occlusion<Encoding>(a, root, q, s, frame, out.flags);
  }
}

// Second half: the occlusion of a started query.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float finish_query(const PendingQuery& pending) {
  if (pending.done) return pending.occlusion;
  float weighted = 0.0f;
  for (uint32_t i = 0; i < pending.count; ++i) {
    const PendingCandidate& c = pending.candidates[i];
    float coverage = c.value;
    if (c.lookups != 0) {
      const float first = finish_lookup<Encoding>(pending.lookups[2 * i]);
      coverage = first;
      if (c.lookups == 2) {
        const float second = finish_lookup<Encoding>(pending.lookups[2 * i + 1]);
        coverage = first + c.blend * (second - first);
      }
    }
    weighted += c.weight * coverage;
  }
  return clamp01(weighted / pending.weight_sum);
}
#endif

// The batch's first step, a block of shafts at a time: the cull, the regime flags
// (cull_and_classify) and the candidate_cell of lane_width(simd) shafts in one pass of the
// lane kernels, or of one shaft on the scalar path. Asked in increasing order of the shafts.
class ShaftClassifier {
 public:
  ShaftClassifier(const imp_asset& a, const QueryParams& q, const imp_shaft* shafts, size_t count)
      : a_(a), q_(q), shafts_(shafts), count_(count), width_(lane_width(q.simd)) {}

  // Did the cull let shaft i through; its flags so far (IMP_FLAG_CULLED when it did not)
  // and, when it did, its candidate cell.
  PCSO_INTERNAL_ALWAYS_INLINE bool met(size_t i, uint32_t& flags, uint32_t& cell) {
    if (width_ == 1) {
      flags = 0;
      if (cull_and_classify(a_, shafts_[i], flags)) {
        cell = candidate_cell(a_, q_, shafts_[i]);
        return true;
      }
      flags = IMP_FLAG_CULLED;
      return false;
    }
    if (i >= end_) {
      begin_ = i;
      const size_t left = count_ - i;
      const uint32_t n = left < width_ ? static_cast<uint32_t>(left) : width_;
      end_ = i + n;
      met_ = classify_shafts(q_.simd, a_, q_, shafts_ + i, n, flags_, cells_);
    }
    const size_t lane = i - begin_;
    flags = flags_[lane];
    cell = cells_[lane];
    return (met_ >> lane) & 1u;
  }

 private:
  const imp_asset& a_;
  const QueryParams& q_;
  const imp_shaft* shafts_;
  size_t count_;
  uint32_t width_;
  size_t begin_ = 0, end_ = 0;
  uint32_t met_ = 0;
  uint32_t flags_[8], cells_[8];
};

#if defined(__SSE2__)
// The batch on the lane paths (SSE2, AVX2), a block of shafts at a time: the first step in
// lanes (ShaftClassifier), each shaft's candidates flattened into one list of (shaft, plane)
// pairs, the pairs' plane hits, widths and levels in lanes (candidate_lookups), the texel
// loads pair by pair, their blends in lanes (pair_coverages), and each shaft's weighted mean
// in plane order. The same
// arithmetic as the one-shaft code, so the same answers bit for bit. Shafts that the block
// cannot take (a direction the table does not serve, no candidate) are answered directly.
template <uint32_t Encoding>
void batch_lanes(const imp_asset& a, const QueryParams& q, const imp_shaft* shafts, size_t count,
                 float* visibility, uint32_t* flags) {
  using B = CandidateBlock;
  ShaftClassifier classifier(a, q, shafts, count);
  const Node& root = a.nodes[0];
  const Plane* planes = a.planes.data();
  const uint32_t level_count = root.level_end - root.level_begin;
  const float threshold = similarity_threshold(a, q);
  const float offset = weight_offset(q, threshold);
  B b;
  uint32_t shaft_flags[B::kShafts];
  for (size_t begin = 0; begin < count;) {
    uint32_t pairs = 0, slots = 0;
    // The block: shafts while their candidates surely fit.
    for (; begin + slots < count && slots < B::kShafts && pairs + kChunk <= B::kPairs; ++slots) {
      const imp_shaft& s = shafts[begin + slots];
      uint32_t cell;
      b.occ[slots] = 0.0f;
      b.weight_sum[slots] = 0.0f;
      b.weighted_sum[slots] = 0.0f;
      if (!classifier.met(begin + slots, shaft_flags[slots], cell)) continue;
      const PlaneSet set = planes_of_cell(a, cell);
      if (set.count > kChunk) {  // a direction the table does not serve (rare)
        b.occ[slots] = occlusion_met_one<Encoding>(a, root, q, s, shaft_flags[slots]);
        continue;
      }
      float sum = 0.0f;
      for_each_candidate(planes + root.first_plane, set, s, threshold,
                         [&](const Plane& plane, float dn) {
                           b.shaft[pairs] = static_cast<int32_t>(slots);
                           b.plane[pairs] = static_cast<int32_t>(&plane - planes);
                           b.dn[pairs] = dn;
                           b.weight[pairs] = std::fabs(dn) - offset;
                           sum += b.weight[pairs];
                           ++pairs;
                         });
      // No weight (candidates at the threshold only, or none): the fallback answers, but the
      // candidates' pairs stay, for the flags their coverage sets (the wide rule's), as in
      // the one-shaft code.
      if (!(sum > 0.0f)) {
        b.occ[slots] =
            fallback_occlusion<Encoding>(a, root, q, s, ShaftFrame(root, s), shaft_flags[slots]);
        continue;
      }
      b.weight_sum[slots] = sum;
    }
    if (pairs > 0) {
      for (uint32_t p = pairs; p < pairs + B::kPad; ++p) {  // lanes past the last pair
        b.shaft[p] = b.shaft[pairs - 1];
        b.plane[p] = b.plane[pairs - 1];
        b.dn[p] = b.dn[pairs - 1];
        b.weight[p] = b.weight[pairs - 1];
      }
      candidate_lookups(q.simd, a, root.center, level_count - 1, q.level_by_envelope,
                        shafts + begin, b, pairs);
      // The lookups of kinds kPairOne and kPairTwo (nearly every pair) in the lanes' code,
      // the others here.
      const bool others = stage_lookups(q.simd, a, b, pairs, Encoding);
      for (uint32_t p = 0; others && p < pairs; ++p) {
        const int32_t kind = b.kind[p];
        if (kind == kPairWide) {
          b.value[0][p] = wide_coverage<Encoding>(planes[b.plane[p]], level_count,
                                                  _mm_setr_ps(0.0f, b.u[p], b.v[p], 0.0f),
                                                  b.width[p], q, shaft_flags[b.shaft[p]]);
          b.interior[0][p] = 0;
        } else if (kind == kPairMiss) {
          b.value[0][p] = 0.0f;
          b.interior[0][p] = 0;
        }
      }
      pair_coverages(q.simd, b, pairs, raw_scale<Encoding>(),
                     Encoding == PCSO_ENCODING_BC4 ? kTapBc4
                     : kByteTaps<Encoding>         ? kTapBytes
                                                   : kTapFloats);
      // Each shaft's sum in plane order (its pairs are consecutive, in plane order).
      for (uint32_t p = 0; p < pairs; ++p) b.weighted_sum[b.shaft[p]] += b.weighted[p];
    }
    shaft_answers(q.simd, b, slots);
    std::memcpy(visibility + begin, b.visibility, slots * sizeof(float));
    if (flags != nullptr) std::memcpy(flags + begin, shaft_flags, slots * sizeof(uint32_t));
    begin += slots;
  }
}
#endif

template <uint32_t Encoding>
void batch_as(const imp_asset& a, const QueryParams& q, const imp_shaft* shafts, size_t count,
              float* visibility, uint32_t* flags) {
#if defined(__SSE2__)
  // The candidate kernels in lanes find each pair's texels at the plane crossing: a file with
  // depth moves that point first (depth_step), so its candidates go through plane_coverage
  // below (the shafts' first step still in lanes).
  if constexpr (Encoding != 0) {
    if (q.simd != IMP_SIMD_SCALAR && pipeline_fits(a, q) && candidate_lanes_fit(a) &&
        a.depth_levels.empty())
      return batch_lanes<Encoding>(a, q, shafts, count, visibility, flags);
  }
#endif
  ShaftClassifier classifier(a, q, shafts, count);
#if defined(__SSE2__)
  // Trilinear shafts, two lookups per candidate, gain from the pipeline. Rays are answered
  // directly: they make one level-0 lookup per candidate after short arithmetic, and
  // measured faster that way (the deferral's stores and reloads cost more than the wait
  // they hide). Batches are usually of one kind, so the first shaft decides for the batch;
  // both ways give the same answers for any shaft. Large plane sets take it through the
  // candidate table.
  if constexpr (Encoding != 0) {
    if (pipeline_fits(a, q) && count > 1 && !is_ray(q, shafts[0])) {
      PendingQuery pending[2];
      auto start = [&](size_t i) {
        uint32_t f, cell;
        const bool met = classifier.met(i, f, cell);
        start_query<Encoding>(a, q, shafts[i], met, f, cell, pending[i & 1]);
      };
      start(0);
      for (size_t i = 0; i < count; ++i) {
        if (i + 1 < count) start(i + 1);
        const PendingQuery& done = pending[i & 1];
        visibility[i] = clamp01(1.0f - finish_query<Encoding>(done));
        if (flags != nullptr) flags[i] = done.flags;
      }
      return;
    }
  }
#endif
  for (size_t i = 0; i < count; ++i) {
    uint32_t f, cell;
    const float occ =
        classifier.met(i, f, cell)
            ? occlusion_met<Encoding>(a, a.nodes[0], q, shafts[i], planes_of_cell(a, cell), f)
            : 0.0f;
    visibility[i] = clamp01(1.0f - occ);
    if (flags != nullptr) flags[i] = f;
  }
}

}  // namespace

namespace {

// The polytope of node `node`, or null (out of memory).
const MeshBound* node_bound(const imp_asset& a, uint32_t node) {
  try {
    return &object_bound(a, node);
  } catch (const std::bad_alloc&) {  // out of memory: the box, as for no polytope
    return nullptr;
  }
}

// Does the ball of radius r >= 0 about p reach into node n's box, grown by its contact margin,
// and into its mesh's polytope (when one is known)?
bool ball_in_node_bound(const imp_asset& a, uint32_t node, const float p[3], float r) {
  const Node& n = a.nodes[node];
  const float grow = r + n.contact_margin;
  for (int i = 0; i < 3; ++i) {
    if (!(p[i] >= n.box.lo[i] - grow && p[i] <= n.box.hi[i] + grow)) return false;
  }
  const MeshBound* bound = node_bound(a, node);
  return bound == nullptr || bound->sides.empty() || ball_in_sides(bound->sides, p, grow);
}

}  // namespace

PCSO_INTERNAL_NOINLINE bool end_in_mesh_bound(const imp_asset& a, uint32_t node,
                                              const imp_shaft& s) {
  for (const float t : {s.t0, s.t1}) {
    const float r = s.r0 + s.k * t;
    const float p[3] = {s.origin[0] + t * s.dir[0], s.origin[1] + t * s.dir[1],
                        s.origin[2] + t * s.dir[2]};
    if (ball_in_node_bound(a, node, p, r > 0.0f ? r : 0.0f)) return true;
  }
  return false;
}

namespace {

// candidate_spread for levels of one encoding (0: any, dispatched per texel), as the query
// specialises its own candidate step: the same coverages, fewer branches per texel.
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE CandidateSpread candidate_spread_in(const imp_asset& a, const QueryParams& q,
                                                           const imp_shaft& s) {
  const Node& n = a.nodes[0];
  const ShaftFrame frame(n, s);
  const float threshold = similarity_threshold(a, q);
  const float offset = weight_offset(q, threshold);
  CandidateSpread out{0, 0.0f, 0.0f};
  float weight_sum = 0.0f, mean = 0.0f, m2 = 0.0f;
  uint32_t flags = 0;  // the query's own flags are the caller's
  for_each_candidate(&a.planes[n.first_plane], candidate_planes(a, q, s), s, threshold,
                     [&](const Plane& plane, float dn) {
                       const float w = std::fabs(dn) - offset;
                       const float c =
                           plane_coverage<Encoding, false>(n, q, s, frame, plane, dn, flags);
                       ++out.count;
                       out.best_similarity = std::fmax(out.best_similarity, std::fabs(dn));
                       // West's weighted running variance: no cancellation of large sums.
                       weight_sum += w;
                       if (!(weight_sum > 0.0f)) return;
                       const float delta = c - mean;
                       mean += delta * w / weight_sum;
                       m2 += w * delta * (c - mean);
                     });
  if (weight_sum > 0.0f && m2 > 0.0f) out.spread = std::sqrt(m2 / weight_sum);
  return out;
}

}  // namespace

CandidateSpread candidate_spread(const imp_asset& a, const QueryParams& q, const imp_shaft& s) {
  switch (a.encoding) {  // the unorm8 and BC4 levels of the baker; others per texel
    case PCSO_ENCODING_UNORM8: return candidate_spread_in<PCSO_ENCODING_UNORM8>(a, q, s);
    case PCSO_ENCODING_BC4: return candidate_spread_in<PCSO_ENCODING_BC4>(a, q, s);
    default: return candidate_spread_in<0>(a, q, s);
  }
}

namespace {

QueryParams params_from(const imp_query_config& c) {
  QueryParams params;
  params.auto_threshold = c.similarity_threshold == IMP_SIMILARITY_AUTO;
  params.threshold = params.auto_threshold ? 0.0f : c.similarity_threshold;
  params.level_by_envelope = c.level_selection == IMP_LEVEL_BY_ENVELOPE;
  params.fallback_unoccluded = c.fallback == IMP_FALLBACK_UNOCCLUDED;
  params.fallback_plane_count = c.fallback_plane_count;
  params.wide_clamp_top = c.wide_rule == IMP_WIDE_CLAMP_TOP;
  params.similarity_weights = c.weighting == IMP_WEIGHT_SIMILARITY;
  params.instance_mask = c.instance_mask;
  params.skip_instance = c.skip_instance;
  params.min_visibility = c.min_visibility;
  params.simd = resolve_simd(c.simd);
  return params;
}

}  // namespace

imp_result resolve_query_config(const imp_query_config* config, QueryParams& params) {
  if (config == nullptr) {
    // The common case, decoded once (a function-local static: thread-safe initialisation).
    static const QueryParams defaults = params_from(imp_query_config_default());
    params = defaults;
    return IMP_OK;
  }
  if (config->struct_size < 2 * sizeof(uint32_t)) return IMP_ERROR_INVALID_ARGUMENT;
  imp_query_config c = imp_query_config_default();
  std::memcpy(&c, config, config->struct_size < sizeof c ? config->struct_size : sizeof c);
  const bool threshold_ok = c.similarity_threshold == IMP_SIMILARITY_AUTO ||
                            (c.similarity_threshold >= 0.0f && c.similarity_threshold <= 1.0f);
  if (!threshold_ok || c.level_selection > IMP_LEVEL_BY_ENVELOPE ||
      c.fallback > IMP_FALLBACK_UNOCCLUDED || c.fallback_plane_count < 1 ||
      c.fallback_plane_count > kMaxFallbackPlanes || c.wide_rule > IMP_WIDE_CLAMP_TOP ||
      c.weighting > IMP_WEIGHT_SIMILARITY || c.simd > IMP_SIMD_AVX2 ||
      !(c.min_visibility >= 0.0f && c.min_visibility <= 1.0f)) {
    return IMP_ERROR_INVALID_ARGUMENT;
  }
  params = params_from(c);
  return IMP_OK;
}

float occlusion(const imp_asset& a, const QueryParams& q, const imp_shaft& s, uint32_t& flags) {
  if (a.nodes.size() > 1) {
    switch (a.encoding) {
      case PCSO_ENCODING_UNORM8: return tree_occlusion<PCSO_ENCODING_UNORM8>(a, q, s, flags);
      case PCSO_ENCODING_UNORM16: return tree_occlusion<PCSO_ENCODING_UNORM16>(a, q, s, flags);
      case PCSO_ENCODING_HALF: return tree_occlusion<PCSO_ENCODING_HALF>(a, q, s, flags);
      case PCSO_ENCODING_FLOAT: return tree_occlusion<PCSO_ENCODING_FLOAT>(a, q, s, flags);
      default: return tree_occlusion<0>(a, q, s, flags);
    }
  }
  // The cull first, here: a culled shaft (most of a scene's instances) costs neither the call
  // nor the frame set-up of the big function.
  if (!cull_and_classify(a, s, flags)) {
    flags |= IMP_FLAG_CULLED;
    return 0.0f;
  }
  switch (a.encoding) {
    case PCSO_ENCODING_UNORM8:
      return occlusion_met_one<PCSO_ENCODING_UNORM8>(a, a.nodes[0], q, s, flags);
    case PCSO_ENCODING_UNORM16:
      return occlusion_met_one<PCSO_ENCODING_UNORM16>(a, a.nodes[0], q, s, flags);
    case PCSO_ENCODING_HALF:
      return occlusion_met_one<PCSO_ENCODING_HALF>(a, a.nodes[0], q, s, flags);
    case PCSO_ENCODING_FLOAT:
      return occlusion_met_one<PCSO_ENCODING_FLOAT>(a, a.nodes[0], q, s, flags);
    case PCSO_ENCODING_BC4: return occlusion_met_one<PCSO_ENCODING_BC4>(a, a.nodes[0], q, s, flags);
    default: return occlusion_met_one<0>(a, a.nodes[0], q, s, flags);
  }
}

namespace {

// The batch loop instantiated per encoding: the dispatch happens once per batch.
void query_batch(const imp_asset& a, const QueryParams& q, const imp_shaft* shafts, size_t count,
                 float* visibility, uint32_t* flags) {
  if (a.nodes.size() > 1) {  // a hierarchical asset: the descent, shaft by shaft
    for (size_t i = 0; i < count; ++i) {
      uint32_t f = 0;
      visibility[i] = clamp01(1.0f - occlusion(a, q, shafts[i], f));
      if (flags != nullptr) flags[i] = f;
    }
    return;
  }
  switch (a.encoding) {
    case PCSO_ENCODING_UNORM8:
      return batch_as<PCSO_ENCODING_UNORM8>(a, q, shafts, count, visibility, flags);
    case PCSO_ENCODING_UNORM16:
      return batch_as<PCSO_ENCODING_UNORM16>(a, q, shafts, count, visibility, flags);
    case PCSO_ENCODING_HALF:
      return batch_as<PCSO_ENCODING_HALF>(a, q, shafts, count, visibility, flags);
    case PCSO_ENCODING_FLOAT:
      return batch_as<PCSO_ENCODING_FLOAT>(a, q, shafts, count, visibility, flags);
    case PCSO_ENCODING_BC4:
      return batch_as<PCSO_ENCODING_BC4>(a, q, shafts, count, visibility, flags);
    default: return batch_as<0>(a, q, shafts, count, visibility, flags);
  }
}

}  // namespace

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

extern "C" imp_result imp_asset_query_sigma(const imp_asset* asset, const imp_query_config* config,
                                            const imp_shaft* shaft, float* visibility,
                                            uint32_t* flags, float* sigma) {
  // The plain query's answer (the same call, so the same bits), then sigma beside it.
  uint32_t f = 0;
  const imp_result r = imp_asset_query(asset, config, shaft, visibility, &f);
  if (r != IMP_OK) return r;
  if (flags != nullptr) *flags = f;
  if (sigma == nullptr) return IMP_OK;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result rc = resolve_query_config(config, q); rc != IMP_OK) return rc;
    *sigma = impostor::detail::answer_sigma(*asset, q, *shaft, *visibility, f);
    return IMP_OK;
  });
}

extern "C" imp_result imp_asset_sigma_terms(const imp_asset* asset, const imp_query_config* config,
                                            const imp_shaft* shaft, imp_sigma_terms* terms) {
  if (asset == nullptr || shaft == nullptr || terms == nullptr ||
      terms->struct_size < 2 * sizeof(uint32_t))
    return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    const impostor::detail::SigmaTerms t = impostor::detail::sigma_terms(*asset, q, *shaft);
    imp_sigma_terms out;
    out.struct_size =
        terms->struct_size < sizeof out ? terms->struct_size : static_cast<uint32_t>(sizeof out);
    out.kind = t.kind;
    out.candidates = t.candidates.count;
    out.spread = t.candidates.spread;
    out.best_similarity = t.candidates.best_similarity;
    out.threshold = t.threshold;
    out.footprint = t.footprint;
    out.end_distance = t.end_distance;
    out.contact = t.end_in_box ? 1u : 0u;
    out.partial = t.partial ? 1u : 0u;
    std::memcpy(terms, &out, out.struct_size);
    return IMP_OK;
  });
}

extern "C" imp_result imp_asset_end_inside(const imp_asset* asset, const float center[3],
                                           float radius, int* inside) {
  if (asset == nullptr || center == nullptr || inside == nullptr || !std::isfinite(radius) ||
      radius < 0.0f || !std::isfinite(center[0]) || !std::isfinite(center[1]) ||
      !std::isfinite(center[2]))
    return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    *inside = 0;
    for (uint32_t n = 0; n < asset->nodes.size() && *inside == 0; ++n) {
      if (asset->nodes[n].child_count == 0 &&
          impostor::detail::ball_in_node_bound(*asset, n, center, radius))
        *inside = 1;
    }
    return IMP_OK;
  });
}

extern "C" imp_result imp_asset_similarity_threshold(const imp_asset* asset,
                                                     const imp_query_config* config,
                                                     float* out_threshold) {
  if (asset == nullptr || out_threshold == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    *out_threshold = impostor::detail::similarity_threshold(*asset, q);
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
    impostor::detail::query_batch(*asset, q, shafts, count, visibility, flags);
    return IMP_OK;
  });
}

extern "C" imp_result imp_asset_query_batch_sigma(const imp_asset* asset,
                                                  const imp_query_config* config,
                                                  const imp_shaft* shafts, size_t count,
                                                  float* visibility, uint32_t* flags,
                                                  float* sigma) {
  if (sigma == nullptr)
    return imp_asset_query_batch(asset, config, shafts, count, visibility, flags);
  if (asset == nullptr || (count > 0 && (shafts == nullptr || visibility == nullptr)))
    return IMP_ERROR_INVALID_ARGUMENT;
  return impostor::detail::guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    // The answers of the plain batch (block by block, the same bits), then sigma from each
    // answer's value and flags.
    constexpr size_t kBlock = 256;
    uint32_t block_flags[kBlock];
    for (size_t begin = 0; begin < count; begin += kBlock) {
      const size_t n = count - begin < kBlock ? count - begin : kBlock;
      uint32_t* f = flags != nullptr ? flags + begin : block_flags;
      impostor::detail::query_batch(*asset, q, shafts + begin, n, visibility + begin, f);
      for (size_t i = 0; i < n; ++i) {
        sigma[begin + i] = impostor::detail::answer_sigma(*asset, q, shafts[begin + i],
                                                          visibility[begin + i], f[i]);
      }
    }
    return IMP_OK;
  });
}
