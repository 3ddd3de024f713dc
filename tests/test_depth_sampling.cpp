// The depth-aware sampling prototype of tools/eval on a generated scene: it reads each plane
// where the centre line meets the occluders (a ray through an off-centre ball is blocked,
// which the plain sampling misses), it is libimpostor without depth, and its answers are
// symmetric and continuous in direction and width.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "bake.h"
#include "depth_prototype.h"
#include "generated_meshes.h"
#include "impostor/impostor.hpp"

namespace {

using namespace pcso::eval;
using pcso::BakedImpostor;
using pcso::BakeSettings;
using pcso::LoadedMesh;
using pcso::Vec3;

constexpr double kPi = 3.14159265358979323846;

// Two small balls far apart along x (the box centre, where the planes pass, lies between
// them): a shaft along x meets one of them 2 units from the planes.
struct Scene {
  BakedImpostor baked;
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
  Scene() {
    LoadedMesh m;
    m.mesh = pcso::test::uv_sphere(0.15, {2, 0, 0}, 12, 24);
    const pcso::Mesh other = pcso::test::uv_sphere(0.15, {-2, 1, 0}, 12, 24);
    const uint32_t base = static_cast<uint32_t>(m.mesh.positions.size());
    m.mesh.positions.insert(m.mesh.positions.end(), other.positions.begin(), other.positions.end());
    for (const auto& t : other.triangles)
      m.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    m.source_name = "two-balls";
    BakeSettings s;
    s.planes = 64;
    s.resolution = 64;
    s.encoding = PCSO_ENCODING_FLOAT;
    s.depth = true;
    baked = pcso::bake_nodes(m, s);
    bytes = pcso::serialize_pcso(baked);
    asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

// Coarse to fine: the first step at a level that reaches the parallax, the second at level 2.
DepthSampling two_steps() {
  for (const DepthSampling& v : depth_sampling_variants())
    if (v.coarse_first && v.steps == 2 && v.depth_level == 2) return v;
  ADD_FAILURE() << "no coarse-to-fine variant";
  return {};
}

DepthSampling no_depth() {
  return depth_sampling_variants().front();
}

std::vector<double> answers(const std::vector<ShaftQuery>& queries, const DepthSampling& v) {
  GroundTruthSet set;
  for (const ShaftQuery& q : queries) set.queries.push_back({q, Regime::far, 0, 0, 0});
  return evaluate_depth_sampling(scene().baked, scene().asset.get(), v, set).visibility;
}

// A segment through the ball at (2, 0, 0), `angle` degrees off the x axis in the xz plane.
ShaftQuery through_ball(double angle_deg, Kind kind = Kind::p2p, double rb = 0) {
  const double a = angle_deg * kPi / 180;
  const Vec3 d{std::cos(a), 0, std::sin(a)};
  return {kind, Vec3{2, 0, 0} - 6.0 * d, 0, Vec3{2, 0, 0} + 3.0 * d, rb};
}

TEST(DepthSampling, WithoutDepthItIsLibimpostorsQuery) {
  std::vector<ShaftQuery> qs;
  for (int i = 0; i < 40; ++i)
    qs.push_back(through_ball(0.5 * i, i % 2 ? Kind::p2c : Kind::p2p, 0.05 * (i % 3)));
  const std::vector<double> v = answers(qs, no_depth());
  for (size_t i = 0; i < qs.size(); ++i) {
    imp_shaft s;
    ASSERT_EQ(make_shaft(qs[i], &s), IMP_OK);
    float lib = 0;
    ASSERT_EQ(imp_asset_query(scene().asset.get(), nullptr, &s, &lib, nullptr), IMP_OK);
    EXPECT_NEAR(v[i], lib, 1e-4) << "query " << i;
  }
}

TEST(DepthSampling, ARayThroughAnOffCentreBallIsBlockedWhereThePlainSamplingMissesIt) {
  std::vector<ShaftQuery> qs;
  for (int i = 1; i <= 20; ++i) qs.push_back(through_ball(0.7 * i));  // up to 14 degrees
  const std::vector<double> with = answers(qs, two_steps());
  const std::vector<double> without = answers(qs, no_depth());
  double mean_with = 0, mean_without = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    mean_with += with[i] / static_cast<double>(qs.size());
    mean_without += without[i] / static_cast<double>(qs.size());
  }
  EXPECT_LT(mean_with, 0.15);  // every ray is blocked: exact visibility 0
  EXPECT_GT(mean_without, mean_with + 0.2);
}

TEST(DepthSampling, AnswersAreTheSameBothWaysAlongAShaft) {
  std::vector<ShaftQuery> forward, backward;
  for (int i = 0; i < 24; ++i) {
    const Kind kind = i % 3 == 0 ? Kind::p2p : Kind::c2c;
    ShaftQuery q = through_ball(0.6 * i, kind);
    q.b.y += 0.01 * i;  // not every shaft through the ball's centre
    if (kind == Kind::c2c) {
      q.ra = 0.05 + 0.01 * i;
      q.rb = 0.3;
    }
    forward.push_back(q);
    backward.push_back({q.kind, q.b, q.rb, q.a, q.ra});
  }
  const std::vector<double> f = answers(forward, two_steps());
  const std::vector<double> b = answers(backward, two_steps());
  for (size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(f[i], b[i], 1e-4) << "shaft " << i;
}

TEST(DepthSampling, AnswersAreContinuousInDirectionAndAcrossLevels) {
  // A cone grazing the ball, turned in steps of 0.02 degrees, then widened in steps of 1 %
  // through every level: no jump between neighbours (candidates enter with zero weight,
  // levels blend linearly, and the depth is read from a blurred level).
  std::vector<ShaftQuery> turning, widening;
  for (int i = 0; i < 500; ++i) {
    ShaftQuery q = through_ball(0.02 * i, Kind::p2c, 0.2);
    q.b.y += 0.15;
    turning.push_back(q);
  }
  for (int i = 0; i < 400; ++i) {
    ShaftQuery q = through_ball(3.0, Kind::p2c, 0.005 * std::pow(1.01, i));
    q.b.y += 0.1;
    widening.push_back(q);
  }
  for (const std::vector<ShaftQuery>* qs : {&turning, &widening}) {
    const std::vector<double> v = answers(*qs, two_steps());
    double worst = 0;
    for (size_t i = 1; i < v.size(); ++i) worst = std::max(worst, std::fabs(v[i] - v[i - 1]));
    EXPECT_LT(worst, 0.03) << (qs == &turning ? "turning" : "widening");
  }
}

}  // namespace
