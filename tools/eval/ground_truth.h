// Exact visibility by ray casting against the original triangles (Embree 3), and the two
// estimators built on it: the stratified reference of `pcso eval` and plain Monte Carlo, the
// competitor of the impostor (docs/results.md, "How we measure").
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "mesh.h"
#include "random.h"
#include "shaft_query.h"
#include "vec3.h"

namespace pcso::eval {

// A reference value and its own standard error (0 for p2p, which is one exact ray).
struct Estimate {
  double value = 1;
  double std_error = 0;
  uint32_t rays = 0;  // rays actually cast
};

class GroundTruth {
 public:
  // Builds an Embree scene of the mesh's triangles (robust, high build quality). `threads`
  // bounds Embree's build threads (0: Embree's default). Throws std::runtime_error when
  // Embree fails.
  explicit GroundTruth(const Mesh& mesh, int threads = 0);
  ~GroundTruth();
  GroundTruth(const GroundTruth&) = delete;
  GroundTruth& operator=(const GroundTruth&) = delete;

  // Is the open segment (a, b) free of triangles? The ends are excluded by an epsilon of
  // 1e-5 of the scene's bounding-box diagonal (at most a quarter of the segment), so end
  // points placed on a surface do not see it. Thread-safe.
  bool visible(Vec3 a, Vec3 b) const;

  // Does the full line through p along unit d (within the scene's bounding sphere, both
  // ways) meet a triangle? For finding silhouettes.
  bool line_hits(Vec3 p, Vec3 d) const;

  // The first hit along the ray (p, unit d) within tmax, or a negative value when none.
  double first_hit(Vec3 p, Vec3 d, double tmax) const;

  // The stratified reference of a query, with about `rays` rays (p2p: one). p2c stratifies
  // the volume of ball B (3 dimensions), c2c the two balls jointly (6 dimensions), on a grid
  // of `rays / 2` cells or fewer (the largest power-of-two split of the dimensions) with the
  // same number (at least 2) of uniform samples in each cell, so the within-cell variance
  // gives an unbiased standard error. Deterministic in `seed`. Thread-safe.
  Estimate reference(const ShaftQuery& q, uint32_t rays, uint64_t seed) const;

  // Plain Monte Carlo with n independent uniform samples of the same distribution: the
  // fraction of unblocked rays. What a renderer would do without the impostor.
  double monte_carlo(const ShaftQuery& q, uint32_t n, Rng& rng) const;

  Vec3 bbox_min() const { return lo_; }
  Vec3 bbox_max() const { return hi_; }
  double diagonal() const { return diagonal_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Vec3 lo_, hi_;
  double diagonal_ = 0;
  double eps_ = 0;
};

}  // namespace pcso::eval
