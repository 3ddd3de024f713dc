// The object-space bound of libimpostor/src/object_bound.h (the polytope of each plane's grid
// slabs and the box, behind the world boxes of turned scene instances) on baked meshes: every
// mesh vertex lies inside every slab and the box, the hull of the polytope's vertices holds
// every vertex in every direction, the bound is tighter than the box, degenerate inputs give
// no bound (the box serves), and a scene of one turned instance culls only shafts that miss
// the mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "bake.h"
#include "generated_meshes.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "mesh_loader.h"
#include "object_bound.h"
#include "pcso_bytes.h"
#include "testdata.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
using impostor::detail::Point3d;
using impostor::detail::Slab;

// The slabs of node 0's first stored level of every plane, read through the C API, and the
// polytope: what the reader builds on first use.
struct Bound {
  imp_asset_info info{};
  std::vector<Slab> slabs;
  impostor::detail::MeshBound mesh;  // its vertices (world boxes) and sides (ends of shafts)
  std::vector<Point3d> vertices;     // mesh.vertices
  bool coarse_levels = false;        // some plane's first stored level is above 0 (a tree's root)
};

Bound bound_of(const impostor::Asset& asset) {
  Bound b;
  b.info = asset.info();
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double side = double(b.info.bbox_max[k]) - b.info.bbox_min[k];
    d2 += side * side;
  }
  for (uint32_t p = 0; p < b.info.plane_count; ++p) {
    imp_plane_info plane{};
    EXPECT_EQ(imp_asset_get_plane(asset.get(), p, &plane), IMP_OK);
    imp_level_info level{};
    uint32_t l = 0;
    while (imp_asset_get_level(asset.get(), p, l, &level) != IMP_OK) ++l;
    b.coarse_levels = b.coarse_levels || l > 0;
    impostor::detail::grid_slabs(b.info.center, plane.axis_u, plane.axis_v, level.origin_u,
                                 level.origin_v, level.texel_size, level.width, level.height,
                                 level.blur_radius, std::sqrt(d2), b.slabs);
  }
  b.mesh = impostor::detail::bound_mesh(b.info.bbox_min, b.info.bbox_max, b.slabs);
  b.vertices = b.mesh.vertices;
  return b;
}

double dot(const double a[3], const Point3d& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// The vertices that triangles use.
std::vector<Point3d> used_vertices(const pcso::Mesh& mesh) {
  std::vector<char> used(mesh.positions.size(), 0);
  for (const auto& t : mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  std::vector<Point3d> out;
  for (size_t i = 0; i < used.size(); ++i) {
    if (used[i]) out.push_back({mesh.positions[i].x, mesh.positions[i].y, mesh.positions[i].z});
  }
  return out;
}

// The checks of the header on one baked mesh; returns the bound.
Bound expect_bound_holds(const pcso::LoadedMesh& mesh, const pcso::BakeSettings& settings,
                         const std::string& name) {
  const std::vector<uint8_t> bytes = pcso::bake_impostor(mesh, settings);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const Bound b = bound_of(asset);
  bool flat = false;
  for (int k = 0; k < 3; ++k) flat = flat || b.info.bbox_max[k] == b.info.bbox_min[k];
  if (flat) {  // a flat box: no bound, the box of the corners serves
    EXPECT_TRUE(b.vertices.empty()) << name;
    std::printf("%s: flat box, no bound\n", name.c_str());
    return b;
  }
  EXPECT_GE(b.vertices.size(), 4u) << name;
  const std::vector<Point3d> points = used_vertices(mesh.mesh);
  double magnitude = 0;
  for (int k = 0; k < 3; ++k) {
    magnitude = std::max(
        {magnitude, std::fabs(double(b.info.bbox_min[k])), std::fabs(double(b.info.bbox_max[k]))});
  }
  // The file's box is the mesh's rounded to float: a vertex may be out by half an ulp.
  const double box_slack = 1e-7 * magnitude;
  size_t outside_box = 0, outside_slab = 0, short_directions = 0;
  for (const Point3d& x : points) {
    for (int k = 0; k < 3; ++k) {
      outside_box += x[k] < b.info.bbox_min[k] - box_slack || x[k] > b.info.bbox_max[k] + box_slack;
    }
    for (const Slab& slab : b.slabs) {
      const double along = dot(slab.axis.data(), x);
      outside_slab += along < slab.lo || along > slab.hi;
    }
  }
  EXPECT_EQ(outside_box, 0u) << name;
  EXPECT_EQ(outside_slab, 0u) << name << ": vertex-slab pairs with the vertex outside";
  // The sides that bound the cut (what an end of a shaft in the box is tested against) hold
  // every vertex too, and are fewer than the slabs' sides.
  const impostor::detail::MeshBound& mb = b.mesh;
  EXPECT_FALSE(mb.sides.empty()) << name;
  EXPECT_EQ(mb.sides.size() % 4, 0u) << name;
  EXPECT_LE(mb.sides.size(), 2 * b.slabs.size() + 3) << name;
  size_t outside_sides = 0;
  for (const Point3d& x : points) {
    const float p[3] = {float(x[0]), float(x[1]), float(x[2])};
    outside_sides += !impostor::detail::ball_in_sides(mb.sides, p, float(box_slack));
  }
  EXPECT_EQ(outside_sides, 0u) << name << ": vertices outside the bound's sides";
  // The hull of the bound's vertices reaches as far as the mesh in every direction (what the
  // world box of a turned instance relies on).
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss;
  for (int i = 0; i < 2000; ++i) {
    double d[3] = {gauss(rng), gauss(rng), gauss(rng)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& x : d) x /= n;
    double mesh_reach = -INFINITY, bound_reach = -INFINITY;
    for (const Point3d& x : points) mesh_reach = std::max(mesh_reach, dot(d, x));
    for (const Point3d& v : b.vertices) bound_reach = std::max(bound_reach, dot(d, v));
    short_directions += bound_reach < mesh_reach - box_slack;
  }
  EXPECT_EQ(short_directions, 0u) << name << ": of 2000 directions";
  double corner_reach = 0, bound_reach = -INFINITY;
  const double diagonal[3] = {1 / std::sqrt(3.0), 1 / std::sqrt(3.0), 1 / std::sqrt(3.0)};
  for (int k = 0; k < 3; ++k) corner_reach += diagonal[k] * b.info.bbox_max[k];
  for (const Point3d& v : b.vertices) bound_reach = std::max(bound_reach, dot(diagonal, v));
  EXPECT_LE(bound_reach, corner_reach) << name;
  std::printf("%s: %zu slabs, %zu vertices%s\n", name.c_str(), b.slabs.size(), b.vertices.size(),
              b.coarse_levels ? ", coarse levels at the root" : "");
  return b;
}

pcso::LoadedMesh loaded(pcso::Mesh mesh) {
  pcso::LoadedMesh m;
  m.mesh = std::move(mesh);
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "generated";
  return m;
}

TEST(ObjectBound, HoldsEveryVertexOfGeneratedMeshes) {
  // A ball: its bound reaches about its radius along the box's diagonal, not sqrt(3) of it.
  const pcso::LoadedMesh ball = loaded(pcso::test::uv_sphere(1.0, {0.3, -0.2, 0.1}));
  const Bound b = expect_bound_holds(ball, pcso::BakeSettings{}, "ball");
  const double diagonal[3] = {1 / std::sqrt(3.0), 1 / std::sqrt(3.0), 1 / std::sqrt(3.0)};
  double reach = -INFINITY;
  for (const Point3d& v : b.vertices)
    reach = std::max(reach, dot(diagonal, v) - dot(diagonal, {0.3, -0.2, 0.1}));
  // The box's corner: 1.73; the fine polytope's 1.00; the coarse one's within 1/cos of half
  // the spacing of its 16 axes.
  EXPECT_LT(reach, 1.2);
  // Two balls as a tree of nodes, whose root stores coarse levels only: their grids are
  // padded by the blur radius, which the slabs take off.
  pcso::BakeSettings tree;
  tree.leaf_triangles = 256;
  tree.planes = 64;
  expect_bound_holds(pcso::test::two_balls(0.5, {-1, 0, 0}, {1.2, 0.3, 0}, 12, 24), tree,
                     "two balls, a tree of nodes");
  pcso::BakeSettings few;
  few.planes = 16;
  few.resolution = 16;
  expect_bound_holds(ball, few, "ball, 16 planes at 16 texels");
}

TEST(ObjectBound, HoldsEveryVertexOfTheTestMeshes) {
  PCSO_REQUIRE_TESTDATA();
  pcso::BakeSettings s;  // 144 planes, as by default
  s.resolution = 16;     // the grid's extent does not depend on the texels
  s.supersample = 2;
  for (const char* file : {"meshes/lsys_tree.obj", "meshes/stanford-bunny.obj", "meshes/teapot.obj",
                           "meshes/suzanne.ply", "meshes/spot.obj", "gltf/Duck.glb"}) {
    expect_bound_holds(pcso::load_mesh(pcso::test::testdata(file).string()), s, file);
  }
}

TEST(ObjectBound, DegeneratePolytopesGiveNoBound) {
  const float lo[3] = {0, 0, 0}, hi[3] = {1, 2, 3};
  std::vector<Slab> slabs = {{{1, 0, 0}, 0.2, 0.8}};
  EXPECT_GE(impostor::detail::bound_mesh(lo, hi, slabs).vertices.size(), 8u);
  // Slabs outside the box, pinching it flat, or empty: nothing left, the box serves.
  slabs.push_back({{0, 1, 0}, 5, 6});
  EXPECT_TRUE(impostor::detail::bound_mesh(lo, hi, slabs).vertices.empty());
  slabs.back() = {{0, 0.6, 0.8}, 1.0, 0.5};
  EXPECT_TRUE(impostor::detail::bound_mesh(lo, hi, slabs).vertices.empty());
  const float flat_hi[3] = {1, 2, 0};
  EXPECT_TRUE(impostor::detail::bound_mesh(lo, flat_hi, {}).vertices.empty());
}

// The shaft `s` (unit direction) comes within its envelope of the point x.
bool envelope_reaches(const imp_shaft& s, const Point3d& x) {
  double t = 0, d2 = 0;
  for (int k = 0; k < 3; ++k) t += (x[k] - s.origin[k]) * s.dir[k];
  t = std::clamp(t, double(s.t0), double(s.t1));
  for (int k = 0; k < 3; ++k) {
    const double e = x[k] - (s.origin[k] + t * s.dir[k]);
    d2 += e * e;
  }
  const double r = s.r0 + s.k * t;
  return d2 <= r * r * 1.0001 + 1e-9;
}

TEST(ObjectBound, ATurnedInstanceCullsOnlyShaftsThatMissTheMesh) {
  // One instance turned 45 degrees about y and 30 about x. A shaft that meets its world box
  // gets the asset's own answer for the shaft in object space; a shaft that misses the box
  // but meets the box of the turned corners (the scene's instance box before the bound)
  // misses the mesh, so its true factor is 1: the scene answers 1, culled, where the asset's
  // query, which culls with its object box, may read a plane's texels and answer less.
  const pcso::LoadedMesh ball = loaded(pcso::test::uv_sphere(1.0, {0, 0, 0}, 12, 24));
  const std::vector<uint8_t> bytes = pcso::bake_impostor(ball, pcso::BakeSettings{});
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const double cy = std::cos(0.25 * kPi), sy = std::sin(0.25 * kPi);
  const double cx = std::cos(kPi / 6), sx = std::sin(kPi / 6);
  const double r[3][3] = {{cy, sy * sx, sy * cx}, {0, cx, -sx}, {-sy, cy * sx, cy * cx}};  // Ry Rx
  const double t[3] = {5, -2, 1};
  std::array<float, 12> xform{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) xform[size_t(4 * i + j)] = float(r[i][j]);
    xform[size_t(4 * i + 3)] = float(t[i]);
  }
  impostor::Scene scene;
  scene.add(asset, xform);
  scene.commit();
  auto to_object = [&](const std::array<float, 3>& w) {  // R^T (w - t)
    std::array<float, 3> o{};
    for (int j = 0; j < 3; ++j) {
      double x = 0;
      for (int i = 0; i < 3; ++i) x += r[i][j] * (w[size_t(i)] - t[i]);
      o[size_t(j)] = float(x);
    }
    return o;
  };
  const std::vector<Point3d> points = used_vertices(ball.mesh);
  std::mt19937 rng(41);
  std::uniform_real_distribution<float> pos(-1.8f, 1.8f), radius(0.0f, 0.1f);
  int culled_by_the_bound = 0, met = 0;
  for (int i = 0; i < 3000; ++i) {
    // World shafts along z, through the box of the turned corners and around it.
    const float x = 5 + pos(rng), y = -2 + pos(rng);
    const std::array<float, 3> a = {x, y, -3.0f}, b = {x + 0.1f * pos(rng), y, 5.0f};
    const float rb = i % 2 ? radius(rng) : 0.0f;
    const imp_shaft object = impostor::Shaft::point_to_sphere(to_object(a), to_object(b), rb);
    const impostor::Visibility expected = asset.query(object);
    const impostor::Visibility got = scene.query(impostor::Shaft::point_to_sphere(a, b, rb));
    if (got.flags & IMP_FLAG_CULLED) {
      EXPECT_EQ(got.value, 1.0f);
      for (const Point3d& p : points) ASSERT_FALSE(envelope_reaches(object, p)) << i;
      culled_by_the_bound += (expected.flags & IMP_FLAG_CULLED) == 0;
      continue;
    }
    ++met;
    ASSERT_NEAR(got.value, expected.value, 2e-4f) << i;
    ASSERT_EQ(got.flags, expected.flags) << i;
  }
  EXPECT_GT(met, 1000);
  EXPECT_GT(culled_by_the_bound, 50);  // the bound culls what the box of the corners did not
  std::printf("%d shafts met, %d culled by the bound alone\n", met, culled_by_the_bound);
}

TEST(ObjectBound, EndsInTheBoxButOffTheMeshAreNotFlagged) {
  // A ball of radius 1 in its box [-1, 1]^3: the box's corners are far outside the ball
  // (sqrt 3), so a shaft from one is answered like a shaft from outside the box; a shaft
  // from the ball's surface is still in contact.
  const pcso::LoadedMesh ball = loaded(pcso::test::uv_sphere(1.0, {0, 0, 0}, 24, 48));
  const std::vector<uint8_t> bytes = pcso::bake_impostor(ball, pcso::BakeSettings{});
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const std::array<float, 3> corner = {0.8f, 0.8f, 0.8f}, out = {8.0f, 8.0f, 8.0f};
  const std::array<float, 3> across = {-8.0f, -8.0f, -8.0f}, beside = {-8.0f, 0.8f, 0.8f};
  // Away from the ball: nothing in the way.
  impostor::Visibility v = asset.query(impostor::Shaft::point_to_sphere(corner, out, 0.2f));
  EXPECT_EQ(v.flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  EXPECT_EQ(v.value, 1.0f);
  // Through the ball: blocked.
  v = asset.query(impostor::Shaft::point_to_sphere(corner, across, 0.2f));
  EXPECT_EQ(v.flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  EXPECT_LT(v.value, 0.05f);
  // Past it (the line from (0.8, 0.8, 0.8) along -x stays 1.13 from the centre).
  v = asset.query(impostor::Shaft::point_to_point(corner, beside));
  EXPECT_EQ(v.flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  EXPECT_GT(v.value, 0.95f);
  // On the surface, looking out: in contact.
  const float s = 1.0f / std::sqrt(3.0f);
  v = asset.query(impostor::Shaft::point_to_sphere({s, s, s}, out, 0.2f));
  EXPECT_NE(v.flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  // Just off the surface, nearer than the polytope's pad: in contact too.
  v = asset.query(impostor::Shaft::point_to_sphere({1.01f * s, 1.01f * s, 1.01f * s}, out, 0.2f));
  EXPECT_NE(v.flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);

  // Random shafts with ends anywhere in the box: every path (one by one, scalar, SSE2 and
  // AVX2 batches, with and without sigma) flags and answers the same, and an end that the
  // polytope lets go is at least the contact margin off every vertex of the mesh.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> in_box(-1.0f, 1.0f), far(-9.0f, 9.0f), radius(0.0f, 0.3f);
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < 4000; ++i) {
    const std::array<float, 3> a = {in_box(rng), in_box(rng), in_box(rng)};
    const std::array<float, 3> b = {far(rng), far(rng), far(rng)};
    shafts.push_back(i % 3 == 0   ? impostor::Shaft::point_to_point(a, b)
                     : i % 3 == 1 ? impostor::Shaft::point_to_sphere(a, b, radius(rng))
                                  : impostor::Shaft::sphere_to_sphere(a, 0.01f, b, radius(rng)));
  }
  const size_t n = shafts.size();
  std::vector<float> one(n), batch(n), sigma(n);
  std::vector<uint32_t> one_flags(n), batch_flags(n);
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(imp_asset_query(asset.get(), nullptr, &shafts[i], &one[i], &one_flags[i]), IMP_OK);
  }
  const std::vector<Point3d> points = used_vertices(ball.mesh);
  const imp_asset_info info = asset.info();
  double d2 = 0;
  for (int k = 0; k < 3; ++k)
    d2 += double(info.bbox_max[k] - info.bbox_min[k]) * (info.bbox_max[k] - info.bbox_min[k]);
  const double margin = 1e-3 * std::sqrt(d2);
  size_t let_go = 0, in_contact = 0;
  for (size_t i = 0; i < n; ++i) {
    const imp_shaft& sh = shafts[i];
    const bool flagged = (one_flags[i] & IMP_FLAG_ENDPOINT_INSIDE) != 0;
    // imp_asset_end_inside predicts the flag from the ends alone.
    bool predicted = false;
    for (const float t : {sh.t0, sh.t1}) {
      const float r = sh.r0 + sh.k * t;
      predicted =
          predicted || asset.end_inside({sh.origin[0] + t * sh.dir[0], sh.origin[1] + t * sh.dir[1],
                                         sh.origin[2] + t * sh.dir[2]},
                                        r > 0.0f ? r : 0.0f);
    }
    ASSERT_EQ(predicted, flagged) << i;
    in_contact += flagged;
    if (flagged) continue;
    ++let_go;
    // Neither end's ball comes within the margin of a vertex.
    for (const float t : {sh.t0, sh.t1}) {
      const double r = std::max(0.0f, sh.r0 + sh.k * t);
      for (const Point3d& x : points) {
        double e2 = 0;
        for (int k = 0; k < 3; ++k) {
          const double e = x[k] - (sh.origin[k] + double(t) * sh.dir[k]);
          e2 += e * e;
        }
        ASSERT_GT(std::sqrt(e2), r + margin) << i;
      }
    }
  }
  // Sigma's contact term still covers every end in the box, answered or not (the terms say
  // so), and no shaft with both ends out of it.
  for (size_t i = 0; i < n; i += 7) {
    imp_sigma_terms terms{};
    terms.struct_size = sizeof terms;
    ASSERT_EQ(imp_asset_sigma_terms(asset.get(), nullptr, &shafts[i], &terms), IMP_OK);
    ASSERT_EQ(terms.contact, 1u) << i;
  }
  imp_sigma_terms outside{};
  outside.struct_size = sizeof outside;
  const imp_shaft from_afar = impostor::Shaft::point_to_sphere({-5, -5, -5}, out, 0.2f);
  ASSERT_EQ(imp_asset_sigma_terms(asset.get(), nullptr, &from_afar, &outside), IMP_OK);
  EXPECT_EQ(outside.contact, 0u);
  EXPECT_GT(let_go, n / 4);      // most of the box is off the ball
  EXPECT_GT(in_contact, n / 4);  // about half of it is in the ball
  for (uint32_t simd : {IMP_SIMD_SCALAR, IMP_SIMD_SSE2, IMP_SIMD_AVX2, IMP_SIMD_AUTO}) {
    imp_query_config c = imp_query_config_default();
    c.simd = simd;
    ASSERT_EQ(
        imp_asset_query_batch(asset.get(), &c, shafts.data(), n, batch.data(), batch_flags.data()),
        IMP_OK);
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(batch_flags[i], one_flags[i]) << "simd " << simd << ", " << i;
      ASSERT_EQ(batch[i], one[i]) << "simd " << simd << ", " << i;
    }
    ASSERT_EQ(imp_asset_query_batch_sigma(asset.get(), &c, shafts.data(), n, batch.data(),
                                          batch_flags.data(), sigma.data()),
              IMP_OK);
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(batch_flags[i], one_flags[i]) << "sigma, " << i;
  }
  std::printf("%zu of %zu shafts with an end in the box let go, %zu in contact\n", let_go, n,
              in_contact);
}

TEST(ObjectBound, ATreeOfNodesFlagsOnlyEndsInALeafsBound) {
  // Two balls baked as a tree of nodes: an end flagged ENDPOINT_INSIDE reaches some leaf's
  // box, an end inside a ball is always flagged, and the corners of a ball's box, off the
  // ball, are answered (each leaf's polytope lets them go).
  pcso::BakeSettings tree;
  tree.leaf_triangles = 256;
  tree.planes = 64;
  const pcso::Vec3 ca = {-1, 0, 0}, cb = {1.2, 0.3, 0};
  const pcso::LoadedMesh balls = pcso::test::two_balls(0.5, ca, cb, 12, 24);
  const std::vector<uint8_t> bytes = pcso::bake_impostor(balls, tree);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  ASSERT_GT(imp_asset_node_count(asset.get()), 2u);
  const impostor::Visibility away = asset.query(
      impostor::Shaft::point_to_sphere({-1.45f, -0.45f, -0.45f}, {-9.0f, -9.0f, -9.0f}, 0.5f));
  EXPECT_EQ(away.flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  EXPECT_EQ(away.value, 1.0f);
  EXPECT_TRUE(asset.query(impostor::Shaft::point_to_sphere({-1, 0, 0}, {-9, -9, -9}, 0.5f)).flags &
              IMP_FLAG_ENDPOINT_INSIDE);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> x(-1.5f, 1.7f), y(-0.5f, 0.8f), z(-0.5f, 0.5f);
  std::uniform_real_distribution<float> far(-9.0f, 9.0f);
  int flagged = 0, let_go = 0, unraised = 0;
  for (int i = 0; i < 3000; ++i) {
    const std::array<float, 3> a = {x(rng), y(rng), z(rng)}, b = {far(rng), far(rng), far(rng)};
    const impostor::Visibility v = asset.query(impostor::Shaft::point_to_point(a, b));
    const bool in_ball = std::hypot(a[0] - ca.x, a[1] - ca.y, a[2] - ca.z) < 0.49 ||
                         std::hypot(a[0] - cb.x, a[1] - cb.y, a[2] - cb.z) < 0.49;
    const bool is_flagged = (v.flags & IMP_FLAG_ENDPOINT_INSIDE) != 0;
    // The far end is out of every box. A flag is always predicted; a predicted one is not
    // raised where the end lies within a leaf's contact margin (a texel) but the shaft
    // leaves that leaf's box behind and the descent culls it.
    const bool predicted = asset.end_inside(a);
    if (is_flagged) {
      ASSERT_TRUE(predicted) << i;
    }
    unraised += predicted && !is_flagged;
    if (in_ball) {
      ASSERT_TRUE(is_flagged) << i;
    }
    // Off the balls by more than the polytopes' slack (a texel and the pad): answered.
    const bool clear = std::hypot(a[0] - ca.x, a[1] - ca.y, a[2] - ca.z) > 0.75 &&
                       std::hypot(a[0] - cb.x, a[1] - cb.y, a[2] - cb.z) > 0.75;
    if (clear) {
      ASSERT_FALSE(is_flagged) << i;
    }
    ASSERT_GE(v.value, 0.0f);
    ASSERT_LE(v.value, 1.0f);
    flagged += is_flagged;
    let_go += clear;
  }
  EXPECT_GT(flagged, 300);
  EXPECT_GT(let_go, 300);
  EXPECT_LT(unraised, 100);  // ends within a texel of a leaf's box only
  int inside = -1;
  const float center[3] = {0, 0, 0};
  EXPECT_EQ(imp_asset_end_inside(asset.get(), center, -1.0f, &inside), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_end_inside(asset.get(), center, NAN, &inside), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_end_inside(asset.get(), nullptr, 0.0f, &inside), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_end_inside(nullptr, center, 0.0f, &inside), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_end_inside(asset.get(), center, 0.0f, nullptr), IMP_ERROR_INVALID_ARGUMENT);
}

TEST(ObjectBound, GridsThatMissTheBoxFallBackToTheBox) {
  // A file whose level-0 grids lie far outside its box (its answers are wrong, but it opens):
  // the polytope is empty, and the instance's world box is the box of its turned corners,
  // finite, met by a shaft through its centre.
  const pcso::LoadedMesh ball = loaded(pcso::test::uv_sphere(1.0, {0, 0, 0}, 12, 24));
  pcso::BakeSettings s;
  s.planes = 16;
  s.resolution = 16;
  std::vector<uint8_t> bytes = pcso::bake_impostor(ball, s);
  const pcso_file_header h = pcso::test::read_at<pcso_file_header>(bytes, 0);
  for (uint64_t i = 0; i < h.level_count * uint64_t(h.plane_count); ++i) {
    pcso_level_record2 r = pcso::test::level_record_at(bytes, i);
    r.base.origin_u = -3e38f;
    pcso::test::set_level_record_at(bytes, i, r);
  }
  pcso::test::reseal(bytes);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  EXPECT_TRUE(bound_of(asset).vertices.empty());
  impostor::Scene scene;
  const float c = std::cos(0.5f), sn = std::sin(0.5f);
  scene.add(asset, {c, 0, sn, 0, 0, 1, 0, 0, -sn, 0, c, 0});
  scene.commit();
  const impostor::Visibility v =
      scene.query(impostor::Shaft::point_to_point({0, 0, -3}, {0, 0, 3}));
  EXPECT_EQ(v.flags & IMP_FLAG_CULLED, 0u);
  EXPECT_TRUE(std::isfinite(v.value));
}

}  // namespace
