#include "planes.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcso {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Shirley-Chiu concentric map of [-1,1]^2 onto the unit disk: preserves strata and
// relative areas, so a stratified grid stays evenly spread.
void concentric_disk(double a, double b, double* x, double* y) {
  if (a == 0 && b == 0) {
    *x = *y = 0;
    return;
  }
  double r, phi;
  if (std::abs(a) > std::abs(b)) {
    r = a;
    phi = (kPi / 4) * (b / a);
  } else {
    r = b;
    phi = kPi / 2 - (kPi / 4) * (a / b);
  }
  *x = r * std::cos(phi);
  *y = r * std::sin(phi);
}

// Orthonormal frame around n, continuous except at n.z = -1 (never reached: z >= 0).
void frame_around(Vec3 n, Vec3* u, Vec3* v) {
  const double sign = std::copysign(1.0, n.z);
  const double a = -1.0 / (sign + n.z);
  const double b = n.x * n.y * a;
  *u = normalize(Vec3{1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x});
  *v = normalize(cross(n, *u));
}

}  // namespace

std::vector<PlaneFrame> make_planes(uint32_t count) {
  if (count == 0) throw std::invalid_argument("plane count must be at least 1");
  // The most square factorisation nx * ny = count, nx <= ny.
  uint32_t nx = static_cast<uint32_t>(std::sqrt(static_cast<double>(count)));
  while (count % nx != 0) --nx;
  const uint32_t ny = count / nx;

  std::vector<PlaneFrame> planes;
  planes.reserve(count);
  for (uint32_t j = 0; j < ny; ++j) {
    for (uint32_t i = 0; i < nx; ++i) {
      const double a = 2.0 * (i + 0.5) / nx - 1.0;
      const double b = 2.0 * (j + 0.5) / ny - 1.0;
      double dx, dy;
      concentric_disk(a, b, &dx, &dy);
      // Equal-area lift of the disk onto the hemisphere (Shirley-Chiu).
      const double r2 = dx * dx + dy * dy;
      const double s = std::sqrt(std::max(0.0, 2.0 - r2));
      PlaneFrame f;
      f.normal = normalize(Vec3{dx * s, dy * s, 1.0 - r2});
      frame_around(f.normal, &f.axis_u, &f.axis_v);
      planes.push_back(f);
    }
  }
  return planes;
}

double covering_similarity(const std::vector<PlaneFrame>& planes, uint32_t samples) {
  // Fibonacci spiral over the upper hemisphere; directions modulo sign need no more.
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  double worst = 1.0;
  for (uint32_t k = 0; k < samples; ++k) {
    const double z = 1.0 - (k + 0.5) / samples;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * k;
    const Vec3 d{r * std::cos(phi), r * std::sin(phi), z};
    double best = 0.0;
    for (const PlaneFrame& p : planes) best = std::max(best, std::abs(dot(d, p.normal)));
    worst = std::min(worst, best);
  }
  return worst;
}

}  // namespace pcso
