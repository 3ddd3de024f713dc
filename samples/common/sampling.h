// Sampling maps shared by the sample renderers.
#pragma once

#include <cmath>

namespace pcso::samples {

constexpr double kPi = 3.14159265358979323846;

// Shirley and Chiu's concentric map of the unit square [0, 1)^2 onto the unit disk: area
// preserving and low in distortion, so square strata become disk strata of equal area.
// (tools/baker/planes.cpp has the baker's own copy, on [-1, 1]^2, for the plane normals.)
inline void concentric_disk(double a, double b, double* x, double* y) {
  const double sa = 2 * a - 1, sb = 2 * b - 1;
  if (sa == 0 && sb == 0) {
    *x = *y = 0;
    return;
  }
  double r, phi;
  if (std::fabs(sa) > std::fabs(sb)) {
    r = sa;
    phi = (kPi / 4) * (sb / sa);
  } else {
    r = sb;
    phi = kPi / 2 - (kPi / 4) * (sa / sb);
  }
  *x = r * std::cos(phi);
  *y = r * std::sin(phi);
}

}  // namespace pcso::samples
