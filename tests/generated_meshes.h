// Meshes generated for the tests, so that they need no files.
#pragma once

#include <cmath>
#include <cstdint>

#include "mesh.h"

namespace pcso::test {

// A closed UV sphere of radius r around c: 2 * segments * (rings - 1) triangles.
inline Mesh uv_sphere(double r, Vec3 c = {0, 0, 0}, uint32_t rings = 24, uint32_t segments = 48) {
  constexpr double kPi = 3.14159265358979323846;
  Mesh m;
  m.positions.push_back(c + Vec3{0, 0, r});
  for (uint32_t i = 1; i < rings; ++i) {
    const double theta = kPi * i / rings;
    for (uint32_t j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      m.positions.push_back(c + Vec3{r * std::sin(theta) * std::cos(phi),
                                     r * std::sin(theta) * std::sin(phi), r * std::cos(theta)});
    }
  }
  m.positions.push_back(c + Vec3{0, 0, -r});
  const uint32_t south = static_cast<uint32_t>(m.positions.size() - 1);
  auto ring = [&](uint32_t i, uint32_t j) { return 1 + (i - 1) * segments + j % segments; };
  for (uint32_t j = 0; j < segments; ++j) {
    m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
    m.triangles.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
    for (uint32_t i = 1; i + 1 < rings; ++i) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  return m;
}

// Two uv spheres of radius r around a and b, as one mesh named "two-balls".
inline LoadedMesh two_balls(double r, Vec3 a, Vec3 b, uint32_t rings, uint32_t segments) {
  LoadedMesh m;
  m.mesh = uv_sphere(r, a, rings, segments);
  const Mesh other = uv_sphere(r, b, rings, segments);
  const uint32_t base = static_cast<uint32_t>(m.mesh.positions.size());
  m.mesh.positions.insert(m.mesh.positions.end(), other.positions.begin(), other.positions.end());
  for (const auto& t : other.triangles)
    m.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  m.source_name = "two-balls";
  return m;
}

}  // namespace pcso::test
