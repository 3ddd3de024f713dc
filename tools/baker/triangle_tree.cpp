#include "triangle_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace pcso {
namespace {

constexpr int kBins = 16;

struct Box {
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  void grow(Vec3 p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  void grow(const Box& b) {
    if (b.lo.x <= b.hi.x) {
      grow(b.lo);
      grow(b.hi);
    }
  }
  double half_area() const {
    if (!(lo.x <= hi.x)) return 0;
    const Vec3 e = hi - lo;
    return e.x * e.y + e.y * e.z + e.z * e.x;
  }
};

double axis(Vec3 v, int k) {
  return k == 0 ? v.x : k == 1 ? v.y : v.z;
}

struct Work {
  std::vector<Box> boxes;       // per triangle
  std::vector<Vec3> centroids;  // per triangle
};

Box range_box(const Work& w, const std::vector<uint32_t>& order, uint32_t begin, uint32_t end,
              Box* centroid_box) {
  Box b;
  for (uint32_t i = begin; i < end; ++i) {
    b.grow(w.boxes[order[i]]);
    centroid_box->grow(w.centroids[order[i]]);
  }
  return b;
}

// Reorders order[begin, end) into two non-empty halves and returns where the second
// starts: the binned-SAH plane of the cheapest axis, or the median of the longest axis.
uint32_t partition(const Work& w, std::vector<uint32_t>& order, uint32_t begin, uint32_t end,
                   const Box& centroids) {
  double best_cost = std::numeric_limits<double>::infinity();
  int best_axis = -1, best_bin = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = axis(centroids.lo, k), extent = axis(centroids.hi, k) - lo;
    if (!(extent > 0)) continue;
    Box bins[kBins];
    uint32_t counts[kBins] = {};
    for (uint32_t i = begin; i < end; ++i) {
      const uint32_t t = order[i];
      const int b = std::min(kBins - 1, int((axis(w.centroids[t], k) - lo) / extent * kBins));
      bins[b].grow(w.boxes[t]);
      ++counts[b];
    }
    // Cost of cutting after bin b: area(left) * count(left) + area(right) * count(right).
    double right_area[kBins];
    uint32_t right_count[kBins];
    Box acc;
    uint32_t n = 0;
    for (int b = kBins - 1; b > 0; --b) {
      acc.grow(bins[b]);
      n += counts[b];
      right_area[b] = acc.half_area();
      right_count[b] = n;
    }
    Box left;
    uint32_t left_count = 0;
    for (int b = 0; b < kBins - 1; ++b) {
      left.grow(bins[b]);
      left_count += counts[b];
      if (left_count == 0 || right_count[b + 1] == 0) continue;
      const double cost = left.half_area() * left_count + right_area[b + 1] * right_count[b + 1];
      if (cost < best_cost) {
        best_cost = cost;
        best_axis = k;
        best_bin = b;
      }
    }
  }
  if (best_axis >= 0) {
    const double lo = axis(centroids.lo, best_axis);
    const double extent = axis(centroids.hi, best_axis) - lo;
    const auto mid =
        std::stable_partition(order.begin() + begin, order.begin() + end, [&](uint32_t t) {
          return std::min(kBins - 1,
                          int((axis(w.centroids[t], best_axis) - lo) / extent * kBins)) <= best_bin;
        });
    return static_cast<uint32_t>(mid - order.begin());
  }
  // Every centroid in one point or one bin: halve by index (the order is deterministic).
  return begin + (end - begin) / 2;
}

}  // namespace

TriangleTree split_triangles(const Mesh& mesh, uint32_t leaf_triangles, uint32_t max_depth) {
  const uint32_t count = static_cast<uint32_t>(mesh.triangles.size());
  Work w;
  w.boxes.resize(count);
  w.centroids.resize(count);
  for (uint32_t t = 0; t < count; ++t) {
    Vec3 sum{0, 0, 0};
    for (uint32_t v : mesh.triangles[t]) {
      w.boxes[t].grow(mesh.positions[v]);
      sum = sum + mesh.positions[v];
    }
    w.centroids[t] = sum * (1.0 / 3.0);
  }
  TriangleTree tree;
  tree.order.resize(count);
  for (uint32_t t = 0; t < count; ++t) tree.order[t] = t;
  tree.nodes.push_back({});
  tree.nodes[0].end = count;
  // Breadth first: nodes[i]'s children are appended together, after every node before them.
  for (size_t i = 0; i < tree.nodes.size(); ++i) {
    TriangleNode node = tree.nodes[i];
    Box centroids;
    const Box box = range_box(w, tree.order, node.begin, node.end, &centroids);
    node.bbox_min = box.lo;
    node.bbox_max = box.hi;
    const uint32_t n = node.end - node.begin;
    if (leaf_triangles > 0 && n > leaf_triangles && n > 1 && node.depth < max_depth) {
      const uint32_t mid = partition(w, tree.order, node.begin, node.end, centroids);
      node.first_child = static_cast<uint32_t>(tree.nodes.size());
      node.child_count = 2;
      TriangleNode left, right;
      left.begin = node.begin;
      left.end = right.begin = mid;
      right.end = node.end;
      left.depth = right.depth = node.depth + 1;
      tree.nodes.push_back(left);
      tree.nodes.push_back(right);
    }
    tree.nodes[i] = node;
  }
  return tree;
}

Mesh sub_mesh(const Mesh& mesh, const std::vector<uint32_t>& order, uint32_t begin, uint32_t end) {
  Mesh out;
  out.triangles.reserve(end - begin);
  std::unordered_map<uint32_t, uint32_t> remap;
  for (uint32_t i = begin; i < end; ++i) {
    std::array<uint32_t, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh.triangles[order[i]][size_t(k)];
      const auto [it, added] = remap.emplace(v, static_cast<uint32_t>(out.positions.size()));
      if (added) out.positions.push_back(mesh.positions[v]);
      tri[size_t(k)] = it->second;
    }
    out.triangles.push_back(tri);
  }
  return out;
}

}  // namespace pcso
