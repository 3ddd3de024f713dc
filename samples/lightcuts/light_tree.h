// The light trees of lightcuts (Walter et al. 2005): a binary tree per kind of light
// (directional lights; oriented point lights, the VPLs), each node a cluster with the bounds
// the cut's error bound needs and a representative light.
//
// Built top-down (directional lights: one subtree per source, sky and sun, under the root): a
// node's lights are split at the median of the axis of largest extent (for
// directional lights, of their direction vectors; for VPLs, of their positions or of their
// normals scaled by the light region's diameter, whichever spreads more, so that clusters
// stay small both in space and in orientation, Walter's size + orientation metric). The
// representative of an inner node is one of its children's, chosen with probability
// proportional to the children's luminous intensity (deterministic for a seed).
#pragma once

#include <cstdint>
#include <vector>

#include "color.h"
#include "lights.h"
#include "vec3.h"

namespace pcso::lightcuts {

struct LightNode {
  Rgb intensity;     // sum over the cluster: irradiance (directional) or intensity (VPL)
  uint32_t rep = 0;  // index of the representative light
  int32_t left = -1, right = -1;  // children, -1 for a leaf
  uint32_t count = 1;             // lights in the cluster
  // Directional: the cone of the light directions; VPL: the cone of the normals.
  Vec3 axis{0, 1, 0};
  double half_angle = 0;  // radians, in [0, pi]
  // VPL only: the box of the positions.
  Vec3 lo, hi;

  bool leaf() const { return left < 0; }
};

struct LightTree {
  std::vector<LightNode> nodes;  // nodes[0] is the root when not empty
  bool empty() const { return nodes.empty(); }
};

LightTree build_directional_tree(const std::vector<DirectionalLight>& lights, uint64_t seed);
// `orientation_scale` weighs normals against positions (the light region's diameter).
LightTree build_point_tree(const std::vector<PointLight>& lights, double orientation_scale,
                           uint64_t seed);

// The smallest cone we compute around a set of unit vectors: axis = their normalised mean
// (any unit vector when it vanishes), half-angle = the largest angle from it.
void bounding_cone(const std::vector<Vec3>& dirs, Vec3* axis, double* half_angle);

}  // namespace pcso::lightcuts
