// A lightcuts scene: objects (meshes in their own space, each baked once into an impostor),
// instances of them in the world (Embree sees the instanced triangles, libimpostor the
// instanced impostors), a ground plane, materials, a camera and a sky.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bake.h"
#include "color.h"
#include "impostor/impostor.hpp"
#include "lights.h"
#include "mesh.h"
#include "placement.h"
#include "ray_scene.h"
#include "vec3.h"

namespace pcso::lightcuts {

using samples::Placement;
using samples::RayScene;

// Diffuse plus one glossy (normalised Blinn-Phong) lobe:
//   f(wi, wo) = diffuse / pi + specular (exponent + 8) / (8 pi) max(0, n.h)^exponent.
struct Material {
  Rgb diffuse{0.6, 0.6, 0.6};
  double specular = 0;
  double exponent = 32;
};

struct Object {
  LoadedMesh mesh;  // object space, validated (bake_impostor's input)
  // Convex objects cannot shadow their own surface, so a shading point on an instance of one
  // may ask the impostors of every *other* instance for its shafts (the scene query skips
  // the instance the point lies on). A shading point on a
  // non-convex object (self-shadowing, outside the method's domain) is shaded with rays.
  bool convex = false;
  // > 0: the object is baked as a hierarchical impostor whose leaves hold at most this many
  // triangles (the run's cut-over): parts that meet share parent impostors. Such an object
  // is not convex: shading points on it use rays (RenderOptions::shafts_on_hierarchical:
  // shafts through every instance, its own included, falling back where its leaves flag
  // them).
  uint32_t leaf_triangles = 0;
};

struct Instance {
  uint32_t object = 0;
  Placement placement;
  uint32_t material = 0;
};

struct CameraView {
  Vec3 eye{0, 5, 10};
  Vec3 target{0, 0, 0};
  Vec3 up{0, 1, 0};
  double fov_y_degrees = 45;
};

struct SceneDescription {
  std::string name;
  std::vector<Object> objects;
  std::vector<Instance> instances;
  std::vector<Material> materials;  // indexed by Instance::material and ground_material
  uint32_t ground_material = 0;
  double ground_half_size = 30;  // the ground is |x|, |z| <= this at y = 0
  CameraView camera;
  Sky sky;
  // The region that VPLs are traced into (a ball; light paths start on a disk covering it).
  Vec3 light_region_center;
  double light_region_radius = 10;
  double vpl_clamp_distance = 0.25;
};

// The baked, ready scene. Immutable after construction; queries are thread-safe.
class LightcutsScene {
 public:
  // Bakes every object once with `bake` (the bytes stay in memory; bake.leaf_triangles > 0
  // overrides the leaf budget of the hierarchical objects, and no other is hierarchical), builds
  // the Embree scene of the instanced triangles and the ground, and the committed libimpostor scene
  // (instance i of the description is its instance i). Throws std::runtime_error (Embree, a bad
  // placement) or whatever bake_impostor throws.
  LightcutsScene(SceneDescription description, const BakeSettings& bake, int embree_threads = 0);

  const SceneDescription& description() const { return description_; }
  const RayScene& rays() const { return *rays_; }
  // Every instance's impostor.
  const imp_scene* impostors() const { return impostors_.get(); }
  // May a shading point on `instance` use shafts through impostors() (skipping `instance`)?
  // True when the instance's object is convex; shade the points of the others with rays.
  bool shafts_from(uint32_t instance) const;
  // Is the instance's object hierarchical (Object::leaf_triangles > 0)?
  bool hierarchical(uint32_t instance) const;
  const impostor::Asset& asset(uint32_t object) const { return assets_[object]; }

  // Which instance a triangle of the Embree mesh belongs to (RayScene::Hit::primitive).
  uint32_t instance_of_triangle(uint32_t triangle) const { return triangle_instance_[triangle]; }
  const Material& material_of_hit(const RayScene::Hit& hit) const;

  double ray_epsilon() const { return epsilon_; }
  // A ball holding every instance and the light region (for the length of environment shafts).
  Vec3 bounds_center() const { return bounds_center_; }
  double bounds_radius() const { return bounds_radius_; }
  double bake_seconds() const { return bake_seconds_; }
  uint64_t triangle_count() const { return triangle_instance_.size(); }

 private:
  SceneDescription description_;
  std::vector<std::vector<uint8_t>> baked_;
  std::vector<impostor::Asset> assets_;
  impostor::Scene impostors_;
  std::unique_ptr<RayScene> rays_;
  std::vector<uint32_t> triangle_instance_;
  double epsilon_ = 1e-4;
  Vec3 bounds_center_;
  double bounds_radius_ = 1;
  double bake_seconds_ = 0;
};

// Traces `count` light paths from the directional lights into the scene (each starts on a
// disk perpendicular to its light, covering the light region, light chosen in proportion to
// its luminance) and leaves a VPL where a path first meets a surface, carrying the path's
// flux times the surface's diffuse albedo. Paths that meet nothing leave no VPL (the flux
// estimate stays unbiased). Deterministic for a seed.
std::vector<PointLight> trace_vpls(const LightcutsScene& scene,
                                   const std::vector<DirectionalLight>& lights, uint32_t count,
                                   uint64_t seed);

}  // namespace pcso::lightcuts
