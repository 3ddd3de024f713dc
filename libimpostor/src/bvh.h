// A bounding volume hierarchy over axis-aligned boxes (binned surface-area heuristic), for
// any set of boxes: the instances of a scene today, the parts of an asset later. The tree
// only groups the boxes; what a visit means (a shaft test, a query) belongs to its user.
#pragma once

#include <cstdint>
#include <vector>

namespace impostor::detail {

struct BvhBox {
  float lo[3], hi[3];
};

// A node's box is the exact union of its boxes (no padding, no rounding), so a test that is
// monotone in the box (a larger box never fails where a smaller one passes) visits a node
// whenever it would pass any box below it.
struct BvhNode {
  float lo[3];
  uint32_t first;  // inner node: index of the left child, the right one is first + 1;
                   // leaf: index into Bvh::order of its first box
  float hi[3];
  uint32_t count;  // 0: inner node; leaf: its number of boxes, 1 .. kBvhMaxLeafSize
};
static_assert(sizeof(BvhNode) == 32, "two nodes per cache line");

constexpr uint32_t kBvhMaxLeafSize = 4;  // at most 255 (BvhWideNode::count)
// No leaf is deeper than this (the root has depth 0), whatever the boxes: a traversal that
// keeps the right child while it descends the left needs a stack of kBvhMaxDepth entries.
constexpr uint32_t kBvhMaxDepth = 64;

struct Bvh {
  std::vector<BvhNode> nodes;   // nodes[0] is the root; empty for no boxes
  std::vector<uint32_t> order;  // the boxes' indices, leaf after leaf
};

// Builds the tree over `count` boxes (finite, lo <= hi) in O(count log count). Deterministic:
// the same boxes in the same order give the same tree. Throws std::bad_alloc.
Bvh build_bvh(const BvhBox* boxes, uint32_t count);

// Children per node of the wide tree (a multiple of 4: one SSE register holds one coordinate
// of four children).
constexpr uint32_t kBvhWidth = 8;

// The same tree with up to kBvhWidth children per node (a binary node's grandchildren pulled
// up, the largest first), their boxes side by side so that one SSE register holds one
// coordinate of four of them: a few tests answer for every child, and the tree is a third as
// deep as the binary one. A node is four cache lines, on a line boundary.
struct alignas(64) BvhWideNode {
  float lo[3][kBvhWidth];     // lo[axis][child]; unused children: 0
  float hi[3][kBvhWidth];     // the same for hi
  uint32_t first[kBvhWidth];  // inner child: index of its wide node; leaf: index into Bvh::order
  uint8_t count[kBvhWidth];   // 0: inner child; leaf: its number of boxes
  uint32_t children;          // 1 .. kBvhWidth (1 only for a root that is a leaf)
  uint32_t reserved[5];
};
static_assert(kBvhWidth == 8 && sizeof(BvhWideNode) == 256, "four cache lines");

struct BvhWide {
  std::vector<BvhWideNode> nodes;  // nodes[0] is the root; empty for no boxes
  std::vector<uint32_t> order;     // as Bvh::order
};

// `bvh` collapsed to up to kBvhWidth children per node. No deeper than `bvh`, so a traversal
// that keeps up to kBvhWidth - 1 siblings per level needs a stack of
// (kBvhWidth - 1) kBvhMaxDepth + 1 entries.
BvhWide widen_bvh(Bvh bvh);

}  // namespace impostor::detail
