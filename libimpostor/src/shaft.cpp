// Shaft constructors: the envelope r(t) = r0 + k t and the footprint w(t)^2 = c0 + c1 t + c2 t^2
// of a ray, a cone from a point to a ball and the frustum between two balls (impostor.h,
// docs/guide.md "The method in one page").
//
// Computed in double from float inputs and rounded once, so the float shaft is as exact as
// its inputs allow; every output is checked finite, so no NaN ever leaves a constructor. The
// ball-pair queries (imp_asset_query_spheres, imp_scene_query_spheres) build their shafts
// with the same code and answer them with the batch calls.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#include "impostor/impostor.h"

namespace {

bool finite3(const float v[3]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

bool all_finite(const imp_shaft& s) {
  // The first 13 fields are floats, laid out contiguously.
  static_assert(offsetof(imp_shaft, c2) == 12 * sizeof(float), "imp_shaft layout");
  static_assert(sizeof(imp_shaft) == 16 * sizeof(float), "imp_shaft layout");
  float f[16];
  std::memcpy(f, &s, sizeof f);
  for (int i = 0; i < 13; ++i) {
    if (!std::isfinite(f[i])) return false;
  }
  return true;
}

imp_result reject(imp_shaft* out) {
  if (out != nullptr) std::memset(out, 0, sizeof *out);
  return IMP_ERROR_INVALID_ARGUMENT;
}

// The canonical order of two balls: the smaller radius first; equal radii, the
// lexicographically smaller centre first. Makes (A, B) and (B, A) build the same shaft.
bool first_is_canonical(const float a[3], float ra, const float b[3], float rb) {
  if (ra != rb) return ra < rb;
  for (int i = 0; i < 3; ++i) {
    if (a[i] != b[i]) return a[i] < b[i];
  }
  return true;
}

// w(t)^2 >= -tolerance and r(t) >= -tolerance over [t0, t1].
bool widths_valid(double t0, double t1, double r0, double k, double c0, double c1, double c2) {
  const double T = std::fmax(std::fabs(t0), std::fabs(t1));
  const double r_tol = 1e-6 * (std::fabs(r0) + std::fabs(k) * T) + 1e-30;
  if (r0 + k * t0 < -r_tol || r0 + k * t1 < -r_tol) return false;  // linear: ends suffice
  const double w_tol = 1e-6 * (std::fabs(c0) + std::fabs(c1) * T + std::fabs(c2) * T * T) + 1e-30;
  auto w2 = [&](double t) { return c0 + t * (c1 + t * c2); };
  if (w2(t0) < -w_tol || w2(t1) < -w_tol) return false;
  if (c2 > 0) {  // a convex quadratic's minimum may lie inside the interval
    const double tv = -c1 / (2 * c2);
    if (tv > t0 && tv < t1 && w2(tv) < -w_tol) return false;
  }
  return true;
}

// The shaft between the balls (a, ra) and (b, rb), in canonical orientation; false when it
// cannot be built (`s` is then partly written). The one builder of every constructor and of
// the sphere-array queries.
bool build_between_balls(const float a_in[3], float ra_in, const float b_in[3], float rb_in,
                         imp_shaft& s) {
  if (!finite3(a_in) || !finite3(b_in) || !std::isfinite(ra_in) || !std::isfinite(rb_in) ||
      ra_in < 0.0f || rb_in < 0.0f) {
    return false;
  }
  const bool keep = first_is_canonical(a_in, ra_in, b_in, rb_in);
  const float* a = keep ? a_in : b_in;
  const float* b = keep ? b_in : a_in;
  const double ra = keep ? ra_in : rb_in, rb = keep ? rb_in : ra_in;
  const double e[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double D = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  if (!(D > 0.0)) return false;  // a == b (D is finite: float differences cannot overflow it)

  for (int i = 0; i < 3; ++i) {
    s.origin[i] = a[i];
    s.dir[i] = static_cast<float>(e[i] / D);
  }
  s.t0 = 0.0f;
  s.t1 = static_cast<float>(D);
  // Envelope: the frustum tangent to both balls, r(t) = ra + (rb - ra) t / D.
  s.r0 = static_cast<float>(ra);
  s.k = static_cast<float>((rb - ra) / D);
  s.reserved[0] = s.reserved[1] = s.reserved[2] = 0.0f;
  // Rounding to float can break the invariants of absurd proportions (balls 1e25 times
  // smaller than their distance: c2 underflows to 0 and w(t)^2 turns negative; a distance
  // past FLT_MAX), so a constructor refuses exactly what imp_shaft_check refuses. Of its
  // tests, only these can fail here: origin and r0 are finite inputs, |e[i]| <= D keeps dir
  // finite and of length 1 within float rounding, D >= 2^-149 (the smallest float
  // difference) keeps t1 > t0 = 0, r0 >= 0 and k >= 0 (the smaller radius first) keep
  // r(t) >= 0, and what follows.
  if (!std::isfinite(s.t1) || !std::isfinite(s.k)) return false;
  // Footprint: w(t)^2 = ((1 - t/D) ra)^2 + (t/D rb)^2 expanded in t.
  if (ra == 0.0) {  // from a point: the general expressions' bits, one division fewer
    s.c0 = 0.0f;
    s.c1 = -0.0f;
    s.c2 = static_cast<float>(rb * rb / (D * D));
    return std::isfinite(s.c2);  // w(t)^2 = c2 t^2 >= 0
  }
  s.c0 = static_cast<float>(ra * ra);
  s.c1 = static_cast<float>(-2.0 * ra * ra / D);
  s.c2 = static_cast<float>((ra * ra + rb * rb) / (D * D));
  if (!std::isfinite(s.c0) || !std::isfinite(s.c1) || !std::isfinite(s.c2)) return false;
  // With c0, -c1, c2 and t1 normal floats, each holds its value within a relative 2^-24:
  // w(t1)^2 = rb^2 + E with |E| <= 11 rb^2 2^-24, and the minimum ra^2 rb^2 / (ra^2 + rb^2)
  // (at most halfway, since ra <= rb) comes out at least ra^2 (1/2 - 3 2^-24), both > 0, so
  // w(t)^2 >= 0 needs no test. Subnormal or underflowed widths take the full test.
  constexpr float kNormal = std::numeric_limits<float>::min();
  if (s.c0 >= kNormal && -s.c1 >= kNormal && s.c2 >= kNormal && s.t1 >= kNormal) return true;
  return widths_valid(s.t0, s.t1, s.r0, s.k, s.c0, s.c1, s.c2);
}

}  // namespace

extern "C" imp_result imp_shaft_sphere_to_sphere(const float a[3], float ra, const float b[3],
                                                 float rb, imp_shaft* out) {
  if (out == nullptr || a == nullptr || b == nullptr) return reject(out);
  imp_shaft s;  // not built in *out: a caller may pass end points that lie in it
  if (!build_between_balls(a, ra, b, rb, s)) return reject(out);
  *out = s;
  return IMP_OK;
}

extern "C" imp_result imp_shaft_point_to_sphere(const float a[3], const float b[3], float rb,
                                                imp_shaft* out) {
  return imp_shaft_sphere_to_sphere(a, 0.0f, b, rb, out);
}

extern "C" imp_result imp_shaft_point_to_point(const float a[3], const float b[3], imp_shaft* out) {
  return imp_shaft_sphere_to_sphere(a, 0.0f, b, 0.0f, out);
}

extern "C" imp_result imp_shaft_general(const float origin[3], const float dir[3], float t0,
                                        float t1, float r0, float k, float c0, float c1, float c2,
                                        imp_shaft* out) {
  if (out == nullptr || origin == nullptr || dir == nullptr) return reject(out);
  imp_shaft s;
  std::memset(&s, 0, sizeof s);
  for (int i = 0; i < 3; ++i) {
    s.origin[i] = origin[i];
    s.dir[i] = dir[i];
  }
  s.t0 = t0;
  s.t1 = t1;
  s.r0 = r0;
  s.k = k;
  s.c0 = c0;
  s.c1 = c1;
  s.c2 = c2;
  if (imp_shaft_check(&s) != IMP_OK) return reject(out);
  const double len =
      std::sqrt(double(dir[0]) * dir[0] + double(dir[1]) * dir[1] + double(dir[2]) * dir[2]);
  for (int i = 0; i < 3; ++i) s.dir[i] = static_cast<float>(dir[i] / len);
  *out = s;
  return IMP_OK;
}

extern "C" imp_result imp_shaft_check(const imp_shaft* s) {
  if (s == nullptr || !all_finite(*s)) return IMP_ERROR_INVALID_ARGUMENT;
  const double len = std::sqrt(double(s->dir[0]) * s->dir[0] + double(s->dir[1]) * s->dir[1] +
                               double(s->dir[2]) * s->dir[2]);
  if (!(std::fabs(len - 1.0) <= 1e-3)) return IMP_ERROR_INVALID_ARGUMENT;
  if (!(s->t0 < s->t1)) return IMP_ERROR_INVALID_ARGUMENT;
  if (!widths_valid(s->t0, s->t1, s->r0, s->k, s->c0, s->c1, s->c2))
    return IMP_ERROR_INVALID_ARGUMENT;
  return IMP_OK;
}

// ---- queries of ball pairs: the shafts built and answered in one call ------------------------

namespace {

constexpr size_t kSphereChunk = 256;  // shafts built per batch call (16 KiB on the stack)

template <class Object>
using BatchQuery = imp_result (*)(const Object*, const imp_query_config*, const imp_shaft*, size_t,
                                  float*, uint32_t*, float*);

// Builds the shafts of the ball pairs a chunk at a time and answers each chunk with `batch`
// (imp_asset_query_batch_sigma or imp_scene_query_batch_sigma, which are the plain batch
// calls when sigma is null), so the answers are the batch call's.
template <class Object>
imp_result query_spheres(const Object* object, const imp_query_config* config,
                         BatchQuery<Object> batch, const float* a, const float* ra,
                         size_t ra_stride, const float* b, const float* rb, size_t rb_stride,
                         size_t count, float* visibility, uint32_t* flags, float* sigma,
                         size_t* bad_shaft) {
  if (bad_shaft != nullptr) *bad_shaft = count;
  if (object == nullptr || (count > 0 && (a == nullptr || ra == nullptr || b == nullptr ||
                                          rb == nullptr || visibility == nullptr))) {
    return IMP_ERROR_INVALID_ARGUMENT;
  }
  // The config (and a scene's commit) before any shaft: an empty batch checks them.
  if (imp_result r = batch(object, config, nullptr, 0, nullptr, nullptr, nullptr); r != IMP_OK)
    return r;
  imp_shaft shafts[kSphereChunk];
  for (size_t begin = 0; begin < count; begin += kSphereChunk) {
    const size_t n = std::min(kSphereChunk, count - begin);
    size_t built = 0;
    for (; built < n; ++built) {
      const size_t i = begin + built;
      // + 0.0f turns a radius of -0 into +0 (the kinds' constructors see 0 either way) and
      // keeps every other value, NaN included.
      if (!build_between_balls(a + 3 * i, ra[i * ra_stride] + 0.0f, b + 3 * i,
                               rb[i * rb_stride] + 0.0f, shafts[built])) {
        break;
      }
    }
    if (built > 0) {
      const imp_result r = batch(object, config, shafts, built, visibility + begin,
                                 flags != nullptr ? flags + begin : nullptr,
                                 sigma != nullptr ? sigma + begin : nullptr);
      if (r != IMP_OK) return r;
    }
    if (built < n) {
      if (bad_shaft != nullptr) *bad_shaft = begin + built;
      return IMP_ERROR_INVALID_ARGUMENT;
    }
  }
  return IMP_OK;
}

}  // namespace

extern "C" imp_result imp_asset_query_spheres(const imp_asset* asset,
                                              const imp_query_config* config, const float* a,
                                              const float* ra, size_t ra_stride, const float* b,
                                              const float* rb, size_t rb_stride, size_t count,
                                              float* visibility, uint32_t* flags,
                                              size_t* bad_shaft) {
  return query_spheres(asset, config, &imp_asset_query_batch_sigma, a, ra, ra_stride, b, rb,
                       rb_stride, count, visibility, flags, nullptr, bad_shaft);
}

extern "C" imp_result imp_asset_query_spheres_sigma(
    const imp_asset* asset, const imp_query_config* config, const float* a, const float* ra,
    size_t ra_stride, const float* b, const float* rb, size_t rb_stride, size_t count,
    float* visibility, uint32_t* flags, float* sigma, size_t* bad_shaft) {
  return query_spheres(asset, config, &imp_asset_query_batch_sigma, a, ra, ra_stride, b, rb,
                       rb_stride, count, visibility, flags, sigma, bad_shaft);
}

extern "C" imp_result imp_scene_query_spheres(const imp_scene* scene,
                                              const imp_query_config* config, const float* a,
                                              const float* ra, size_t ra_stride, const float* b,
                                              const float* rb, size_t rb_stride, size_t count,
                                              float* visibility, uint32_t* flags,
                                              size_t* bad_shaft) {
  return query_spheres(scene, config, &imp_scene_query_batch_sigma, a, ra, ra_stride, b, rb,
                       rb_stride, count, visibility, flags, nullptr, bad_shaft);
}

extern "C" imp_result imp_scene_query_spheres_sigma(
    const imp_scene* scene, const imp_query_config* config, const float* a, const float* ra,
    size_t ra_stride, const float* b, const float* rb, size_t rb_stride, size_t count,
    float* visibility, uint32_t* flags, float* sigma, size_t* bad_shaft) {
  return query_spheres(scene, config, &imp_scene_query_batch_sigma, a, ra, ra_stride, b, rb,
                       rb_stride, count, visibility, flags, sigma, bad_shaft);
}
