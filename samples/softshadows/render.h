// The soft-shadow renderer as a library: a mesh on a ground plane under a spherical
// area light. Camera rays find the shading points (Embree); a shadow method then estimates
// each point's visibility of the light, the only term in which the methods differ:
//   rays N     distributed ray tracing: N stratified shadow rays, uniform over the solid
//              angle the light subtends (Embree, exact against the triangles);
//   shaft      one point-to-cluster shaft from the point to the light's bounding sphere,
//              against the mesh's impostor (libimpostor);
//   shafts K   the light's cone split into K equal-solid-angle strata, one shaft each,
//              averaged.
// Shaft methods can fall back to rays where the impostor is unreliable: where libimpostor
// flags the query (IMP_FLAG_UNRELIABLE_MASK: e.g. ground points at the trunk, inside the
// impostor's grown box) and at every shading point on the mesh itself (self-shadowing).
//
// No file I/O here, so tests render straight from memory; main.cpp adds the command line and
// the images.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "light_sampling.h"
#include "mesh.h"
#include "placement.h"
#include "ray_scene.h"
#include "vec3.h"

namespace pcso::softshadows {

using samples::RayScene;

using samples::fit_on_ground;
using samples::Placement;
using samples::rotation_to_y_up;

// The mesh (Embree, in world space) and its impostor (one libimpostor instance under the same
// placement) under one spherical light.
class ShadowScene {
 public:
  // `object_mesh` is the mesh the impostor was baked from, in its own space; `asset` must stay
  // open while the scene exists. The ground is |x|, |z| <= ground_half_size at y = 0.
  ShadowScene(const Mesh& object_mesh, const Placement& placement, const impostor::Asset& asset,
              const SphereLight& light, double ground_half_size = 30, int embree_threads = 0);

  const RayScene& rays() const { return *rays_; }
  const imp_scene* impostors() const { return impostors_.get(); }
  const SphereLight& light() const { return light_; }
  // Offset of shadow-ray origins along the normal (scene-relative, against self-hits).
  double ray_epsilon() const { return epsilon_; }

 private:
  std::unique_ptr<RayScene> rays_;
  impostor::Scene impostors_;
  SphereLight light_;
  double epsilon_ = 1e-4;
};

struct Camera {
  Vec3 eye{2.5, 6, 8.5};
  Vec3 target{1.3, 1.2, 1.5};
  Vec3 up{0, 1, 0};
  double fov_y_degrees = 44;
};

enum class Surface : uint8_t { background = 0, ground = 1, mesh = 2 };

// One shading point per pixel (row-major, row 0 at the top of the image).
struct ShadingPoints {
  int width = 0, height = 0;
  std::vector<Surface> surface;
  std::vector<Vec3> position;  // world space
  std::vector<Vec3> normal;    // unit, facing the viewer
  // Unshadowed direct light: sin^2(alpha) cos(theta) (proportional to the irradiance of the
  // spherical light, see light_sampling.h), divided by its value at the world origin facing
  // +y, so a lit ground point under the tree is about 1. 0 when the light's centre is below
  // the point's horizon or the point is inside the light: those points get no shadow
  // computation and count in no error.
  std::vector<float> direct;

  double seconds = 0, cpu_seconds = 0;  // of trace_camera: wall, and its workers' CPU

  size_t size() const { return surface.size(); }
  // Appends one point (for tests and for callers with their own shading points).
  void add(Surface s, Vec3 p, Vec3 n, const SphereLight& light);
};

// Casts one camera ray through each pixel centre. `threads` 0: all hardware threads.
ShadingPoints trace_camera(const ShadowScene& scene, const Camera& camera, int width, int height,
                           int threads = 0);

enum class Fallback : uint8_t { none, rays };

struct ShadowMethod {
  enum class Kind : uint8_t { rays, shafts } kind = Kind::shafts;
  uint32_t count = 1;                  // rays: rays per pixel; shafts: shafts per pixel
  Fallback fallback = Fallback::none;  // shafts only

  // "rays:N", "shaft" (= shafts:1), "shafts:K", the last two optionally followed by
  // "@rays" or "@none" (else `default_fallback`). Throws std::invalid_argument.
  static ShadowMethod parse(const std::string& text, Fallback default_fallback);
  // "rays-64", "shaft", "shafts-4", with "-fallback" when shafts fall back to rays.
  std::string name() const;
};

struct ShadowOptions {
  uint32_t fallback_rays = 64;  // rays per pixel where a shaft method falls back
  // With the rays fallback: also fall back where the shafts' predicted error (the mean of
  // their sigmas, imp_scene_query_sigma) exceeds this; 0: only where flagged.
  double max_sigma = 0;
  uint64_t seed = 1;  // of the ray samples (per pixel streams: thread-independent)
  int threads = 0;    // 0: all hardware threads
  imp_query_config query = imp_query_config_default();
};

struct ShadowImage {
  std::vector<float> visibility;   // per pixel in [0, 1]; 1 on the background
  std::vector<uint32_t> flags;     // OR of the pixel's shafts' IMP_FLAG_* (0 for rays)
  std::vector<uint8_t> fell_back;  // 1 where rays replaced the impostor
  uint64_t rays = 0, shafts = 0;   // cast / queried
  // Lit pixels per surface (index Surface), and of those: flagged unreliable by libimpostor
  // (IMP_FLAG_UNRELIABLE_MASK); unreliable (flagged, or on the mesh: self-shadowing is
  // outside the method's domain whatever the flags say, or with max_sigma a predicted error
  // above it); fallen back to rays.
  std::array<uint64_t, 3> lit{}, flagged{}, unreliable{}, fallen_back{};
  std::array<uint64_t, 5> flag_counts{};  // lit pixels with flag bit i set (IMP_FLAG_* order)
  double seconds = 0;                     // wall time of the pass
  double cpu_seconds = 0;                 // CPU time of its workers, summed
};

ShadowImage compute_shadows(const ShadowScene& scene, const ShadingPoints& points,
                            const ShadowMethod& method, const ShadowOptions& options);

// Visibility of the light from one point by N stratified rays (the `rays` method).
// `stream` picks the sample stream. Thread-safe.
float ray_visibility(const ShadowScene& scene, Vec3 p, Vec3 n, uint32_t rays, uint64_t stream);

// Visibility by K shafts (the `shafts` method); flags receives the OR of their flags, sigma
// (may be null: not asked) the mean of their predicted errors (errors of neighbouring strata
// are alike, so they are not assumed to average out).
float shaft_visibility(const ShadowScene& scene, Vec3 p, uint32_t shafts,
                       const imp_query_config& config, uint32_t* flags, float* sigma = nullptr);

// Penumbra: lit pixels whose reference visibility is strictly between these.
constexpr float kPenumbraLow = 0.02f, kPenumbraHigh = 0.98f;

struct ErrorStats {
  double rmse_image = 0;     // over every lit pixel (mesh and ground)
  double rmse_penumbra = 0;  // over the lit pixels in the reference's penumbra
  double rmse_penumbra_ground = 0;
  double bias_penumbra = 0;  // mean signed error (estimate - reference) in the penumbra
  uint64_t image_pixels = 0, penumbra_pixels = 0, penumbra_ground_pixels = 0;
};

ErrorStats compare_visibility(const ShadingPoints& points, const std::vector<float>& visibility,
                              const std::vector<float>& reference);

struct Materials {
  std::array<float, 3> ground{0.75f, 0.75f, 0.75f};
  std::array<float, 3> mesh{0.55f, 0.50f, 0.38f};
  std::array<float, 3> sky{0.62f, 0.72f, 0.86f};
  float ambient = 0.08f;  // unshadowed fraction (the same for every method)
};

// Linear RGB radiance, 3 floats per pixel: albedo * (ambient + (1 - ambient) direct V).
std::vector<float> shade(const ShadingPoints& points, const std::vector<float>& visibility,
                         const Materials& materials = {});

// The signed visibility error as colours: white where the method matches the reference, red
// where it is too dark (visibility below the reference), blue where too bright, saturating at
// |error| >= 1 / scale; the background is mid grey, unlit pixels light grey. RGB, display
// values.
std::vector<float> difference_colors(const ShadingPoints& points,
                                     const std::vector<float>& visibility,
                                     const std::vector<float>& reference, float scale);

}  // namespace pcso::softshadows
