// The lightcuts renderer (Walter et al. 2005) with impostor shafts (the paper's section IV.A).
//
// A pixel's shading point sums the light of every light: directional lights of the sky and
// sun, and VPLs. Lightcuts replaces the sum by a *cut* through the light trees: each cut node
// (cluster) contributes intensity(cluster) * M * G * V evaluated at its representative light,
// and carries an upper bound on its error, intensity * M_ub * G_ub * V_ub (material, geometric
// and visibility terms bounded over the cluster). Starting from the roots, the node with the
// largest bound is replaced by its children until every bound is at most `error_threshold`
// times the pixel's estimated total (luminance), or the cut reaches `max_cut` nodes. A leaf
// (one light) is exact.
//
// Modes differ only in the visibility term of inner (cluster) nodes:
//   accurate  V = a ray to the representative (Embree), V_ub = 1 (the conservative bound);
//   smooth    V = the impostors' visibility of a point-to-cluster shaft from the shading point
//             over the cluster (libimpostor imp_scene_query): for directional clusters the
//             cone of their directions, for VPL clusters the ball around their box; V_ub = 1;
//   bound     V as accurate (a ray to the representative; RenderOptions::bound_estimate
//             shaft: as smooth), and V_ub = min(1, V_s + bound_sigmas sigma + bound_offset)
//             from the cluster's shaft, V_s its visibility and sigma its predicted error
//             (imp_scene_query_sigma); by default 2 sigma, and no offset (the paper's fixed
//             offset is bound_sigmas 0, bound_offset 0.125). With ray estimates a cluster's
//             error bound is min(I M_ub G_ub, max(estimate, I M_ub G_ub V_ub)): its error is at
//             most the larger of its estimate and its light.
// Leaves keep a ray in every mode (individually discernible shadows stay sharp). A shaft
// falls back to the accurate treatment (ray, V_ub = 1) when libimpostor flags it with any bit
// of `fallback_flags`, when the shading point is too close to a VPL cluster for a cone, and
// for every cluster of a shading point on a non-convex object (self-shadowing; a hierarchical
// object counts as non-convex unless RenderOptions::shafts_on_hierarchical). Bound mode asks
// a shaft needed for the bound alone only when its cluster would be refined (lazy_bounds);
// with ray estimates every shaft is such, and it is asked only where it can stop the
// refinement and costs less than the refinement (RenderOptions: min_shaft_lights,
// min_shaft_ratio, predict_flags, opacity_cut), and in render() not where the node's last shaft
// in the image row failed to stop its refinement (shaft_gate).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "color.h"
#include "impostor/impostor.h"
#include "light_tree.h"
#include "lightcuts_scene.h"
#include "lights.h"

namespace pcso::lightcuts {

enum class Mode : uint8_t { accurate, smooth, bound, brute_force };

const char* mode_name(Mode mode);
// "accurate", "smooth", "bound" or "brute" (brute force: every light, a ray each). Throws
// std::invalid_argument naming the text.
Mode parse_mode(const std::string& text);

// The lights and their trees.
struct LightHierarchy {
  LightSet lights;
  LightTree directional, points;
};
LightHierarchy build_light_hierarchy(LightSet lights, double orientation_scale, uint64_t seed);

struct LightCounts {
  uint32_t sky = 1024;   // directional lights of the dome
  uint32_t sun = 64;     // directional lights of the sun disk
  uint32_t vpls = 1024;  // light paths traced for VPLs (paths that meet nothing leave none)
};
// The scene's sky as directional lights, the VPLs traced from them, and the trees (normals
// weighed by the light region's diameter). Deterministic for a seed.
LightHierarchy make_lights(const LightcutsScene& scene, const LightCounts& counts, uint64_t seed);

enum class BoundEstimate : uint8_t { ray, shaft };

struct RenderOptions {
  Mode mode = Mode::accurate;
  double error_threshold = 0.01;  // relative to the pixel's total (luminance)
  uint32_t max_cut = 1000;
  double bound_sigmas = 2.0;  // bound mode: V_ub = min(1, V_shaft + sigmas sigma + offset)
  double bound_offset = 0.0;
  // Bound mode: a cluster whose estimate needs no shaft enters the heap with the bound of
  // visibility 1 and asks its shaft only when it reaches the top and would be refined; then
  // it goes back with the shaft's bound. With shaft estimates the same cut and image as
  // asking every shaft at once (false), with fewer shafts; with ray estimates false asks
  // the shaft of every cluster of more than min_shaft_lights lights as it enters the cut.
  bool lazy_bounds = true;
  // Bound mode: what an inner cluster's estimate uses. ray (the default): the
  // representative's ray, as accurate mode; a shaft serves the bound alone, asked only where
  // its answer can stop a refinement (see shade_point). shaft: the smooth mode's shaft, which
  // every cluster that adds light asks for its estimate (the paper's approximate mode).
  BoundEstimate bound_estimate = BoundEstimate::ray;
  // Bound mode with ray estimates: clusters of at most this many lights ask no shaft (their
  // refinement costs fewer rays than a shaft costs). Shafts are asked lazily, and not where
  // the cluster's estimate alone passes the limit (the shaft cannot stop the refinement).
  uint32_t min_shaft_lights = 16;
  // Bound mode with ray estimates: a shaft asked for the bound alone stops its traversal of
  // the scene once the visibility falls below what the refinement decision needs
  // (imp_query_config::min_visibility); the bound then comes from that partial product.
  bool opacity_cut = true;
  // Bound mode with ray estimates: shafts that libimpostor would flag (an end inside an
  // instance's box, wider than the pyramid or shorter than the box diagonal at an instance
  // they meet) or cull (meeting no instance) are predicted from the instances' boxes and not
  // asked; their bound stays 1, as a flagged or culled shaft's would.
  bool predict_flags = true;
  // Bound mode with ray estimates: a cluster asks its shaft only where its bound is at least
  // this many times the limit (below, its refinement costs less than the shaft).
  double min_shaft_ratio = 2;
  // Bound mode with ray estimates, in render(): neighbouring pixels of an image row see
  // nearly the same occluders, so a node whose last shaft in the row did not stop its
  // refinement (or was predicted flagged) asks none at its next refinements in the row, but
  // for every gate_reprobe-th (a shadow edge entering the row is found). The state is reset
  // at every row, so images do not depend on the thread count. shade_point has no gate.
  bool shaft_gate = true;
  uint32_t gate_reprobe = 32;  // 1: every time (no gate)
  // Points on a hierarchical object (Object::leaf_triangles > 0) ask shafts through every
  // instance, their own included, and fall back where its leaves flag them (an end inside a
  // leaf box); false: they are shaded with rays, as on any non-convex object.
  bool shafts_on_hierarchical = false;
  uint32_t fallback_flags = IMP_FLAG_UNRELIABLE_MASK;
  imp_query_config query = imp_query_config_default();
  int threads = 0;  // 0: all hardware threads
};

struct ShadingPoint {
  Vec3 position, normal, wo;  // normal and wo unit, the normal facing the viewer
  Material material;
  // The impostors this point may use for shafts; nullptr: none (rays only).
  const imp_scene* impostors = nullptr;
  // The instance of `impostors` the point lies on, which its shafts skip.
  uint32_t skip_instance = IMP_INSTANCE_NONE;
};

enum class LightKind : uint8_t { directional, points };

// For tests and diagnostics: a light's contribution I M G without visibility, and a node's
// error bound (luminance) with the visibility bound 1. For every shading point and node,
// unoccluded_bound >= the luminance of the sum of unoccluded_contribution over its lights.
Rgb unoccluded_contribution(const LightHierarchy& h, LightKind kind, uint32_t light,
                            const ShadingPoint& p);
double unoccluded_bound(const LightHierarchy& h, LightKind kind, const LightNode& node,
                        const ShadingPoint& p);

struct PixelStats {
  uint32_t cut_size = 0;
  uint32_t cut_directional = 0, cut_leaves = 0;  // of the cut: directional nodes; leaves
  uint32_t rays = 0, shafts = 0, fallbacks = 0;  // fallbacks: shafts refused or flagged
  // Bound mode: shafts not asked at a refinement because the cluster's estimate alone passed
  // the limit (the shaft could not have stopped it).
  uint32_t skipped_estimate = 0;
  uint32_t skipped_ratio = 0;      // ... because the bound was below min_shaft_ratio x the limit
  uint32_t predicted_flagged = 0;  // shafts not asked: predicted flagged
  uint32_t skipped_gate = 0;       // shafts not asked: the node's last shaft in the row failed
  uint32_t decisive = 0;           // shafts whose bound stopped the refinement they were asked for
  // Shafts whose libimpostor flags held bit i (IMP_FLAG_* order: culled, no candidate, wider
  // than the pyramid, endpoint inside, short shaft), whether or not they fell back.
  std::array<uint32_t, 5> flagged{};
};

// The radiance reflected towards wo (without emission); stats may be null.
Rgb shade_point(const LightcutsScene& scene, const LightHierarchy& lights, const ShadingPoint& p,
                const RenderOptions& options, PixelStats* stats);

struct Image {
  int width = 0, height = 0;
  std::vector<Rgb> radiance;       // row 0 at the top
  std::vector<uint32_t> cut_size;  // 0 on the background
  std::vector<uint8_t> surface;    // 1 where a camera ray met a surface
  uint64_t rays = 0, shafts = 0, fallbacks = 0;
  uint64_t skipped_estimate = 0;        // summed PixelStats::skipped_estimate
  uint64_t skipped_ratio = 0;           // summed PixelStats::skipped_ratio
  uint64_t predicted_flagged = 0;       // summed PixelStats::predicted_flagged
  uint64_t skipped_gate = 0;            // summed PixelStats::skipped_gate
  uint64_t decisive = 0;                // summed PixelStats::decisive
  std::array<uint64_t, 5> flagged{};    // summed PixelStats::flagged
  uint64_t shaded = 0;                  // pixels with a surface
  uint64_t rays_only = 0;               // of those, on non-convex objects (no shafts)
  double seconds = 0, cpu_seconds = 0;  // wall; summed CPU of the render threads
  double mean_cut() const;              // over the shaded pixels
};

// One camera ray through each pixel centre, then shade_point (or the brute-force sum).
Image render(const LightcutsScene& scene, const LightHierarchy& lights, int width, int height,
             const RenderOptions& options);

struct ErrorStats {
  double relative_rmse = 0;  // RMS luminance error over shaded pixels / mean reference
  double mean_relative = 0;  // mean over shaded pixels of |Y - Y_ref| / Y_ref (Y_ref > 0)
  double max_relative = 0;
  double mean_signed = 0;     // mean of (Y - Y_ref) / Y_ref: the bias
  double over_threshold = 0;  // fraction of shaded pixels whose relative error > 2 * eps
  uint64_t pixels = 0;
};
ErrorStats compare(const Image& image, const Image& reference, double threshold);

}  // namespace pcso::lightcuts
