// The predicted error of an answer (imp_asset_query_sigma and the batch and scene forms): the
// answers are the plain queries' bit for bit, sigma is finite and >= 0 for every kind of shaft,
// 0 for culled shafts, the single and batch forms agree, and a NULL sigma is the plain query.
// What sigma is computed from (imp_asset_sigma_terms): the candidates' spread is the weighted
// deviation of their coverages, worked out here by hand from the public introspection calls.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "bake.h"
#include "generated_meshes.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"

namespace {

struct Baked {
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
};

Baked bake_mesh(pcso::Mesh mesh, uint32_t leaf_triangles) {
  pcso::LoadedMesh m;
  m.mesh = std::move(mesh);
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "sphere";
  pcso::BakeSettings settings;
  settings.planes = 16;
  settings.resolution = 32;
  settings.leaf_triangles = leaf_triangles;
  // The spread by hand below reads each candidate where it sees the centre line's point
  // nearest the centre: no depth channel (which would move the read).
  settings.depth = false;
  Baked b;
  b.bytes = pcso::bake_impostor(m, settings);
  b.asset = impostor::Asset::open_memory(b.bytes.data(), b.bytes.size());
  return b;
}

Baked bake_sphere(uint32_t leaf_triangles) {
  return bake_mesh(pcso::test::uv_sphere(1.0), leaf_triangles);
}

// Two balls one behind the other along z, offset in x: planes of different directions see
// them overlap differently, so near their edges the candidates disagree.
Baked bake_two_balls() {
  pcso::Mesh m = pcso::test::uv_sphere(0.5, {0, 0, -1});
  const pcso::Mesh other = pcso::test::uv_sphere(0.5, {0.6, 0, 1});
  const uint32_t base = static_cast<uint32_t>(m.positions.size());
  m.positions.insert(m.positions.end(), other.positions.begin(), other.positions.end());
  for (const auto& t : other.triangles)
    m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  return bake_mesh(std::move(m), 0);
}

// Rays, cones and frusta from all around, through the sphere, beside it and inside its box.
std::vector<imp_shaft> shafts_of_every_kind() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), radius(0.01f, 0.8f);
  std::vector<imp_shaft> out;
  for (int i = 0; i < 300; ++i) {
    const float scale = i % 5 == 0 ? 0.8f : 4.0f;  // some ends inside the box
    const std::array<float, 3> a = {scale * unit(rng), scale * unit(rng), scale * unit(rng)};
    const std::array<float, 3> b = {-a[0] + unit(rng), -a[1] + unit(rng), -a[2] + unit(rng)};
    switch (i % 3) {
      case 0: out.push_back(impostor::Shaft::point_to_point(a, b)); break;
      case 1: out.push_back(impostor::Shaft::point_to_sphere(a, b, radius(rng))); break;
      default: out.push_back(impostor::Shaft::sphere_to_sphere(a, radius(rng), b, radius(rng)));
    }
  }
  for (int i = 0; i < 30; ++i) {  // beside the box: culled
    const float y = 2 * unit(rng);
    out.push_back(impostor::Shaft::point_to_sphere({3, y, -4}, {3, y, 4}, 0.1f));
  }
  for (int i = 0; i < 30; ++i) {  // across the silhouette's edge: fractional answers
    const float x = 0.9f + 0.1f * unit(rng);
    out.push_back(impostor::Shaft::point_to_sphere({x, 0, -4}, {x, 0, 4}, 0.4f));
  }
  return out;
}

void expect_sigma_matches_plain(const impostor::Asset& asset) {
  const std::vector<imp_shaft> shafts = shafts_of_every_kind();
  const size_t n = shafts.size();
  std::vector<float> plain(n), with(n), sigma(n, -1.0f), no_sigma(n);
  std::vector<uint32_t> plain_flags(n), with_flags(n), no_sigma_flags(n);
  asset.query_batch(shafts, plain.data(), plain_flags.data());
  asset.query_batch_sigma(shafts, with.data(), sigma.data(), with_flags.data());
  ASSERT_EQ(imp_asset_query_batch_sigma(asset.get(), nullptr, shafts.data(), n, no_sigma.data(),
                                        no_sigma_flags.data(), nullptr),
            IMP_OK);
  int culled = 0, partial = 0;
  float largest = 0.0f;
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(plain[i], with[i]) << "shaft " << i;
    ASSERT_EQ(plain_flags[i], with_flags[i]) << "shaft " << i;
    ASSERT_EQ(plain[i], no_sigma[i]) << "shaft " << i;
    ASSERT_EQ(plain_flags[i], no_sigma_flags[i]) << "shaft " << i;
    ASSERT_TRUE(std::isfinite(sigma[i])) << "shaft " << i;
    ASSERT_GE(sigma[i], 0.0f) << "shaft " << i;
    const impostor::Visibility one = asset.query_with_sigma(shafts[i]);
    ASSERT_EQ(one.value, plain[i]) << "shaft " << i;
    ASSERT_EQ(one.flags, plain_flags[i]) << "shaft " << i;
    ASSERT_EQ(one.sigma, sigma[i]) << "shaft " << i;
    if (plain_flags[i] & IMP_FLAG_CULLED) {
      ++culled;
      EXPECT_EQ(sigma[i], 0.0f) << "a culled shaft is exactly visible, shaft " << i;
    } else {
      EXPECT_GT(sigma[i], 0.0f) << "shaft " << i;
    }
    if (plain[i] > 0.05f && plain[i] < 0.95f) ++partial;
    largest = std::fmax(largest, sigma[i]);
  }
  EXPECT_GT(culled, 10);
  EXPECT_GT(partial, 10);
  EXPECT_LE(largest, 1.0f) << "an RMS error of a value in [0, 1] is at most 1";
}

TEST(Sigma, AnswersAreThePlainQueriesAndSigmaIsFiniteAndNonNegativeForEveryKind) {
  expect_sigma_matches_plain(bake_sphere(0).asset);
}

TEST(Sigma, HierarchicalAssetsAnswerAsThePlainQueryToo) {
  const Baked b = bake_sphere(256);
  ASSERT_GT(imp_asset_node_count(b.asset.get()), 1u);
  expect_sigma_matches_plain(b.asset);
}

TEST(Sigma, GrowsWithTheUncertaintyOfTheAnswer) {
  // The same ray through the edge of the silhouette (a fractional answer) and through the
  // middle (a full one): the straddling answer is the less sure.
  const Baked b = bake_sphere(0);
  const impostor::Visibility middle =
      b.asset.query_with_sigma(impostor::Shaft::point_to_sphere({0, 0, -4}, {0, 0, 4}, 0.4f));
  const impostor::Visibility edge = b.asset.query_with_sigma(
      impostor::Shaft::point_to_sphere({0.95f, 0, -4}, {0.95f, 0, 4}, 0.4f));
  EXPECT_LT(middle.value, 0.05f);
  EXPECT_GT(edge.value, 0.1f);
  EXPECT_LT(edge.value, 0.9f);
  EXPECT_GT(edge.sigma, middle.sigma) << edge.value;
}

TEST(Sigma, SceneOfOneIdentityInstanceGivesTheAssetsSigma) {
  const Baked b = bake_sphere(0);
  impostor::Scene scene;
  scene.add(b.asset, impostor::Scene::identity());
  scene.commit();
  const std::vector<imp_shaft> shafts = shafts_of_every_kind();
  const size_t n = shafts.size();
  std::vector<float> v(n), s(n), sv(n), ss(n), plain(n);
  std::vector<uint32_t> f(n), sf(n), plain_flags(n);
  b.asset.query_batch_sigma(shafts, v.data(), s.data(), f.data());
  scene.query_batch_sigma(shafts, sv.data(), ss.data(), sf.data());
  scene.query_batch(shafts, plain.data(), plain_flags.data());
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(sv[i], plain[i]) << "shaft " << i;
    ASSERT_EQ(sf[i], plain_flags[i]) << "shaft " << i;
    // The instance's object space is the world's up to rounding of the transform.
    ASSERT_NEAR(sv[i], v[i], 1e-5f) << "shaft " << i;
    EXPECT_NEAR(ss[i], s[i], 1e-4f * (1 + s[i])) << "shaft " << i;
    const impostor::Visibility one = scene.query_with_sigma(shafts[i]);
    ASSERT_EQ(one.value, plain[i]);
    ASSERT_EQ(one.sigma, ss[i]);
  }
}

TEST(Sigma, TwoInstancesCombineAsAProductOfIndependentFactors) {
  // Two spheres one behind the other on the shaft: var = s1^2 v2^2 + v1^2 s2^2.
  const Baked b = bake_sphere(0);
  impostor::Scene scene;
  scene.add(b.asset, impostor::Scene::identity());
  scene.add(b.asset, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3});
  scene.commit();
  const imp_shaft s = impostor::Shaft::point_to_sphere({0.95f, 0, -4}, {0.95f, 0, 8}, 0.05f);
  const impostor::Visibility both = scene.query_with_sigma(s);
  const imp_shaft s2 = impostor::Shaft::point_to_sphere({0.95f, 0, -7}, {0.95f, 0, 5}, 0.05f);
  const impostor::Visibility first = b.asset.query_with_sigma(s);
  const impostor::Visibility second = b.asset.query_with_sigma(s2);
  ASSERT_GT(first.sigma, 0.0f);
  ASSERT_GT(second.sigma, 0.0f);
  const float expected = std::sqrt(first.sigma * first.sigma * second.value * second.value +
                                   first.value * first.value * second.sigma * second.sigma);
  EXPECT_NEAR(both.sigma, expected, 1e-4f);
}

imp_sigma_terms terms_of(const impostor::Asset& asset, const imp_shaft& s) {
  imp_sigma_terms t{};
  t.struct_size = sizeof t;
  EXPECT_EQ(imp_asset_sigma_terms(asset.get(), nullptr, &s, &t), IMP_OK);
  return t;
}

// The candidates of a ray from a to b by hand: every plane within the threshold, its level-0
// coverage where the centre line crosses it (imp_level_sample), weighted by similarity less
// the threshold. Returns the weighted standard deviation; `count` and `best` as the terms.
double spread_by_hand(const impostor::Asset& asset, const std::array<float, 3>& a,
                      const std::array<float, 3>& b, uint32_t& count, double& best) {
  imp_asset_info info{};
  EXPECT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);
  float threshold = 0;
  EXPECT_EQ(imp_asset_similarity_threshold(asset.get(), nullptr, &threshold), IMP_OK);
  double d[3], oc[3], length = 0;
  for (int k = 0; k < 3; ++k) {
    d[k] = b[k] - a[k];
    length += d[k] * d[k];
    oc[k] = a[k] - 0.5 * (info.bbox_min[k] + info.bbox_max[k]);
  }
  length = std::sqrt(length);
  for (double& x : d) x /= length;
  double wsum = 0, wc = 0, wc2 = 0;
  count = 0;
  best = 0;
  for (uint32_t j = 0; j < info.plane_count; ++j) {
    imp_plane_info p{};
    EXPECT_EQ(imp_asset_get_plane(asset.get(), j, &p), IMP_OK);
    const double dn = d[0] * p.normal[0] + d[1] * p.normal[1] + d[2] * p.normal[2];
    if (std::fabs(dn) < threshold) continue;
    // Read where the plane sees the centre line's point nearest the box centre.
    const double t = -(oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]);
    double x[3], u = 0, v = 0;
    for (int k = 0; k < 3; ++k) x[k] = oc[k] + t * d[k];
    for (int k = 0; k < 3; ++k) {
      u += x[k] * p.axis_u[k];
      v += x[k] * p.axis_v[k];
    }
    const double c =
        imp_level_sample(asset.get(), j, 0, static_cast<float>(u), static_cast<float>(v));
    const double w = std::fabs(dn) - threshold;
    wsum += w;
    wc += w * c;
    wc2 += w * c * c;
    ++count;
    best = std::fmax(best, std::fabs(dn));
  }
  const double mean = wc / wsum;
  return std::sqrt(std::fmax(0.0, wc2 / wsum - mean * mean));
}

TEST(SigmaTerms, CandidatesThatAgreeHaveNoSpread) {
  // Through the middle of the sphere every candidate plane is fully covered.
  const Baked b = bake_sphere(0);
  const imp_shaft s = impostor::Shaft::point_to_point({0.05f, 0.02f, -4}, {-0.03f, 0.01f, 4});
  const imp_sigma_terms t = terms_of(b.asset, s);
  EXPECT_EQ(t.kind, 0u);
  EXPECT_GE(t.candidates, 1u);
  EXPECT_EQ(t.spread, 0.0f);
  EXPECT_GE(t.best_similarity, t.threshold);
  EXPECT_LE(t.best_similarity, 1.0f);
  EXPECT_EQ(t.footprint, 0.0f) << "a ray has no footprint";
  EXPECT_GT(t.end_distance, 0.5f) << "both ends far outside the box";
}

TEST(SigmaTerms, SpreadIsTheWeightedDeviationOfTheCandidatesCoverages) {
  // Rays along z across the two balls' edges, tilted a little so that several planes are
  // candidates.
  const Baked b = bake_two_balls();
  int spread_out = 0;
  for (int i = 0; i <= 24; ++i) {
    const float x = -0.6f + 0.075f * static_cast<float>(i);
    const std::array<float, 3> a = {x, 0.1f, -4}, e = {x + 0.1f, 0.05f, 4};
    uint32_t count = 0;
    double best = 0;
    const double expected = spread_by_hand(b.asset, a, e, count, best);
    const imp_sigma_terms t = terms_of(b.asset, impostor::Shaft::point_to_point(a, e));
    EXPECT_EQ(t.candidates, count) << "x " << x;
    EXPECT_NEAR(t.best_similarity, best, 1e-5) << "x " << x;
    EXPECT_NEAR(t.spread, expected, 2e-4) << "x " << x;
    spread_out += t.spread > 0.01f;
  }
  EXPECT_GT(spread_out, 0) << "some of these rays see the candidates disagree";
}

TEST(SigmaTerms, KindFootprintAndNearEnd) {
  const Baked b = bake_sphere(0);
  imp_asset_info info{};
  ASSERT_EQ(imp_asset_get_info(b.asset.get(), &info), IMP_OK);
  double diagonal = 0;
  for (int k = 0; k < 3; ++k) diagonal += std::pow(info.bbox_max[k] - info.bbox_min[k], 2.0);
  diagonal = std::sqrt(diagonal);
  // A cone from a point 4 from the centre to a ball of radius 0.4 at 4 beyond it: the
  // footprint at the centre (half way) is 0.2.
  const imp_sigma_terms cone =
      terms_of(b.asset, impostor::Shaft::point_to_sphere({0, 0, -4}, {0, 0, 4}, 0.4f));
  EXPECT_EQ(cone.kind, 1u);
  EXPECT_NEAR(cone.footprint, 0.2 / diagonal, 1e-4);
  EXPECT_NEAR(cone.end_distance, (4.0 - info.bbox_max[2] - 0.4) / diagonal, 1e-3)
      << "the ball's end is the nearer: its surface is 0.4 nearer the box than the point";
  const imp_sigma_terms frustum =
      terms_of(b.asset, impostor::Shaft::sphere_to_sphere({0, 0, -4}, 0.3f, {0, 0, 4}, 0.3f));
  EXPECT_EQ(frustum.kind, 2u);
  // Every field of a shorter struct, and nothing past it, is written.
  imp_sigma_terms shorter{};
  std::memset(&shorter, 0x7f, sizeof shorter);
  shorter.struct_size = 3 * sizeof(uint32_t);
  const imp_shaft s = impostor::Shaft::point_to_point({0, 0, -4}, {0, 0, 4});
  ASSERT_EQ(imp_asset_sigma_terms(b.asset.get(), nullptr, &s, &shorter), IMP_OK);
  EXPECT_EQ(shorter.kind, 0u);
  EXPECT_GE(shorter.candidates, 1u);
  uint32_t untouched;
  std::memcpy(&untouched, &shorter.spread, sizeof untouched);
  EXPECT_EQ(untouched, 0x7f7f7f7fu);
  // An older struct without the last field: it is not written.
  imp_sigma_terms older{};
  std::memset(&older, 0x7f, sizeof older);
  older.struct_size = offsetof(imp_sigma_terms, partial);
  ASSERT_EQ(imp_asset_sigma_terms(b.asset.get(), nullptr, &s, &older), IMP_OK);
  EXPECT_EQ(older.contact, 0u);
  EXPECT_EQ(older.partial, 0x7f7f7f7fu);
}

TEST(SigmaTerms, PartialWhereThePlanesCrossTheLineBeyondAnEnd) {
  // The unit sphere's planes pass through its centre. A shaft through it crosses them between
  // its ends; one that starts past the centre (inside the ball, or beyond it) and leads away
  // from it crosses them behind its start, in either direction.
  const Baked b = bake_sphere(0);
  using impostor::Shaft;
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_point({0.1f, 0, -4}, {0, 0.1f, 4})).partial, 0u);
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_sphere({0, 0, -4}, {0, 0, 4}, 0.3f)).partial, 0u);
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_point({0, 0, 0.3f}, {0.2f, 0, 4})).partial, 1u);
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_point({0.2f, 0, 4}, {0, 0, 0.3f})).partial, 1u);
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_sphere({0, 0.5f, 0.4f}, {1, 3, 4}, 0.5f)).partial,
            1u);
  EXPECT_EQ(
      terms_of(b.asset, Shaft::sphere_to_sphere({1, 3, 4}, 0.5f, {0, 0.5f, 0.4f}, 0.1f)).partial,
      1u);
  // Inside the ball but short of the centre, towards and past it: the planes are crossed.
  EXPECT_EQ(terms_of(b.asset, Shaft::point_to_point({0, 0, -0.3f}, {0, 0.2f, 4})).partial, 0u);
  // The term raises sigma: two rays from just inside the surface, in contact both, with the
  // same power term (answers 0 and 1) and no spread; only the second leaves the centre behind.
  float v_in = 0, v_out = 0, s_in = 0, s_out = 0;
  uint32_t f_in = 0, f_out = 0;
  const imp_shaft across = Shaft::point_to_point({0, 0, -0.05f}, {0, 0, 4});
  const imp_shaft away = Shaft::point_to_point({0, 0, 0.05f}, {0, 0, 4});
  ASSERT_EQ(imp_asset_query_sigma(b.asset.get(), nullptr, &across, &v_in, &f_in, &s_in), IMP_OK);
  ASSERT_EQ(imp_asset_query_sigma(b.asset.get(), nullptr, &away, &v_out, &f_out, &s_out), IMP_OK);
  EXPECT_EQ(terms_of(b.asset, away).partial, 1u);
  EXPECT_EQ(f_in, f_out);
  EXPECT_GT(s_out, s_in) << "answers " << v_in << ", " << v_out;
}

TEST(SigmaTerms, RejectsBadArguments) {
  const Baked b = bake_sphere(0);
  const imp_shaft s = impostor::Shaft::point_to_point({0, 0, -4}, {0, 0, 4});
  imp_sigma_terms t{};
  t.struct_size = sizeof t;
  EXPECT_EQ(imp_asset_sigma_terms(nullptr, nullptr, &s, &t), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_sigma_terms(b.asset.get(), nullptr, nullptr, &t), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_sigma_terms(b.asset.get(), nullptr, &s, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  t.struct_size = 4;
  EXPECT_EQ(imp_asset_sigma_terms(b.asset.get(), nullptr, &s, &t), IMP_ERROR_INVALID_ARGUMENT);
  t.struct_size = sizeof t;
  imp_query_config bad = imp_query_config_default();
  bad.fallback_plane_count = 0;
  EXPECT_EQ(imp_asset_sigma_terms(b.asset.get(), &bad, &s, &t), IMP_ERROR_INVALID_ARGUMENT);
}

TEST(Sigma, RejectsWhatThePlainQueryRejects) {
  const Baked b = bake_sphere(0);
  const imp_shaft s = impostor::Shaft::point_to_point({0, 0, -4}, {0, 0, 4});
  float v = 0, sigma = 0;
  EXPECT_EQ(imp_asset_query_sigma(nullptr, nullptr, &s, &v, nullptr, &sigma),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query_sigma(b.asset.get(), nullptr, nullptr, &v, nullptr, &sigma),
            IMP_ERROR_INVALID_ARGUMENT);
  imp_query_config bad = imp_query_config_default();
  bad.fallback_plane_count = 0;
  EXPECT_EQ(imp_asset_query_batch_sigma(b.asset.get(), &bad, &s, 1, &v, nullptr, &sigma),
            IMP_ERROR_INVALID_ARGUMENT);
  impostor::Scene scene;
  scene.add(b.asset, impostor::Scene::identity());
  EXPECT_EQ(imp_scene_query_sigma(scene.get(), nullptr, &s, &v, nullptr, &sigma),
            IMP_ERROR_SCENE_NOT_COMMITTED);
  scene.commit();
  EXPECT_EQ(imp_scene_query_sigma(scene.get(), nullptr, nullptr, &v, nullptr, &sigma),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_scene_query_sigma(scene.get(), nullptr, &s, &v, nullptr, &sigma), IMP_OK);
}

}  // namespace
