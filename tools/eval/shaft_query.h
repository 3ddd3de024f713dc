// One visibility question in its physical form (p2p, p2c, c2c of docs/results.md): between two
// points, a point and a ball, or two balls. Ground truth answers it with rays, the impostor with
// the shaft libimpostor's constructors build from it.
#pragma once

#include <cstdint>

#include "impostor/impostor.h"
#include "vec3.h"

namespace pcso::eval {

enum class Kind : uint8_t {
  p2p,  // V(a, b), 0 or 1
  p2c,  // mean of V(a, b) for b uniform in the ball (b, rb)
  c2c   // mean of V(a, b) for a uniform in (a, ra) and b uniform in (b, rb)
};
constexpr int kKindCount = 3;

inline const char* kind_name(Kind k) {
  switch (k) {
    case Kind::p2p: return "p2p";
    case Kind::p2c: return "p2c";
    default: return "c2c";
  }
}

struct ShaftQuery {
  Kind kind = Kind::p2p;
  Vec3 a;
  double ra = 0;  // 0 unless c2c
  Vec3 b;
  double rb = 0;  // 0 for p2p
};

// The libimpostor shaft of a query (object space of the asset). Returns the constructor's
// result; IMP_OK for every query the generators produce.
inline imp_result make_shaft(const ShaftQuery& q, imp_shaft* out) {
  const float a[3] = {static_cast<float>(q.a.x), static_cast<float>(q.a.y),
                      static_cast<float>(q.a.z)};
  const float b[3] = {static_cast<float>(q.b.x), static_cast<float>(q.b.y),
                      static_cast<float>(q.b.z)};
  switch (q.kind) {
    case Kind::p2p: return imp_shaft_point_to_point(a, b, out);
    case Kind::p2c: return imp_shaft_point_to_sphere(a, b, static_cast<float>(q.rb), out);
    default:
      return imp_shaft_sphere_to_sphere(a, static_cast<float>(q.ra), b, static_cast<float>(q.rb),
                                        out);
  }
}

}  // namespace pcso::eval
