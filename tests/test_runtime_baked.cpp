// libimpostor against impostors baked by the real baker (tools/baker): analytic cases (a
// square seen face-on) and instancing (an instance under rotation and uniform
// scale answers like a bake of the transformed mesh).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "bake.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"

namespace {

using Mat34 = std::array<float, 12>;  // row-major object -> world

pcso::LoadedMesh make_mesh(const std::vector<pcso::Vec3>& positions,
                           const std::vector<std::array<uint32_t, 3>>& triangles) {
  pcso::LoadedMesh m;
  m.mesh.positions = positions;
  m.mesh.triangles = triangles;
  m.stats.triangles_read = triangles.size();
  m.source_name = "generated";
  return m;
}

// The square [-h, h]^2 in the plane z = 0.
pcso::LoadedMesh square(double h) {
  return make_mesh({{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}}, {{0, 1, 2}, {0, 2, 3}});
}

// An asymmetric closed shape: a 2 x 1 x 0.5 box with a 0.5 cube on one corner, so that no
// rotation maps it onto itself.
pcso::LoadedMesh boxes() {
  std::vector<pcso::Vec3> p;
  std::vector<std::array<uint32_t, 3>> t;
  auto add_box = [&](pcso::Vec3 lo, pcso::Vec3 hi) {
    const uint32_t base = uint32_t(p.size());
    for (int i = 0; i < 8; ++i) {
      p.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    }
    const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      t.push_back({base + f[0], base + f[1], base + f[2]});
      t.push_back({base + f[0], base + f[2], base + f[3]});
    }
  };
  add_box({-1, -0.5, -0.25}, {1, 0.5, 0.25});
  add_box({0.5, 0.5, -0.25}, {1, 1, 0.25});
  return make_mesh(p, t);
}

pcso::LoadedMesh transformed(pcso::LoadedMesh m, const Mat34& x) {
  for (pcso::Vec3& v : m.mesh.positions) {
    const pcso::Vec3 o = v;
    v = {x[0] * o.x + x[1] * o.y + x[2] * o.z + x[3], x[4] * o.x + x[5] * o.y + x[6] * o.z + x[7],
         x[8] * o.x + x[9] * o.y + x[10] * o.z + x[11]};
  }
  return m;
}

// Uniform scale s times the rotation by `angle` about the unit `axis`, then a translation.
Mat34 similarity(double s, pcso::Vec3 axis, double angle, pcso::Vec3 t) {
  axis = pcso::normalize(axis);
  const double c = std::cos(angle), sn = std::sin(angle), C = 1 - c;
  const double x = axis.x, y = axis.y, z = axis.z;
  const double r[3][3] = {{c + x * x * C, x * y * C - z * sn, x * z * C + y * sn},
                          {y * x * C + z * sn, c + y * y * C, y * z * C - x * sn},
                          {z * x * C - y * sn, z * y * C + x * sn, c + z * z * C}};
  const double tt[3] = {t.x, t.y, t.z};
  Mat34 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[size_t(4 * i + j)] = float(s * r[i][j]);
    m[size_t(4 * i + 3)] = float(tt[i]);
  }
  return m;
}

struct Baked {
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
};

Baked bake(const pcso::LoadedMesh& mesh, uint32_t planes, uint32_t resolution, bool depth = true) {
  pcso::BakeSettings settings;
  settings.planes = planes;
  settings.resolution = resolution;
  settings.depth = depth;
  Baked b;
  b.bytes = pcso::bake_impostor(mesh, settings);
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;  // the baker's output must pass `pcso verify`
  b.asset = impostor::Asset::open_memory(b.bytes.data(), b.bytes.size(), options);
  return b;
}

// A one-node asset's contact margin: 1e-3 of its diagonal, or its largest level-0 texel.
double contact_margin(const impostor::Asset& asset, double diagonal) {
  double margin = 1e-3 * diagonal;
  for (uint32_t p = 0; p < asset.info().plane_count; ++p) {
    imp_level_info level{};
    EXPECT_EQ(imp_asset_get_level(asset.get(), p, 0, &level), IMP_OK);
    margin = std::max(margin, double(level.texel_size));
  }
  return margin;
}

TEST(RuntimeBaked, SquareFaceOnIsOccludedInTheMiddleAndNotOutside) {
  const Baked b = bake(square(1.0), 16, 64);
  // A ray and narrow cones through the middle, from either side.
  EXPECT_LT(b.asset.query(impostor::Shaft::point_to_point({0, 0, -10}, {0, 0, 10})).value, 0.01f);
  EXPECT_LT(
      b.asset.query(impostor::Shaft::point_to_point({0.3f, -0.4f, 5}, {0.3f, -0.4f, -5})).value,
      0.01f);
  const impostor::Visibility cone =
      b.asset.query(impostor::Shaft::point_to_sphere({0, 0, -10}, {0, 0, 10}, 0.2f));
  EXPECT_LT(cone.value, 0.02f);
  EXPECT_TRUE(cone.reliable()) << cone.flags;
  EXPECT_LT(
      b.asset.query(impostor::Shaft::sphere_to_sphere({0, 0, -10}, 0.1f, {0, 0, 10}, 0.2f)).value,
      0.02f);
  // Well outside: culled, exactly visible.
  const impostor::Visibility out =
      b.asset.query(impostor::Shaft::point_to_point({3, 3, -10}, {3, 3, 10}));
  EXPECT_EQ(out.value, 1.0f);
  EXPECT_EQ(out.flags, IMP_FLAG_CULLED);
  // Beside the square but inside the box grown by the cone (radius 0.4 at the square, the box
  // grown by 0.8 to x = 1.8): examined, and still unoccluded.
  const impostor::Visibility beside =
      b.asset.query(impostor::Shaft::point_to_sphere({1.6f, 0, -10}, {1.6f, 0, 10}, 0.8f));
  EXPECT_EQ(beside.flags & IMP_FLAG_CULLED, 0u);
  EXPECT_GT(beside.value, 0.98f);
  // Edge-on, the square blocks nothing of a cone that passes over its middle.
  EXPECT_GT(
      b.asset.query(impostor::Shaft::point_to_sphere({-10, 0, 0.5f}, {10, 0, 0.5f}, 0.05f)).value,
      0.98f);
  // A cone as wide as the square, centred on it: partly blocked, neither 0 nor 1.
  const float wide =
      b.asset.query(impostor::Shaft::point_to_sphere({0, 0, -10}, {0, 0, 10}, 4.0f)).value;
  EXPECT_GT(wide, 0.05f);
  EXPECT_LT(wide, 0.95f);
}

TEST(RuntimeBaked, BakedAssetPassesVerification) {
  const Baked b = bake(boxes(), 16, 32);
  EXPECT_NO_THROW(b.asset.verify_payloads());
  const imp_asset_info info = b.asset.info();
  EXPECT_EQ(info.plane_count, 16u);
  EXPECT_GE(info.level_count, 2u);
  EXPECT_EQ(info.triangle_count, 24u);
  EXPECT_GT(info.covering_similarity, 0.5f);
}

// Far-field cones and frusta around a world-space centre.
std::vector<imp_shaft> far_field_queries(pcso::Vec3 center, double distance, int count,
                                         uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<float> radius(0.05f, 0.6f), offset(-0.8f, 0.8f);
  std::vector<imp_shaft> shafts;
  while (int(shafts.size()) < count) {
    pcso::Vec3 d{gauss(rng), gauss(rng), gauss(rng)};
    if (pcso::length(d) < 1e-3) continue;
    d = pcso::normalize(d);
    const pcso::Vec3 jitter{offset(rng), offset(rng), offset(rng)};
    const pcso::Vec3 a = center + jitter - d * distance, b = center + jitter + d * distance;
    const std::array<float, 3> fa = {float(a.x), float(a.y), float(a.z)};
    const std::array<float, 3> fb = {float(b.x), float(b.y), float(b.z)};
    const float ra = shafts.size() % 2 ? radius(rng) : 0.0f;
    shafts.push_back(impostor::Shaft::sphere_to_sphere(fa, ra, fb, radius(rng)));
  }
  return shafts;
}

struct Agreement {
  double rmse = 0, max_abs = 0;
};

Agreement compare(const impostor::Scene& scene, const impostor::Asset& reference,
                  const std::vector<imp_shaft>& shafts) {
  std::vector<float> got(shafts.size()), expected(shafts.size());
  scene.query_batch(shafts, got.data());
  reference.query_batch(shafts, expected.data());
  Agreement a;
  for (size_t i = 0; i < shafts.size(); ++i) {
    const double e = double(got[i]) - expected[i];
    a.rmse += e * e;
    a.max_abs = std::max(a.max_abs, std::fabs(e));
  }
  a.rmse = std::sqrt(a.rmse / double(shafts.size()));
  return a;
}

TEST(RuntimeBaked, InstanceUnderUniformScaleAndTranslationMatchesABakeOfTheMovedMesh) {
  // Scale and translation keep the plane directions: the two impostors are the same up to
  // rounding, so the answers agree to about one UNORM8 step.
  const pcso::LoadedMesh mesh = boxes();
  const Mat34 xform = similarity(1.5, {0, 0, 1}, 0.0, {2, -1, 0.5});
  const Baked object = bake(mesh, 16, 64);
  const Baked moved = bake(transformed(mesh, xform), 16, 64);
  impostor::Scene scene;
  scene.add(object.asset, xform);
  scene.commit();
  const Agreement a = compare(scene, moved.asset, far_field_queries({2, -1, 0.5}, 8.0, 4000, 1));
  EXPECT_LT(a.max_abs, 0.02) << "rmse " << a.rmse;
}

TEST(RuntimeBaked, InstanceUnderQuarterTurnAndUniformScaleMatchesABakeOfTheMovedMesh) {
  // A quarter turn about z maps the baker's plane set (a concentric map of a square grid
  // around z) onto itself: both impostors see the mesh along the same directions, and differ
  // only by the resampling of their texel grids. Stated tolerance: RMSE < 0.01, worst < 0.25.
  // With the depth channel the resampling moves each read a little, and a read near a
  // silhouette edge changes more: measured RMSE 0.045; stated bound 0.06.
  const pcso::LoadedMesh mesh = boxes();
  const Mat34 xform = similarity(1.7, {0, 0, 1}, 3.14159265358979 / 2, {-3, 1, 2});
  for (const bool depth : {false, true}) {
    const Baked object = bake(mesh, 16, 64, depth);
    const Baked moved = bake(transformed(mesh, xform), 16, 64, depth);
    impostor::Scene scene;
    scene.add(object.asset, xform);
    scene.commit();
    const Agreement a = compare(scene, moved.asset, far_field_queries({-3, 1, 2}, 12.0, 4000, 3));
    std::printf("quarter turn + scale 1.7, 4000 shafts, depth %d: RMSE %.4f, worst %.4f\n",
                int(depth), a.rmse, a.max_abs);
    EXPECT_LT(a.rmse, depth ? 0.06 : 0.01);
    if (!depth) {
      EXPECT_LT(a.max_abs, 0.25);
    }
  }
}

// Exact visibility of a shaft by Monte Carlo rays against the triangles (the definition of
// p2c/c2c in docs/results.md, "How we measure": mean over end points uniform in the balls).
bool segment_blocked(const pcso::Mesh& mesh, pcso::Vec3 a, pcso::Vec3 b) {
  const pcso::Vec3 d = b - a;
  for (const auto& tri : mesh.triangles) {
    const pcso::Vec3 p0 = mesh.positions[tri[0]], e1 = mesh.positions[tri[1]] - p0,
                     e2 = mesh.positions[tri[2]] - p0;
    const pcso::Vec3 h = pcso::cross(d, e2);
    const double det = pcso::dot(e1, h);
    if (std::fabs(det) < 1e-14) continue;
    const double inv = 1.0 / det;
    const pcso::Vec3 s0 = a - p0;
    const double u = pcso::dot(s0, h) * inv;
    if (u < 0 || u > 1) continue;
    const pcso::Vec3 q = pcso::cross(s0, e1);
    const double v = pcso::dot(d, q) * inv;
    if (v < 0 || u + v > 1) continue;
    const double t = pcso::dot(e2, q) * inv;
    if (t > 0 && t < 1) return true;
  }
  return false;
}

pcso::Vec3 in_ball(std::mt19937& rng, pcso::Vec3 c, double r) {
  std::uniform_real_distribution<double> u(-1, 1);
  for (;;) {
    const pcso::Vec3 p{u(rng), u(rng), u(rng)};
    if (pcso::dot(p, p) <= 1) return c + p * r;
  }
}

struct Ball {
  pcso::Vec3 center;
  double radius;
};

TEST(RuntimeBaked, InstanceUnderRotationAndUniformScaleMatchesABakeOfTheMovedMesh) {
  // A rotation moves the plane set relative to the mesh, so the two impostors sample other
  // directions and agree only to the method's angular error, not to rounding. So the stated
  // tolerance is against the truth: over far-field p2c/c2c shafts (64 planes), the instance's
  // RMSE against Monte Carlo ground truth is within 0.03 of the fresh bake's, and the two
  // differ by less than 0.15 RMSE. (Measured with the default query: 0.117 and 0.091 against
  // the truth, 0.110 between them; the automatic threshold averages fewer planes than 0.85
  // did (0.121 / 0.099 / 0.062), so each is closer to the truth and they differ more.)
  const pcso::LoadedMesh mesh = boxes();
  const Mat34 xform = similarity(1.7, {1, 2, 3}, 0.7, {-3, 1, 2});
  const pcso::LoadedMesh moved_mesh = transformed(mesh, xform);
  const Baked object = bake(mesh, 64, 64);
  const Baked moved = bake(moved_mesh, 64, 64);
  impostor::Scene scene;
  scene.add(object.asset, xform);
  scene.commit();

  std::mt19937 rng(2);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> radius(0.1, 1.0), offset(-0.8, 0.8);
  const int count = 1500, rays = 256;
  double se_instance = 0, se_bake = 0, se_between = 0;
  for (int i = 0; i < count; ++i) {
    pcso::Vec3 d{gauss(rng), gauss(rng), gauss(rng)};
    d = pcso::normalize(d);
    const pcso::Vec3 center =
        pcso::Vec3{-3, 1, 2} + pcso::Vec3{offset(rng), offset(rng), offset(rng)};
    const Ball A{center - d * 10.0, i % 2 ? radius(rng) : 0.0}, B{center + d * 10.0, radius(rng)};
    int visible = 0;
    for (int k = 0; k < rays; ++k) {
      visible += !segment_blocked(moved_mesh.mesh, in_ball(rng, A.center, A.radius),
                                  in_ball(rng, B.center, B.radius));
    }
    const double truth = double(visible) / rays;
    const imp_shaft s = impostor::Shaft::sphere_to_sphere(
        {float(A.center.x), float(A.center.y), float(A.center.z)}, float(A.radius),
        {float(B.center.x), float(B.center.y), float(B.center.z)}, float(B.radius));
    const double v_instance = scene.query(s).value, v_bake = moved.asset.query(s).value;
    se_instance += (v_instance - truth) * (v_instance - truth);
    se_bake += (v_bake - truth) * (v_bake - truth);
    se_between += (v_instance - v_bake) * (v_instance - v_bake);
  }
  const double rmse_instance = std::sqrt(se_instance / count);
  const double rmse_bake = std::sqrt(se_bake / count);
  const double rmse_between = std::sqrt(se_between / count);
  std::printf(
      "rotation + scale 1.7, %d shafts: RMSE vs truth %.4f (instance) %.4f (bake of the "
      "moved mesh); between them %.4f\n",
      count, rmse_instance, rmse_bake, rmse_between);
  EXPECT_LT(rmse_instance, rmse_bake + 0.03);
  EXPECT_LT(rmse_between, 0.15);
}

// The batch entry points run their own loops (a software pipeline for shafts that are not
// rays, chosen by the first shaft of the batch) and must answer every shaft exactly as a
// single query does, for every encoding, every kind, and batches that mix kinds.
TEST(RuntimeBaked, BatchesAnswerExactlyLikeSingleQueriesForEveryEncodingAndKind) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), radius(0.0f, 0.6f);
  std::vector<imp_shaft> by_kind[3];  // p2p, p2c, c2c through and around the boxes
  for (int i = 0; i < 600; ++i) {
    const std::array<float, 3> a = {4 * unit(rng), 4 * unit(rng), 4 * unit(rng)};
    const std::array<float, 3> b = {-a[0] + unit(rng), -a[1] + unit(rng), -a[2] + unit(rng)};
    by_kind[0].push_back(impostor::Shaft::point_to_point(a, b));
    by_kind[1].push_back(impostor::Shaft::point_to_sphere(a, b, radius(rng)));
    by_kind[2].push_back(impostor::Shaft::sphere_to_sphere(a, radius(rng), b, radius(rng)));
  }
  std::vector<imp_shaft> mixed;  // starts with a cone: the pipeline, with rays inside
  for (size_t i = 0; i < by_kind[0].size(); ++i) mixed.push_back(by_kind[(i + 1) % 3][i]);
  std::vector<imp_shaft> mixed_ray_first = mixed;  // starts with a ray: the direct loop
  mixed_ray_first.insert(mixed_ray_first.begin(), by_kind[0][0]);

  for (uint32_t encoding :
       {PCSO_ENCODING_UNORM8, PCSO_ENCODING_UNORM16, PCSO_ENCODING_HALF, PCSO_ENCODING_FLOAT}) {
    pcso::BakeSettings settings;
    settings.planes = 16;
    settings.resolution = 48;
    settings.encoding = encoding;
    const std::vector<uint8_t> bytes = pcso::bake_impostor(boxes(), settings);
    const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
    impostor::Scene scene;
    scene.add(asset, similarity(1.3, {0, 0, 1}, 0.4, {0.5, 0, 0}));
    scene.add(asset, impostor::Scene::identity());
    scene.commit();
    for (const std::vector<imp_shaft>* set :
         {&by_kind[0], &by_kind[1], &by_kind[2], &mixed, &mixed_ray_first}) {
      std::vector<float> values(set->size()), scene_values(set->size());
      std::vector<uint32_t> flags(set->size()), scene_flags(set->size());
      asset.query_batch(*set, values.data(), flags.data());
      scene.query_batch(*set, scene_values.data(), scene_flags.data());
      int met = 0;
      for (size_t i = 0; i < set->size(); ++i) {
        const impostor::Visibility one = asset.query((*set)[i]);
        ASSERT_EQ(values[i], one.value) << "encoding " << encoding << ", shaft " << i;
        ASSERT_EQ(flags[i], one.flags) << "encoding " << encoding << ", shaft " << i;
        const impostor::Visibility in_scene = scene.query((*set)[i]);
        ASSERT_EQ(scene_values[i], in_scene.value) << "encoding " << encoding << ", " << i;
        ASSERT_EQ(scene_flags[i], in_scene.flags) << "encoding " << encoding << ", " << i;
        met += (one.flags & IMP_FLAG_CULLED) == 0 && one.value < 1.0f;
      }
      EXPECT_GT(met, 50) << "the set should reach the occluding path";
    }
  }
}

// The automatic threshold looks its candidates up in a table of the planes near each
// direction (built at open for plane sets larger than one chunk) instead of scanning every
// plane; an explicit threshold always scans. The two must give the same bits for every
// shaft: the table's lists are conservative supersets, tested in plane order. The shafts
// aim at what a wrong table would miss: directions on the threshold cone of a plane (the
// plane that barely qualifies), near plane normals, on and beside the cube-map cell borders
// of every table side the library may choose, along axes and diagonals, and random ones;
// as rays, cones, frusta and general shafts, through the single, batch and scene entry
// points and with every option the candidate step depends on.
TEST(RuntimeBaked, AutomaticThresholdAnswersExactlyLikeTheFullScanForLargePlaneSets) {
  struct Setup {
    uint32_t planes, resolution;
  };
  for (const Setup setup : {Setup{33, 24}, Setup{64, 32}, Setup{144, 64}, Setup{256, 24}}) {
    const Baked b = bake(boxes(), setup.planes, setup.resolution);
    const impostor::Asset& asset = b.asset;
    const float T = asset.similarity_threshold();
    const uint32_t P = asset.info().plane_count;
    ASSERT_EQ(P, setup.planes);
    std::vector<imp_plane_info> planes(P);
    for (uint32_t j = 0; j < P; ++j) {
      ASSERT_EQ(imp_asset_get_plane(asset.get(), j, &planes[j]), IMP_OK);
    }

    std::mt19937 rng(11 + setup.planes);
    std::uniform_real_distribution<double> unit(-1.0, 1.0), angle(0.0, 6.283185307179586);
    std::normal_distribution<double> gauss;
    auto normalized = [](pcso::Vec3 v) { return pcso::normalize(v); };
    auto from_plane = [&](const imp_plane_info& p, double theta, double phi) {
      const pcso::Vec3 n{p.normal[0], p.normal[1], p.normal[2]};
      const pcso::Vec3 u{p.axis_u[0], p.axis_u[1], p.axis_u[2]};
      const pcso::Vec3 v{p.axis_v[0], p.axis_v[1], p.axis_v[2]};
      return normalized(n * std::cos(theta) +
                        (u * std::cos(phi) + v * std::sin(phi)) * std::sin(theta));
    };
    std::vector<pcso::Vec3> dirs;
    const double cone = std::acos(double(T));
    for (const double delta : {-1e-4, -1e-5, -1e-6, -1e-7, 0.0, 1e-7, 1e-6, 1e-5, 1e-4}) {
      for (int i = 0; i < 120; ++i) {
        dirs.push_back(from_plane(planes[rng() % P], cone + delta, angle(rng)));
      }
    }
    for (int i = 0; i < 300; ++i) {
      dirs.push_back(from_plane(planes[rng() % P], 1e-3 * std::fabs(unit(rng)), angle(rng)));
    }
    // Cell borders of the half cube map (asset.h) at the sides 8, 16 and 32: face k holds
    // the directions whose largest component is along axis k.
    for (int i = 0; i < 900; ++i) {
      const int side = 8 << (rng() % 3), face = int(rng() % 3), m = int(rng() % (side + 1));
      const double eps[] = {0.0, 1e-7, -1e-7, 1e-6, -1e-6, 1e-5, -1e-5};
      double c[3];
      c[face] = (rng() & 1) ? 1.0 : -1.0;
      const double border = std::clamp(-1.0 + 2.0 * m / side + eps[rng() % 7], -1.0, 1.0);
      const bool first = rng() & 1;
      c[(face + 1) % 3] = first ? border : unit(rng);
      c[(face + 2) % 3] = first ? unit(rng) : border;
      dirs.push_back(normalized({c[0], c[1], c[2]}));
    }
    for (const pcso::Vec3 d : {pcso::Vec3{1, 0, 0}, pcso::Vec3{0, 1, 0}, pcso::Vec3{0, 0, 1},
                               pcso::Vec3{1, 1, 0}, pcso::Vec3{0, -1, 1}, pcso::Vec3{1, 0, -1},
                               pcso::Vec3{1, 1, 1}, pcso::Vec3{-1, 1, 1}, pcso::Vec3{1, -1, 1}}) {
      dirs.push_back(normalized(d));
    }
    for (int i = 0; i < 600; ++i) dirs.push_back(normalized({gauss(rng), gauss(rng), gauss(rng)}));

    // What the set reaches, by a brute-force scan of the planes in the query's float
    // arithmetic: shafts with several candidates, and candidates within 1e-6 of T.
    int several = 0, near_threshold = 0;
    std::vector<imp_shaft> by_kind[4];  // p2p, p2c, c2c, general
    std::uniform_real_distribution<float> radius(0.01f, 0.4f), offset(-0.6f, 0.6f);
    for (const pcso::Vec3& d : dirs) {
      const std::array<float, 3> df = {float(d.x), float(d.y), float(d.z)};
      int candidates = 0;
      for (const imp_plane_info& p : planes) {
        const float dn = std::fabs(df[0] * p.normal[0] + df[1] * p.normal[1] + df[2] * p.normal[2]);
        candidates += dn >= T;
        near_threshold += std::fabs(dn - T) < 1e-6f;
      }
      several += candidates >= 2;
      const std::array<float, 3> through = {offset(rng), 0.25f + offset(rng), 0.5f * offset(rng)};
      std::array<float, 3> a, e;
      for (int k = 0; k < 3; ++k) {
        a[size_t(k)] = through[size_t(k)] - 6.0f * df[size_t(k)];
        e[size_t(k)] = through[size_t(k)] + 6.0f * df[size_t(k)];
      }
      by_kind[0].push_back(impostor::Shaft::point_to_point(a, e));
      by_kind[1].push_back(impostor::Shaft::point_to_sphere(a, e, radius(rng)));
      by_kind[2].push_back(impostor::Shaft::sphere_to_sphere(a, radius(rng), e, radius(rng)));
      by_kind[3].push_back(
          impostor::Shaft::general(a, df, 0.0f, 12.0f, radius(rng), 0.02f, 0.01f, 0.0f, 1e-4f));
    }
    EXPECT_GT(several, 200) << P << " planes";
    EXPECT_GT(near_threshold, 200) << P << " planes";
    std::vector<imp_shaft> mixed;  // starts with a cone: the pipeline, with rays inside
    for (size_t i = 0; i < dirs.size(); ++i) mixed.push_back(by_kind[(i + 1) % 4][i]);

    impostor::Scene scene;
    scene.add(asset, impostor::Scene::identity());
    scene.commit();
    auto bits = [](float f) {
      uint32_t u;
      std::memcpy(&u, &f, sizeof u);
      return u;
    };
    for (int variant = 0; variant < 5; ++variant) {
      imp_query_config automatic = imp_query_config_default();
      if (variant == 1) automatic.level_selection = IMP_LEVEL_BY_ENVELOPE;
      if (variant == 2) automatic.weighting = IMP_WEIGHT_SIMILARITY;
      if (variant == 3) automatic.fallback = IMP_FALLBACK_UNOCCLUDED;
      if (variant == 4)
        automatic.fallback_plane_count = 1, automatic.wide_rule = IMP_WIDE_CLAMP_TOP;
      imp_query_config full_scan = automatic;  // the same value, given explicitly
      full_scan.similarity_threshold = asset.similarity_threshold(&automatic);
      ASSERT_EQ(full_scan.similarity_threshold, T);
      const imp_query_config* auto_config = variant == 0 ? nullptr : &automatic;
      for (const std::vector<imp_shaft>* set :
           {&by_kind[0], &by_kind[1], &by_kind[2], &by_kind[3], &mixed}) {
        const size_t n = set->size();
        std::vector<float> values(n), expected(n), scene_values(n), scene_expected(n);
        std::vector<uint32_t> flags(n), expected_flags(n), scene_flags(n), scene_expected_flags(n);
        asset.query_batch(*set, values.data(), flags.data(), auto_config);
        asset.query_batch(*set, expected.data(), expected_flags.data(), &full_scan);
        scene.query_batch(*set, scene_values.data(), scene_flags.data(), auto_config);
        scene.query_batch(*set, scene_expected.data(), scene_expected_flags.data(), &full_scan);
        int occluding = 0;
        for (size_t i = 0; i < n; ++i) {
          const imp_shaft& s = (*set)[i];
          const impostor::Visibility reference = asset.query(s, &full_scan);
          const impostor::Visibility one = asset.query(s, auto_config);
          const impostor::Visibility in_scene = scene.query(s, auto_config);
          const impostor::Visibility in_scene_reference = scene.query(s, &full_scan);
          const auto where = [&] {
            return ::testing::Message()
                   << P << " planes, variant " << variant << ", shaft " << i << " dir (" << s.dir[0]
                   << ", " << s.dir[1] << ", " << s.dir[2] << ")";
          };
          ASSERT_EQ(bits(one.value), bits(reference.value)) << where();
          ASSERT_EQ(one.flags, reference.flags) << where();
          ASSERT_EQ(bits(values[i]), bits(reference.value)) << where();
          ASSERT_EQ(flags[i], reference.flags) << where();
          ASSERT_EQ(bits(expected[i]), bits(reference.value)) << where();
          ASSERT_EQ(expected_flags[i], reference.flags) << where();
          ASSERT_EQ(bits(in_scene.value), bits(in_scene_reference.value)) << where();
          ASSERT_EQ(in_scene.flags, in_scene_reference.flags) << where();
          ASSERT_EQ(bits(scene_values[i]), bits(in_scene_reference.value)) << where();
          ASSERT_EQ(scene_flags[i], in_scene_reference.flags) << where();
          ASSERT_EQ(bits(scene_expected[i]), bits(in_scene_reference.value)) << where();
          ASSERT_EQ(scene_expected_flags[i], in_scene_reference.flags) << where();
          occluding += (reference.flags & IMP_FLAG_CULLED) == 0 && reference.value < 1.0f;
        }
        EXPECT_GT(occluding, int(n) / 4) << P << " planes: the set should reach the candidates";
      }
    }
    // A dense sweep of every plane's threshold cone, just inside it (the plane is a
    // candidate by a hair): a cell that fails to list a plane whose cone crosses it shows
    // here, wherever in the cell the crossing is.
    {
      imp_query_config full_scan = imp_query_config_default();
      full_scan.similarity_threshold = T;
      int compared = 0;
      for (uint32_t j = 0; j < P; ++j) {
        for (int k = 0; k < 96; ++k) {
          const double delta = k % 2 ? -1e-6 : -1e-5;
          const pcso::Vec3 d = from_plane(planes[j], cone + delta, angle(rng));
          const std::array<float, 3> through = {offset(rng), 0.25f + offset(rng),
                                                0.5f * offset(rng)};
          std::array<float, 3> a, e;
          const double dd[3] = {d.x, d.y, d.z};
          for (size_t c = 0; c < 3; ++c) {
            a[c] = through[c] - 6.0f * float(dd[c]);
            e[c] = through[c] + 6.0f * float(dd[c]);
          }
          const imp_shaft s = impostor::Shaft::point_to_point(a, e);
          const impostor::Visibility one = asset.query(s), reference = asset.query(s, &full_scan);
          ASSERT_EQ(bits(one.value), bits(reference.value)) << P << " planes, plane " << j;
          ASSERT_EQ(one.flags, reference.flags) << P << " planes, plane " << j;
          compared += (reference.flags & IMP_FLAG_CULLED) == 0;
        }
      }
      EXPECT_GT(compared, int(P) * 48);
    }
    // Thresholds a hair off the automatic value scan every plane; batches and single
    // queries still agree there.
    for (const float t : {std::nextafter(T, 0.0f), std::nextafter(T, 1.0f), T + 1e-4f}) {
      imp_query_config c = imp_query_config_default();
      c.similarity_threshold = t;
      std::vector<float> values(mixed.size());
      std::vector<uint32_t> flags(mixed.size());
      asset.query_batch(mixed, values.data(), flags.data(), &c);
      for (size_t i = 0; i < mixed.size(); ++i) {
        const impostor::Visibility one = asset.query(mixed[i], &c);
        ASSERT_EQ(bits(values[i]), bits(one.value)) << P << " planes, threshold " << t << ", " << i;
        ASSERT_EQ(flags[i], one.flags) << P << " planes, threshold " << t << ", " << i;
      }
    }
  }
}

// IMP_FLAG_ENDPOINT_INSIDE: an end of the shaft, the point o + t d at t = t0 or t1, lies in
// the box grown on every side by its radius r(t) (0 if negative) plus 1e-3 of the box
// diagonal. Checked against that rule in double precision on shafts whose ends fall in and
// around the box, both ends on either side, for rays, cones and frusta; shafts within
// rounding of the boundary are skipped, and culled ones carry no other flag.
TEST(RuntimeBaked, EndpointInsideFlagFollowsTheGrownBoxAndTheMeshAtBothEnds) {
  const Baked b = bake(boxes(), 16, 32);
  const imp_asset_info info = b.asset.info();
  double lo[3], hi[3], diagonal2 = 0;
  for (int i = 0; i < 3; ++i) {
    lo[i] = info.bbox_min[i];
    hi[i] = info.bbox_max[i];
    diagonal2 += (hi[i] - lo[i]) * (hi[i] - lo[i]);
  }
  const double margin = contact_margin(b.asset, std::sqrt(diagonal2));
  // How far the point at t lies outside the grown box (negative: inside), by the largest
  // axis excess.
  auto excess = [&](const imp_shaft& s, double t) {
    const double r = std::max(0.0, double(s.r0) + double(s.k) * t);
    double worst = -INFINITY;
    for (int i = 0; i < 3; ++i) {
      const double x = double(s.origin[i]) + t * double(s.dir[i]);
      worst = std::max({worst, lo[i] - (r + margin) - x, x - (hi[i] + r + margin)});
    }
    return worst;
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> near(-1.4f, 1.4f), far(-5.0f, 5.0f), radius(0.0f, 0.3f);
  int inside = 0, outside = 0, in_box_off_mesh = 0;
  for (int i = 0; i < 3000; ++i) {
    const std::array<float, 3> a = {near(rng), near(rng), 0.6f * near(rng)};
    const std::array<float, 3> e = i % 2 ? std::array<float, 3>{far(rng), far(rng), far(rng)}
                                         : std::array<float, 3>{near(rng), near(rng), near(rng)};
    const imp_shaft s = i % 3 == 0 ? impostor::Shaft::point_to_point(a, e)
                        : i % 3 == 1
                            ? impostor::Shaft::point_to_sphere(e, a, radius(rng))
                            : impostor::Shaft::sphere_to_sphere(a, radius(rng), e, radius(rng));
    const double x0 = excess(s, s.t0), x1 = excess(s, s.t1);
    if (std::fabs(x0) < 1e-4 || std::fabs(x1) < 1e-4) continue;
    const impostor::Visibility v = b.asset.query(s);
    if (v.flags & IMP_FLAG_CULLED) continue;
    const bool flagged = (v.flags & IMP_FLAG_ENDPOINT_INSIDE) != 0;
    // Both ends out of the grown box: never flagged. An end in the solid first box of the
    // mesh: always. An end in the box but off the mesh may go unflagged (the polytope that
    // bounds the mesh decides, tests/test_object_bound.cpp).
    if (x0 > 0 && x1 > 0) {
      ASSERT_FALSE(flagged) << "shaft " << i << ": ends " << x0 << ", " << x1
                            << " outside the grown box";
      ++outside;
      continue;
    }
    bool in_solid = false;
    for (const float t : {s.t0, s.t1}) {
      bool in = true;
      for (int k = 0; k < 3; ++k) {
        const double x = double(s.origin[k]) + double(t) * double(s.dir[k]);
        in = in && std::fabs(x) < (k == 0 ? 1.0 : k == 1 ? 0.5 : 0.25);
      }
      in_solid = in_solid || in;
    }
    if (in_solid) {
      ASSERT_TRUE(flagged) << "shaft " << i << ": an end in the mesh";
    }
    (flagged ? inside : in_box_off_mesh) += 1;
  }
  EXPECT_GT(inside, 300);
  EXPECT_GT(outside, 300);
  EXPECT_GT(in_box_off_mesh, 20);  // the mesh fills most of its box
  std::printf("%d flagged, %d outside the box, %d in the box and let go\n", inside, outside,
              in_box_off_mesh);
}

// A shaft that starts within a texel of a flat card and runs along it: the impostor cannot
// tell whether the card blocks it (the truth is anywhere from 0 to 1, the answer about 0), so
// it is in contact and flagged. Three texels off, it is answered.
TEST(RuntimeBaked, AnEndWithinATexelOfAFlatCardIsInContact) {
  const Baked b = bake(square(0.5), 16, 64, false);
  const double texel = 1.0 / 64, margin = contact_margin(b.asset, std::sqrt(2.0));
  ASSERT_GE(margin, texel);
  ASSERT_LT(margin, 2 * texel);
  EXPECT_EQ(b.asset.node(0).contact_margin, float(margin));  // what the reader reports
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> across(-0.45f, 0.45f), angle(0.0f, 6.2831853f);
  int flagged = 0, answered = 0, culled = 0;
  for (int i = 0; i < 400; ++i) {
    const bool within = i % 2 == 0;
    const float lift = within ? float((0.1 + 0.8 * (i % 10) / 10.0) * texel) : float(3 * texel);
    const float phi = angle(rng);
    const std::array<float, 3> a = {across(rng), across(rng), lift};
    // Along the card or rising off it; three texels off, down across its plane.
    const std::array<float, 3> e = {a[0] + 4 * std::cos(phi), a[1] + 4 * std::sin(phi),
                                    within ? lift + 0.05f * float(i % 3) : -0.2f};
    const float r = 0.2f * lift;
    const imp_shaft s = i % 4 < 2 ? impostor::Shaft::point_to_sphere(a, e, 0.1f)
                                  : impostor::Shaft::sphere_to_sphere(a, r, e, 0.1f);
    const impostor::Visibility v = b.asset.query(s);
    if (v.flags & IMP_FLAG_CULLED) {  // rising off the card: the envelope never reaches it
      ASSERT_EQ(v.value, 1.0f);
      ++culled;
      continue;
    }
    const bool contact = (v.flags & IMP_FLAG_ENDPOINT_INSIDE) != 0;
    if (within) {
      ASSERT_TRUE(contact) << "shaft " << i << " from " << lift << " above the card";
      ++flagged;
    } else {
      ASSERT_FALSE(contact) << "shaft " << i << " from " << lift << " above the card";
      ++answered;
    }
  }
  EXPECT_GT(flagged, 100);
  EXPECT_GT(answered, 100);
  EXPECT_EQ(flagged + answered + culled, 400);
  std::printf("%d in contact, %d answered, %d culled\n", flagged, answered, culled);
}

}  // namespace

// Batches run on one shaft at a time, four (SSE2) or eight (AVX2) at a time (imp_simd); every
// path must give the scalar path's bits, values and flags, for every encoding, kind and
// plane set (with and without the candidate table), with shafts that the lane kernels treat
// apart: axis-parallel directions, directions the table does not serve, ends inside or on
// the box, short shafts, shafts that miss, shafts wider than the pyramid, and batch lengths that
// leave a partial block; hierarchical assets, the level chosen by the envelope and an explicit
// threshold too. Scenes too (their leaves test four instance boxes at once).
TEST(RuntimeBaked, EverySimdPathAnswersExactlyLikeTheScalarOne) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), radius(0.0f, 0.6f);
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < 500; ++i) {
    const float spread = (i % 5 == 0) ? 0.7f : 4.0f;  // some ends inside the box
    std::array<float, 3> a = {spread * unit(rng), spread * unit(rng), spread * unit(rng)};
    std::array<float, 3> b = {-a[0] + unit(rng), -a[1] + unit(rng), -a[2] + unit(rng)};
    if (i % 7 == 0) b[i % 3] = a[i % 3];             // an axis-parallel direction
    if (i % 11 == 0) b = {a[0] + 0.3f, a[1], a[2]};  // short, along x
    if (i % 13 == 0) {                               // moved beside the box: culled
      a[1] += 12.0f;
      b[1] += 12.0f;
    }
    switch (i % 3) {
      case 0: shafts.push_back(impostor::Shaft::point_to_point(a, b)); break;
      case 1: shafts.push_back(impostor::Shaft::point_to_sphere(a, b, radius(rng))); break;
      default: {
        const float ra = radius(rng), rb = radius(rng);
        const bool wide = i % 23 == 2;  // wider than the pyramid's top level
        shafts.push_back(
            impostor::Shaft::sphere_to_sphere(a, wide ? 2.5f : ra, b, wide ? 2.5f : rb));
      }
    }
    if (i % 17 == 0) {  // |d| = 1.0005, within the invariant, too long for the candidate table
      for (float& x : shafts.back().dir) x *= 1.0005f;
    }
  }
  // The same shafts sorted by kind, so that each batch kind takes its own loop (the first
  // shaft chooses), and a batch that starts with a cone.
  std::vector<imp_shaft> by_kind;
  for (int kind = 0; kind < 3; ++kind) {
    for (size_t i = static_cast<size_t>(kind); i < shafts.size(); i += 3)
      by_kind.push_back(shafts[i]);
  }
  std::vector<imp_shaft> cone_first(by_kind.begin() + 167, by_kind.end());

  // Configurations that take the lanes' other branches: the level chosen by the envelope,
  // and an explicit threshold (every plane scanned) with the paper's weights.
  auto answers = [](auto& object, const std::vector<imp_shaft>& set, uint32_t simd,
                    int variant = 0) {
    imp_query_config config = imp_query_config_default();
    config.simd = simd;
    if (variant == 1) config.level_selection = IMP_LEVEL_BY_ENVELOPE;
    if (variant == 2) {
      config.similarity_threshold = 0.9f;
      config.weighting = IMP_WEIGHT_SIMILARITY;
    }
    std::vector<float> values(set.size());
    std::vector<uint32_t> flags(set.size());
    object.query_batch(set, values.data(), flags.data(), &config);
    return std::make_pair(values, flags);
  };
  struct Bake {
    uint32_t planes, encoding, leaf_triangles;  // leaf_triangles > 0: a hierarchical asset
    bool depth;                                 // with the depth channel (format 2.2)
  };
  std::vector<Bake> bakes;
  for (uint32_t planes : {16u, 144u}) {
    for (uint32_t encoding : {PCSO_ENCODING_UNORM8, PCSO_ENCODING_UNORM16, PCSO_ENCODING_HALF,
                              PCSO_ENCODING_FLOAT, PCSO_ENCODING_BC4})
      bakes.push_back({planes, encoding, 0, false});
    for (uint32_t encoding : {PCSO_ENCODING_UNORM8, PCSO_ENCODING_HALF, PCSO_ENCODING_BC4})
      bakes.push_back({planes, encoding, 0, true});
  }
  bakes.push_back({16, PCSO_ENCODING_UNORM8, 6, false});
  bakes.push_back({16, PCSO_ENCODING_BC4, 6, false});
  bakes.push_back({16, PCSO_ENCODING_BC4, 6, true});
  for (const Bake& bake : bakes) {
    const uint32_t planes = bake.planes, encoding = bake.encoding;
    pcso::BakeSettings settings;
    settings.planes = planes;
    settings.resolution = 32;
    settings.encoding = encoding;
    settings.leaf_triangles = bake.leaf_triangles;
    settings.depth = bake.depth;
    const std::vector<uint8_t> bytes = pcso::bake_impostor(boxes(), settings);
    const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
    if (bake.leaf_triangles > 0) {
      ASSERT_GT(asset.node_count(), 1u) << "a hierarchical asset";
    }
    impostor::Scene scene;
    for (int k = 0; k < 9; ++k) {  // overlapping instances: leaves of several
      scene.add(asset, similarity(0.5 + 0.1 * k, {0, 0, 1}, 0.7 * k,
                                  {0.4 * (k % 3) - 0.4, 0.4 * (k / 3) - 0.4, 0}));
    }
    scene.commit();
    for (const std::vector<imp_shaft>* set : {&shafts, &by_kind, &cone_first}) {
      for (size_t length : {set->size(), size_t{1}, size_t{5}, size_t{13}}) {
        const std::vector<imp_shaft> batch(set->begin(),
                                           set->begin() + static_cast<ptrdiff_t>(length));
        const auto scalar = answers(asset, batch, IMP_SIMD_SCALAR);
        const auto scene_scalar = answers(scene, batch, IMP_SIMD_SCALAR);
        int met = 0;
        for (uint32_t i = 0; i < batch.size(); ++i)
          met += (scalar.second[i] & IMP_FLAG_CULLED) == 0 && scalar.first[i] < 1.0f;
        if (length == set->size()) {
          EXPECT_GT(met, 50) << "the set should reach the occluders";
          EXPECT_TRUE(std::any_of(scalar.second.begin(), scalar.second.end(), [](uint32_t f) {
            return (f & IMP_FLAG_WIDER_THAN_PYRAMID) != 0;
          })) << "the set should hold shafts wider than the pyramid";
        }
        for (uint32_t simd : {IMP_SIMD_SSE2, IMP_SIMD_AVX2, IMP_SIMD_AUTO}) {
          const auto lanes = answers(asset, batch, simd);
          const auto scene_lanes = answers(scene, batch, simd);
          for (size_t i = 0; i < batch.size(); ++i) {
            ASSERT_EQ(lanes.first[i], scalar.first[i])
                << planes << " planes, encoding " << encoding << ", depth " << bake.depth
                << ", simd " << simd << ", " << i;
            ASSERT_EQ(lanes.second[i], scalar.second[i])
                << planes << " planes, encoding " << encoding << ", simd " << simd << ", " << i;
            ASSERT_EQ(scene_lanes.first[i], scene_scalar.first[i]) << "scene, simd " << simd;
            ASSERT_EQ(scene_lanes.second[i], scene_scalar.second[i]) << "scene, simd " << simd;
          }
        }
        if (length != set->size()) continue;
        for (int variant : {1, 2}) {
          const auto variant_scalar = answers(asset, batch, IMP_SIMD_SCALAR, variant);
          for (uint32_t simd : {IMP_SIMD_SSE2, IMP_SIMD_AVX2}) {
            const auto lanes = answers(asset, batch, simd, variant);
            for (size_t i = 0; i < batch.size(); ++i) {
              ASSERT_EQ(lanes.first[i], variant_scalar.first[i])
                  << planes << " planes, encoding " << encoding << ", variant " << variant;
              ASSERT_EQ(lanes.second[i], variant_scalar.second[i])
                  << planes << " planes, encoding " << encoding << ", variant " << variant;
            }
          }
        }
      }
    }
  }
}

TEST(RuntimeBaked, RejectsAnUnknownSimdPath) {
  const std::vector<uint8_t> bytes = pcso::bake_impostor(square(1.0), pcso::BakeSettings{});
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  imp_query_config config = imp_query_config_default();
  config.simd = IMP_SIMD_AVX2 + 1;
  const imp_shaft shaft = impostor::Shaft::point_to_point({0, 0, -2}, {0, 0, 2});
  float v = 0;
  EXPECT_EQ(imp_asset_query_batch(asset.get(), &config, &shaft, 1, &v, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
}
