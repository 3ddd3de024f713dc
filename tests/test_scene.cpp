// Scenes at scale: the BVH over instances answers like a scan of every instance, masks and
// skip_instance leave instances out, min_visibility stops early only below the cut, answers
// are the same bits whatever the thread, and the commit rules hold. The instances are the
// golden files' impostors (tests/golden/), so the suite needs libimpostor alone.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "impostor/impostor.h"
#include "impostor/impostor.hpp"

namespace {

using Mat34 = std::array<float, 12>;  // row-major object -> world
using impostor::Vec3;

const impostor::Asset& golden(int which) {
  static const impostor::Asset unorm8 = impostor::Asset::open_file(
      std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v1.0-unorm8.pcso");
  static const impostor::Asset half = impostor::Asset::open_file(
      std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v1.0-half.pcso");
  return which == 0 ? unorm8 : half;
}

// The largest side of the golden mesh's box.
float golden_size() {
  const imp_asset_info info = golden(0).info();
  float size = 0.0f;
  for (int i = 0; i < 3; ++i) size = std::fmax(size, info.bbox_max[i] - info.bbox_min[i]);
  return size;
}

// A random rotation times a scale (uniform, or non-uniform along a second random frame),
// then a translation.
Mat34 random_transform(std::mt19937& rng, const Vec3& translation, int scale_kind) {
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  auto rotation = [&](double r[3][3]) {
    double q[4] = {gauss(rng), gauss(rng), gauss(rng), gauss(rng)};
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& x : q) x /= n;
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double m[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                            {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                            {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    std::memcpy(r, m, sizeof m);
  };
  double r1[3][3], r2[3][3];
  rotation(r1);
  rotation(r2);
  double s[3];
  const double base = 0.5 + 1.5 * uniform(rng);
  for (double& v : s) v = scale_kind == 0 ? base : 0.4 + 1.6 * uniform(rng);
  Mat34 m{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      // R1 S R2 (non-uniform) or R1 s (uniform).
      double a = 0;
      for (int k = 0; k < 3; ++k) a += r1[i][k] * s[k] * (scale_kind == 0 ? (k == j) : r2[k][j]);
      m[size_t(4 * i + j)] = float(a);
    }
    m[size_t(4 * i + 3)] = translation[size_t(i)];
  }
  return m;
}

// A random scene of n instances of the two golden assets, filling a cube about 2.5 golden
// sizes per instance on a side, so that a shaft across it meets a handful of instances.
struct RandomScene {
  std::vector<Mat34> xforms;
  std::vector<int> asset;  // which golden file
  float side = 0;
};

RandomScene random_scene(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  RandomScene s;
  s.side = 2.5f * golden_size() * std::cbrt(float(n));
  std::uniform_real_distribution<float> pos(0.0f, s.side);
  for (size_t i = 0; i < n; ++i) {
    s.xforms.push_back(random_transform(rng, {pos(rng), pos(rng), pos(rng)}, int(i % 2)));
    s.asset.push_back(int((i / 2) % 2));
  }
  return s;
}

void fill(impostor::Scene& scene, const RandomScene& r, const std::vector<bool>* keep = nullptr) {
  for (size_t i = 0; i < r.xforms.size(); ++i) {
    if (keep == nullptr || (*keep)[i]) scene.add(golden(r.asset[i]), r.xforms[i]);
  }
}

// `r` in `scene`, instance i with mask 1 << (i % kinds), committed.
void fill_masked(impostor::Scene& scene, const RandomScene& r, uint32_t kinds) {
  fill(scene, r);
  for (uint32_t i = 0; i < r.xforms.size(); ++i) scene.set_mask(i, 1u << (i % kinds));
  scene.commit();
}

// Shafts between random points of the scene's cube (a little beyond it): p2p, p2c and c2c
// in turn.
std::vector<imp_shaft> random_shafts(float side, size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-0.1f * side, 1.1f * side);
  std::uniform_real_distribution<float> radius(0.0f, 0.05f * side + golden_size());
  std::vector<imp_shaft> out;
  while (out.size() < count) {
    const Vec3 a = {pos(rng), pos(rng), pos(rng)}, b = {pos(rng), pos(rng), pos(rng)};
    const float ra = radius(rng), rb = radius(rng);
    switch (out.size() % 3) {
      case 0: out.push_back(impostor::Shaft::point_to_point(a, b)); break;
      case 1: out.push_back(impostor::Shaft::point_to_sphere(a, b, rb)); break;
      default: out.push_back(impostor::Shaft::sphere_to_sphere(a, ra, b, rb)); break;
    }
  }
  return out;
}

// The reference: every instance on its own (a one-instance scene each), the product of the
// visibilities of those the shaft meets and the OR of their flags. A one-instance scene has
// the same world box as the instance in the big scene (the turned bound of its mesh,
// docs/architecture.md), so the two cull the same shafts; an asset query of the shaft in
// object space would not (it culls with the object box only).
struct Reference {
  std::vector<impostor::Scene> singles;
  explicit Reference(const RandomScene& r) {
    for (size_t i = 0; i < r.xforms.size(); ++i) {
      singles.emplace_back();
      singles.back().add(golden(r.asset[i]), r.xforms[i]);
      singles.back().commit();
    }
  }
  impostor::Visibility query(const imp_shaft& s, const std::vector<bool>* keep = nullptr) const {
    impostor::Visibility v;
    bool met = false;
    for (size_t i = 0; i < singles.size(); ++i) {
      if (keep != nullptr && !(*keep)[i]) continue;
      const impostor::Visibility one = singles[i].query(s);
      if (one.flags & IMP_FLAG_CULLED) continue;
      met = true;
      v.value *= one.value;
      v.flags |= one.flags;
    }
    if (!met) v.flags = IMP_FLAG_CULLED;
    return v;
  }
};

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

// ---------------------------------------------------------------------------------------
// The BVH against the scan
// ---------------------------------------------------------------------------------------

class SceneScan : public ::testing::TestWithParam<size_t> {};

TEST_P(SceneScan, BvhAnswersEqualTheScanOfEveryInstance) {
  const size_t n = GetParam();
  const RandomScene r = random_scene(n, uint32_t(n) + 1);
  impostor::Scene scene;
  fill(scene, r);
  scene.commit();
  const Reference reference(r);
  const std::vector<imp_shaft> shafts = random_shafts(r.side, n >= 10000 ? 300 : 900, 7);
  std::vector<float> batch(shafts.size());
  std::vector<uint32_t> batch_flags(shafts.size());
  scene.query_batch(shafts, batch.data(), batch_flags.data());
  size_t met = 0, occluded = 0;
  for (size_t i = 0; i < shafts.size(); ++i) {
    const impostor::Visibility expected = reference.query(shafts[i]);
    const impostor::Visibility got = scene.query(shafts[i]);
    ASSERT_NEAR(got.value, expected.value, 1e-6f) << "shaft " << i << " of " << n;
    ASSERT_EQ(got.flags, expected.flags) << "shaft " << i << " of " << n;
    ASSERT_EQ(bits(batch[i]), bits(got.value)) << "batch, shaft " << i;
    ASSERT_EQ(batch_flags[i], got.flags) << "batch, shaft " << i;
    met += (got.flags & IMP_FLAG_CULLED) == 0;
    occluded += got.value < 1.0f;
  }
  // The scene is dense enough that the comparison means something.
  EXPECT_GT(met, shafts.size() / 4) << n;
  EXPECT_GT(occluded, shafts.size() / 20) << n;
}

INSTANTIATE_TEST_SUITE_P(Sizes, SceneScan, ::testing::Values(1, 10, 100, 1000, 10000));

TEST(Scene, AxisParallelShaftsAnswerLikeTheScan) {
  // Directions with zero components take the node test's portable path.
  const RandomScene r = random_scene(1000, 23);
  impostor::Scene scene;
  fill(scene, r);
  scene.commit();
  const Reference reference(r);
  std::mt19937 rng(24);
  std::uniform_real_distribution<float> pos(0.0f, r.side), radius(0.0f, golden_size());
  int occluded = 0;
  for (int i = 0; i < 600; ++i) {
    Vec3 a = {pos(rng), pos(rng), pos(rng)}, b = a;
    b[size_t(i % 3)] = a[size_t(i % 3)] + (i % 2 ? r.side : -r.side);
    if (i % 6 >= 3) b[size_t((i + 1) % 3)] += r.side;  // one zero component, not two
    const imp_shaft s = i % 4 == 0
                            ? impostor::Shaft::point_to_point(a, b)
                            : impostor::Shaft::sphere_to_sphere(a, radius(rng), b, radius(rng));
    const impostor::Visibility expected = reference.query(s);
    const impostor::Visibility got = scene.query(s);
    ASSERT_NEAR(got.value, expected.value, 1e-6f) << i;
    ASSERT_EQ(got.flags, expected.flags) << i;
    occluded += got.value < 1.0f;
  }
  EXPECT_GT(occluded, 30);
}

TEST(Scene, CoincidentInstancesAnswerLikeTheScan) {
  // Many instances on a few spots (centres that do not spread: the builder's median split)
  // and a few far out: the tree stays within its depth bound and finds every one.
  RandomScene r;
  r.side = 4.0f * golden_size();
  std::mt19937 rng(21);
  for (int i = 0; i < 3000; ++i) {
    const float x = i % 500 == 0 ? 40.0f * r.side : float(i % 3) * r.side / 3.0f;
    r.xforms.push_back({1, 0, 0, x, 0, 1, 0, 0.5f * r.side, 0, 0, 1, 0.5f * r.side});
    r.asset.push_back(i % 2);
  }
  impostor::Scene scene;
  fill(scene, r);
  scene.commit();
  const Reference reference(r);
  for (const imp_shaft& s : random_shafts(r.side, 300, 22)) {
    const impostor::Visibility expected = reference.query(s);
    const impostor::Visibility got = scene.query(s);
    // A shaft meets up to a thousand coincident instances: their product in the tree's order
    // rounds differently from the scan's.
    ASSERT_NEAR(got.value, expected.value, 1e-4f);
    ASSERT_EQ(got.flags, expected.flags);
  }
}

TEST(Scene, OneAssetAtManyPlacesEqualsTheAssetQueryForIdentityInstances) {
  // Instances under pure translations, far apart: a shaft through one of them sees exactly
  // that instance, whose answer is the asset's own for the shaft moved into object space.
  const impostor::Asset& asset = golden(0);
  const float spacing = 10.0f * golden_size();
  impostor::Scene scene;
  for (int i = 0; i < 64; ++i) {
    scene.add(asset,
              {1, 0, 0, spacing * float(i % 8), 0, 1, 0, spacing * float(i / 8), 0, 0, 1, 0});
  }
  scene.commit();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> offset(-0.4f * golden_size(), 0.4f * golden_size());
  int occluded = 0;
  for (int k = 0; k < 640; ++k) {
    const int i = k % 64;
    const Vec3 a = {offset(rng), offset(rng), -2 * golden_size()};
    const Vec3 b = {offset(rng), offset(rng), 2 * golden_size()};
    const float x = spacing * float(i % 8), y = spacing * float(i / 8);
    const impostor::Visibility expected =
        asset.query(impostor::Shaft::point_to_sphere(a, b, 0.05f * golden_size()));
    const impostor::Visibility got = scene.query(impostor::Shaft::point_to_sphere(
        {a[0] + x, a[1] + y, a[2]}, {b[0] + x, b[1] + y, b[2]}, 0.05f * golden_size()));
    // Within the float rounding of carrying a point 70 sizes away into object space.
    ASSERT_NEAR(got.value, expected.value, 1e-4f) << k;
    ASSERT_EQ(got.flags, expected.flags) << k;
    occluded += got.value < 1.0f;
  }
  EXPECT_GT(occluded, 100);
}

// ---------------------------------------------------------------------------------------
// Determinism
// ---------------------------------------------------------------------------------------

TEST(Scene, SameBitsAcrossCommitsAndEightThreads) {
  const RandomScene r = random_scene(1000, 5);
  impostor::Scene scene, again;
  fill(scene, r);
  fill(again, r);
  scene.commit();
  again.commit();
  const std::vector<imp_shaft> shafts = random_shafts(r.side, 6000, 8);
  std::vector<float> reference(shafts.size()), second(shafts.size());
  std::vector<uint32_t> reference_flags(shafts.size()), second_flags(shafts.size());
  scene.query_batch(shafts, reference.data(), reference_flags.data());
  again.query_batch(shafts, second.data(), second_flags.data());
  ASSERT_EQ(std::memcmp(reference.data(), second.data(), shafts.size() * sizeof(float)), 0);
  ASSERT_EQ(reference_flags, second_flags);
  // Built in two steps, with a commit (and a query) between: the same tree, the same bits.
  impostor::Scene stepwise;
  for (size_t i = 0; i < 400; ++i) stepwise.add(golden(r.asset[i]), r.xforms[i]);
  stepwise.commit();
  stepwise.query(shafts[0]);
  for (size_t i = 400; i < r.xforms.size(); ++i) stepwise.add(golden(r.asset[i]), r.xforms[i]);
  stepwise.commit();
  stepwise.query_batch(shafts, second.data(), second_flags.data());
  ASSERT_EQ(std::memcmp(reference.data(), second.data(), shafts.size() * sizeof(float)), 0);
  ASSERT_EQ(reference_flags, second_flags);

  const int thread_count = 8;
  std::vector<std::vector<float>> values(thread_count, std::vector<float>(shafts.size()));
  std::vector<std::vector<uint32_t>> flags(thread_count, std::vector<uint32_t>(shafts.size()));
  std::vector<std::thread> threads;
  for (int t = 0; t < thread_count; ++t) {
    threads.emplace_back([&, t] {
      for (size_t k = 0; k < shafts.size(); ++k) {
        const size_t i = (k * 7919 + size_t(t) * 131) % shafts.size();
        imp_scene_query(scene.get(), nullptr, &shafts[i], &values[size_t(t)][i],
                        &flags[size_t(t)][i]);
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < thread_count; ++t) {
    ASSERT_EQ(
        std::memcmp(values[size_t(t)].data(), reference.data(), shafts.size() * sizeof(float)), 0)
        << t;
    ASSERT_EQ(flags[size_t(t)], reference_flags) << t;
  }
}

// An asset's instance bound is computed at its first instance in any scene: eight threads
// that each build a scene of one freshly opened asset at once (their first adds race) get the
// scenes that one thread builds after them, bit for bit.
TEST(Scene, ScenesBuiltAtOnceFromAFreshAssetAnswerAlike) {
  const impostor::Asset fresh = impostor::Asset::open_file(std::string(PCSO_SOURCE_DIR) +
                                                           "/tests/golden/pcso-v1.0-unorm8.pcso");
  const RandomScene r = random_scene(300, 21);
  const std::vector<imp_shaft> shafts = random_shafts(r.side, 3000, 22);
  auto build_and_ask = [&](std::vector<float>& out) {
    impostor::Scene scene;
    for (const Mat34& x : r.xforms) scene.add(fresh, x);
    scene.commit();
    out.resize(shafts.size());
    scene.query_batch(shafts, out.data(), nullptr);
  };
  const int thread_count = 8;
  std::vector<std::vector<float>> values(thread_count);
  std::vector<std::thread> threads;
  for (int t = 0; t < thread_count; ++t)
    threads.emplace_back([&, t] { build_and_ask(values[size_t(t)]); });
  for (std::thread& th : threads) th.join();
  std::vector<float> after;
  build_and_ask(after);
  for (int t = 0; t < thread_count; ++t) {
    ASSERT_EQ(std::memcmp(values[size_t(t)].data(), after.data(), after.size() * sizeof(float)), 0)
        << t;
  }
}

TEST(Scene, LargeBatchesAnswerEachShaftAsItsOwnQuery) {
  // A batch large enough (and a scene large enough) to be taken in the Morton order of the
  // shafts' origins, longer than one chunk of that order, with a short tail, and walked
  // several shafts at a time (scenes of 4096 instances and more): every shaft still gets its
  // own answer, at its own index, bit for bit, with and without sigma, under a mask, with
  // the opacity cut and skipping an instance. Small batches (fewer shafts than walks in
  // flight, and a few more) too.
  const RandomScene r = random_scene(5000, 31);
  impostor::Scene scene;
  fill_masked(scene, r, 2);
  std::vector<imp_shaft> shafts = random_shafts(r.side, (size_t(1) << 16) + 500, 32);
  for (imp_shaft& s : shafts) s.t1 = s.t0 + 0.2f * (s.t1 - s.t0);  // shorter: a quicker test
  imp_query_config masked = imp_query_config_default();
  masked.instance_mask = 2u;
  imp_query_config cut = imp_query_config_default();
  cut.min_visibility = 0.7f;
  imp_query_config skip = imp_query_config_default();
  skip.skip_instance = 1234u;
  for (const imp_query_config* config :
       {static_cast<const imp_query_config*>(nullptr),
        static_cast<const imp_query_config*>(&masked), static_cast<const imp_query_config*>(&cut),
        static_cast<const imp_query_config*>(&skip)}) {
    for (size_t count : {shafts.size(), size_t(3), size_t(13), size_t(40)}) {
      // With sigma, and without (the batch then answers its instances through the asset's
      // batch query).
      std::vector<float> batch(count), sigma(count), plain(count);
      std::vector<uint32_t> batch_flags(count), plain_flags(count);
      ASSERT_EQ(imp_scene_query_batch_sigma(scene.get(), config, shafts.data(), count, batch.data(),
                                            batch_flags.data(), sigma.data()),
                IMP_OK);
      ASSERT_EQ(imp_scene_query_batch(scene.get(), config, shafts.data(), count, plain.data(),
                                      plain_flags.data()),
                IMP_OK);
      size_t occluded = 0;
      for (size_t i = 0; i < count; ++i) {
        float v = -1.0f, one_sigma = -1.0f;
        uint32_t f = 0;
        ASSERT_EQ(imp_scene_query_sigma(scene.get(), config, &shafts[i], &v, &f, &one_sigma),
                  IMP_OK);
        ASSERT_EQ(bits(batch[i]), bits(v)) << count << " " << i;
        ASSERT_EQ(batch_flags[i], f) << count << " " << i;
        ASSERT_EQ(bits(sigma[i]), bits(one_sigma)) << count << " " << i;
        ASSERT_EQ(bits(plain[i]), bits(v)) << count << " " << i;
        ASSERT_EQ(plain_flags[i], f) << count << " " << i;
        occluded += v < 1.0f;
      }
      if (count == shafts.size()) {
        EXPECT_GT(occluded, shafts.size() / 20);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Masks, skip_instance, min_visibility
// ---------------------------------------------------------------------------------------

TEST(Scene, InstanceMaskVisitsOnlyMatchingInstances) {
  const RandomScene r = random_scene(300, 11);
  impostor::Scene scene;
  fill_masked(scene, r, 3);
  const Reference reference(r);
  const std::vector<imp_shaft> shafts = random_shafts(r.side, 600, 12);
  for (uint32_t query_mask : {1u, 2u, 5u, 0u, IMP_MASK_ALL}) {
    std::vector<bool> keep(r.xforms.size());
    for (size_t i = 0; i < keep.size(); ++i) keep[i] = ((1u << (i % 3)) & query_mask) != 0;
    imp_query_config config = imp_query_config_default();
    config.instance_mask = query_mask;
    for (size_t i = 0; i < shafts.size(); ++i) {
      const impostor::Visibility expected = reference.query(shafts[i], &keep);
      const impostor::Visibility got = scene.query(shafts[i], &config);
      ASSERT_NEAR(got.value, expected.value, 1e-6f) << query_mask << " " << i;
      ASSERT_EQ(got.flags, expected.flags) << query_mask << " " << i;
    }
  }
}

TEST(Scene, MaskZeroHidesAnInstanceFromEveryQuery) {
  // Instances whose mask is 0 are met by no query, not even one that asks every bit: the
  // scene answers like the scene without them, one shaft at a time and in batches, in a
  // small scene and in one large enough for the batch to walk several shafts at a time.
  for (size_t n : {size_t(300), size_t(4500)}) {
    const RandomScene r = random_scene(n, 41);
    std::vector<bool> keep(n);
    for (size_t i = 0; i < n; ++i) keep[i] = i % 5 != 0;
    impostor::Scene scene, without;
    fill(scene, r);
    for (uint32_t i = 0; i < n; ++i) {
      if (!keep[i]) scene.set_mask(i, 0u);
    }
    scene.commit();
    fill(without, r, &keep);
    without.commit();
    const std::vector<imp_shaft> shafts = random_shafts(r.side, 600, 42);
    std::vector<float> batch(shafts.size());
    std::vector<uint32_t> batch_flags(shafts.size());
    scene.query_batch(shafts, batch.data(), batch_flags.data());
    size_t hidden = 0;
    for (size_t i = 0; i < shafts.size(); ++i) {
      const impostor::Visibility expected = without.query(shafts[i]);
      const impostor::Visibility got = scene.query(shafts[i]);
      ASSERT_NEAR(got.value, expected.value, 1e-6f) << n << " " << i;
      ASSERT_EQ(got.flags, expected.flags) << n << " " << i;
      ASSERT_EQ(bits(batch[i]), bits(got.value)) << n << " " << i;
      ASSERT_EQ(batch_flags[i], got.flags) << n << " " << i;
      imp_query_config zero = imp_query_config_default();
      zero.instance_mask = 0u;  // no instance at all
      hidden += scene.query(shafts[i], &zero).value == 1.0f;
    }
    EXPECT_EQ(hidden, shafts.size());
  }
}

TEST(Scene, SkipInstanceAnswersLikeTheSceneWithoutIt) {
  const RandomScene r = random_scene(200, 13);
  impostor::Scene scene;
  fill(scene, r);
  scene.commit();
  const std::vector<imp_shaft> shafts = random_shafts(r.side, 300, 14);
  std::mt19937 rng(15);
  int changed = 0;
  for (int round = 0; round < 6; ++round) {
    // Aim at one instance: shafts through its world position.
    const uint32_t skip = uint32_t(rng() % r.xforms.size());
    std::vector<bool> keep(r.xforms.size(), true);
    keep[skip] = false;
    impostor::Scene without;
    fill(without, r, &keep);
    without.commit();
    imp_query_config config = imp_query_config_default();
    config.skip_instance = skip;
    const Mat34& x = r.xforms[skip];
    std::vector<imp_shaft> aimed = shafts;
    for (size_t i = 0; i < 100; ++i) {
      aimed.push_back(impostor::Shaft::point_to_sphere(
          {x[3] - r.side, x[7] + float(i % 10) * 0.02f * golden_size(), x[11]},
          {x[3] + r.side, x[7], x[11] + float(i / 10) * 0.02f * golden_size()}, 0.1f));
    }
    for (size_t i = 0; i < aimed.size(); ++i) {
      const impostor::Visibility expected = without.query(aimed[i]);
      const impostor::Visibility got = scene.query(aimed[i], &config);
      ASSERT_NEAR(got.value, expected.value, 1e-6f) << skip << " " << i;
      ASSERT_EQ(got.flags, expected.flags) << skip << " " << i;
      changed += got.value != scene.query(aimed[i]).value;
    }
  }
  EXPECT_GT(changed, 100);  // skipping made a difference where the shafts met the instance
  // An id past the end skips nothing.
  imp_query_config config = imp_query_config_default();
  config.skip_instance = uint32_t(r.xforms.size());
  for (const imp_shaft& s : shafts) {
    ASSERT_EQ(bits(scene.query(s, &config).value), bits(scene.query(s).value));
  }
}

TEST(Scene, MinVisibilityStopsOnlyBelowTheCut) {
  const RandomScene r = random_scene(2000, 17);
  impostor::Scene scene;
  fill(scene, r);
  scene.commit();
  const std::vector<imp_shaft> shafts = random_shafts(r.side, 3000, 18);
  std::vector<float> full(shafts.size());
  std::vector<uint32_t> full_flags(shafts.size());
  scene.query_batch(shafts, full.data(), full_flags.data());
  // The default (0) is the full product, as is an explicit 0.
  imp_query_config config = imp_query_config_default();
  EXPECT_EQ(config.min_visibility, 0.0f);
  std::vector<float> cut(shafts.size());
  scene.query_batch(shafts, cut.data(), nullptr, &config);
  ASSERT_EQ(std::memcmp(cut.data(), full.data(), shafts.size() * sizeof(float)), 0);
  int stopped_early = 0;
  for (float c : {0.2f, 0.5f, 0.9f, 1.0f}) {
    config.min_visibility = c;
    std::vector<uint32_t> cut_flags(shafts.size());
    scene.query_batch(shafts, cut.data(), cut_flags.data(), &config);
    for (size_t i = 0; i < shafts.size(); ++i) {
      if (cut[i] >= c) {
        // Never fell below the cut: the full product, bit for bit.
        ASSERT_EQ(bits(cut[i]), bits(full[i])) << c << " " << i;
        ASSERT_EQ(cut_flags[i], full_flags[i]) << c << " " << i;
      } else {
        // Stopped (or finished) below the cut: a partial product of the same factors.
        ASSERT_LT(full[i], c) << c << " " << i;
        ASSERT_GE(cut[i], full[i]) << c << " " << i;
        stopped_early += cut[i] > full[i];
      }
    }
  }
  EXPECT_GT(stopped_early, 0);
  for (float bad : {-0.1f, 1.5f, NAN}) {
    config.min_visibility = bad;
    float v = 0.0f;
    EXPECT_EQ(imp_scene_query(scene.get(), &config, &shafts[0], &v, nullptr),
              IMP_ERROR_INVALID_ARGUMENT)
        << bad;
  }
}

TEST(Scene, ConfigOfAnOlderCallerTakesTheDefaultsOfTheNewFields) {
  const RandomScene r = random_scene(100, 19);
  impostor::Scene scene;
  fill(scene, r);
  for (uint32_t i = 0; i < 100; ++i) scene.set_mask(i, i % 2 ? 1u : 2u);
  scene.commit();
  // A config that ends before instance_mask, followed by bytes that would mean "visit
  // nothing" and "stop at once" if they were read.
  imp_query_config config = imp_query_config_default();
  config.struct_size = uint32_t(offsetof(imp_query_config, instance_mask));
  config.instance_mask = 0;
  config.skip_instance = 0;
  config.min_visibility = 1.0f;
  for (const imp_shaft& s : random_shafts(r.side, 300, 20)) {
    ASSERT_EQ(bits(scene.query(s, &config).value), bits(scene.query(s).value));
  }
}

// ---------------------------------------------------------------------------------------
// Commit rules and bad input
// ---------------------------------------------------------------------------------------

imp_result query_result(const impostor::Scene& scene) {
  const imp_shaft s = impostor::Shaft::point_to_point({-5, 0, 0}, {5, 0, 0});
  float v = -7.0f;
  uint32_t f = 77;
  const imp_result r = imp_scene_query(scene.get(), nullptr, &s, &v, &f);
  if (r != IMP_OK) {
    EXPECT_EQ(v, -7.0f) << "a failed query writes nothing";
    EXPECT_EQ(f, 77u);
  }
  float bv[2] = {-7.0f, -7.0f};
  const imp_shaft two[2] = {s, s};
  EXPECT_EQ(imp_scene_query_batch(scene.get(), nullptr, two, 2, bv, nullptr), r);
  if (r != IMP_OK) {
    EXPECT_EQ(bv[0], -7.0f);
  }
  return r;
}

TEST(Scene, QueriesNeedACommitAfterEveryChange) {
  impostor::Scene scene;
  EXPECT_EQ(query_result(scene), IMP_ERROR_SCENE_NOT_COMMITTED);
  scene.commit();
  EXPECT_EQ(query_result(scene), IMP_OK);  // empty
  const uint32_t id = scene.add(golden(0), impostor::Scene::identity());
  EXPECT_EQ(query_result(scene), IMP_ERROR_SCENE_NOT_COMMITTED);
  EXPECT_EQ(imp_scene_commit(scene.get()), IMP_OK);
  EXPECT_EQ(imp_scene_commit(scene.get()), IMP_OK);  // again: fine
  EXPECT_EQ(query_result(scene), IMP_OK);
  scene.set_mask(id, 4u);
  EXPECT_EQ(query_result(scene), IMP_ERROR_SCENE_NOT_COMMITTED);
  scene.commit();
  EXPECT_EQ(query_result(scene), IMP_OK);
  // Refused changes leave the scene as it was, committed.
  EXPECT_EQ(imp_scene_set_instance_mask(scene.get(), 1, 4u), IMP_ERROR_OUT_OF_RANGE);
  EXPECT_EQ(imp_scene_set_instance_mask(scene.get(), IMP_INSTANCE_NONE, 4u),
            IMP_ERROR_OUT_OF_RANGE);
  const float nan_xform[12] = {1, 0, 0, NAN, 0, 1, 0, 0, 0, 0, 1, 0};
  EXPECT_EQ(imp_scene_add_instance(scene.get(), golden(0).get(), nan_xform, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(scene.size(), 1u);
  EXPECT_EQ(query_result(scene), IMP_OK);
  // The C++ wrapper throws the code.
  scene.add(golden(1), impostor::Scene::identity());
  try {
    scene.query(impostor::Shaft::point_to_point({-5, 0, 0}, {5, 0, 0}));
    FAIL() << "expected impostor::Error";
  } catch (const impostor::Error& e) {
    EXPECT_EQ(e.code(), IMP_ERROR_SCENE_NOT_COMMITTED);
  }
  EXPECT_THROW(scene.set_mask(2, 1u), impostor::Error);
  EXPECT_EQ(imp_scene_commit(nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_scene_set_instance_mask(nullptr, 0, 1u), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_STRNE(imp_result_string(IMP_ERROR_SCENE_NOT_COMMITTED), "unknown imp_result");
}

TEST(Scene, EmptySceneAnswersOne) {
  impostor::Scene scene;
  scene.commit();
  const impostor::Visibility v =
      scene.query(impostor::Shaft::point_to_sphere({0, 0, 0}, {1, 2, 3}, 0.5f));
  EXPECT_EQ(v.value, 1.0f);
  EXPECT_EQ(v.flags, IMP_FLAG_CULLED);
  std::vector<imp_shaft> none;
  scene.query_batch(none, nullptr);
}

TEST(Scene, RefusesNonFiniteAndDegenerateTransformsAtAdd) {
  impostor::Scene scene;
  const imp_asset* asset = golden(0).get();
  const float bad[][12] = {
      {1, 0, 0, INFINITY, 0, 1, 0, 0, 0, 0, 1, 0},   // infinite translation
      {1, 0, 0, 0, 0, -INFINITY, 0, 0, 0, 0, 1, 0},  // infinite scale
      {1, 0, 0, 0, 0, 1, NAN, 0, 0, 0, 1, 0},        // NaN
      {1, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0},          // rank 2 (third row in the others' span)
      {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},          // zero
      {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1e-13f, 0}};    // |det| too small for its entries
  for (const auto& x : bad) {
    uint32_t id = 12345;
    EXPECT_EQ(imp_scene_add_instance(scene.get(), asset, x, &id), IMP_ERROR_INVALID_ARGUMENT)
        << x[0] << " " << x[3] << " " << x[5] << " " << x[6] << " " << x[10];
    EXPECT_EQ(id, 12345u);
  }
  EXPECT_EQ(scene.size(), 0u);
  // A tiny but proportionate transform is fine.
  EXPECT_EQ(scene.add(golden(0), {1e-6f, 0, 0, 0, 0, 1e-6f, 0, 0, 0, 0, 1e-6f, 0}), 0u);
}

}  // namespace
