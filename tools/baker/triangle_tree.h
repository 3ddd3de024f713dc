// The top-down split of a mesh's triangles into the node tree of a hierarchical impostor.
// A triangle goes to exactly one child, by reference: its coverage is never clipped, so a
// node's box is the box of its own triangles and sibling boxes may overlap.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh.h"

namespace pcso {

struct TriangleNode {
  Vec3 bbox_min, bbox_max;                    // of the node's triangles' vertices
  uint32_t first_child = 0, child_count = 0;  // nodes[first_child, +child_count); 0: a leaf
  uint32_t begin = 0, end = 0;                // its triangles: order[begin, end)
  uint32_t depth = 0;                         // 0 at the root
};

struct TriangleTree {
  std::vector<TriangleNode> nodes;  // node 0 the root; a node's children are consecutive and
                                    // come after it (breadth first)
  std::vector<uint32_t> order;      // a permutation of the mesh's triangle indices
};

// Splits in two, top-down, with a binned surface-area heuristic over triangle centroids
// (the median along the longest axis where every centroid falls in one bin), until a node
// has at most `leaf_triangles` triangles or is `max_depth` deep. leaf_triangles 0: the root
// alone. Deterministic.
TriangleTree split_triangles(const Mesh& mesh, uint32_t leaf_triangles, uint32_t max_depth);

// The mesh of the triangles order[begin, end), with only the vertices they use.
Mesh sub_mesh(const Mesh& mesh, const std::vector<uint32_t>& order, uint32_t begin, uint32_t end);

}  // namespace pcso
