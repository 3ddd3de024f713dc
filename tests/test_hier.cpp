// Hierarchical impostors: the split of a mesh's triangles into a node tree and the bake of
// every node (tools/baker), and the queries' descent of the tree (libimpostor).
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
#include "pcso_writer.h"
#include "pyramid.h"
#include "triangle_tree.h"

namespace {

using pcso::Vec3;

pcso::LoadedMesh make_mesh(std::vector<Vec3> positions,
                           std::vector<std::array<uint32_t, 3>> triangles) {
  pcso::LoadedMesh m;
  m.mesh.positions = std::move(positions);
  m.mesh.triangles = std::move(triangles);
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "generated";
  return m;
}

// `count` small triangles scattered in a 4 x 2 x 1 box, some sharing vertices.
pcso::LoadedMesh scattered(uint32_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p;
  std::vector<std::array<uint32_t, 3>> t;
  for (uint32_t i = 0; i < count; ++i) {
    const Vec3 c{4 * u(rng), 2 * u(rng), u(rng)};
    const uint32_t base = static_cast<uint32_t>(p.size());
    p.push_back(c);
    p.push_back(c + Vec3{0.1 * u(rng) + 0.01, 0, 0.05 * u(rng)});
    p.push_back(c + Vec3{0, 0.1 * u(rng) + 0.01, 0.05 * u(rng)});
    // Every fourth triangle reuses the previous triangle's vertices.
    if (i % 4 == 3) {
      t.push_back({base - 3, base - 1, base + 1});
    } else {
      t.push_back({base, base + 1, base + 2});
    }
  }
  return make_mesh(p, t);
}

// Two unit squares facing +z, side by side in x with a gap of `gap` between them.
pcso::LoadedMesh two_squares(double gap) {
  const double a = 0.5 * gap, b = a + 1.0;
  return make_mesh({{-b, -0.5, 0},
                    {-a, -0.5, 0},
                    {-a, 0.5, 0},
                    {-b, 0.5, 0},
                    {a, -0.5, 0},
                    {b, -0.5, 0},
                    {b, 0.5, 0},
                    {a, 0.5, 0}},
                   {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}});
}

bool contains(const pcso::TriangleNode& n, Vec3 p) {
  return p.x >= n.bbox_min.x && p.x <= n.bbox_max.x && p.y >= n.bbox_min.y && p.y <= n.bbox_max.y &&
         p.z >= n.bbox_min.z && p.z <= n.bbox_max.z;
}

TEST(TriangleTree, EveryTriangleLandsInExactlyOneLeaf) {
  const pcso::LoadedMesh m = scattered(1000, 7);
  const pcso::TriangleTree tree = pcso::split_triangles(m.mesh, 16, 30);
  ASSERT_GT(tree.nodes.size(), 1u);
  // The order is a permutation of the triangles.
  std::vector<uint32_t> sorted = tree.order;
  std::sort(sorted.begin(), sorted.end());
  for (uint32_t i = 0; i < sorted.size(); ++i) ASSERT_EQ(sorted[i], i);
  EXPECT_EQ(sorted.size(), m.mesh.triangles.size());
  // The leaves' ranges tile [0, T) without a gap or an overlap; every child range lies in
  // its parent's, and the children's ranges tile the parent's.
  std::vector<std::pair<uint32_t, uint32_t>> leaves;
  for (size_t i = 0; i < tree.nodes.size(); ++i) {
    const pcso::TriangleNode& n = tree.nodes[i];
    for (uint32_t k = n.begin; k < n.end; ++k) {
      for (uint32_t v : m.mesh.triangles[tree.order[k]]) {
        ASSERT_TRUE(contains(n, m.mesh.positions[v])) << "node " << i;
      }
    }
    if (n.child_count == 0) {
      leaves.emplace_back(n.begin, n.end);
      EXPECT_LE(n.end - n.begin, 16u) << "leaf " << i;
      EXPECT_GT(n.end, n.begin) << "leaf " << i;
      continue;
    }
    ASSERT_GT(n.first_child, i) << "children come after their parent";
    uint32_t at = n.begin;
    for (uint32_t c = n.first_child; c < n.first_child + n.child_count; ++c) {
      ASSERT_LT(c, tree.nodes.size());
      EXPECT_EQ(tree.nodes[c].begin, at);
      EXPECT_EQ(tree.nodes[c].depth, n.depth + 1);
      at = tree.nodes[c].end;
    }
    EXPECT_EQ(at, n.end);
  }
  std::sort(leaves.begin(), leaves.end());
  uint32_t at = 0;
  for (const auto& [begin, end] : leaves) {
    EXPECT_EQ(begin, at);
    at = end;
  }
  EXPECT_EQ(at, m.mesh.triangles.size());
}

TEST(TriangleTree, NoBudgetIsOneNodeAndTheDepthIsBounded) {
  const pcso::LoadedMesh m = scattered(300, 3);
  const pcso::TriangleTree one = pcso::split_triangles(m.mesh, 0, 30);
  ASSERT_EQ(one.nodes.size(), 1u);
  EXPECT_EQ(one.nodes[0].end, 300u);
  const pcso::TriangleTree shallow = pcso::split_triangles(m.mesh, 1, 2);
  uint32_t deepest = 0;
  for (const pcso::TriangleNode& n : shallow.nodes) deepest = std::max(deepest, n.depth);
  EXPECT_EQ(deepest, 2u);
  EXPECT_EQ(shallow.nodes.size(), 7u);
}

TEST(TriangleTree, SubMeshKeepsOnlyTheVerticesItUses) {
  const pcso::LoadedMesh m = two_squares(1.0);
  const pcso::TriangleTree tree = pcso::split_triangles(m.mesh, 2, 8);
  ASSERT_EQ(tree.nodes.size(), 3u);
  for (uint32_t c = 1; c < 3; ++c) {
    const pcso::Mesh part =
        pcso::sub_mesh(m.mesh, tree.order, tree.nodes[c].begin, tree.nodes[c].end);
    EXPECT_EQ(part.triangles.size(), 2u);
    EXPECT_EQ(part.positions.size(), 4u);
    for (const auto& t : part.triangles) {
      for (uint32_t v : t) ASSERT_LT(v, part.positions.size());
    }
  }
}

pcso::BakeSettings small_hierarchy() {
  pcso::BakeSettings s;
  s.planes = 16;
  s.resolution = 32;
  s.leaf_triangles = 8;
  return s;
}

TEST(HierarchicalBake, IsTheSameWhateverTheThreadCount) {
  const pcso::LoadedMesh m = scattered(200, 11);
  pcso::BakeSettings s = small_hierarchy();
  s.threads = 1;
  const pcso::BakedImpostor one = pcso::bake_nodes(m, s);
  s.threads = 3;
  const pcso::BakedImpostor three = pcso::bake_nodes(m, s);
  ASSERT_GT(one.nodes.size(), 3u);
  ASSERT_EQ(one.nodes.size(), three.nodes.size());
  for (size_t n = 0; n < one.nodes.size(); ++n) {
    const pcso::BakedNode &a = one.nodes[n], &b = three.nodes[n];
    ASSERT_EQ(a.level_begin, b.level_begin);
    ASSERT_EQ(a.planes.size(), b.planes.size());
    for (size_t p = 0; p < a.planes.size(); ++p) {
      EXPECT_EQ(a.planes[p].covered_area, b.planes[p].covered_area);
      ASSERT_EQ(a.planes[p].levels.size(), b.planes[p].levels.size());
      for (size_t l = 0; l < a.planes[p].levels.size(); ++l) {
        ASSERT_EQ(a.planes[p].levels[l].image.texels, b.planes[p].levels[l].image.texels)
            << "node " << n << " plane " << p << " level " << l;
      }
    }
  }
}

TEST(HierarchicalBake, NodesKeepTheLevelsTheyServe) {
  const pcso::LoadedMesh m = scattered(200, 5);
  const pcso::BakeSettings s = small_hierarchy();
  const pcso::BakedImpostor imp = pcso::bake_nodes(m, s);
  uint64_t leaf_triangles = 0;
  for (size_t n = 0; n < imp.nodes.size(); ++n) {
    const pcso::BakedNode& node = imp.nodes[n];
    const double diagonal = pcso::length(node.bbox_max - node.bbox_min);
    ASSERT_EQ(node.planes.size(), s.planes);
    if (node.child_count == 0) {
      leaf_triangles += node.triangle_count;
      EXPECT_EQ(node.cutover_radius, 0.0);
      EXPECT_EQ(node.level_begin, 0u);
      continue;
    }
    EXPECT_NEAR(node.cutover_radius, s.cutover_fraction * diagonal, 1e-12 * diagonal);
    // The first level kept is no wider than the narrowest shaft the node answers (half its
    // cut-over radius) on any plane.
    for (const pcso::BakedPlane& p : node.planes) {
      EXPECT_LE(p.levels[0].blur_radius, 0.5 * node.cutover_radius * (1 + 1e-12)) << "node " << n;
    }
  }
  EXPECT_EQ(leaf_triangles, m.mesh.triangles.size());
  EXPECT_GT(imp.nodes[0].level_begin, 0u) << "the root needs no level finer than its band";
}

TEST(HierarchicalBake, RefusesADepthBeyondTheLimit) {
  pcso::BakeSettings s = small_hierarchy();
  s.max_depth = 49;
  EXPECT_THROW(pcso::bake_nodes(two_squares(1.0), s), std::invalid_argument);
  s.max_depth = 8;
  s.cutover_fraction = 0;
  EXPECT_THROW(pcso::bake_nodes(two_squares(1.0), s), std::invalid_argument);
}

// Two unit cubes, [-1.5, -0.5] and [0.5, 1.5] in x, [-0.5, 0.5] in y and z: a gap of 1.
pcso::LoadedMesh two_cubes() {
  std::vector<Vec3> p;
  std::vector<std::array<uint32_t, 3>> t;
  for (const double x0 : {-1.5, 0.5}) {
    const uint32_t base = static_cast<uint32_t>(p.size());
    for (int i = 0; i < 8; ++i) {
      p.push_back({(i & 1) ? x0 + 1 : x0, (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5});
    }
    const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      t.push_back({base + f[0], base + f[1], base + f[2]});
      t.push_back({base + f[0], base + f[2], base + f[3]});
    }
  }
  return make_mesh(p, t);
}

struct Opened {
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
};

Opened open(const pcso::BakedImpostor& imp) {
  Opened o;
  o.bytes = pcso::serialize_pcso(imp);
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  o.asset = impostor::Asset::open_memory(o.bytes.data(), o.bytes.size(), options);
  return o;
}

// The root of a hierarchical bake alone, as a one-node asset.
pcso::BakedImpostor root_alone(pcso::BakedImpostor imp) {
  imp.nodes.resize(1);
  imp.nodes[0].first_child = imp.nodes[0].child_count = 0;
  imp.nodes[0].cutover_radius = 0;
  return imp;
}

// The cubes as a root and two leaves, and the root alone.
struct CubesTree {
  Opened tree, root;
  CubesTree() {
    pcso::BakeSettings s;
    s.planes = 36;
    s.resolution = 64;
    s.leaf_triangles = 12;
    const pcso::BakedImpostor imp = pcso::bake_nodes(two_cubes(), s);
    EXPECT_EQ(imp.nodes.size(), 3u);
    tree = open(imp);
    root = open(root_alone(imp));
  }
};

const CubesTree& cubes() {
  static const CubesTree c;
  return c;
}

TEST(HierarchicalQuery, WideFarShaftsAnswerAsTheRoot) {
  const CubesTree& c = cubes();
  ASSERT_EQ(c.tree.asset.node_count(), 3u);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int compared = 0;
  for (int i = 0; i < 300; ++i) {
    const float dx = u(rng), dy = u(rng), dz = u(rng);
    const float len = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (len < 0.1f) continue;
    const impostor::Vec3 a{20 * dx / len + u(rng), 20 * dy / len + u(rng), 20 * dz / len};
    const impostor::Vec3 b{-a[0] + u(rng), -a[1] + u(rng), -a[2] + u(rng)};
    const float radius = 2.5f + u(rng);
    const imp_shaft shaft = impostor::Shaft::sphere_to_sphere(a, radius, b, radius);
    const impostor::Visibility tree = c.tree.asset.query(shaft);
    const impostor::Visibility root = c.root.asset.query(shaft);
    ASSERT_EQ(tree.value, root.value) << "shaft " << i;
    ASSERT_EQ(tree.flags, root.flags) << "shaft " << i;
    compared += root.value < 1.0f;
  }
  EXPECT_GT(compared, 100);
}

TEST(HierarchicalQuery, NarrowShaftsThroughTheGapBeatTheRoot) {
  // Rays along z at x across both cubes and the gap: visibility 0 through a cube, 1 outside.
  const CubesTree& c = cubes();
  double tree_se = 0, root_se = 0;
  int n = 0;
  for (float x = -1.45f; x <= 1.45f; x += 0.05f, ++n) {
    const imp_shaft ray = impostor::Shaft::point_to_point({x, 0.1f, -5}, {x, 0.1f, 5});
    const double truth = std::fabs(x) > 0.5f && std::fabs(x) < 1.5f ? 0.0 : 1.0;
    const double tree = c.tree.asset.query(ray).value, root = c.root.asset.query(ray).value;
    tree_se += (tree - truth) * (tree - truth);
    root_se += (root - truth) * (root - truth);
  }
  const double tree_rmse = std::sqrt(tree_se / n), root_rmse = std::sqrt(root_se / n);
  EXPECT_LT(tree_rmse, 0.5 * root_rmse) << "tree " << tree_rmse << ", root " << root_rmse;
  // A ray through the middle of the gap meets neither leaf: exactly visible.
  EXPECT_EQ(c.tree.asset.query(impostor::Shaft::point_to_point({0, 0, -5}, {0, 0, 5})).value, 1.0f);
}

TEST(HierarchicalQuery, AnswersAreContinuousAcrossTheCutover) {
  // Shafts through the middle of the gap, ever wider: the root's cut-over band lies inside
  // the sweep (the footprint crosses half the cut-over radius and the cut-over radius).
  const CubesTree& c = cubes();
  const float cutover = c.tree.asset.node(0).cutover_radius;
  ASSERT_GT(cutover, 0.0f);
  float previous = -1, widest_step = 0, widest_departure = 0;
  const int steps = 400;
  for (int i = 0; i <= steps; ++i) {
    const float r = 0.05f + 3.0f * cutover * float(i) / steps;
    const imp_shaft shaft = impostor::Shaft::sphere_to_sphere({0, 0, -20}, r, {0, 0, 20}, r);
    const float v = c.tree.asset.query(shaft).value;
    if (previous >= 0) widest_step = std::max(widest_step, std::fabs(v - previous));
    previous = v;
    widest_departure = std::max(widest_departure, std::fabs(v - c.root.asset.query(shaft).value));
  }
  EXPECT_LT(widest_step, 0.02f) << widest_step;
  // Narrow, the children answer, and differently from the root (which answers the wide):
  // a switch from one to the other without the blend would jump by this much.
  EXPECT_GT(widest_departure, 4 * widest_step) << widest_departure << " " << widest_step;
}

TEST(HierarchicalQuery, FlaggedOnlyWhenAnEndIsInsideALeafBox) {
  const CubesTree& c = cubes();
  // From the gap (inside the root's box, outside both leaves') up and away.
  const imp_shaft from_gap = impostor::Shaft::point_to_point({0, 0, 0}, {0.3f, 0.2f, 10});
  EXPECT_EQ(c.tree.asset.query(from_gap).flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  EXPECT_NE(c.root.asset.query(from_gap).flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  // From inside a cube.
  const imp_shaft from_cube = impostor::Shaft::point_to_point({-1, 0, 0}, {-1, 0, 10});
  EXPECT_NE(c.tree.asset.query(from_cube).flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  // Past the gap from far away: no end near anything.
  const imp_shaft far = impostor::Shaft::point_to_point({-1, 0, -10}, {-1, 0, 10});
  EXPECT_EQ(c.tree.asset.query(far).flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
}

TEST(HierarchicalQuery, AnInstanceAnswersAsTheAssetAndBatchesAsSingleQueries) {
  const CubesTree& c = cubes();
  impostor::Scene scene;
  scene.add(c.tree.asset, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0});
  scene.commit();
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < 200; ++i) {
    const float radius = 0.05f + 0.5f * std::fabs(u(rng));
    shafts.push_back(
        impostor::Shaft::point_to_sphere({u(rng), u(rng), -6}, {u(rng), u(rng), 6}, radius));
  }
  std::vector<float> batch(shafts.size());
  std::vector<uint32_t> flags(shafts.size());
  c.tree.asset.query_batch(shafts, batch.data(), flags.data());
  for (size_t i = 0; i < shafts.size(); ++i) {
    const impostor::Visibility one = c.tree.asset.query(shafts[i]);
    const impostor::Visibility in_scene = scene.query(shafts[i]);
    ASSERT_EQ(one.value, batch[i]) << i;
    ASSERT_EQ(one.flags, flags[i]) << i;
    ASSERT_NEAR(one.value, in_scene.value, 1e-6f) << i;  // the scene's object-space shaft
    ASSERT_EQ(one.flags, in_scene.flags) << i;
  }
}

// A deeper tree (scattered triangles, 8 a leaf) and shafts through it from outside and from
// inside its box, rays and cones of every width across the cut-over bands.
struct ScatteredTree {
  Opened tree;
  std::vector<imp_shaft> shafts;
  ScatteredTree() {
    const pcso::BakedImpostor imp = pcso::bake_nodes(scattered(300, 7), small_hierarchy());
    EXPECT_GT(imp.nodes.size(), 15u);
    tree = open(imp);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int i = 0; i < 1500; ++i) {
      const bool inside = i % 3 == 0;
      const impostor::Vec3 a = inside ? impostor::Vec3{4 * u(rng), 2 * u(rng), u(rng)}
                                      : impostor::Vec3{-3 + 10 * u(rng), -3 + 8 * u(rng), -4};
      const impostor::Vec3 b{-3 + 10 * u(rng), -3 + 8 * u(rng), 5};
      const float radius = i % 4 == 0 ? 0.0f : 1.5f * u(rng) * u(rng);
      shafts.push_back(radius > 0.0f ? impostor::Shaft::point_to_sphere(a, b, radius)
                                     : impostor::Shaft::point_to_point(a, b));
    }
  }
};

imp_query_config with_cut(float cut) {
  imp_query_config c = imp_query_config_default();
  c.min_visibility = cut;
  return c;
}

uint32_t bits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

TEST(HierarchicalQuery, AnOpacityCutStopsTheDescentOnlyBelowIt) {
  static const ScatteredTree t;
  const impostor::Asset& asset = t.tree.asset;
  ASSERT_GT(asset.node_count(), 15u);
  impostor::Scene scene;
  scene.add(asset, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0});
  scene.commit();
  int partial = 0, full_kept = 0;
  for (size_t i = 0; i < t.shafts.size(); ++i) {
    const imp_shaft& s = t.shafts[i];
    const impostor::Visibility full = asset.query(s);
    const impostor::Visibility full_scene = scene.query(s);
    // Fixed cuts, the answer itself (kept) and the next float above it (below the cut).
    const float cuts[] = {
        0.02f, 0.1f, 0.3f, 0.6f, 0.95f, full.value, std::nextafter(full.value, 2.0f)};
    for (const float cut : cuts) {
      if (!(cut > 0.0f && cut <= 1.0f)) continue;
      const imp_query_config c = with_cut(cut);
      const impostor::Visibility v = asset.query(s, &c);
      if (full.value >= cut) {
        ASSERT_EQ(bits(v.value), bits(full.value)) << "shaft " << i << " cut " << cut;
        ASSERT_EQ(v.flags, full.flags) << "shaft " << i << " cut " << cut;
        ++full_kept;
      } else {
        ASSERT_LT(v.value, cut) << "shaft " << i;
        // A partial answer leaves factors out: never below the full answer (up to rounding).
        ASSERT_GE(v.value, full.value - 1e-5f) << "shaft " << i;
        partial += v.value != full.value;
      }
      // Deterministic, and the batch and the scene (one instance) answer as the query.
      ASSERT_EQ(bits(asset.query(s, &c).value), bits(v.value)) << "shaft " << i;
      float batch = -1.0f;
      uint32_t batch_flags = 0;
      ASSERT_EQ(imp_asset_query_batch(asset.get(), &c, &s, 1, &batch, &batch_flags), IMP_OK);
      ASSERT_EQ(bits(batch), bits(v.value)) << "shaft " << i;
      ASSERT_EQ(batch_flags, v.flags) << "shaft " << i;
      const impostor::Visibility in_scene = scene.query(s, &c);
      if (full_scene.value >= cut) {
        ASSERT_EQ(bits(in_scene.value), bits(full_scene.value)) << "shaft " << i;
      } else {
        ASSERT_LT(in_scene.value, cut) << "shaft " << i;
      }
    }
  }
  // The cut did stop descents (answers that differ from the full ones), and kept the rest.
  EXPECT_GT(partial, 100) << partial;
  EXPECT_GT(full_kept, 1000) << full_kept;
}

}  // namespace
