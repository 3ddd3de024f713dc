// Plane layout of an impostor: P unit normals over the hemisphere (directions modulo
// sign), each with an orthonormal in-plane frame.
#pragma once

#include <cstdint>
#include <vector>

#include "vec3.h"

namespace pcso {

struct PlaneFrame {
  Vec3 normal;  // z >= 0: the plane serves normal and -normal
  Vec3 axis_u;  // texel columns grow along axis_u
  Vec3 axis_v;  // = cross(normal, axis_u)
};

// `count` normals from a stratified nx * ny grid (nx * ny == count, as square as possible)
// pushed through the concentric (Shirley-Chiu) square-to-disk map and the equal-area
// disk-to-hemisphere lift, as in the paper.
std::vector<PlaneFrame> make_planes(uint32_t count);

// The covering similarity: min over all directions d of max_j |dot(d, n_j)|, estimated over a
// dense deterministic spiral of directions. A query needs a plane with similarity >= its
// threshold (by default this less 0.002, and at least 0.85), so this says whether every
// direction finds one.
double covering_similarity(const std::vector<PlaneFrame>& planes, uint32_t samples = 100000);

}  // namespace pcso
