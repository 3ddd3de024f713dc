#include "lights.h"

#include <algorithm>
#include <cmath>

#include "random.h"
#include "sampling.h"

namespace pcso::lightcuts {
namespace {

using samples::kPi;

// An orthonormal frame (u, v, w) around the unit vector w.
void frame(Vec3 w, Vec3* u, Vec3* v) {
  const Vec3 helper = std::fabs(w.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  *u = normalize(cross(helper, w));
  *v = cross(w, *u);
}

// The concentric map onto the cone of directions within `one_minus_cos_max` of w (uniform in
// solid angle): 1 - cos(theta) = r^2 (1 - cos(max)).
Vec3 cone_direction(Vec3 w, double one_minus_cos_max, double a, double b) {
  double x, y;
  samples::concentric_disk(a, b, &x, &y);
  const double r2 = x * x + y * y;
  const double omc = r2 * one_minus_cos_max;
  const double cos_t = 1 - omc, sin_t = std::sqrt(std::fmax(0.0, omc * (2 - omc)));
  if (r2 <= 0) return w;
  Vec3 u, v;
  frame(w, &u, &v);
  const double inv_r = 1 / std::sqrt(r2);
  return normalize(u * (x * inv_r * sin_t) + v * (y * inv_r * sin_t) + w * cos_t);
}

}  // namespace

Rgb Sky::radiance(Vec3 dir) const {
  if (!(dir.y > 0)) return {};
  const double t = std::pow(dir.y, 0.5);  // quick turn from horizon to zenith colour
  return horizon * (1 - t) + zenith * t;
}

Rgb Sky::background(Vec3 dir) const {
  const double c = dot(dir, sun_direction);
  if (c >= std::cos(sun_half_angle)) {
    const double solid_angle = 2 * kPi * (1 - std::cos(sun_half_angle));
    return sun_irradiance * (1 / solid_angle);
  }
  return dir.y > 0 ? radiance(dir) : Rgb{0.25, 0.25, 0.25};
}

std::vector<DirectionalLight> environment_lights(const Sky& sky, uint32_t sky_count,
                                                 uint32_t sun_count, uint64_t seed) {
  std::vector<DirectionalLight> lights;
  lights.reserve(sky_count + sun_count);
  eval::Rng rng(eval::stream_seed(seed, 0x736b79));
  // The most nearly square grid nx * ny == count.
  auto grid = [](uint32_t n, uint32_t* nx, uint32_t* ny) {
    uint32_t best = 1;
    for (uint32_t i = 1; uint64_t(i) * i <= n; ++i) {
      if (n % i == 0) best = i;
    }
    *nx = best;
    *ny = n / best;
  };
  uint32_t nx, ny;
  if (sky_count > 0) {
    grid(sky_count, &nx, &ny);
    const double solid_angle = 2 * kPi / sky_count;
    for (uint32_t i = 0; i < nx; ++i) {
      for (uint32_t j = 0; j < ny; ++j) {
        const double a = (i + rng.uniform()) / nx, b = (j + rng.uniform()) / ny;
        // The hemisphere around +y is the cone with 1 - cos(max) = 1.
        Vec3 d = cone_direction({0, 1, 0}, 1.0, a, b);
        d.y = std::max(d.y, 1e-4);  // keep the lowest strata just above the horizon
        d = normalize(d);
        lights.push_back({d, sky.radiance(d) * solid_angle, 0});
      }
    }
  }
  if (sun_count > 0) {
    grid(sun_count, &nx, &ny);
    const double omc = 1 - std::cos(sky.sun_half_angle);
    for (uint32_t i = 0; i < nx; ++i) {
      for (uint32_t j = 0; j < ny; ++j) {
        const double a = (i + rng.uniform()) / nx, b = (j + rng.uniform()) / ny;
        const Vec3 d = cone_direction(normalize(sky.sun_direction), omc, a, b);
        if (!(d.y > 0)) continue;  // a sun on the horizon loses its lower part
        lights.push_back({d, sky.sun_irradiance * (1.0 / sun_count), 1});
      }
    }
  }
  return lights;
}

}  // namespace pcso::lightcuts
