// Where a mesh stands in the world: a similarity transform (uniform scale, rotation, offset),
// the same for the Embree triangles and the libimpostor instance. Shared by the samples.
#pragma once

#include <array>
#include <string>

#include "mesh.h"
#include "vec3.h"

namespace pcso::samples {

// Where the mesh stands in the world: world = scale * rotation * object + offset, with a
// proper rotation (libimpostor instances take any similarity).
struct Placement {
  double scale = 1;
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  Vec3 offset;

  Vec3 apply(Vec3 p) const;
  std::array<float, 12> matrix() const;  // for imp_scene_add_instance
};

// The rotation that turns the object axis `up` ("x", "y", "z", "-x", "-y" or "-z") to the
// world's +y. Throws std::invalid_argument for anything else.
std::array<double, 9> rotation_to_y_up(const std::string& up);

// The placement that turns `up` to +y, then makes `mesh` `height` units tall (height <= 0:
// its own size), its lowest point on y = 0 and its bounding box centred on the y axis.
Placement fit_on_ground(const Mesh& mesh, double height, const std::string& up = "y");

}  // namespace pcso::samples
