// The exact side of the sample renderers: a world-space mesh and the ground quad in one
// Embree 3 scene, for camera rays (closest hit with its normal and triangle) and shadow rays
// (any hit). Shared by samples/softshadows and samples/lightcuts; InstancedRayScene (one mesh,
// many instances) is the competitor of benchmarks/scene_benchmark.cpp.
//
// Local rather than tools/eval's GroundTruth: the renderer needs the hit's geometry and normal
// for camera rays and a ground quad beside the mesh, and GroundTruth builds a robust,
// high-quality BVH of the mesh alone for accuracy studies. A renderer's default (non-robust,
// medium build quality) scene is the fair competitor for timings.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "mesh.h"
#include "vec3.h"

namespace pcso::samples {

class RayScene {
 public:
  enum Geometry : uint32_t { kMesh = 0, kGround = 1, kNone = 0xffffffffu };

  struct Hit {
    double t = -1;              // distance along the (unit) ray direction
    uint32_t geometry = kNone;  // kMesh, kGround or kNone
    Vec3 normal;                // unit geometric normal, as wound (not yet facing the ray)
    uint32_t primitive = 0;     // the triangle's index in its geometry (the mesh's triangles)
  };

  // `world_mesh` in world space; the ground is the square |x|, |z| <= ground_half_size in the
  // plane y = 0, facing +y (none when ground_half_size <= 0: the mesh alone, as the query
  // benchmark times it). `threads` bounds Embree's build threads (0: Embree's default).
  // Throws std::runtime_error when Embree fails.
  RayScene(const Mesh& world_mesh, double ground_half_size, int threads = 0);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // The closest hit of the ray origin + t dir, t in [0, tfar]; dir unit. Thread-safe.
  Hit intersect(Vec3 origin, Vec3 dir, double tfar) const;

  // Does anything lie on origin + t dir for t in [tnear, tfar]? Thread-safe.
  bool occluded(Vec3 origin, Vec3 dir, double tnear, double tfar) const;

  Vec3 mesh_min() const { return lo_; }
  Vec3 mesh_max() const { return hi_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Vec3 lo_, hi_;
};

// One object-space mesh under many transforms, as renderers hold forests: a two-level Embree
// scene (one bottom-level scene of the triangles, one instance per transform, default build
// quality), for shadow rays.
class InstancedRayScene {
 public:
  // `transforms`: 3x4 row-major object-to-world matrices (Placement::matrix()). Throws
  // std::runtime_error when Embree fails.
  InstancedRayScene(const Mesh& object_mesh, const std::vector<std::array<float, 12>>& transforms,
                    int threads = 0);
  ~InstancedRayScene();
  InstancedRayScene(const InstancedRayScene&) = delete;
  InstancedRayScene& operator=(const InstancedRayScene&) = delete;

  // As RayScene::occluded. Thread-safe.
  bool occluded(Vec3 origin, Vec3 dir, double tnear, double tfar) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pcso::samples
