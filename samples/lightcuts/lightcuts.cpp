#include "lightcuts.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "camera.h"
#include "parallel.h"
#include "sampling.h"

namespace pcso::lightcuts {
namespace {

using samples::kPi;

constexpr double kHalfPi = 0.5 * kPi;
// Directional clusters wider than this get no shaft (a cone of 75 degrees half-angle is
// wider than any pyramid level; libimpostor would flag it anyway).
constexpr double kMaxShaftHalfAngle = 1.3;

double angle_between(Vec3 a, Vec3 b) {
  return std::acos(std::clamp(dot(a, b), -1.0, 1.0));
}

Rgb brdf(const ShadingPoint& p, Vec3 wi) {
  const Material& m = p.material;
  Rgb f = m.diffuse * (1 / kPi);
  if (m.specular > 0) {
    const Vec3 h = normalize(wi + p.wo);
    const double c = std::max(0.0, dot(h, p.normal));
    const double s = m.specular * (m.exponent + 8) / (8 * kPi) * std::pow(c, m.exponent);
    f = f + Rgb{s, s, s};
  }
  return f;
}

// An upper bound of f(wi, wo) cos(theta_i) over the incoming directions wi within `beta` of
// the unit `axis`. cos(theta_i) <= cos(max(0, angle(n, axis) - beta)). For the lobe: the
// angle between wi and the mirror direction r of wo is at most twice the angle between the
// half vector and n (reflections about h and about n compose to a rotation by twice their
// angle), so n.h <= cos(max(0, angle(r, axis) - beta) / 2).
Rgb material_bound(const ShadingPoint& p, Vec3 axis, double beta) {
  const double a = std::max(0.0, angle_between(p.normal, axis) - beta);
  if (a >= kHalfPi) return {};
  const Material& m = p.material;
  Rgb f = m.diffuse * (1 / kPi);
  if (m.specular > 0) {
    const Vec3 r = p.normal * (2 * dot(p.normal, p.wo)) - p.wo;
    const double phi = std::max(0.0, angle_between(r, axis) - beta);
    const double s =
        m.specular * (m.exponent + 8) / (8 * kPi) * std::pow(std::cos(0.5 * phi), m.exponent);
    f = f + Rgb{s, s, s};
  }
  return f * std::cos(a);
}

double box_distance2(Vec3 x, Vec3 lo, Vec3 hi) {
  const double dx = std::max({lo.x - x.x, 0.0, x.x - hi.x});
  const double dy = std::max({lo.y - x.y, 0.0, x.y - hi.y});
  const double dz = std::max({lo.z - x.z, 0.0, x.z - hi.z});
  return dx * dx + dy * dy + dz * dz;
}

using TreeKind = LightKind;

struct Evaluation {
  Rgb estimate;
  double bound = 0;
  double ray_visibility = -1;  // the representative's ray, when one was cast (for reuse)
  double base = 0;             // the bound with visibility 1

  // Bound mode with lazy bounds: a node whose estimate needs no shaft enters the heap with
  // its visibility-free bound, and its shaft (to shaft_end, radius shaft_radius) is asked
  // only when it reaches the top and would be refined.
  bool bound_pending = false;
  Vec3 shaft_end;
  double shaft_radius = -1;
};

struct CutEntry {
  double bound;
  int32_t node;
  TreeKind kind;
  Evaluation eval;
};

Rgb directional_mg(const ShadingPoint& p, const DirectionalLight& l) {
  const double c = dot(p.normal, l.direction);
  return c > 0 ? brdf(p, l.direction) * c : Rgb{};
}

Rgb point_mg(const ShadingPoint& p, const PointLight& l, double clamp_distance) {
  const Vec3 to = l.position - p.position;
  const double d2 = dot(to, to);
  if (!(d2 > 0)) return {};
  const Vec3 wi = to * (1 / std::sqrt(d2));
  const double cx = dot(p.normal, wi), cl = -dot(l.normal, wi);
  if (!(cx > 0 && cl > 0)) return {};
  return brdf(p, wi) * (cx * cl / std::max(d2, clamp_distance * clamp_distance));
}

}  // namespace

Rgb unoccluded_contribution(const LightHierarchy& h, LightKind kind, uint32_t light,
                            const ShadingPoint& p) {
  if (kind == LightKind::directional) {
    const DirectionalLight& l = h.lights.directional[light];
    return l.irradiance * directional_mg(p, l);
  }
  const PointLight& l = h.lights.vpls[light];
  return l.intensity * point_mg(p, l, h.lights.clamp_distance);
}

double unoccluded_bound(const LightHierarchy& h, LightKind kind, const LightNode& node,
                        const ShadingPoint& p) {
  if (kind == LightKind::directional) {
    return (node.intensity * material_bound(p, node.axis, node.half_angle)).luminance();
  }
  // The cone of directions from p to the ball around the cluster's box.
  const Vec3 c = (node.lo + node.hi) * 0.5;
  const double radius = 0.5 * length(node.hi - node.lo);
  const Vec3 to = c - p.position;
  const double dist = length(to);
  Vec3 w{0, 1, 0};
  double beta = kPi;
  if (dist > radius && dist > 0) {
    w = to * (1 / dist);
    beta = std::asin(std::min(1.0, radius / dist));
  }
  const Rgb f = material_bound(p, w, beta);
  // The emitters' cosine: their normals within half_angle of the axis, the directions from
  // them to p within beta of -w.
  double cos_l = 1;
  if (beta < kPi) {
    const double a = std::max(0.0, angle_between(node.axis, w * -1.0) - node.half_angle - beta);
    cos_l = a >= kHalfPi ? 0.0 : std::cos(a);
  }
  const double dmin = h.lights.clamp_distance;
  const double g = cos_l / std::max(box_distance2(p.position, node.lo, node.hi), dmin * dmin);
  return (node.intensity * f).luminance() * g;
}

namespace {

// Does a render with these options predict flags (bound mode with ray estimates)?
bool predicts_flags(const RenderOptions& o) {
  return o.mode == Mode::bound && o.bound_estimate == BoundEstimate::ray && o.predict_flags;
}

// What libimpostor will flag or cull, known before asking (bound mode with ray estimates
// skips such shafts: a flagged shaft falls back to the bound 1 and a culled one answers 1,
// so skipping it gives the same bound without its cost). Predicted from the instances' boxes
// in their object space (the query's own tests, up to rounding):
//   ENDPOINT_INSIDE: an end's ball reaches into a box grown by its contact margin
//     (imp_node_info: a texel of the node's finest level, at least) and the polytope that
//     bounds the mesh there: the asset's, or for a hierarchical asset its leaves' (inner
//     nodes hand such shafts to their children). The boxes reject most balls here;
//     libimpostor's imp_asset_end_inside decides the rest. The origin's (a ball of radius 0
//     for the cones from the shading point) per point; a VPL cluster's ball per tree node; a
//     directional cluster's far ball per shaft.
//   WIDER_THAN_PYRAMID: a cone of slope k (footprint k t at distance t) is wider than the
//     pyramid at every plane of an instance when k dist > R, dist the distance from the origin
//     to the instance's box and R the largest top-level radius of its planes (world units;
//     the candidate planes meet the centre line no nearer than the box, up to their tilt).
//     Predicted when it holds at an instance (not the one the point skips) that the cone
//     meets: its centre line meets the box grown as the query's cull grows it (cone_meets).
//     Hierarchical instances are never predicted wide (their leaves answer with their own
//     pyramids).
//   SHORT_SHAFT: a cone shorter than the box diagonal of an instance it meets (not predicted
//     for hierarchical instances either: their answering nodes are smaller).
//   Culled: a cone that meets no instance.
class FlagPredictor {
 public:
  // For a render that predicts no flags (PixelCut asks it nothing): empty.
  FlagPredictor(const LightcutsScene& scene, const LightHierarchy& h, const RenderOptions& o) {
    if (!predicts_flags(o)) return;
    const SceneDescription& d = scene.description();
    for (const Instance& inst : d.instances) {
      Shape shape;
      shape.placement = inst.placement;
      const impostor::Asset& asset = scene.asset(inst.object);
      shape.asset = &asset;
      const bool tree = asset.node_count() > 1;
      for (uint32_t n = 0; n < asset.node_count(); ++n) {
        const imp_node_info node = asset.node(n);
        if (n > 0 && node.child_count > 0) continue;  // inner nodes hand ends down
        if (n == 0 && tree) {
          shape.bounds = box_of(node, 0);
          continue;
        }
        shape.flag_boxes.push_back(box_of(node, node.contact_margin));
        if (n == 0) shape.bounds = box_of(node, 0);
      }
      if (!tree) {
        shape.short_length = inst.placement.scale * length(shape.bounds.hi - shape.bounds.lo);
        longest_short_ = std::max(longest_short_, shape.short_length);
        const imp_asset_info info = asset.info();
        for (uint32_t plane = 0; plane < info.plane_count; ++plane) {
          imp_level_info level{};
          if (imp_asset_get_level(asset.get(), plane, info.level_count - 1, &level) != IMP_OK)
            continue;
          shape.wide_radius = std::max(
              shape.wide_radius,
              inst.placement.scale * std::max<double>(level.blur_radius, 0.5 * level.texel_size));
        }
      } else {
        shape.wide_radius = std::numeric_limits<double>::infinity();
      }
      shapes_.push_back(std::move(shape));
    }
    // Per VPL node: the first two instances whose flag boxes its ball reaches.
    vpl_inside_.assign(h.points.nodes.size(), {kNone, kNone});
    for (size_t i = 0; i < h.points.nodes.size(); ++i) {
      const LightNode& node = h.points.nodes[i];
      if (node.leaf()) continue;
      const Vec3 c = (node.lo + node.hi) * 0.5;
      const double radius = 0.5 * length(node.hi - node.lo);
      uint32_t found = 0;
      for (uint32_t k = 0; k < shapes_.size() && found < 2; ++k) {
        if (ball_reaches(shapes_[k], c, radius)) vpl_inside_[i][found++] = k;
      }
    }
  }

  // Per shading point (origin, the instance it skips): would every shaft from it be flagged
  // ENDPOINT_INSIDE? Otherwise `slopes` receives, per instance but the skipped one, the
  // largest slope of a cone it answers without WIDER_THAN_PYRAMID, smallest first.
  bool at(Vec3 origin, uint32_t skip, std::vector<std::pair<double, uint32_t>>& slopes) const {
    slopes.clear();
    for (uint32_t i = 0; i < shapes_.size(); ++i) {
      if (i == skip) continue;
      const Shape& shape = shapes_[i];
      if (ball_reaches(shape, origin, 0)) return true;
      const double dist =
          shape.placement.scale *
          std::sqrt(box_distance2(object_point(shape, origin), shape.bounds.lo, shape.bounds.hi));
      slopes.push_back(
          {dist > 0 ? shape.wide_radius / dist : std::numeric_limits<double>::infinity(), i});
    }
    std::sort(slopes.begin(), slopes.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    return false;
  }
  // Does the cone from `origin` to the ball (end, radius) meet an instance where it is wider
  // than the pyramid or shorter than the box diagonal (SHORT_SHAFT), or meet none (culled:
  // visibility 1)? `slopes` as at() gave them.
  bool cone_wide_or_culled(Vec3 origin, Vec3 end, double radius,
                           const std::vector<std::pair<double, uint32_t>>& slopes) const {
    const Vec3 axis = end - origin;
    const double length2 = dot(axis, axis);
    if (!(length2 > 0)) return false;
    const double reach = std::sqrt(length2), k = radius / reach;
    const Vec3 d = axis * (1 / reach);
    const bool may_be_short = reach < longest_short_;
    bool met = false;
    for (const auto& [slope, i] : slopes) {
      // Neither this instance nor the rest see it wide (or short).
      if (met && !(slope < k) && !may_be_short) return false;
      const Shape& shape = shapes_[i];
      if (cone_meets(shape, origin, d, reach, k)) {
        if (slope < k || reach < shape.short_length) return true;
        met = true;
      }
    }
    return !met;
  }
  // Does the ball reach into the flag box of an instance other than skip?
  bool ball_inside(Vec3 center, double radius, uint32_t skip) const {
    for (uint32_t i = 0; i < shapes_.size(); ++i) {
      if (i != skip && ball_reaches(shapes_[i], center, radius)) return true;
    }
    return false;
  }
  // Does the ball of VPL node `node` reach into the flag box of an instance other than skip?
  bool vpl_end_inside(size_t node, uint32_t skip) const {
    const std::array<uint32_t, 2>& ids = vpl_inside_[node];
    return (ids[0] != kNone && ids[0] != skip) || (ids[1] != kNone && ids[1] != skip);
  }

 private:
  static constexpr uint32_t kNone = 0xffffffffu;
  struct Box {
    Vec3 lo, hi;
  };
  struct Shape {
    Placement placement;
    const impostor::Asset* asset = nullptr;
    Box bounds;                   // object space: node 0's box
    std::vector<Box> flag_boxes;  // object space, grown by their contact margins
    double wide_radius = 0;       // world units
    double short_length = 0;      // world: node 0's diagonal (0 for hierarchical assets)
  };
  static Box box_of(const imp_node_info& n, double grow) {
    return {{n.bbox_min[0] - grow, n.bbox_min[1] - grow, n.bbox_min[2] - grow},
            {n.bbox_max[0] + grow, n.bbox_max[1] + grow, n.bbox_max[2] + grow}};
  }
  // world = scale R object + offset, so object = R^T (world - offset) / scale.
  static Vec3 object_point(const Shape& s, Vec3 w) {
    const std::array<double, 9>& r = s.placement.rotation;
    const Vec3 x = (w - s.placement.offset) * (1 / s.placement.scale);
    return {r[0] * x.x + r[3] * x.y + r[6] * x.z, r[1] * x.x + r[4] * x.y + r[7] * x.z,
            r[2] * x.x + r[5] * x.y + r[8] * x.z};
  }
  static Vec3 object_direction(const Shape& s, Vec3 w) {
    const std::array<double, 9>& r = s.placement.rotation;
    return {r[0] * w.x + r[3] * w.y + r[6] * w.z, r[1] * w.x + r[4] * w.y + r[7] * w.z,
            r[2] * w.x + r[5] * w.y + r[8] * w.z};
  }
  // The query's cull in the instance's object space: the centre line over [0, reach] against
  // node 0's box grown by the larger of twice the envelope (slope k) where the line passes
  // nearest the box's centre and the envelope at the box corner farthest along the line.
  static bool cone_meets(const Shape& s, Vec3 origin, Vec3 dir, double reach, double k) {
    const Vec3 o = object_point(s, origin), d = object_direction(s, dir);
    const double length = reach / s.placement.scale;
    const Vec3 c = (s.bounds.lo + s.bounds.hi) * 0.5;
    const Vec3 far_corner = {d.x > 0 ? s.bounds.hi.x : s.bounds.lo.x,
                             d.y > 0 ? s.bounds.hi.y : s.bounds.lo.y,
                             d.z > 0 ? s.bounds.hi.z : s.bounds.lo.z};
    const double t_center = std::clamp(dot(c - o, d), 0.0, length);
    const double t_far = std::clamp(dot(far_corner - o, d), 0.0, length);
    const double grow = std::max(2 * k * t_center, k * t_far);
    double near = 0, far = length;
    const double oa[3] = {o.x, o.y, o.z}, da[3] = {d.x, d.y, d.z};
    const double lo[3] = {s.bounds.lo.x - grow, s.bounds.lo.y - grow, s.bounds.lo.z - grow};
    const double hi[3] = {s.bounds.hi.x + grow, s.bounds.hi.y + grow, s.bounds.hi.z + grow};
    for (int a = 0; a < 3; ++a) {
      if (std::fabs(da[a]) < 1e-12) {
        if (oa[a] < lo[a] || oa[a] > hi[a]) return false;
        continue;
      }
      double t0 = (lo[a] - oa[a]) / da[a], t1 = (hi[a] - oa[a]) / da[a];
      if (t0 > t1) std::swap(t0, t1);
      near = std::max(near, t0);
      far = std::min(far, t1);
      if (near > far) return false;
    }
    return true;
  }
  static bool ball_reaches(const Shape& s, Vec3 world_center, double world_radius) {
    const Vec3 c = object_point(s, world_center);
    const double r = world_radius / s.placement.scale;
    for (const Box& b : s.flag_boxes) {
      if (c.x >= b.lo.x - r && c.x <= b.hi.x + r && c.y >= b.lo.y - r && c.y <= b.hi.y + r &&
          c.z >= b.lo.z - r && c.z <= b.hi.z + r)
        return s.asset->end_inside({float(c.x), float(c.y), float(c.z)}, float(r));
    }
    return false;
  }

  std::vector<Shape> shapes_;
  double longest_short_ = 0;  // the largest Shape::short_length
  std::vector<std::array<uint32_t, 2>> vpl_inside_;
};

// Bound mode with ray estimates (RenderOptions::shaft_gate): per light-tree node, what its
// last shaft in the current image row did. Nodes whose last shaft failed to stop the
// refinement it was asked for (or was predicted flagged) skip their shafts, but for every
// `reprobe`-th. One per render worker, reset at the start of every row.
class ShaftGate {
 public:
  ShaftGate(const LightHierarchy& h, uint32_t reprobe)
      : reprobe_(std::clamp<uint32_t>(reprobe, 1, 255 - kFailed)),
        directional_(h.directional.nodes.size(), kUnknown),
        points_(h.points.nodes.size(), kUnknown) {}

  void reset() {
    std::fill(directional_.begin(), directional_.end(), kUnknown);
    std::fill(points_.begin(), points_.end(), kUnknown);
  }
  // Should node `index` ask its shaft? Counts a skip.
  bool ask(TreeKind kind, int32_t index) {
    uint8_t& s = state(kind, index);
    if (s < kFailed) return true;
    if (static_cast<uint32_t>(s - kFailed) + 1 >= reprobe_) return true;
    ++s;
    return false;
  }
  // The node's shaft stopped its refinement (or not: failed, or predicted flagged).
  void record(TreeKind kind, int32_t index, bool stopped) {
    state(kind, index) = stopped ? kStopped : kFailed;
  }

 private:
  // kFailed + n: failed, then n refinements skipped since.
  static constexpr uint8_t kUnknown = 0, kStopped = 1, kFailed = 2;
  uint8_t& state(TreeKind kind, int32_t index) {
    return (kind == TreeKind::directional ? directional_ : points_)[static_cast<size_t>(index)];
  }
  uint32_t reprobe_;
  std::vector<uint8_t> directional_, points_;
};

class PixelCut {
 public:
  PixelCut(const LightcutsScene& scene, const LightHierarchy& h, const FlagPredictor& flags,
           const ShadingPoint& p, const RenderOptions& o, PixelStats& stats,
           ShaftGate* gate = nullptr)
      : scene_(scene), h_(h), flags_(flags), p_(p), o_(o), stats_(stats), gate_(gate) {
    origin_ = p.position + p.normal * (4 * scene.ray_epsilon());
    ray_estimates_ = o.mode == Mode::bound && o.bound_estimate == BoundEstimate::ray;
    predict_ = predicts_flags(o) && p.impostors != nullptr;
  }

  Rgb run() {
    Rgb total;
    std::vector<CutEntry>& heap = heap_;
    heap.clear();
    uint32_t cut = 0;
    auto push = [&](TreeKind kind, int32_t node, const Evaluation& e) {
      total += e.estimate;
      ++cut;
      const LightTree& tree = kind == TreeKind::directional ? h_.directional : h_.points;
      if (kind == TreeKind::directional) ++directional_;
      if (tree.nodes[static_cast<size_t>(node)].leaf()) ++leaves_;
      if (!tree.nodes[static_cast<size_t>(node)].leaf() && e.bound > 0) {
        heap.push_back({e.bound, node, kind, e});
        std::push_heap(heap.begin(), heap.end(), less);
      }
    };
    if (!h_.directional.empty())
      push(TreeKind::directional, 0, evaluate(TreeKind::directional, 0, nullptr));
    if (!h_.points.empty()) push(TreeKind::points, 0, evaluate(TreeKind::points, 0, nullptr));
    while (!heap.empty() && cut < o_.max_cut) {
      if (!(heap.front().bound > o_.error_threshold * std::max(0.0, total.luminance()))) break;
      std::pop_heap(heap.begin(), heap.end(), less);
      CutEntry top = heap.back();
      heap.pop_back();
      if (top.eval.bound_pending) {
        // Its bound so far had visibility 1, an upper bound of the shaft's: with the shaft's
        // bound it goes back (the cut unchanged), and the top is refined only if it still
        // leads. With ray estimates the shaft is asked only where it may stop the refinement
        // and pay for itself: the bound cannot fall below the estimate (a cluster's error is
        // at most the larger of its estimate and its light), a bound below min_shaft_ratio
        // times the limit is cheaper to refine, and a shaft predicted flagged gives the
        // bound 1; the traversal may stop at the visibility the decision needs.
        top.eval.bound_pending = false;
        const double limit = o_.error_threshold * std::max(0.0, total.luminance());
        if (!ray_estimates_) {
          top.eval.bound *= visibility_bound(top.eval.shaft_end, top.eval.shaft_radius);
          top.bound = top.eval.bound;
          if (top.bound > 0) {
            heap.push_back(top);
            std::push_heap(heap.begin(), heap.end(), less);
          }
          continue;
        }
        if (top.eval.estimate.luminance() > limit) {
          ++stats_.skipped_estimate;
        } else if (top.bound < o_.min_shaft_ratio * limit) {
          ++stats_.skipped_ratio;
        } else if (gate_ && !gate_->ask(top.kind, top.node)) {
          ++stats_.skipped_gate;
        } else if (predicted_flagged(top.kind == TreeKind::directional, top.node,
                                     top.eval.shaft_end, top.eval.shaft_radius)) {
          ++stats_.predicted_flagged;
          if (gate_) gate_->record(top.kind, top.node, false);
        } else {
          const double stop = o_.opacity_cut && top.eval.base > 0 ? limit / top.eval.base : 0.0;
          with_shaft(top.eval, visibility_bound(top.eval.shaft_end, top.eval.shaft_radius, stop));
          top.bound = top.eval.bound;
          const bool stopped = !(top.bound > limit);
          if (stopped) ++stats_.decisive;
          if (gate_) gate_->record(top.kind, top.node, stopped);
          if (top.bound > 0) {
            heap.push_back(top);
            std::push_heap(heap.begin(), heap.end(), less);
          }
          continue;
        }
      }
      total -= top.eval.estimate;
      --cut;
      if (top.kind == TreeKind::directional) --directional_;
      const LightTree& tree = top.kind == TreeKind::directional ? h_.directional : h_.points;
      const LightNode& node = tree.nodes[static_cast<size_t>(top.node)];
      for (int32_t child : {node.left, node.right}) {
        const LightNode& c = tree.nodes[static_cast<size_t>(child)];
        push(top.kind, child, evaluate(top.kind, child, c.rep == node.rep ? &top.eval : nullptr));
      }
    }
    stats_.cut_size = cut;
    stats_.cut_directional = directional_;
    stats_.cut_leaves = leaves_;
    return total;
  }

  // Every light, a ray each (where it could contribute).
  Rgb brute_force() {
    Rgb total;
    for (const DirectionalLight& l : h_.lights.directional) {
      const Rgb mg = directional_mg(l);
      if (mg.max() > 0 && ray_to_directional(l) > 0) total += mg * l.irradiance;
    }
    for (const PointLight& l : h_.lights.vpls) {
      const Rgb mg = point_mg(l);
      if (mg.max() > 0 && ray_to_point(l) > 0) total += mg * l.intensity;
    }
    stats_.cut_size = static_cast<uint32_t>(h_.lights.size());
    return total;
  }

 private:
  static bool less(const CutEntry& a, const CutEntry& b) { return a.bound < b.bound; }

  Rgb directional_mg(const DirectionalLight& l) const { return lightcuts::directional_mg(p_, l); }
  Rgb point_mg(const PointLight& l) const {
    return lightcuts::point_mg(p_, l, h_.lights.clamp_distance);
  }
  double ray_to_directional(const DirectionalLight& l) {
    ++stats_.rays;
    return scene_.rays().occluded(origin_, l.direction, 0.0,
                                  std::numeric_limits<double>::infinity())
               ? 0.0
               : 1.0;
  }
  double ray_to_point(const PointLight& l) {
    ++stats_.rays;
    const Vec3 to = l.position - origin_;
    const double d = length(to);
    if (!(d > 2 * scene_.ray_epsilon())) return 1.0;
    return scene_.rays().occluded(origin_, to * (1 / d), 0.0, d - 2 * scene_.ray_epsilon()) ? 0.0
                                                                                            : 1.0;
  }

  // The impostors' visibility of a shaft; false when there is none to ask or it is flagged.
  // The shaft's visibility in *v, and its predicted error in *sigma (may be null: not asked).
  // cut > 0: the traversal may stop once the visibility falls below it (then *v is the
  // partial product, still < cut).
  bool shaft(Vec3 end, double radius, double* v, double* sigma, double cut = 0) {
    if (!p_.impostors) return false;
    const float a[3] = {static_cast<float>(origin_.x), static_cast<float>(origin_.y),
                        static_cast<float>(origin_.z)};
    const float b[3] = {static_cast<float>(end.x), static_cast<float>(end.y),
                        static_cast<float>(end.z)};
    imp_shaft s;
    float vis = 1, sig = 0;
    uint32_t flags = 0;
    ++stats_.shafts;
    imp_query_config config = o_.query;
    config.skip_instance = p_.skip_instance;
    config.min_visibility = static_cast<float>(std::clamp(cut, 0.0, 1.0));
    const bool answered =
        imp_shaft_point_to_sphere(a, b, static_cast<float>(radius), &s) == IMP_OK &&
        imp_scene_query_sigma(p_.impostors, &config, &s, &vis, &flags,
                              sigma != nullptr ? &sig : nullptr) == IMP_OK;
    for (size_t bit = 0; bit < stats_.flagged.size(); ++bit) {
      if (flags & (1u << bit)) ++stats_.flagged[bit];
    }
    if (!answered || (flags & o_.fallback_flags) != 0) {
      ++stats_.fallbacks;
      return false;
    }
    *v = vis;
    if (sigma != nullptr) *sigma = sig;
    return true;
  }

  // Would libimpostor flag the shaft of node `index` (FlagPredictor)?
  bool predicted_flagged(bool directional, int32_t index, Vec3 end, double radius) {
    if (!predict_) return false;
    if (!origin_known_) {  // at the first shaft the point may ask
      origin_known_ = true;
      origin_inside_ = flags_.at(origin_, p_.skip_instance, slopes_);
    }
    if (origin_inside_) return true;
    if (!directional && flags_.vpl_end_inside(static_cast<size_t>(index), p_.skip_instance))
      return true;
    if (flags_.cone_wide_or_culled(origin_, end, radius, slopes_)) return true;
    // A directional cluster's far end is a wide ball at the edge of the scene.
    return directional && flags_.ball_inside(end, radius, p_.skip_instance);
  }

  // Bound mode's visibility bound from a shaft's answer and its predicted error.
  double bound_of(double v, double sigma) const {
    return std::min(1.0, v + o_.bound_sigmas * sigma + o_.bound_offset);
  }
  // The visibility bound of a shaft asked for the bound alone: 1 when it falls back.
  double visibility_bound(Vec3 end, double radius, double cut = 0) {
    double v = 1, sigma = 0;
    return shaft(end, radius, &v, o_.bound_sigmas > 0 ? &sigma : nullptr, cut) ? bound_of(v, sigma)
                                                                               : 1.0;
  }
  // Bound mode with ray estimates: a cluster's error is at most the larger of its estimate
  // and its light (at most base v_bound with its shaft's visibility bound v_bound), and never
  // above the bound with visibility 1.
  static void with_shaft(Evaluation& e, double v_bound) {
    e.bound = std::min(e.base, std::max(e.estimate.luminance(), e.base * v_bound));
  }

  // `parent`: the evaluation of the node's parent when the node's representative is the
  // parent's (its ray is reused); null otherwise.
  Evaluation evaluate(TreeKind kind, int32_t index, const Evaluation* parent) {
    const bool directional = kind == TreeKind::directional;
    const LightTree& tree = directional ? h_.directional : h_.points;
    const LightNode& node = tree.nodes[static_cast<size_t>(index)];
    Evaluation e;
    Rgb mg;
    double base = 0;  // the bound without its visibility term
    Vec3 shaft_end;
    double shaft_radius = -1;  // < 0: no shaft for this node
    if (directional) {
      const DirectionalLight& rep = h_.lights.directional[node.rep];
      mg = directional_mg(rep);
      if (!node.leaf()) {
        base = unoccluded_bound(h_, LightKind::directional, node, p_);
        if (node.half_angle < kMaxShaftHalfAngle) {
          // Out to where the centre line leaves the scene's bounding ball.
          const Vec3 rel = origin_ - scene_.bounds_center();
          const double b = dot(node.axis, rel);
          const double c = dot(rel, rel) - scene_.bounds_radius() * scene_.bounds_radius();
          const double reach = 1.01 * (-b + std::sqrt(std::max(0.0, b * b - c))) + 1e-3;
          shaft_end = origin_ + node.axis * reach;
          shaft_radius = reach * std::tan(node.half_angle);
        }
      }
    } else {
      const PointLight& rep = h_.lights.vpls[node.rep];
      mg = point_mg(rep);
      if (!node.leaf()) {
        base = unoccluded_bound(h_, LightKind::points, node, p_);
        const Vec3 c = (node.lo + node.hi) * 0.5;
        const double radius = 0.5 * length(node.hi - node.lo);
        const double dist = length(c - p_.position);
        if (dist > 1.5 * radius && radius > 0) {
          shaft_end = c;
          shaft_radius = radius;
        }
      }
    }
    const bool need_estimate = mg.max() > 0;
    if (node.leaf()) {  // exact: a ray, and no error
      if (need_estimate) {
        e.ray_visibility = parent && parent->ray_visibility >= 0 ? parent->ray_visibility
                           : directional ? ray_to_directional(h_.lights.directional[node.rep])
                                         : ray_to_point(h_.lights.vpls[node.rep]);
        e.estimate = node.intensity * mg * e.ray_visibility;
      }
      return e;
    }
    if (!need_estimate && !(base > 0)) return e;
    e.base = base;
    const bool bound_mode = o_.mode == Mode::bound;
    if (ray_estimates_) {
      // The accurate mode's estimate and bound; a shaft may tighten the bound.
      if (need_estimate) {
        e.ray_visibility = parent && parent->ray_visibility >= 0 ? parent->ray_visibility
                           : directional ? ray_to_directional(h_.lights.directional[node.rep])
                                         : ray_to_point(h_.lights.vpls[node.rep]);
        e.estimate = node.intensity * mg * e.ray_visibility;
      }
      e.bound = base;
      if (shaft_radius < 0 || !p_.impostors || !(base > 0) || node.count <= o_.min_shaft_lights)
        return e;
      if (o_.lazy_bounds) {
        e.bound_pending = true;
        e.shaft_end = shaft_end;
        e.shaft_radius = shaft_radius;
      } else {
        with_shaft(e, visibility_bound(shaft_end, shaft_radius));
      }
      return e;
    }
    if (!need_estimate && bound_mode && o_.lazy_bounds && shaft_radius >= 0) {
      e.bound = base;
      e.bound_pending = true;
      e.shaft_end = shaft_end;
      e.shaft_radius = shaft_radius;
      return e;
    }
    double v = 1, v_bound = 1;
    bool by_shaft = false;
    if (o_.mode != Mode::accurate && shaft_radius >= 0 &&
        (need_estimate || (o_.mode == Mode::bound && base > 0))) {
      const bool bound = o_.mode == Mode::bound;
      double sigma = 0;
      by_shaft = shaft(shaft_end, shaft_radius, &v, bound ? &sigma : nullptr);
      if (by_shaft && bound) v_bound = bound_of(v, sigma);
    }
    if (!by_shaft && need_estimate) {
      v = parent && parent->ray_visibility >= 0 ? parent->ray_visibility
          : directional ? ray_to_directional(h_.lights.directional[node.rep])
                        : ray_to_point(h_.lights.vpls[node.rep]);
      e.ray_visibility = v;
    }
    e.estimate = need_estimate ? node.intensity * mg * v : Rgb{};
    e.bound = base * v_bound;
    return e;
  }

  const LightcutsScene& scene_;
  const LightHierarchy& h_;
  const FlagPredictor& flags_;
  const ShadingPoint& p_;
  const RenderOptions& o_;
  PixelStats& stats_;
  ShaftGate* gate_;  // null: every shaft the rules allow is asked
  Vec3 origin_;
  bool ray_estimates_ = false;  // bound mode with ray estimates
  // With predict_flags (predict_), at the first shaft the point may ask (origin_known_):
  // would every shaft from it be flagged ENDPOINT_INSIDE, and the slopes of FlagPredictor::at.
  bool predict_ = false, origin_known_ = false, origin_inside_ = false;
  std::vector<std::pair<double, uint32_t>> slopes_;
  std::vector<CutEntry> heap_;
  uint32_t directional_ = 0, leaves_ = 0;
};

}  // namespace

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::accurate: return "accurate";
    case Mode::smooth: return "smooth";
    case Mode::bound: return "bound";
    case Mode::brute_force: return "brute";
  }
  return "?";
}

Mode parse_mode(const std::string& text) {
  for (Mode m : {Mode::accurate, Mode::smooth, Mode::bound, Mode::brute_force}) {
    if (text == mode_name(m)) return m;
  }
  throw std::invalid_argument("unknown mode '" + text +
                              "' (expected accurate, smooth, bound or brute)");
}

LightHierarchy build_light_hierarchy(LightSet lights, double orientation_scale, uint64_t seed) {
  LightHierarchy h;
  h.lights = std::move(lights);
  h.directional = build_directional_tree(h.lights.directional, seed);
  h.points = build_point_tree(h.lights.vpls, orientation_scale, seed + 1);
  return h;
}

LightHierarchy make_lights(const LightcutsScene& scene, const LightCounts& counts, uint64_t seed) {
  const SceneDescription& d = scene.description();
  LightSet set;
  set.directional = environment_lights(d.sky, counts.sky, counts.sun, seed);
  set.vpls = trace_vpls(scene, set.directional, counts.vpls, seed);
  set.clamp_distance = d.vpl_clamp_distance;
  return build_light_hierarchy(std::move(set), 2 * d.light_region_radius, seed);
}

Rgb shade_point(const LightcutsScene& scene, const LightHierarchy& lights, const ShadingPoint& p,
                const RenderOptions& options, PixelStats* stats) {
  PixelStats local;
  PixelStats& s = stats ? *stats : local;
  s = PixelStats{};
  const FlagPredictor flags(scene, lights, options);
  PixelCut cut(scene, lights, flags, p, options, s);
  return options.mode == Mode::brute_force ? cut.brute_force() : cut.run();
}

double Image::mean_cut() const {
  uint64_t sum = 0;
  for (size_t i = 0; i < cut_size.size(); ++i) {
    if (surface[i]) sum += cut_size[i];
  }
  return shaded > 0 ? static_cast<double>(sum) / static_cast<double>(shaded) : 0.0;
}

Image render(const LightcutsScene& scene, const LightHierarchy& lights, int width, int height,
             const RenderOptions& options) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("the image size must be positive");
  const CameraView& view = scene.description().camera;
  const samples::PinholeCamera camera(view.eye, view.target, view.up, view.fov_y_degrees, width,
                                      height);
  Image img;
  img.width = width;
  img.height = height;
  const size_t count = static_cast<size_t>(width) * static_cast<size_t>(height);
  img.radiance.assign(count, Rgb{});
  img.cut_size.assign(count, 0);
  img.surface.assign(count, 0);
  struct Counters {
    uint64_t rays = 0, shafts = 0, fallbacks = 0, skipped = 0, predicted = 0, decisive = 0,
             ratio = 0, gated = 0, shaded = 0, rays_only = 0;
    std::array<uint64_t, 5> flagged{};
  };
  std::vector<Counters> counters(samples::worker_count(options.threads));
  const FlagPredictor flags(scene, lights, options);
  // One gate per worker, reset at every row (a chunk is one row).
  const bool gated = options.shaft_gate && options.mode == Mode::bound &&
                     options.bound_estimate == BoundEstimate::ray && options.lazy_bounds;
  std::vector<ShaftGate> gates;
  if (gated) gates.assign(counters.size(), ShaftGate(lights, options.gate_reprobe));
  const auto start = std::chrono::steady_clock::now();
  img.cpu_seconds = samples::parallel_chunks(
      count, static_cast<size_t>(width), options.threads,
      [&](size_t begin, size_t end, unsigned worker) {
        Counters& acc = counters[worker];
        ShaftGate* gate = gated ? &gates[worker] : nullptr;
        if (gate) gate->reset();
        for (size_t i = begin; i < end; ++i) {
          const double px = static_cast<double>(i % static_cast<size_t>(width)) + 0.5;
          const double py = static_cast<double>(i / static_cast<size_t>(width)) + 0.5;
          const Vec3 dir = camera.direction(px, py);
          const RayScene::Hit hit =
              scene.rays().intersect(camera.eye(), dir, std::numeric_limits<double>::infinity());
          if (hit.geometry == RayScene::kNone) {
            img.radiance[i] = scene.description().sky.background(dir);
            continue;
          }
          ShadingPoint p;
          p.position = camera.eye() + dir * hit.t;
          p.normal = dot(hit.normal, dir) > 0 ? hit.normal * -1.0 : hit.normal;
          p.wo = dir * -1.0;
          p.material = scene.material_of_hit(hit);
          if (hit.geometry == RayScene::kGround) {
            p.impostors = scene.impostors();
          } else if (const uint32_t instance = scene.instance_of_triangle(hit.primitive);
                     scene.shafts_from(instance)) {
            p.impostors = scene.impostors();
            p.skip_instance = instance;
          } else if (options.shafts_on_hierarchical && scene.hierarchical(instance)) {
            p.impostors = scene.impostors();
          } else {
            ++acc.rays_only;
          }
          PixelStats s;
          PixelCut cut(scene, lights, flags, p, options, s, gate);
          img.radiance[i] = options.mode == Mode::brute_force ? cut.brute_force() : cut.run();
          img.cut_size[i] = s.cut_size;
          img.surface[i] = 1;
          ++acc.shaded;
          acc.rays += s.rays;
          acc.shafts += s.shafts;
          acc.fallbacks += s.fallbacks;
          acc.skipped += s.skipped_estimate;
          acc.predicted += s.predicted_flagged;
          acc.decisive += s.decisive;
          acc.ratio += s.skipped_ratio;
          acc.gated += s.skipped_gate;
          for (size_t k = 0; k < acc.flagged.size(); ++k) acc.flagged[k] += s.flagged[k];
        }
      });
  img.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const Counters& c : counters) {
    img.rays += c.rays;
    img.shafts += c.shafts;
    img.fallbacks += c.fallbacks;
    img.skipped_estimate += c.skipped;
    img.predicted_flagged += c.predicted;
    img.decisive += c.decisive;
    img.skipped_ratio += c.ratio;
    img.skipped_gate += c.gated;
    img.shaded += c.shaded;
    img.rays_only += c.rays_only;
    for (size_t k = 0; k < img.flagged.size(); ++k) img.flagged[k] += c.flagged[k];
  }
  return img;
}

ErrorStats compare(const Image& image, const Image& reference, double threshold) {
  if (image.radiance.size() != reference.radiance.size()) {
    throw std::invalid_argument("compare: images of different sizes");
  }
  ErrorStats e;
  double sum2 = 0, sum_ref = 0, sum_rel = 0, sum_signed = 0;
  uint64_t rel_count = 0, over = 0;
  for (size_t i = 0; i < image.radiance.size(); ++i) {
    if (!reference.surface[i]) continue;
    const double y = image.radiance[i].luminance(), y_ref = reference.radiance[i].luminance();
    sum2 += (y - y_ref) * (y - y_ref);
    sum_ref += y_ref;
    ++e.pixels;
    if (y_ref > 0) {
      const double rel = std::fabs(y - y_ref) / y_ref;
      sum_rel += rel;
      sum_signed += (y - y_ref) / y_ref;
      e.max_relative = std::max(e.max_relative, rel);
      ++rel_count;
      if (rel > 2 * threshold) ++over;
    }
  }
  if (e.pixels > 0 && sum_ref > 0) {
    e.relative_rmse =
        std::sqrt(sum2 / static_cast<double>(e.pixels)) / (sum_ref / static_cast<double>(e.pixels));
  }
  if (rel_count > 0) {
    e.mean_relative = sum_rel / static_cast<double>(rel_count);
    e.mean_signed = sum_signed / static_cast<double>(rel_count);
    e.over_threshold = static_cast<double>(over) / static_cast<double>(e.pixels);
  }
  return e;
}

}  // namespace pcso::lightcuts
