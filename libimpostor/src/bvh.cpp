// The binned-SAH builder: top down, each node's boxes binned by their centres along the axis
// where the centres spread most, split where the surface-area cost (area times count, both
// sides) is least. Leaves hold at most kBvhMaxLeafSize boxes. Past a depth that leaves 33
// levels, or when the centres do not spread, the split is at the median centre instead: it
// halves the count every level, which bounds the depth for any input.
#include "bvh.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace impostor::detail {
namespace {

constexpr uint32_t kBins = 16;
constexpr uint32_t kMedianDepth = kBvhMaxDepth - 33;  // 2^32 boxes need 31 halvings to leaves

struct Bounds {
  float lo[3] = {INFINITY, INFINITY, INFINITY};
  float hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  void grow(const float* box_lo, const float* box_hi) {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], box_lo[i]);
      hi[i] = std::max(hi[i], box_hi[i]);
    }
  }
  void grow(const Bounds& b) { grow(b.lo, b.hi); }
  // Half the surface area; 0 for an empty bounds.
  float half_area() const {
    if (!(lo[0] <= hi[0])) return 0.0f;
    const float x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
    return x * y + y * z + z * x;
  }
};

class Builder {
 public:
  Builder(const BvhBox* boxes, uint32_t count) : boxes_(boxes), centres_(size_t(count) * 3) {
    for (uint32_t i = 0; i < count; ++i) {
      for (int k = 0; k < 3; ++k)
        centres_[3 * size_t(i) + size_t(k)] = boxes[i].lo[k] + boxes[i].hi[k];
    }
    bvh_.order.resize(count);
    std::iota(bvh_.order.begin(), bvh_.order.end(), 0u);
    bvh_.nodes.reserve(count > 0 ? 2 * size_t(count) - 1 : 0);
  }

  Bvh build() {
    if (!bvh_.order.empty()) {
      bvh_.nodes.emplace_back();
      build_node(0, 0, static_cast<uint32_t>(bvh_.order.size()), 0);
    }
    return std::move(bvh_);
  }

 private:
  float centre(uint32_t box, int axis) const { return centres_[3 * size_t(box) + size_t(axis)]; }

  void build_node(uint32_t node, uint32_t begin, uint32_t end, uint32_t depth) {
    if (depth >= kBvhMaxDepth) throw std::logic_error("bvh deeper than its bound");
    Bounds box, centres;
    for (uint32_t k = begin; k < end; ++k) {
      const BvhBox& b = boxes_[bvh_.order[k]];
      box.grow(b.lo, b.hi);
      const float* c = &centres_[3 * size_t(bvh_.order[k])];
      centres.grow(c, c);
    }
    BvhNode& n = bvh_.nodes[node];
    for (int i = 0; i < 3; ++i) {
      n.lo[i] = box.lo[i];
      n.hi[i] = box.hi[i];
    }
    if (end - begin <= kBvhMaxLeafSize) {
      n.first = begin;
      n.count = end - begin;
      return;
    }
    int axis = 0;
    for (int i = 1; i < 3; ++i) {
      if (centres.hi[i] - centres.lo[i] > centres.hi[axis] - centres.lo[axis]) axis = i;
    }
    uint32_t mid = 0;
    if (depth < kMedianDepth && centres.hi[axis] > centres.lo[axis]) {
      mid = split_sah(begin, end, axis, centres.lo[axis], centres.hi[axis]);
    }
    if (mid <= begin || mid >= end) mid = split_median(begin, end, axis);
    const uint32_t children = static_cast<uint32_t>(bvh_.nodes.size());
    n.first = children;
    n.count = 0;
    bvh_.nodes.emplace_back();  // `n` may dangle from here
    bvh_.nodes.emplace_back();
    build_node(children, begin, mid, depth + 1);
    build_node(children + 1, mid, end, depth + 1);
  }

  // The partition point of the cheapest bin boundary, or 0 when every centre fell into one
  // bin.
  uint32_t split_sah(uint32_t begin, uint32_t end, int axis, float c_lo, float c_hi) {
    const float scale = float(kBins) / (c_hi - c_lo);
    auto bin_of = [&](uint32_t box) {
      const float f = (centre(box, axis) - c_lo) * scale;
      return f >= float(kBins - 1) ? kBins - 1 : (f > 0.0f ? static_cast<uint32_t>(f) : 0u);
    };
    Bounds bins[kBins];
    uint32_t counts[kBins] = {};
    for (uint32_t k = begin; k < end; ++k) {
      const uint32_t b = bin_of(bvh_.order[k]);
      bins[b].grow(boxes_[bvh_.order[k]].lo, boxes_[bvh_.order[k]].hi);
      ++counts[b];
    }
    // right_area[i], right_count[i]: bins i .. kBins - 1.
    float right_area[kBins];
    uint32_t right_count[kBins];
    Bounds right;
    uint32_t right_n = 0;
    for (uint32_t i = kBins; i-- > 0;) {
      right.grow(bins[i]);
      right_n += counts[i];
      right_area[i] = right.half_area();
      right_count[i] = right_n;
    }
    Bounds left;
    uint32_t left_n = 0, best = kBins;
    float best_cost = INFINITY;
    for (uint32_t i = 0; i + 1 < kBins; ++i) {  // split between bins i and i + 1
      left.grow(bins[i]);
      left_n += counts[i];
      if (left_n == 0 || right_count[i + 1] == 0) continue;
      const float cost =
          left.half_area() * float(left_n) + right_area[i + 1] * float(right_count[i + 1]);
      if (cost < best_cost) {
        best_cost = cost;
        best = i;
      }
    }
    if (best == kBins) return 0;
    uint32_t* first = bvh_.order.data() + begin;
    uint32_t* middle = std::partition(first, bvh_.order.data() + end,
                                      [&](uint32_t box) { return bin_of(box) <= best; });
    return begin + static_cast<uint32_t>(middle - first);
  }

  // Half the boxes on each side, by centre along `axis` and then by index.
  uint32_t split_median(uint32_t begin, uint32_t end, int axis) {
    const uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(bvh_.order.begin() + begin, bvh_.order.begin() + mid, bvh_.order.begin() + end,
                     [&](uint32_t a, uint32_t b) {
                       const float ca = centre(a, axis), cb = centre(b, axis);
                       return ca < cb || (ca == cb && a < b);
                     });
    return mid;
  }

  const BvhBox* boxes_;
  std::vector<float> centres_;  // lo + hi per box (twice the centre)
  Bvh bvh_;
};

float half_area(const BvhNode& n) {
  Bounds b;
  b.grow(n.lo, n.hi);
  return b.half_area();
}

// Appends the wide node for binary inner node `index` (and, depth first, those below it);
// returns its index.
uint32_t widen(const Bvh& bvh, uint32_t index, BvhWide& wide) {
  uint32_t kids[kBvhWidth] = {bvh.nodes[index].first, bvh.nodes[index].first + 1};
  uint32_t n = 2;
  while (n < kBvhWidth) {  // open the inner child of largest area (the first on ties)
    int best = -1;
    float best_area = -1.0f;
    for (uint32_t i = 0; i < n; ++i) {
      if (bvh.nodes[kids[i]].count == 0 && half_area(bvh.nodes[kids[i]]) > best_area) {
        best = static_cast<int>(i);
        best_area = half_area(bvh.nodes[kids[i]]);
      }
    }
    if (best < 0) break;
    const uint32_t opened = kids[best];
    for (uint32_t i = n; i > uint32_t(best) + 1; --i) kids[i] = kids[i - 1];
    kids[best] = bvh.nodes[opened].first;
    kids[best + 1] = bvh.nodes[opened].first + 1;
    ++n;
  }
  const uint32_t out = static_cast<uint32_t>(wide.nodes.size());
  wide.nodes.emplace_back();
  BvhWideNode w{};
  w.children = n;
  for (uint32_t i = 0; i < n; ++i) {
    const BvhNode& child = bvh.nodes[kids[i]];
    for (int a = 0; a < 3; ++a) {
      w.lo[a][i] = child.lo[a];
      w.hi[a][i] = child.hi[a];
    }
    w.count[i] = static_cast<uint8_t>(child.count);
    w.first[i] = child.count > 0 ? child.first : widen(bvh, kids[i], wide);
  }
  wide.nodes[out] = w;
  return out;
}

}  // namespace

Bvh build_bvh(const BvhBox* boxes, uint32_t count) {
  return Builder(boxes, count).build();
}

BvhWide widen_bvh(Bvh bvh) {
  BvhWide wide;
  wide.order = std::move(bvh.order);
  if (bvh.nodes.empty()) return wide;
  wide.nodes.reserve(bvh.nodes.size() / 2 + 1);
  const BvhNode& root = bvh.nodes[0];
  if (root.count > 0) {  // a single leaf
    BvhWideNode w{};
    w.children = 1;
    for (int a = 0; a < 3; ++a) {
      w.lo[a][0] = root.lo[a];
      w.hi[a][0] = root.hi[a];
    }
    w.first[0] = root.first;
    w.count[0] = static_cast<uint8_t>(root.count);
    wide.nodes.push_back(w);
    return wide;
  }
  widen(bvh, 0, wide);
  return wide;
}

}  // namespace impostor::detail
