// Hierarchical impostors: the split of a mesh's triangles into a node tree and the bake of
// every node (tools/baker), and the queries' descent of the tree (libimpostor).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "bake.h"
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
  return make_mesh({{-b, -0.5, 0}, {-a, -0.5, 0}, {-a, 0.5, 0}, {-b, 0.5, 0},
                    {a, -0.5, 0}, {b, -0.5, 0}, {b, 0.5, 0}, {a, 0.5, 0}},
                   {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}});
}

bool contains(const pcso::TriangleNode& n, Vec3 p) {
  return p.x >= n.bbox_min.x && p.x <= n.bbox_max.x && p.y >= n.bbox_min.y &&
         p.y <= n.bbox_max.y && p.z >= n.bbox_min.z && p.z <= n.bbox_max.z;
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

}  // namespace
