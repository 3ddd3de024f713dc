#include "placement.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcso::samples {

Vec3 Placement::apply(Vec3 p) const {
  const std::array<double, 9>& r = rotation;
  return Vec3{r[0] * p.x + r[1] * p.y + r[2] * p.z, r[3] * p.x + r[4] * p.y + r[5] * p.z,
              r[6] * p.x + r[7] * p.y + r[8] * p.z} *
             scale +
         offset;
}

std::array<float, 12> Placement::matrix() const {
  std::array<float, 12> m{};
  const double t[3] = {offset.x, offset.y, offset.z};
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) m[4 * i + j] = static_cast<float>(scale * rotation[3 * i + j]);
    m[4 * i + 3] = static_cast<float>(t[i]);
  }
  return m;
}

std::array<double, 9> rotation_to_y_up(const std::string& up) {
  // Each is a rotation (determinant +1) whose middle row picks the `up` axis.
  if (up == "y") return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (up == "-y") return {-1, 0, 0, 0, -1, 0, 0, 0, 1};  // 180 degrees about z
  if (up == "z") return {1, 0, 0, 0, 0, 1, 0, -1, 0};    // -90 degrees about x
  if (up == "-z") return {1, 0, 0, 0, 0, -1, 0, 1, 0};   // +90 degrees about x
  if (up == "x") return {0, -1, 0, 1, 0, 0, 0, 0, 1};    // +90 degrees about z
  if (up == "-x") return {0, 1, 0, -1, 0, 0, 0, 0, 1};   // -90 degrees about z
  throw std::invalid_argument("up axis '" + up + "' is none of x, y, z, -x, -y, -z");
}

Placement fit_on_ground(const Mesh& mesh, double height, const std::string& up) {
  Placement placement;
  placement.rotation = rotation_to_y_up(up);
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& object : mesh.positions) {
    const Vec3 p = placement.apply(object);
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  if (!(hi.y > lo.y)) throw std::invalid_argument("the mesh has no height to fit");
  placement.scale = height > 0 ? height / (hi.y - lo.y) : 1.0;
  placement.offset = {-0.5 * (lo.x + hi.x) * placement.scale, -lo.y * placement.scale,
                      -0.5 * (lo.z + hi.z) * placement.scale};
  return placement;
}

}  // namespace pcso::samples
