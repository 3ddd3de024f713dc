#include "light_tree.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "random.h"

namespace pcso::lightcuts {
namespace {

double angle_between(Vec3 a, Vec3 b) {
  return std::acos(std::clamp(dot(a, b), -1.0, 1.0));
}

double axis_of(Vec3 v, int axis) {
  return axis == 0 ? v.x : axis == 1 ? v.y : v.z;
}

// Top-down build over `order[begin, end)`; `key(light, k)` is the light's k-th split coordinate
// (k < keys), `finish(node, begin, end)` fills the node's bounds from its lights.
template <typename Key, typename Finish>
int32_t build(std::vector<LightNode>& nodes, std::vector<uint32_t>& order, size_t begin, size_t end,
              int keys, const Key& key, const Finish& finish, uint64_t seed) {
  const int32_t index = static_cast<int32_t>(nodes.size());
  nodes.emplace_back();
  if (end - begin == 1) {
    LightNode& leaf = nodes.back();
    leaf.rep = order[begin];
    leaf.count = 1;
    finish(leaf, begin, end);
    return index;
  }
  int best = 0;
  double best_extent = -1;
  for (int k = 0; k < keys; ++k) {
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = begin; i < end; ++i) {
      const double v = key(order[i], k);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (hi - lo > best_extent) {
      best_extent = hi - lo;
      best = k;
    }
  }
  const size_t mid = begin + (end - begin) / 2;
  std::nth_element(order.begin() + static_cast<std::ptrdiff_t>(begin),
                   order.begin() + static_cast<std::ptrdiff_t>(mid),
                   order.begin() + static_cast<std::ptrdiff_t>(end), [&](uint32_t a, uint32_t b) {
                     const double ka = key(a, best), kb = key(b, best);
                     return ka < kb || (ka == kb && a < b);
                   });
  const int32_t left = build(nodes, order, begin, mid, keys, key, finish, seed);
  const int32_t right = build(nodes, order, mid, end, keys, key, finish, seed);
  LightNode& node = nodes[static_cast<size_t>(index)];
  const LightNode& l = nodes[static_cast<size_t>(left)];
  const LightNode& r = nodes[static_cast<size_t>(right)];
  node.left = left;
  node.right = right;
  node.count = l.count + r.count;
  const double wl = std::max(0.0, l.intensity.luminance());
  const double wr = std::max(0.0, r.intensity.luminance());
  eval::Rng rng(eval::stream_seed(seed, static_cast<uint64_t>(index)));
  node.rep = (wl + wr > 0 ? rng.uniform() * (wl + wr) < wl : rng.uniform() < 0.5) ? l.rep : r.rep;
  finish(node, begin, end);
  return index;
}

}  // namespace

void bounding_cone(const std::vector<Vec3>& dirs, Vec3* axis, double* half_angle) {
  Vec3 sum;
  for (const Vec3& d : dirs) sum = sum + d;
  const double len = length(sum);
  *axis = len > 1e-9 * static_cast<double>(dirs.size()) ? sum * (1 / len) : Vec3{0, 1, 0};
  double worst = 0;
  for (const Vec3& d : dirs) worst = std::max(worst, angle_between(*axis, d));
  *half_angle = std::min(worst * (1 + 1e-9) + 1e-12, 3.14159265358979323846);
}

LightTree build_directional_tree(const std::vector<DirectionalLight>& lights, uint64_t seed) {
  LightTree tree;
  if (lights.empty()) return tree;
  std::vector<uint32_t> order(lights.size());
  std::iota(order.begin(), order.end(), 0u);
  tree.nodes.reserve(2 * lights.size());
  std::vector<Vec3> dirs;
  auto key = [&](uint32_t i, int k) { return axis_of(lights[i].direction, k); };
  auto finish = [&](LightNode& node, size_t begin, size_t end) {
    dirs.clear();
    Rgb sum;
    for (size_t i = begin; i < end; ++i) {
      dirs.push_back(lights[order[i]].direction);
      sum += lights[order[i]].irradiance;
    }
    node.intensity = sum;
    bounding_cone(dirs, &node.axis, &node.half_angle);
  };
  // One subtree per source (the sky's lights first), joined under the root.
  const size_t split =
      static_cast<size_t>(std::stable_partition(order.begin(), order.end(),
                                                [&](uint32_t i) { return lights[i].source == 0; }) -
                          order.begin());
  if (split == 0 || split == lights.size()) {
    build(tree.nodes, order, 0, lights.size(), 3, key, finish, seed);
    return tree;
  }
  tree.nodes.emplace_back();
  const int32_t left = build(tree.nodes, order, 0, split, 3, key, finish, seed);
  const int32_t right = build(tree.nodes, order, split, lights.size(), 3, key, finish, seed);
  LightNode& root = tree.nodes[0];
  const LightNode& l = tree.nodes[static_cast<size_t>(left)];
  const LightNode& r = tree.nodes[static_cast<size_t>(right)];
  root.left = left;
  root.right = right;
  root.count = l.count + r.count;
  const double wl = std::max(0.0, l.intensity.luminance());
  const double wr = std::max(0.0, r.intensity.luminance());
  eval::Rng rng(eval::stream_seed(seed, 0));
  root.rep = rng.uniform() * (wl + wr) < wl ? l.rep : r.rep;
  finish(root, 0, lights.size());
  return tree;
}

LightTree build_point_tree(const std::vector<PointLight>& lights, double orientation_scale,
                           uint64_t seed) {
  LightTree tree;
  if (lights.empty()) return tree;
  std::vector<uint32_t> order(lights.size());
  std::iota(order.begin(), order.end(), 0u);
  tree.nodes.reserve(2 * lights.size());
  std::vector<Vec3> dirs;
  auto key = [&](uint32_t i, int k) {
    return k < 3 ? axis_of(lights[i].position, k)
                 : orientation_scale * axis_of(lights[i].normal, k - 3);
  };
  auto finish = [&](LightNode& node, size_t begin, size_t end) {
    dirs.clear();
    Rgb sum;
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = begin; i < end; ++i) {
      const PointLight& l = lights[order[i]];
      dirs.push_back(l.normal);
      sum += l.intensity;
      lo = {std::min(lo.x, l.position.x), std::min(lo.y, l.position.y),
            std::min(lo.z, l.position.z)};
      hi = {std::max(hi.x, l.position.x), std::max(hi.y, l.position.y),
            std::max(hi.z, l.position.z)};
    }
    node.intensity = sum;
    node.lo = lo;
    node.hi = hi;
    bounding_cone(dirs, &node.axis, &node.half_angle);
  };
  build(tree.nodes, order, 0, lights.size(), 6, key, finish, seed);
  return tree;
}

}  // namespace pcso::lightcuts
