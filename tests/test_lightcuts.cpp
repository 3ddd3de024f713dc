// The lightcuts sample's renderer (samples/lightcuts) on its tiny "shelter" scene: a
// square roof (one convex slab, one impostor instance) low over the ground under a sky with a
// sun, a few hundred directional lights and VPLs.
//
// What must hold:
//   - every node's error bound (visibility 1) bounds the light of the node's lights, at any
//     shading point: what makes the accurate mode's cut trustworthy;
//   - accurate mode matches the brute-force sum over all lights within the error threshold;
//   - bound mode (impostor visibility + 2 sigma as the visibility bound) never makes the mean
//     cut larger than accurate mode's, and needs far fewer nodes at a heavily occluded point
//     (under the roof, where the bound 1 makes accurate mode prove the sky away cluster by
//     cluster);
//   - bound mode with ray estimates is accurate mode plus shafts: without shafts it is
//     accurate mode bit for bit, the shafts it predicts flagged and skips change nothing, and
//     its image matches the brute-force sum as accurate mode's does; its shaft gate (per
//     image row) keeps the images independent of the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "bake.h"
#include "lightcuts.h"
#include "scenes.h"

namespace {

using pcso::Vec3;
using namespace pcso::lightcuts;

constexpr double kError = 0.02;
constexpr int kWidth = 40, kHeight = 30;

class LightcutsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = std::make_unique<LightcutsScene>(make_shelter_scene(), pcso::BakeSettings{}, 1);
    LightCounts counts;
    counts.sky = 1024;
    counts.sun = 16;
    counts.vpls = 256;
    lights_ = std::make_unique<LightHierarchy>(make_lights(*scene_, counts, 7));
  }
  static void TearDownTestSuite() {
    lights_.reset();
    scene_.reset();
  }

  static RenderOptions options(Mode mode) {
    RenderOptions o;
    o.mode = mode;
    o.error_threshold = kError;
    o.threads = 2;
    return o;
  }

  static ShadingPoint ground_point(Vec3 p) {
    ShadingPoint s;
    s.position = p;
    s.normal = {0, 1, 0};
    s.wo = normalize(Vec3{0, 3, 5} - p);
    s.material = scene_->description().materials[0];
    s.impostors = scene_->impostors();
    return s;
  }

  static std::unique_ptr<LightcutsScene> scene_;
  static std::unique_ptr<LightHierarchy> lights_;
};

std::unique_ptr<LightcutsScene> LightcutsTest::scene_;
std::unique_ptr<LightHierarchy> LightcutsTest::lights_;

// The sum of the unoccluded contributions of the lights under `node`.
Rgb subtree_light(const LightHierarchy& h, LightKind kind, int32_t node, const ShadingPoint& p) {
  const LightTree& tree = kind == LightKind::directional ? h.directional : h.points;
  const LightNode& n = tree.nodes[static_cast<size_t>(node)];
  if (n.leaf()) return unoccluded_contribution(h, kind, n.rep, p);
  return subtree_light(h, kind, n.left, p) + subtree_light(h, kind, n.right, p);
}

TEST_F(LightcutsTest, LightsAndTreesAreWhole) {
  const LightHierarchy& h = *lights_;
  ASSERT_GE(h.lights.directional.size(), 1024u);
  ASSERT_GT(h.lights.vpls.size(), 100u);  // most paths meet the ground or the roof
  EXPECT_EQ(h.directional.nodes.front().count, h.lights.directional.size());
  EXPECT_EQ(h.points.nodes.front().count, h.lights.vpls.size());
  EXPECT_EQ(h.directional.nodes.size(), 2 * h.lights.directional.size() - 1);
  EXPECT_EQ(h.points.nodes.size(), 2 * h.lights.vpls.size() - 1);
  Rgb sum;
  for (const DirectionalLight& l : h.lights.directional) sum += l.irradiance;
  EXPECT_NEAR(h.directional.nodes.front().intensity.luminance(), sum.luminance(),
              1e-9 * sum.luminance());
  // The dome's lights carry its radiance times their solid angle: their cosine-weighted sum on
  // an upward surface is close to the dome's irradiance, pi times a radiance between the
  // horizon's and the zenith's.
  const Sky& sky = scene_->description().sky;
  double e_dome = 0;
  for (size_t i = 0; i < 1024; ++i) {
    e_dome += h.lights.directional[i].irradiance.luminance() * h.lights.directional[i].direction.y;
  }
  EXPECT_GT(e_dome, 3.14159 * std::min(sky.horizon.luminance(), sky.zenith.luminance()));
  EXPECT_LT(e_dome, 3.14159 * std::max(sky.horizon.luminance(), sky.zenith.luminance()));
}

TEST_F(LightcutsTest, NodeBoundsBoundTheirLights) {
  const LightHierarchy& h = *lights_;
  std::vector<ShadingPoint> points;
  for (Vec3 p : {Vec3{0, 0, 0}, Vec3{2.5, 0, 1}, Vec3{-0.4, 0, 1.45}, Vec3{0.3, 0.7, -0.2}}) {
    points.push_back(ground_point(p));
  }
  points.back().material = scene_->description().materials[1];  // the glossy roof top
  ShadingPoint wall = ground_point({1.5, 0.65, 0.2});           // the roof's side, facing +x
  wall.normal = {1, 0, 0};
  wall.material = scene_->description().materials[1];
  points.push_back(wall);
  uint64_t checked = 0;
  for (const ShadingPoint& p : points) {
    for (LightKind kind : {LightKind::directional, LightKind::points}) {
      const LightTree& tree = kind == LightKind::directional ? h.directional : h.points;
      for (size_t i = 0; i < tree.nodes.size(); ++i) {
        if (tree.nodes[i].leaf()) continue;
        const double actual = subtree_light(h, kind, static_cast<int32_t>(i), p).luminance();
        const double bound = unoccluded_bound(h, kind, tree.nodes[i], p);
        ASSERT_GE(bound, actual * (1 - 1e-9))
            << "node " << i << " of the "
            << (kind == LightKind::directional ? "directional" : "VPL") << " tree at ("
            << p.position.x << ", " << p.position.y << ", " << p.position.z << ")";
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000u);
}

TEST_F(LightcutsTest, AccurateMatchesBruteForceWithinTheThreshold) {
  const Image brute = render(*scene_, *lights_, kWidth, kHeight, options(Mode::brute_force));
  const Image accurate = render(*scene_, *lights_, kWidth, kHeight, options(Mode::accurate));
  ASSERT_GT(brute.shaded, static_cast<uint64_t>(kWidth * kHeight / 2));
  const ErrorStats e = compare(accurate, brute, kError);
  std::printf(
      "accurate vs brute force: mean relative %.5f, max %.5f, relative RMSE %.5f, mean cut %.1f of "
      "%zu lights\n",
      e.mean_relative, e.max_relative, e.relative_rmse, accurate.mean_cut(),
      lights_->lights.size());
  // Each cluster's error is at most the threshold times the pixel's total; a pixel's error
  // sums those of its ~100 clusters, of both signs (the representatives are drawn in
  // proportion to intensity: unbiased, not exact), so it is within the threshold on average
  // over the image, beyond twice the threshold at few pixels, and within a small multiple of
  // it everywhere.
  EXPECT_LE(e.mean_relative, kError);
  EXPECT_LE(e.over_threshold, 0.05);
  EXPECT_LE(e.max_relative, 5 * kError);
  // A tighter threshold converges towards the brute-force sum.
  RenderOptions tight = options(Mode::accurate);
  tight.error_threshold = kError / 4;
  const Image closer = render(*scene_, *lights_, kWidth, kHeight, tight);
  const ErrorStats e_tight = compare(closer, brute, kError / 4);
  std::printf("threshold %.3f: mean relative %.5f, max %.5f, mean cut %.1f\n", kError / 4,
              e_tight.mean_relative, e_tight.max_relative, closer.mean_cut());
  EXPECT_LT(e_tight.mean_relative, 0.8 * e.mean_relative);
  EXPECT_GT(closer.mean_cut(), accurate.mean_cut());
  // And it is a cut, not the brute-force sum in disguise.
  EXPECT_LT(accurate.mean_cut(), 0.5 * static_cast<double>(lights_->lights.size()));
  EXPECT_LT(accurate.rays, brute.rays / 2);
}

TEST_F(LightcutsTest, BoundModeNeverRaisesTheMeanCut) {
  const Image accurate = render(*scene_, *lights_, kWidth, kHeight, options(Mode::accurate));
  const Image bound = render(*scene_, *lights_, kWidth, kHeight, options(Mode::bound));
  const Image smooth = render(*scene_, *lights_, kWidth, kHeight, options(Mode::smooth));
  std::printf("mean cut: accurate %.2f, smooth %.2f, bound %.2f; shafts: smooth %llu, bound %llu\n",
              accurate.mean_cut(), smooth.mean_cut(), bound.mean_cut(),
              static_cast<unsigned long long>(smooth.shafts),
              static_cast<unsigned long long>(bound.shafts));
  EXPECT_LE(bound.mean_cut(), accurate.mean_cut());
  EXPECT_GT(bound.shafts, 0u);
  EXPECT_EQ(accurate.shafts, 0u);
}

TEST_F(LightcutsTest, OccludedPointNeedsFewerNodesInBoundMode) {
  const ShadingPoint p = ground_point({0.1, 0, -0.1});  // under the middle of the roof
  PixelStats accurate, bound, brute;
  const Rgb la = shade_point(*scene_, *lights_, p, options(Mode::accurate), &accurate);
  const Rgb lb = shade_point(*scene_, *lights_, p, options(Mode::bound), &bound);
  const Rgb lr = shade_point(*scene_, *lights_, p, options(Mode::brute_force), &brute);
  std::printf("cut directional/leaves: accurate %u/%u, bound %u/%u\n", accurate.cut_directional,
              accurate.cut_leaves, bound.cut_directional, bound.cut_leaves);
  std::printf(
      "occluded point: cut accurate %u, bound %u; radiance accurate %.5f, bound %.5f, brute %.5f\n",
      accurate.cut_size, bound.cut_size, la.luminance(), lb.luminance(), lr.luminance());
  EXPECT_LT(bound.cut_size, accurate.cut_size * 3 / 4);
  EXPECT_GT(bound.shafts, 0u);
  // One point's error may exceed the threshold a little (a sum of cluster errors, see above).
  EXPECT_NEAR(la.luminance(), lr.luminance(), 3 * kError * lr.luminance());
  // The shade is dark but not black (low sky and the ground's bounce light come in from the
  // sides), and the impostor's answer stays in its neighbourhood.
  EXPECT_GT(lr.luminance(), 0.0);
  EXPECT_NEAR(lb.luminance(), lr.luminance(), 0.25 * lr.luminance());
}

TEST_F(LightcutsTest, ImagesDoNotDependOnTheThreadCount) {
  for (Mode mode : {Mode::accurate, Mode::bound}) {
    RenderOptions one = options(mode), two = options(mode);
    one.threads = 1;
    two.threads = 2;
    const Image a = render(*scene_, *lights_, 16, 12, one);
    const Image b = render(*scene_, *lights_, 16, 12, two);
    ASSERT_EQ(a.radiance.size(), b.radiance.size());
    for (size_t i = 0; i < a.radiance.size(); ++i) {
      EXPECT_EQ(a.radiance[i].r, b.radiance[i].r) << mode_name(mode) << " pixel " << i;
      EXPECT_EQ(a.cut_size[i], b.cut_size[i]) << mode_name(mode) << " pixel " << i;
    }
    EXPECT_EQ(a.rays, b.rays);
    EXPECT_EQ(a.shafts, b.shafts);
  }
}

// Same images, cuts and rays, pixel for pixel.
void expect_same_images(const Image& a, const Image& b, const char* what) {
  ASSERT_EQ(a.radiance.size(), b.radiance.size());
  size_t differing = 0;
  for (size_t i = 0; i < a.radiance.size(); ++i) {
    const bool same = a.radiance[i].r == b.radiance[i].r && a.radiance[i].g == b.radiance[i].g &&
                      a.radiance[i].b == b.radiance[i].b && a.cut_size[i] == b.cut_size[i];
    if (!same) ++differing;
  }
  EXPECT_EQ(differing, 0u) << what;
  EXPECT_EQ(a.rays, b.rays) << what;
}

// Bound mode's shaft gate (a node whose last shaft in the image row failed to stop its
// refinement skips its next ones in the row) keeps its state per row, so its images do not
// depend on the thread count either; it asks fewer shafts than no gate, and its image still
// matches the brute-force sum.
TEST_F(LightcutsTest, ShaftGateImagesDoNotDependOnTheThreadCount) {
  RenderOptions gate = options(Mode::bound), none = options(Mode::bound);
  ASSERT_TRUE(gate.shaft_gate);
  none.shaft_gate = false;
  std::vector<Image> images;
  for (int threads : {1, 2, 3}) {
    gate.threads = threads;
    images.push_back(render(*scene_, *lights_, kWidth, kHeight, gate));
  }
  for (size_t k = 1; k < images.size(); ++k) {
    expect_same_images(images[0], images[k], "gate, 1 thread against more");
    EXPECT_EQ(images[0].shafts, images[k].shafts);
    EXPECT_EQ(images[0].skipped_gate, images[k].skipped_gate);
  }
  const Image& with = images[0];
  const Image without = render(*scene_, *lights_, kWidth, kHeight, none);
  const Image brute = render(*scene_, *lights_, kWidth, kHeight, options(Mode::brute_force));
  const ErrorStats e = compare(with, brute, kError);
  std::printf(
      "shaft gate: %llu shafts (%llu stopped their refinement, %llu skipped by the gate), "
      "without %llu (%llu); mean relative %.5f, max %.5f\n",
      static_cast<unsigned long long>(with.shafts), static_cast<unsigned long long>(with.decisive),
      static_cast<unsigned long long>(with.skipped_gate),
      static_cast<unsigned long long>(without.shafts),
      static_cast<unsigned long long>(without.decisive), e.mean_relative, e.max_relative);
  EXPECT_EQ(without.skipped_gate, 0u);
  EXPECT_GT(with.skipped_gate, 0u);
  EXPECT_LT(with.shafts, without.shafts);
  EXPECT_GT(with.decisive, 0u);
  EXPECT_LE(e.mean_relative, kError);
  EXPECT_LE(e.over_threshold, 0.05);
  EXPECT_LE(e.max_relative, 5 * kError);
}

// Lazy bounds (a cluster whose representative adds no light asks its shaft only when it
// would be refined) give the cut and image of asking every shaft at once, with fewer shafts
// (with the smooth mode's shaft estimates; with ray estimates the lazy shafts also skip the
// refinements they cannot stop, which changes the order of refinement).
TEST_F(LightcutsTest, LazyBoundsGiveTheEagerCutBitForBit) {
  RenderOptions lazy = options(Mode::bound), eager = options(Mode::bound);
  lazy.bound_estimate = eager.bound_estimate = BoundEstimate::shaft;
  lazy.lazy_bounds = true;
  eager.lazy_bounds = false;
  const Image a = render(*scene_, *lights_, kWidth, kHeight, lazy);
  const Image b = render(*scene_, *lights_, kWidth, kHeight, eager);
  expect_same_images(a, b, "lazy against eager");
  std::printf("bound-mode shafts: lazy %llu, eager %llu\n",
              static_cast<unsigned long long>(a.shafts), static_cast<unsigned long long>(b.shafts));
  EXPECT_LT(a.shafts, b.shafts);
}

// Bound mode with ray estimates is accurate mode plus shafts that may tighten bounds: with
// no cluster large enough to ask one, it is accurate mode bit for bit.
TEST_F(LightcutsTest, BoundModeWithoutShaftsIsAccurateMode) {
  RenderOptions none = options(Mode::bound);
  none.min_shaft_lights = std::numeric_limits<uint32_t>::max();
  const Image bound = render(*scene_, *lights_, kWidth, kHeight, none);
  const Image accurate = render(*scene_, *lights_, kWidth, kHeight, options(Mode::accurate));
  EXPECT_EQ(bound.shafts, 0u);
  expect_same_images(bound, accurate, "no shafts against accurate");
  // With them, fewer nodes at the same error against brute force as accurate mode's test.
  const Image with = render(*scene_, *lights_, kWidth, kHeight, options(Mode::bound));
  const Image brute = render(*scene_, *lights_, kWidth, kHeight, options(Mode::brute_force));
  const ErrorStats e = compare(with, brute, kError);
  std::printf(
      "bound (ray estimates): mean cut %.2f (accurate %.2f), %llu shafts, %llu stopped "
      "their refinement; mean relative %.5f, max %.5f\n",
      with.mean_cut(), accurate.mean_cut(), static_cast<unsigned long long>(with.shafts),
      static_cast<unsigned long long>(with.decisive), e.mean_relative, e.max_relative);
  EXPECT_GT(with.shafts, 0u);
  EXPECT_GT(with.decisive, 0u);
  EXPECT_LT(with.mean_cut(), accurate.mean_cut());
  EXPECT_LE(e.mean_relative, kError);
  EXPECT_LE(e.over_threshold, 0.05);
  EXPECT_LE(e.max_relative, 5 * kError);
}

// The shafts that bound mode predicts flagged (an end in the roof's box, wider than its
// pyramid, or missing it) and does not ask would have given the bound 1: the images are the
// ones of asking them, with fewer shafts.
TEST_F(LightcutsTest, PredictedFlagsAreTheFlagsOfTheShafts) {
  RenderOptions predict = options(Mode::bound), ask = options(Mode::bound);
  ask.predict_flags = false;
  const Image a = render(*scene_, *lights_, kWidth, kHeight, predict);
  const Image b = render(*scene_, *lights_, kWidth, kHeight, ask);
  std::printf(
      "shafts: predicting %llu (%llu predicted, %llu fell back), asking %llu (%llu fell "
      "back)\n",
      static_cast<unsigned long long>(a.shafts),
      static_cast<unsigned long long>(a.predicted_flagged),
      static_cast<unsigned long long>(a.fallbacks), static_cast<unsigned long long>(b.shafts),
      static_cast<unsigned long long>(b.fallbacks));
  expect_same_images(a, b, "predicting flags against asking");
  EXPECT_GT(a.predicted_flagged, 0u);
  EXPECT_EQ(a.shafts + a.predicted_flagged, b.shafts);
  EXPECT_LT(a.fallbacks, b.fallbacks);
}

// A hierarchical object (the shelter's roof, each face a leaf) is baked as a node tree; the
// points on it are shaded with rays unless shafts_on_hierarchical asks theirs (through every
// instance, the roof's own included).
TEST(LightcutsHierarchical, ObjectIsBakedAsATreeAndItsPointsUseRays) {
  SceneDescription d = make_shelter_scene();
  d.objects[0].convex = false;
  d.objects[0].leaf_triangles = 2;
  pcso::BakeSettings bake;  // coarse: the test is about which points ask shafts
  bake.planes = 32;
  bake.resolution = 32;
  const LightcutsScene scene(std::move(d), bake, 1);
  EXPECT_GT(scene.asset(0).node_count(), 1u);
  EXPECT_TRUE(scene.hierarchical(0));
  EXPECT_FALSE(scene.shafts_from(0));
  LightCounts counts;
  counts.sky = 256;
  counts.sun = 4;
  counts.vpls = 64;
  const LightHierarchy lights = make_lights(scene, counts, 3);
  RenderOptions o;
  o.mode = Mode::smooth;  // every cluster that adds light asks its shaft
  o.error_threshold = kError;
  o.threads = 1;
  const Image rays = render(scene, lights, 24, 18, o);
  o.shafts_on_hierarchical = true;
  const Image shafts = render(scene, lights, 24, 18, o);
  EXPECT_GT(rays.rays_only, 0u);  // the roof's pixels
  EXPECT_EQ(shafts.rays_only, 0u);
  EXPECT_GT(shafts.shafts, rays.shafts);
  // Only the roof's pixels depend on the option, not the ground's.
  ASSERT_EQ(rays.radiance.size(), shafts.radiance.size());
  uint64_t differing = 0;
  for (size_t i = 0; i < rays.radiance.size(); ++i) {
    if (rays.radiance[i].luminance() != shafts.radiance[i].luminance()) ++differing;
  }
  EXPECT_LE(differing, rays.rays_only);
}

TEST(LightcutsModes, NamesRoundTripAndUnknownNamesAreRefused) {
  for (Mode m : {Mode::accurate, Mode::smooth, Mode::bound, Mode::brute_force}) {
    EXPECT_EQ(parse_mode(mode_name(m)), m);
  }
  EXPECT_THROW(parse_mode("fast"), std::invalid_argument);
  EXPECT_THROW(make_scene("nowhere", "."), std::invalid_argument);
}

}  // namespace
