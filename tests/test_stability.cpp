// Stability of the impostor query where the method is weak (docs/results.md, "Weak spots";
// docs/guide.md, "When not to trust an answer"): one named case per weak spot. Each asserts what
// must hold everywhere (finite, in [0, 1], the documented reliability flag, bounded change under a
// small move, convergence to the exact Embree answer where the method is exact in the limit), never
// a speed or an accuracy that only holds on average. Meshes are generated here; the testdata
// check at the end is skipped without ../shared/testdata.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bake.h"
#include "generated_meshes.h"
#include "ground_truth.h"
#include "impostor/impostor.h"
#include "mesh_loader.h"
#include "query_sets.h"
#include "shaft_query.h"
#include "testdata.h"

namespace {

using pcso::LoadedMesh;
using pcso::Vec3;
using pcso::eval::GroundTruth;
using pcso::eval::Kind;
using pcso::eval::ShaftQuery;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

LoadedMesh from(pcso::Mesh mesh) {
  LoadedMesh m;
  m.mesh = std::move(mesh);
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "generated";
  return m;
}

// An asymmetric closed shape (no rotation maps it onto itself): a 2 x 1 x 0.5 box with a
// 0.5 cube on one corner and a thin 1.2 x 0.1 x 0.1 bar sticking out of another.
pcso::Mesh boxes() {
  pcso::Mesh m;
  auto add_box = [&](Vec3 lo, Vec3 hi) {
    const uint32_t base = static_cast<uint32_t>(m.positions.size());
    for (int i = 0; i < 8; ++i) {
      m.positions.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    }
    const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      m.triangles.push_back({base + f[0], base + f[1], base + f[2]});
      m.triangles.push_back({base + f[0], base + f[2], base + f[3]});
    }
  };
  add_box({-1, -0.5, -0.25}, {1, 0.5, 0.25});
  add_box({0.5, 0.5, -0.25}, {1, 1, 0.25});
  add_box({-1.6, -0.45, 0.05}, {-0.4, -0.35, 0.15});
  return m;
}

// The square [-1, 1]^2 in the plane z = 0: a flat mesh.
pcso::Mesh quad() {
  pcso::Mesh m;
  m.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// A closed cylinder along x of the given length and radius: a long thin mesh.
pcso::Mesh cylinder(double length, double radius, uint32_t segments = 24) {
  pcso::Mesh m;
  for (int side = 0; side < 2; ++side) {
    for (uint32_t j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      m.positions.push_back(
          {(side ? 0.5 : -0.5) * length, radius * std::cos(phi), radius * std::sin(phi)});
    }
  }
  m.positions.push_back({-0.5 * length, 0, 0});
  m.positions.push_back({0.5 * length, 0, 0});
  const uint32_t c0 = 2 * segments, c1 = c0 + 1;
  for (uint32_t j = 0; j < segments; ++j) {
    const uint32_t a = j, b = (j + 1) % segments, c = a + segments, d = b + segments;
    m.triangles.push_back({a, b, d});
    m.triangles.push_back({a, d, c});
    m.triangles.push_back({c0, b, a});
    m.triangles.push_back({c1, c, d});
  }
  return m;
}

pcso::Mesh scaled(pcso::Mesh m, double s) {
  for (Vec3& p : m.positions) p = p * s;
  return m;
}

// An impostor baked in memory and opened from it.
class Baked {
 public:
  Baked(const pcso::Mesh& mesh, uint32_t planes, uint32_t resolution, uint32_t levels = 0) {
    pcso::BakeSettings s;
    s.planes = planes;
    s.resolution = resolution;
    s.levels = levels;
    s.supersample = 8;
    s.threads = 1;
    bytes_ = pcso::bake_impostor(from(mesh), s);
    char err[256] = {0};
    imp_asset* a = nullptr;
    EXPECT_EQ(imp_asset_open_memory(bytes_.data(), bytes_.size(), nullptr, &a, err, sizeof err),
              IMP_OK)
        << err;
    asset_.reset(a);
  }
  const imp_asset* get() const { return asset_.get(); }
  imp_asset_info info() const {
    imp_asset_info i;
    imp_asset_get_info(asset_.get(), &i);
    return i;
  }

 private:
  struct Close {
    void operator()(imp_asset* a) const { imp_asset_close(a); }
  };
  std::vector<uint8_t> bytes_;
  std::unique_ptr<imp_asset, Close> asset_;
};

struct Answer {
  float visibility = -1;
  uint32_t flags = 0;
};

// The query, with the invariants that must hold for every shaft checked on the way.
Answer ask(const Baked& b, const imp_shaft& s, const imp_query_config* config = nullptr) {
  Answer a;
  EXPECT_EQ(imp_asset_query(b.get(), config, &s, &a.visibility, &a.flags), IMP_OK);
  EXPECT_TRUE(std::isfinite(a.visibility));
  EXPECT_GE(a.visibility, 0.0f);
  EXPECT_LE(a.visibility, 1.0f);
  if (a.flags & IMP_FLAG_CULLED) {
    EXPECT_EQ(a.visibility, 1.0f);
  }
  return a;
}

Answer ask(const Baked& b, const ShaftQuery& q, const imp_query_config* config = nullptr) {
  imp_shaft s;
  EXPECT_EQ(pcso::eval::make_shaft(q, &s), IMP_OK);
  return ask(b, s, config);
}

ShaftQuery p2p(Vec3 a, Vec3 b) {
  return {Kind::p2p, a, 0, b, 0};
}
ShaftQuery p2c(Vec3 a, Vec3 b, double rb) {
  return {Kind::p2c, a, 0, b, rb};
}
ShaftQuery c2c(Vec3 a, double ra, Vec3 b, double rb) {
  return {Kind::c2c, a, ra, b, rb};
}

Vec3 direction(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// Largest change of the answer between neighbours of a sequence of shafts.
double max_step(const Baked& b, const std::vector<ShaftQuery>& seq,
                const imp_query_config* config = nullptr) {
  double worst = 0;
  float prev = ask(b, seq.front(), config).visibility;
  for (size_t i = 1; i < seq.size(); ++i) {
    const float v = ask(b, seq[i], config).visibility;
    worst = std::max(worst, double(std::fabs(v - prev)));
    prev = v;
  }
  return worst;
}

// The level-0 texel size of the coarsest plane: the scale of a bilinear lookup's slope.
double largest_texel(const Baked& b) {
  double t = 0;
  for (uint32_t p = 0; p < b.info().plane_count; ++p) {
    imp_level_info level;
    EXPECT_EQ(imp_asset_get_level(b.get(), p, 0, &level), IMP_OK);
    t = std::max(t, double(level.texel_size));
  }
  return t;
}

TEST(Stability, GrazingShaftsAreBoundedAndContinuousAcrossTheSilhouette) {
  const Baked b(pcso::test::uv_sphere(1.0), 16, 64);
  // Centre lines along a fixed direction, swept across the silhouette of the unit sphere in
  // steps of 1e-3: a move of the shaft by dx changes a bilinear lookup by at most about
  // dx / texel (coverage goes from 1 to 0 over one texel), plus rounding.
  const Vec3 d = normalize(Vec3{0.3, 0.2, 1.0});
  const Vec3 side = normalize(cross(d, Vec3{1, 0, 0}));
  const double step = 1e-3;
  const double bound = 2.0 * step / largest_texel(b) + 0.01;
  for (Kind kind : {Kind::p2p, Kind::p2c, Kind::c2c}) {
    std::vector<ShaftQuery> seq;
    for (double x = 0.85; x <= 1.15; x += step) {
      const Vec3 p = side * x;
      const Vec3 a = p - d * 6.0, e = p + d * 6.0;
      seq.push_back(kind == Kind::p2p   ? p2p(a, e)
                    : kind == Kind::p2c ? p2c(a, e, 0.1)
                                        : c2c(a, 0.05, e, 0.1));
    }
    EXPECT_LE(max_step(b, seq), bound) << pcso::eval::kind_name(kind);
    // Well inside the silhouette the ray is blocked, well outside it is free.
    EXPECT_LT(ask(b, p2p(side * 0.5 - d * 6.0, side * 0.5 + d * 6.0)).visibility, 0.05f);
    EXPECT_GT(ask(b, p2p(side * 1.3 - d * 6.0, side * 1.3 + d * 6.0)).visibility, 0.95f);
  }
}

TEST(Stability, RotatingAGrazingShaftChangesTheAnswerByABoundedAmount) {
  // A direction that turns changes the candidate planes: a plane enters the weighted sum at
  // the threshold with weight tau / (S + tau) <= 1/2 (S >= tau: at least one candidate is
  // already there), or the fallback's three planes give way to the candidates. So a small turn
  // can move the answer by at most about 2/3, never more; this is the known discontinuity of
  // the plane weighting, which is why the answer is checked against that bound and not 0.
  const Baked b(boxes(), 16, 64);
  std::vector<ShaftQuery> seq;
  for (double theta = 0; theta <= 90.0; theta += 0.05) {
    const Vec3 d = direction(theta * kDeg, 0.7);
    const Vec3 p{0.2, 0.1, 0.0};
    seq.push_back(p2c(p - d * 8.0, p + d * 8.0, 0.3));
  }
  EXPECT_LE(max_step(b, seq), 0.67);
}

TEST(Stability, ShaftsEndingInsideOrOnTheBoxAreFlaggedAndBounded) {
  const Baked b(boxes(), 16, 64);
  const imp_asset_info info = b.info();
  const Vec3 lo{info.bbox_min[0], info.bbox_min[1], info.bbox_min[2]};
  const Vec3 hi{info.bbox_max[0], info.bbox_max[1], info.bbox_max[2]};
  const Vec3 far{3, 2, 5};
  // Ends inside the mesh, on its faces (which are the box's on five sides), at its corners,
  // and both ends inside.
  std::vector<Vec3> ends = {{0, 0, 0}, {0.7, 0.7, 0}, {-1.5, -0.4, 0.1}, hi};
  // And two ends in the box but off the mesh, on the face x = lo.x, which only the thin bar
  // reaches: the box's corner and the face's point (lo.x, 0.05, 0).
  const std::vector<Vec3> off_mesh = {lo, {lo.x, 0.05, 0.0}};
  for (int axis = 0; axis < 3; ++axis) {
    for (int s = 0; s < 2; ++s) {
      Vec3 p{0.1, 0.05, 0.0};
      double* c = axis == 0 ? &p.x : axis == 1 ? &p.y : &p.z;
      *c = axis == 0 ? (s ? hi.x : lo.x) : axis == 1 ? (s ? hi.y : lo.y) : (s ? hi.z : lo.z);
      if (!(axis == 0 && s == 0)) ends.push_back(p);
    }
  }
  for (const Vec3& e : ends) {
    for (const ShaftQuery& q :
         {p2p(e, far), p2c(e, far, 0.5), c2c(e, 0.05, far, 0.5), p2p(e, Vec3{0.3, 0.2, 0.1})}) {
      const Answer a = ask(b, q);
      EXPECT_TRUE(a.flags & IMP_FLAG_ENDPOINT_INSIDE)
          << "end (" << e.x << ", " << e.y << ", " << e.z << ") flags " << a.flags;
    }
  }
  // Off the mesh the cross-sections answer as for an end outside the box (the mesh is on
  // the far side of a plane through the end), unless the other end is in the mesh.
  for (const Vec3& e : off_mesh) {
    for (const ShaftQuery& q : {p2p(e, far), p2c(e, far, 0.5), c2c(e, 0.05, far, 0.5)}) {
      const Answer a = ask(b, q);
      EXPECT_FALSE(a.flags & IMP_FLAG_UNRELIABLE_MASK)
          << "end (" << e.x << ", " << e.y << ", " << e.z << ") flags " << a.flags;
      EXPECT_GE(a.visibility, 0.0f);
      EXPECT_LE(a.visibility, 1.0f);
    }
    EXPECT_TRUE(ask(b, p2p(e, Vec3{0.3, 0.2, 0.1})).flags & IMP_FLAG_ENDPOINT_INSIDE);
  }
  // An end moving out through a face: the answer stays bounded and moves by a bounded amount
  // per step (the flag drops once the end leaves the grown box).
  std::vector<ShaftQuery> seq;
  for (double z = 0.0; z <= 1.5; z += 0.005) seq.push_back(p2c({0.2, 0.1, z}, far, 0.4));
  EXPECT_LE(max_step(b, seq), 0.2);
  EXPECT_FALSE(ask(b, p2c({0.2, 0.1, 1.5}, far, 0.4)).flags & IMP_FLAG_ENDPOINT_INSIDE);
}

TEST(Stability, VeryWideConesUpTo60DegreesTendToTheAreaLimit) {
  const Baked b(pcso::test::uv_sphere(1.0), 16, 64);
  const Vec3 d = normalize(Vec3{0.2, -0.3, 1.0});
  const Vec3 a = d * -4.0, e = d * 4.0;  // D = 8, the sphere in the middle
  float previous = 0;
  for (double half_angle = 10; half_angle <= 60.0; half_angle += 2.5) {
    const double rb = 8.0 * std::tan(half_angle * kDeg);
    const Answer cone = ask(b, p2c(a, e, rb));
    const Answer frustum = ask(b, c2c(a, 0.3 * rb, e, 0.7 * rb));
    EXPECT_TRUE(std::isfinite(frustum.visibility));
    // Once the footprint at the sphere (4 tan) is wider than the top level, the flag says so.
    if (4.0 * std::tan(half_angle * kDeg) > 2.0 * 1.05) {
      EXPECT_TRUE(cone.flags & IMP_FLAG_WIDER_THAN_PYRAMID) << half_angle;
    }
    // Ever wider cones see ever less of the sphere (up to lookup rounding).
    EXPECT_GE(cone.visibility, previous - 0.02f) << half_angle;
    previous = cone.visibility;
  }
  // At 60 degrees the cross-section at the sphere has radius w = 4 tan 60 = 6.9: occlusion
  // tends to the area ratio pi / (pi w^2) = 0.021.
  const double w = 4.0 * std::tan(60 * kDeg);
  EXPECT_NEAR(ask(b, p2c(a, e, 8.0 * std::tan(60 * kDeg))).visibility, 1.0 - 1.0 / (w * w), 0.03);
}

TEST(Stability, VeryShortShaftsAreFlaggedAndBounded) {
  const Baked b(boxes(), 16, 64);
  const double diagonal = b.info().bbox_max[0] - b.info().bbox_min[0];  // a lower bound
  for (double length : {1e-4, 1e-3, 1e-2, 0.1, 0.5}) {
    ASSERT_LT(length, diagonal);
    for (const Vec3& p : {Vec3{0.0, 0.0, 0.3}, Vec3{0.0, 0.0, 0.0}, Vec3{0.75, 0.75, 0.3}}) {
      const Vec3 d = normalize(Vec3{0.1, 0.2, 1.0});
      for (const ShaftQuery& q : {p2p(p, p + d * length), p2c(p, p + d * length, 0.2 * length),
                                  c2c(p, 0.1 * length, p + d * length, 0.2 * length)}) {
        const Answer a = ask(b, q);
        if (!(a.flags & IMP_FLAG_CULLED)) {
          EXPECT_TRUE(a.flags & IMP_FLAG_SHORT_SHAFT) << length;
        }
      }
    }
    // Short and far from the box: culled, exactly visible.
    const Answer away = ask(b, p2p({10, 10, 10}, Vec3{10, 10, 10} + Vec3{0, 0, length}));
    EXPECT_TRUE(away.flags & IMP_FLAG_CULLED);
  }
}

TEST(Stability, MeshesAtScales1em3And1e3GiveTheSameAnswersAsScale1) {
  const pcso::Mesh base = boxes();
  const Baked one(base, 16, 64);
  std::vector<ShaftQuery> queries;
  pcso::eval::Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    const Vec3 d = pcso::eval::uniform_on_sphere(rng);
    const Vec3 p{rng.uniform(-1, 1), rng.uniform(-0.5, 1), rng.uniform(-0.25, 0.25)};
    const double half = rng.uniform(2, 5);
    const Kind kind = static_cast<Kind>(i % 3);
    queries.push_back({kind, p - d * half, kind == Kind::c2c ? 0.1 : 0.0, p + d * half,
                       kind == Kind::p2p ? 0.0 : 0.3});
  }
  for (double scale : {1e-3, 1e3}) {
    const Baked other(scaled(base, scale), 16, 64);
    for (const ShaftQuery& q : queries) {
      ShaftQuery s = q;
      s.a = q.a * scale;
      s.b = q.b * scale;
      s.ra = q.ra * scale;
      s.rb = q.rb * scale;
      const Answer x = ask(one, q), y = ask(other, s);
      EXPECT_NEAR(x.visibility, y.visibility, 2e-3) << "scale " << scale;
      EXPECT_EQ(x.flags, y.flags) << "scale " << scale;
    }
  }
}

TEST(Stability, SingleQuadIsExactFaceOnAndBoundedEdgeOn) {
  const Baked b(quad(), 16, 64);
  const GroundTruth gt(quad(), 1);
  // Face-on (the quad's normal is a plane normal of every layout: the pole), rays and
  // narrow cones are exact away from the edge.
  EXPECT_LT(ask(b, p2p({0.2, 0.3, -5}, {0.2, 0.3, 5})).visibility, 0.01f);
  EXPECT_GT(ask(b, p2p({1.3, 0.3, -5}, {1.3, 0.3, 5})).visibility, 0.99f);
  // Edge-on and nearly edge-on: the quad has (almost) no projected area; the answer stays
  // bounded and continuous as the direction tilts out of the quad's plane.
  std::vector<ShaftQuery> seq;
  for (double tilt = 0; tilt <= 20.0; tilt += 0.1) {
    const Vec3 d{std::cos(tilt * kDeg), 0, std::sin(tilt * kDeg)};
    seq.push_back(p2c(d * -5.0 + Vec3{0, 0.1, 0}, d * 5.0 + Vec3{0, 0.1, 0}, 0.2));
  }
  EXPECT_LE(max_step(b, seq), 0.67);
  // Known weak spot, recorded rather than asserted: every candidate plane for an edge-on
  // direction is tilted off the quad's plane, where the quad projects to a strip around the
  // centre line, so the impostor reports the edge-on shaft as (almost) fully blocked while
  // Embree sees it free. The tests assert only what must hold; docs/results.md reports this.
  const Answer edge_on = ask(b, seq.front());
  RecordProperty("edge_on_visibility", std::to_string(edge_on.visibility));
  RecordProperty("edge_on_reference", std::to_string(gt.reference(seq.front(), 1024, 1).value));
  // A narrow cone at 30 degrees off the normal against the exact answer.
  const Vec3 d = direction(30 * kDeg, 0.4);
  const ShaftQuery q = p2c(d * -6.0, d * 6.0, 0.3);
  EXPECT_NEAR(ask(b, q).visibility, gt.reference(q, 4096, 1).value, 0.15);
}

TEST(Stability, LongThinCylinderConvergesWithResolution) {
  // Radius 0.01 over a length of 2: at 32 texels along the long side the cylinder is a third
  // of a texel wide, at 512 texels five texels. Along a plane's own normal (threshold 0.999:
  // that plane alone) a ray through the axis must become blocked as the resolution grows.
  // With the default threshold the candidates are tilted by up to 32 degrees and their
  // parallax (depth off the plane times the tilt) exceeds the radius: the ray can miss the
  // cylinder in every candidate, the known weak spot of thin parts, which is only recorded.
  const pcso::Mesh m = cylinder(2.0, 0.01);
  imp_query_config single = imp_query_config_default();
  single.similarity_threshold = 0.999f;
  float previous = 1;
  for (uint32_t res : {32u, 64u, 128u, 256u, 512u}) {
    const Baked b(m, 16, res);
    imp_plane_info pi;
    ASSERT_EQ(imp_asset_get_plane(b.get(), 5, &pi), IMP_OK);
    const Vec3 n{pi.normal[0], pi.normal[1], pi.normal[2]};
    const Vec3 p{0.3, 0, 0};
    const ShaftQuery axis_ray = p2p(p - n * 5.0, p + n * 5.0);
    const float v = ask(b, axis_ray, &single).visibility;
    EXPECT_LE(v, previous + 0.02f) << res;
    previous = v;
    RecordProperty("default_threshold_visibility_at_" + std::to_string(res),
                   std::to_string(ask(b, p2p({0.3, 0, -5}, {0.3, 0, 5})).visibility));
    // A cone much wider than the cylinder: occlusion near the share of the footprint the
    // cylinder covers, 2 r * chord / (pi w^2), small, whatever the texels.
    EXPECT_GT(ask(b, p2c(p - n * 5.0, p + n * 5.0, 0.5)).visibility, 0.9f) << res;
  }
  EXPECT_LT(previous, 0.05f);
}

TEST(Stability, DirectionsWithNoCandidatePlaneAreFlagged) {
  const Baked b(boxes(), 8, 64);
  const imp_asset_info info = b.info();
  ASSERT_LT(info.covering_similarity, 0.85f) << "8 planes should leave gaps at 0.85";
  std::vector<Vec3> normals;
  for (uint32_t p = 0; p < info.plane_count; ++p) {
    imp_plane_info pi;
    ASSERT_EQ(imp_asset_get_plane(b.get(), p, &pi), IMP_OK);
    normals.push_back({pi.normal[0], pi.normal[1], pi.normal[2]});
  }
  imp_query_config unoccluded = imp_query_config_default();
  unoccluded.fallback = IMP_FALLBACK_UNOCCLUDED;
  int gaps = 0;
  pcso::eval::Rng rng(3);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 d = pcso::eval::uniform_on_sphere(rng);
    double best = 0;
    for (const Vec3& n : normals) best = std::max(best, std::fabs(dot(d, n)));
    const ShaftQuery q = p2c(d * -6.0, d * 6.0, 0.3);
    const Answer a = ask(b, q);
    if (best < 0.85 - 1e-4) {
      ++gaps;
      EXPECT_TRUE(a.flags & IMP_FLAG_NO_CANDIDATE);
      EXPECT_EQ(ask(b, q, &unoccluded).visibility, 1.0f);
    } else if (best > 0.85 + 1e-4) {
      EXPECT_FALSE(a.flags & IMP_FLAG_NO_CANDIDATE);
    }
  }
  EXPECT_GT(gaps, 0);
}

TEST(Stability, FarNarrowShaftsConvergeToTheExactAnswerAsResolutionGrows) {
  // Along a plane's own normal (threshold 0.999: that plane alone), far and narrow, the
  // cross-section is the exact silhouette up to its texels: the error against Embree must
  // shrink as the resolution grows.
  const pcso::Mesh m = boxes();
  const GroundTruth gt(m, 1);
  imp_query_config single = imp_query_config_default();
  single.similarity_threshold = 0.999f;
  std::vector<double> rmse;
  for (uint32_t res : {16u, 32u, 64u, 128u, 256u}) {
    const Baked b(m, 16, res);
    imp_plane_info pi;
    ASSERT_EQ(imp_asset_get_plane(b.get(), 5, &pi), IMP_OK);
    const Vec3 n{pi.normal[0], pi.normal[1], pi.normal[2]};
    const Vec3 u{pi.axis_u[0], pi.axis_u[1], pi.axis_u[2]};
    const Vec3 v{pi.axis_v[0], pi.axis_v[1], pi.axis_v[2]};
    double sq = 0;
    int count = 0;
    pcso::eval::Rng rng(11);
    for (int i = 0; i < 60; ++i) {
      const Vec3 p = u * rng.uniform(-1.7, 1.2) + v * rng.uniform(-1.2, 1.2);
      const Kind kind = i % 2 ? Kind::c2c : Kind::p2c;
      // Half-angle 0.1 degrees at D = 60: the rays are parallel to 2e-3.
      const ShaftQuery q = kind == Kind::p2c ? p2c(p - n * 30.0, p + n * 30.0, 0.1)
                                             : c2c(p - n * 30.0, 0.05, p + n * 30.0, 0.05);
      const Answer a = ask(b, q, &single);
      ASSERT_FALSE(a.flags & IMP_FLAG_NO_CANDIDATE);
      const double e = a.visibility - gt.reference(q, 1024, uint64_t(i)).value;
      sq += e * e;
      ++count;
    }
    rmse.push_back(std::sqrt(sq / count));
  }
  for (size_t i = 1; i < rmse.size(); ++i) {
    EXPECT_LE(rmse[i], rmse[i - 1] + 0.01) << "resolution step " << i;
  }
  EXPECT_LT(rmse.back(), 0.03);
  EXPECT_LT(rmse.back(), 0.5 * rmse.front());
}

TEST(Stability, TestdataMeshesStayBoundedInEveryRegime) {
  PCSO_REQUIRE_TESTDATA();
  const LoadedMesh mesh = pcso::load_mesh(pcso::test::testdata("meshes/suzanne.ply").string());
  pcso::BakeSettings s;
  s.resolution = 64;
  s.supersample = 4;
  s.threads = 1;
  const std::vector<uint8_t> bytes = pcso::bake_impostor(mesh, s);
  imp_asset* asset = nullptr;
  ASSERT_EQ(imp_asset_open_memory(bytes.data(), bytes.size(), nullptr, &asset, nullptr, 0), IMP_OK);
  const GroundTruth gt(mesh.mesh, 1);
  pcso::eval::QuerySetOptions o;
  o.per_group = 20;
  const std::vector<pcso::eval::Query> queries = pcso::eval::generate_queries(mesh.mesh, gt, o);
  for (const pcso::eval::Query& q : queries) {
    imp_shaft shaft;
    ASSERT_EQ(pcso::eval::make_shaft(q.shaft, &shaft), IMP_OK);
    float v = -1;
    uint32_t flags = 0;
    ASSERT_EQ(imp_asset_query(asset, nullptr, &shaft, &v, &flags), IMP_OK);
    EXPECT_TRUE(std::isfinite(v) && v >= 0 && v <= 1);
    if (q.regime == pcso::eval::Regime::contact) {
      EXPECT_TRUE(flags & IMP_FLAG_ENDPOINT_INSIDE);
    }
  }
  imp_asset_close(asset);
}

}  // namespace
