// Depth-aware sampling in libimpostor on a generated scene, baked with and without the depth
// channel: with depth each candidate plane is read where the centre line meets the occluders
// (a ray through an off-centre ball is blocked, which the plain sampling misses); answers stay
// symmetric, continuous in direction and in width across level boundaries; a file without
// depth answers as it always did.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "bake.h"
#include "evaluation.h"
#include "generated_meshes.h"
#include "impostor/impostor.hpp"

namespace {

using namespace pcso::eval;
using pcso::BakeSettings;
using pcso::LoadedMesh;
using pcso::Vec3;

constexpr double kPi = 3.14159265358979323846;

// Two small balls far apart along x (the box centre, where the planes pass, lies between
// them): a shaft along x meets one of them 2 units from the planes.
struct Baked {
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
  explicit Baked(bool depth) {
    BakeSettings s;
    s.planes = 64;
    s.resolution = 64;
    s.depth = depth;
    bytes = pcso::bake_impostor(pcso::test::two_balls(0.15, {2, 0, 0}, {-2, 1, 0}, 12, 24), s);
    asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  }
};

const Baked& with_depth() {
  static const Baked b(true);
  return b;
}
const Baked& without_depth() {
  static const Baked b(false);
  return b;
}

std::vector<float> answers(const Baked& b, const std::vector<ShaftQuery>& queries) {
  std::vector<float> out;
  for (const ShaftQuery& q : queries) {
    imp_shaft s;
    EXPECT_EQ(make_shaft(q, &s), IMP_OK);
    float v = -1;
    EXPECT_EQ(imp_asset_query(b.asset.get(), nullptr, &s, &v, nullptr), IMP_OK);
    out.push_back(v);
  }
  return out;
}

// A segment through the ball at (2, 0, 0), `angle` degrees off the x axis in the xz plane.
ShaftQuery through_ball(double angle_deg, Kind kind = Kind::p2p, double rb = 0) {
  const double a = angle_deg * kPi / 180;
  const Vec3 d{std::cos(a), 0, std::sin(a)};
  return {kind, Vec3{2, 0, 0} - 6.0 * d, 0, Vec3{2, 0, 0} + 3.0 * d, rb};
}

TEST(DepthSampling, TheBakerWritesDepthAs2_2AndWithoutItAs2_1) {
  const imp_asset_info a = with_depth().asset.info(), b = without_depth().asset.info();
  EXPECT_EQ(a.version_minor, 2u);
  EXPECT_EQ(b.version_minor, 1u);
  pcso_file_header h;
  std::memcpy(&h, with_depth().bytes.data(), sizeof h);
  EXPECT_EQ(h.flags, PCSO_FLAG_DEPTH);
  EXPECT_EQ(h.depth_level_begin, uint32_t{PCSO_DEPTH_LEVEL_BEGIN});
  std::memcpy(&h, without_depth().bytes.data(), sizeof h);
  EXPECT_EQ(h.flags, 0u);
  EXPECT_EQ(h.depth_records_offset, 0u);
  // Both hold the same coverage.
  imp_level_info la, lb;
  ASSERT_EQ(imp_asset_get_level(with_depth().asset.get(), 3, 2, &la), IMP_OK);
  ASSERT_EQ(imp_asset_get_level(without_depth().asset.get(), 3, 2, &lb), IMP_OK);
  ASSERT_EQ(la.payload_size, lb.payload_size);
  EXPECT_EQ(std::memcmp(la.payload, lb.payload, la.payload_size), 0);
}

TEST(DepthSampling, ARayThroughAnOffCentreBallIsBlockedWhereThePlainSamplingMissesIt) {
  std::vector<ShaftQuery> qs;
  for (int i = 1; i <= 20; ++i) qs.push_back(through_ball(0.7 * i));  // up to 14 degrees
  const std::vector<float> with = answers(with_depth(), qs);
  const std::vector<float> without = answers(without_depth(), qs);
  double mean_with = 0, mean_without = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    mean_with += with[i] / static_cast<double>(qs.size());
    mean_without += without[i] / static_cast<double>(qs.size());
  }
  EXPECT_LT(mean_with, 0.15);  // every ray is blocked: exact visibility 0
  EXPECT_GT(mean_without, mean_with + 0.2);
}

TEST(DepthSampling, ARayPastTheBallStaysUnblocked) {
  // Beside the ball (1 unit off its centre, 0.15 radius) at small angles: with depth the read
  // moves along the ray, not onto the ball.
  std::vector<ShaftQuery> qs;
  for (int i = 1; i <= 20; ++i) {
    ShaftQuery q = through_ball(0.7 * i);
    q.a.y -= 1.0;
    q.b.y -= 1.0;
    qs.push_back(q);
  }
  for (float v : answers(with_depth(), qs)) EXPECT_GT(v, 0.9f);
}

// A shaft that starts beside an occluder and stops before the planes through the box centre
// (between the balls): its crossing of every candidate lies outside it, yet it passes through
// the ball at (2, 0, 0). With depth the occluders' own depth decides whether a plane counts.
// The same shaft turned round, from beside the ball away from it, sees the ball behind its
// start and stays unblocked; so does one that stops before the ball.
TEST(DepthSampling, AShaftFromBesideAnOccluderCountsItWhereverThePlanesCross) {
  std::vector<ShaftQuery> through, away, short_of;
  for (int i = 0; i < 12; ++i) {
    const double a = 0.8 * i * kPi / 180;
    const Vec3 d{-std::cos(a), 0, std::sin(a)};
    const Vec3 ball{2, 0, 0};
    // From 0.5 past the ball to 0.6 before it: the planes cross the line near x = 0.
    through.push_back({Kind::p2p, ball - 0.5 * d, 0, ball + 0.6 * d, 0});
    through.push_back({Kind::p2c, ball - 0.5 * d, 0, ball + 0.6 * d, 0.01});
    away.push_back({Kind::p2p, ball + 0.3 * d, 0, ball + 1.4 * d, 0});
    short_of.push_back({Kind::p2p, ball - 1.5 * d, 0, ball - 0.3 * d, 0});
  }
  for (float v : answers(with_depth(), through)) EXPECT_LT(v, 0.2f);
  for (float v : answers(with_depth(), away)) EXPECT_GT(v, 0.9f);
  for (float v : answers(with_depth(), short_of)) EXPECT_GT(v, 0.9f);
  // Without depth the crossing decides: the planes do not count (what depth is for).
  for (float v : answers(without_depth(), through)) EXPECT_EQ(v, 1.0f);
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
  const std::vector<float> f = answers(with_depth(), forward);
  const std::vector<float> b = answers(with_depth(), backward);
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(f[i], b[i]) << "shaft " << i;
}

TEST(DepthSampling, AnswersAreContinuousInDirectionAndAcrossLevels) {
  // A cone grazing the ball, turned in steps of 0.02 degrees, then widened in steps of 1 %
  // through every level boundary: no jump between neighbours (candidates enter with zero
  // weight, levels blend linearly, and the depth is read from blurred levels, the first one
  // blended between the levels that bracket the parallax).
  std::vector<ShaftQuery> turning, widening, rays;
  for (int i = 0; i < 500; ++i) {
    ShaftQuery q = through_ball(0.02 * i, Kind::p2c, 0.2);
    q.b.y += 0.15;
    turning.push_back(q);
    ShaftQuery r = through_ball(0.02 * i);
    r.b.y += 0.1;
    rays.push_back(r);
  }
  for (int i = 0; i < 400; ++i) {
    ShaftQuery q = through_ball(3.0, Kind::p2c, 0.005 * std::pow(1.01, i));
    q.b.y += 0.1;
    widening.push_back(q);
  }
  const struct {
    const char* name;
    const std::vector<ShaftQuery>* set;
    double bound;
  } cases[] = {{"turning", &turning, 0.03}, {"widening", &widening, 0.03}, {"rays", &rays, 0.06}};
  for (const auto& c : cases) {
    const std::vector<float> v = answers(with_depth(), *c.set);
    double worst = 0;
    for (size_t i = 1; i < v.size(); ++i)
      worst = std::max(worst, std::fabs(double(v[i] - v[i - 1])));
    EXPECT_LT(worst, c.bound) << c.name;
  }
}

TEST(DepthSampling, BatchAndSigmaEntryPointsAnswerAsSingleQueries) {
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < 60; ++i) {
    imp_shaft s;
    ASSERT_EQ(make_shaft(through_ball(0.3 * i, i % 3 == 0 ? Kind::p2p : Kind::p2c, 0.02 * i), &s),
              IMP_OK);
    shafts.push_back(s);
  }
  const std::vector<float> single = [&] {
    std::vector<float> v;
    for (const imp_shaft& s : shafts) {
      float x = -1;
      EXPECT_EQ(imp_asset_query(with_depth().asset.get(), nullptr, &s, &x, nullptr), IMP_OK);
      v.push_back(x);
    }
    return v;
  }();
  std::vector<float> batch(shafts.size()), sigma_batch(shafts.size()), sigma(shafts.size());
  ASSERT_EQ(imp_asset_query_batch(with_depth().asset.get(), nullptr, shafts.data(), shafts.size(),
                                  batch.data(), nullptr),
            IMP_OK);
  ASSERT_EQ(imp_asset_query_batch_sigma(with_depth().asset.get(), nullptr, shafts.data(),
                                        shafts.size(), sigma_batch.data(), nullptr, sigma.data()),
            IMP_OK);
  for (size_t i = 0; i < shafts.size(); ++i) {
    EXPECT_EQ(batch[i], single[i]) << i;
    EXPECT_EQ(sigma_batch[i], single[i]) << i;
    EXPECT_TRUE(std::isfinite(sigma[i]) && sigma[i] >= 0.0f) << i;
  }
}

// The leaf card: a unit quad in z = 0, and cones nearly along it (within 1 to 9 degrees of
// edge-on), through its middle and off it. Candidate planes up to ~10 degrees from the shaft
// see the card as a strip much wider than the shaft does; the footprint stretched across it
// by the depth channel's slope answers near the ray-traced truth (without the stretch these
// cones answer 0.38 RMSE against the truth).
TEST(DepthSampling, AnEdgeOnCardIsAnsweredNearTheTruth) {
  LoadedMesh card;
  card.mesh.positions = {{-0.5, 0, 0}, {0.5, 0, 0}, {0.5, 1, 0}, {-0.5, 1, 0}};
  card.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  card.source_name = "card";
  BakeSettings settings;
  settings.depth = true;
  const std::vector<uint8_t> bytes = pcso::bake_impostor(card, settings);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const GroundTruth truth(card.mesh, 1);
  double squared = 0;
  int count = 0;
  for (int angle = 1; angle <= 9; angle += 2) {
    for (int turn = 0; turn < 3; ++turn) {
      const double tilt = angle * kPi / 180, yaw = (20.0 + 35.0 * turn) * kPi / 180;
      const Vec3 d{std::cos(tilt) * std::cos(yaw), std::cos(tilt) * std::sin(yaw), std::sin(tilt)};
      const Vec3 centre{0.1 * turn - 0.1, 0.5, 0};
      const ShaftQuery q{Kind::p2c, centre - 2.5 * d, 0, centre + 2.5 * d, 0.1 + 0.05 * turn};
      imp_shaft s;
      ASSERT_EQ(make_shaft(q, &s), IMP_OK);
      float v = -1;
      ASSERT_EQ(imp_asset_query(asset.get(), nullptr, &s, &v, nullptr), IMP_OK);
      const double exact = truth.reference(q, 4096, 7).value;
      EXPECT_NEAR(v, exact, 0.3) << angle << " degrees, turn " << turn;
      squared += (v - exact) * (v - exact);
      ++count;
    }
  }
  EXPECT_LT(std::sqrt(squared / count), 0.12);  // 0.076 measured; 0.38 without the stretch
}

}  // namespace
