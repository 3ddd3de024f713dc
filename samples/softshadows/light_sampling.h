// A spherical area light as seen from a shading point: the cone of directions it subtends,
// and equal-solid-angle parametrisations of that cone for stratified shadow rays and for
// splitting the light into k sub-cones (one shaft each).
//
// A sphere of uniform radiance looks, from any outside point p, like a uniformly bright disk
// filling the cone of half-angle alpha around the axis to its centre, sin(alpha) = R / D
// (D = |c - p|). Its irradiance on a surface whose normal makes the angle theta with the
// axis, fully above the horizon, is exactly pi L sin^2(alpha) cos(theta). Visibility is the
// fraction of that cone's solid angle that is unblocked: the quantity every shadow method
// estimates, and the only term in which the methods differ.
#pragma once

#include <cmath>
#include <cstdint>

#include "sampling.h"
#include "vec3.h"

namespace pcso::softshadows {

using samples::concentric_disk;
using samples::kPi;

struct SphereLight {
  Vec3 center{-4, 9, -3};
  double radius = 1;
};

struct LightCone {
  bool valid = false;        // false when the point is inside the light
  Vec3 axis;                 // unit, from the point to the centre
  Vec3 u, v;                 // completes (u, v, axis) to an orthonormal frame
  double distance = 0;       // to the centre
  double one_minus_cos = 0;  // 1 - cos(alpha); the cone's solid angle is 2 pi times it
  double sin2 = 0;           // sin^2(alpha) = (R / D)^2
};

inline LightCone light_cone(Vec3 p, const SphereLight& light) {
  LightCone c;
  const Vec3 to = light.center - p;
  c.distance = length(to);
  if (!(c.distance > light.radius)) return c;
  c.valid = true;
  c.axis = to * (1.0 / c.distance);
  c.sin2 = (light.radius / c.distance) * (light.radius / c.distance);
  // 1 - sqrt(1 - s) without cancellation for small s.
  c.one_minus_cos = c.sin2 / (1.0 + std::sqrt(1.0 - c.sin2));
  const Vec3 helper = std::fabs(c.axis.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  c.u = normalize(cross(helper, c.axis));
  c.v = cross(c.axis, c.u);
  return c;
}

// The unit direction in the cone of the disk point (x, y), x^2 + y^2 <= 1. The map
// 1 - cos(theta) = (x^2 + y^2) (1 - cos(alpha)) carries the disk's area measure onto the
// cone's solid-angle measure (d omega = d(cos theta) d phi), so uniform disk points give
// uniform directions over the light.
inline Vec3 cone_direction_from_disk(const LightCone& c, double x, double y) {
  const double r2 = x * x + y * y;
  const double omc = r2 * c.one_minus_cos;  // 1 - cos(theta)
  const double cos_t = 1 - omc;
  const double sin_t = std::sqrt(std::fmax(0.0, omc * (2 - omc)));
  if (r2 <= 0) return c.axis;
  const double inv_r = 1 / std::sqrt(r2);
  return c.u * (x * inv_r * sin_t) + c.v * (y * inv_r * sin_t) + c.axis * cos_t;
}

// Equal-solid-angle map of the unit square onto the cone.
inline Vec3 cone_direction(const LightCone& c, double a, double b) {
  double x, y;
  concentric_disk(a, b, &x, &y);
  return cone_direction_from_disk(c, x, y);
}

// The distance along unit `dir` (a direction of the cone) from p to the light's near
// surface.
inline double distance_to_light(Vec3 p, Vec3 dir, const SphereLight& light) {
  const Vec3 to = light.center - p;
  const double b = dot(dir, to);
  const double disc = b * b - (dot(to, to) - light.radius * light.radius);
  return b - std::sqrt(std::fmax(0.0, disc));
}

// The most nearly square grid nx * ny == n (nx <= ny): the strata of n samples.
inline void strata_grid(uint32_t n, uint32_t* nx, uint32_t* ny) {
  uint32_t best = 1;
  for (uint32_t i = 1; uint64_t(i) * i <= n; ++i) {
    if (n % i == 0) best = i;
  }
  *nx = best;
  *ny = n / best;
}

}  // namespace pcso::softshadows
