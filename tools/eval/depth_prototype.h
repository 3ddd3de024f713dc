// Depth-aware sampling, measured before the format holds depth: the query's per-candidate
// sampling redone on the baker's in-memory pyramids (float texels, BakedPlane::depth), with
// and without reading each candidate plane where the shaft's centre line meets the occluders
// at the texel's mean depth (parallax correction) instead of where it crosses the plane
// through the centre. Everything else is libimpostor's: the shafts (its constructors), the
// cull, the regime flags, the similarity threshold and the no-candidate fallback, taken from
// its answer on the same bake. Without depth the prototype gives libimpostor's answers (to
// float rounding), which `pcso eval --depth-prototype` checks and prints.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "evaluation.h"
#include "pcso_writer.h"

namespace pcso::eval {

struct DepthSampling {
  std::string name;
  bool depth = false;            // read each plane at its occluders' depth
  uint32_t steps = 1;            // fixed-point steps (depth read, move along the centre line)
  int32_t depth_level = -1;      // the level whose depth is read; -1: the levels the coverage reads
  uint32_t depth_min_level = 0;  // with -1: those levels, but none finer than this one
  // The first step reads the finest level whose blur radius reaches the largest parallax the
  // plane can have (half the node's diagonal times the tangent of the angle between the
  // centre line and the normal): the crossing point may lie off the occluder's footprint,
  // where finer levels have no depth to read.
  bool coarse_first = false;
  // Instead of every plane above the similarity threshold (weights s - T): the three planes
  // of the spherical triangle that contains the direction (the convex hull of the normals
  // and their opposites), weighted by the direction's barycentric coordinates in it.
  bool barycentric = false;
};

// The variants `pcso eval --depth-prototype` scores: none, then one and two steps reading the
// depth at the coverage's levels, at fixed levels, at the coverage's but no finer than 2, and
// coarse-to-fine, and coarse-to-fine over the three planes of a spherical triangulation.
std::vector<DepthSampling> depth_sampling_variants();

// One variant's answers on `set` for node 0 of `baked` (a one-node bake with depth), whose
// serialized form libimpostor opened as `asset`; `flags` are libimpostor's. Untimed.
ImpostorResult evaluate_depth_sampling(const BakedImpostor& baked, const imp_asset* asset,
                                       const DepthSampling& sampling, const GroundTruthSet& set);

}  // namespace pcso::eval
