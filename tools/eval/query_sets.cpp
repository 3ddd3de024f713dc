#include "query_sets.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "random.h"

namespace pcso::eval {
namespace {

constexpr double kDeg = kPi / 180.0;

struct Box {
  Vec3 lo, hi;
  Vec3 center() const { return (lo + hi) * 0.5; }
  double half_diagonal() const { return 0.5 * length(hi - lo); }

  double distance(Vec3 p) const {
    const double dx = std::max({lo.x - p.x, 0.0, p.x - hi.x});
    const double dy = std::max({lo.y - p.y, 0.0, p.y - hi.y});
    const double dz = std::max({lo.z - p.z, 0.0, p.z - hi.z});
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  }

  // The parameter interval of the line p + t d inside the box; false when it misses. A
  // degenerate (flat) box is handled: its slab has zero width.
  bool clip(Vec3 p, Vec3 d, double* t_in, double* t_out) const {
    double t0 = -INFINITY, t1 = INFINITY;
    const double o[3] = {p.x, p.y, p.z}, dir[3] = {d.x, d.y, d.z};
    const double l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
    for (int i = 0; i < 3; ++i) {
      if (std::fabs(dir[i]) < 1e-300) {
        if (o[i] < l[i] || o[i] > h[i]) return false;
        continue;
      }
      const double ta = (l[i] - o[i]) / dir[i], tb = (h[i] - o[i]) / dir[i];
      t0 = std::max(t0, std::min(ta, tb));
      t1 = std::min(t1, std::max(ta, tb));
    }
    *t_in = t0;
    *t_out = t1;
    return t0 <= t1;
  }
};

// Area-weighted random points on the mesh, with the triangle's unit normal.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(const Mesh& mesh) : mesh_(mesh) {
    cdf_.reserve(mesh.triangles.size());
    double sum = 0;
    for (const auto& t : mesh.triangles) {
      const Vec3 e1 = mesh.positions[t[1]] - mesh.positions[t[0]];
      const Vec3 e2 = mesh.positions[t[2]] - mesh.positions[t[0]];
      sum += 0.5 * length(cross(e1, e2));
      cdf_.push_back(sum);
    }
    if (!(sum > 0)) throw std::invalid_argument("query sets: the mesh has no area");
  }

  void sample(Rng& rng, Vec3* point, Vec3* normal) const {
    const double x = rng.uniform() * cdf_.back();
    const size_t i = std::min<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), x) - cdf_.begin(),
                                      cdf_.size() - 1);
    const auto& t = mesh_.triangles[i];
    const Vec3 p0 = mesh_.positions[t[0]], p1 = mesh_.positions[t[1]], p2 = mesh_.positions[t[2]];
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    *point = p0 + (p1 - p0) * u + (p2 - p0) * v;
    *normal = normalize(cross(p1 - p0, p2 - p0));
  }

 private:
  const Mesh& mesh_;
  std::vector<double> cdf_;
};

void orthonormal_frame(Vec3 d, Vec3* u, Vec3* v) {
  const Vec3 helper = std::fabs(d.x) < 0.6 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  *u = normalize(cross(d, helper));
  *v = cross(d, *u);
}

struct AngleRange {
  double lo, hi;  // degrees
  bool log;
};

AngleRange angle_range(Regime r) {
  switch (r) {
    case Regime::narrow: return {0.1, 2.0, true};
    case Regime::medium: return {2.0, 10.0, false};
    case Regime::wide: return {10.0, 30.0, false};
    case Regime::grazing: return {0.25, 5.0, true};
    default: return {0.5, 10.0, true};
  }
}

class Generator {
 public:
  Generator(const Mesh& mesh, const GroundTruth& gt, const QuerySetOptions& o)
      : gt_(gt), sampler_(mesh), options_(o) {
    box_ = {gt.bbox_min(), gt.bbox_max()};
    h_ = box_.half_diagonal();
    if (!(h_ > 0)) throw std::invalid_argument("query sets: the mesh's box is a point");
  }

  bool make(Regime regime, Kind kind, Rng& rng, Query* out) const {
    out->regime = regime;
    out->shaft.kind = kind;
    const double theta = kind == Kind::p2p ? 0.0 : draw_angle(regime, rng) * kDeg;
    switch (regime) {
      case Regime::far: return aimed(kind, theta, {1.0, 3.0}, {1.0, 3.0}, {0.2, 0.8}, rng, out);
      case Regime::near: return aimed(kind, theta, {0.02, 1.0}, {1.0, 3.0}, {0.05, 0.3}, rng, out);
      case Regime::narrow:
      case Regime::medium:
      case Regime::wide: return aimed(kind, theta, {0.25, 2.0}, {0.25, 2.0}, {0.2, 0.8}, rng, out);
      case Regime::contact: return contact(kind, theta, rng, out);
      case Regime::in_box: return in_box(kind, theta, rng, out);
      case Regime::grazing: return grazing(kind, theta, rng, out);
    }
    return false;
  }

 private:
  struct Range {
    double lo, hi;
  };

  double draw_angle(Regime r, Rng& rng) const {
    AngleRange a = angle_range(r);
    if (options_.min_half_angle_deg > 0) a.lo = options_.min_half_angle_deg;
    if (options_.max_half_angle_deg > 0) a.hi = options_.max_half_angle_deg;
    if (a.hi < a.lo) a.hi = a.lo;
    return a.log && a.lo > 0 ? rng.log_uniform(a.lo, a.hi) : rng.uniform(a.lo, a.hi);
  }

  Vec3 aim_point(Rng& rng) const {
    if (rng.uniform() < 0.5) {
      Vec3 p, n;
      sampler_.sample(rng, &p, &n);
      return p;
    }
    return {rng.uniform(box_.lo.x, box_.hi.x), rng.uniform(box_.lo.y, box_.hi.y),
            rng.uniform(box_.lo.z, box_.hi.z)};
  }

  // Ends on the line p + t d, a behind (t < 0) and b ahead, each at a distance from the box
  // (to its ball's nearest point) drawn from its range in units of h; c2c's total radius
  // D tan(theta) is split with A's share drawn from `share`. Ends are pushed out until their
  // balls clear the box by the range's minimum.
  bool place(Kind kind, double theta, Vec3 p, Vec3 d, double t_back, double t_ahead, Range ra_range,
             Range rb_range, Range share, Rng& rng, Query* out) const {
    const double want_a = rng.uniform(ra_range.lo, ra_range.hi) * h_;
    const double want_b = rng.uniform(rb_range.lo, rb_range.hi) * h_;
    const double f = kind == Kind::c2c ? rng.uniform(share.lo, share.hi) : 0.0;
    double sa = t_back + want_a, sb = t_ahead + want_b;
    const double tan_theta = std::tan(theta);
    for (int iter = 0; iter < 200; ++iter) {
      const Vec3 a = p - d * sa, b = p + d * sb;
      const double total = (sa + sb) * tan_theta;
      const double ra = f * total, rb = kind == Kind::p2p ? 0.0 : total - ra;
      const double gap_a = box_.distance(a) - ra - want_a;
      const double gap_b = box_.distance(b) - rb - want_b;
      if (gap_a >= -1e-9 * h_ && gap_b >= -1e-9 * h_) {
        out->shaft.a = a;
        out->shaft.b = b;
        out->shaft.ra = ra;
        out->shaft.rb = rb;
        out->half_angle_deg = std::atan((ra + rb) / (sa + sb)) / kDeg;
        out->distance_a = (box_.distance(a) - ra) / h_;
        out->distance_b = (box_.distance(b) - rb) / h_;
        return true;
      }
      if (gap_a < 0) sa += -gap_a + 0.01 * h_;
      if (gap_b < 0) sb += -gap_b + 0.01 * h_;
    }
    return false;
  }

  bool aimed(Kind kind, double theta, Range ra, Range rb, Range share, Rng& rng, Query* out) const {
    const Vec3 p = aim_point(rng);
    const Vec3 d = uniform_on_sphere(rng);
    double t_in, t_out;
    if (!box_.clip(p, d, &t_in, &t_out)) return false;
    return place(kind, theta, p, d, std::max(0.0, -t_in), std::max(0.0, t_out), ra, rb, share, rng,
                 out);
  }

  // A shading point (or a small cluster of them) on the surface, looking out of it: half the
  // time towards an aim point (across the object: self-shadowing), half the time in a uniform
  // direction of the side it faces (often straight out: trivially visible).
  bool contact(Kind kind, double theta, Rng& rng, Query* out) const {
    Vec3 s, n;
    sampler_.sample(rng, &s, &n);
    Vec3 d = uniform_on_sphere(rng);
    if (rng.uniform() < 0.5) {
      const Vec3 to = aim_point(rng) - s;
      if (!(length(to) > 1e-3 * h_)) return false;
      d = normalize(to);
    }
    if (dot(n, d) < 0) n = n * -1.0;
    return from_inside(kind, theta, s, d, n, 1e-3 * h_, rng, out);
  }

  // A shading point (or a small cluster) anywhere in the box: under a canopy, between parts,
  // or inside a solid (which the impostor should flag). Half the time towards an aim point,
  // half the time in a uniform direction.
  bool in_box(Kind kind, double theta, Rng& rng, Query* out) const {
    const Vec3 s = {rng.uniform(box_.lo.x, box_.hi.x), rng.uniform(box_.lo.y, box_.hi.y),
                    rng.uniform(box_.lo.z, box_.hi.z)};
    Vec3 d = uniform_on_sphere(rng);
    if (rng.uniform() < 0.5) {
      const Vec3 to = aim_point(rng) - s;
      if (!(length(to) > 1e-3 * h_)) return false;
      d = normalize(to);
    }
    return from_inside(kind, theta, s, d, d, 0.0, rng, out);
  }

  // Ends for a shaft from s (in the box) along d: A at s, lifted by `lift` + 1.5 ra along n
  // (c2c: ra 2-10 % of the total radius), B 1-3 h beyond the box, pushed on until its ball
  // clears the box by h.
  bool from_inside(Kind kind, double theta, Vec3 s, Vec3 d, Vec3 n, double lift, Rng& rng,
                   Query* out) const {
    double t_in, t_out;
    if (!box_.clip(s, d, &t_in, &t_out)) t_out = 0;
    const double sb = std::max(0.0, t_out) + rng.uniform(1.0, 3.0) * h_;
    const double tan_theta = std::tan(theta);
    const double total = sb * tan_theta;
    const double ra = kind == Kind::c2c ? rng.uniform(0.02, 0.1) * total : 0.0;
    const double rb = kind == Kind::p2p ? 0.0 : total - ra;
    Vec3 a = s + n * (lift + 1.5 * ra);
    Vec3 b = a + d * sb;
    // Keep the far ball clear of the box.
    for (int iter = 0; iter < 200 && box_.distance(b) < rb + h_; ++iter) b = b + d * (0.05 * h_);
    out->shaft.a = a;
    out->shaft.b = b;
    out->shaft.ra = ra;
    out->shaft.rb = rb;
    out->half_angle_deg = std::atan((ra + rb) / length(b - a)) / kDeg;
    out->distance_a = 0;
    out->distance_b = (box_.distance(b) - rb) / h_;
    return true;
  }

  // A centre line through a silhouette point: bisection between a line through a surface
  // point (hits) and a parallel line beyond the bounding sphere (misses).
  bool grazing(Kind kind, double theta, Rng& rng, Query* out) const {
    const Vec3 d = uniform_on_sphere(rng);
    Vec3 hit, n;
    sampler_.sample(rng, &hit, &n);
    if (!gt_.line_hits(hit, d)) return false;
    Vec3 u, v;
    orthonormal_frame(d, &u, &v);
    const double phi = 2 * kPi * rng.uniform();
    const Vec3 e = u * std::cos(phi) + v * std::sin(phi);
    Vec3 miss = hit + e * (2.2 * h_);
    if (gt_.line_hits(miss, d)) return false;
    for (int i = 0; i < 40; ++i) {
      const Vec3 mid = (hit + miss) * 0.5;
      (gt_.line_hits(mid, d) ? hit : miss) = mid;
    }
    // Within 1e-3 h of the silhouette, either side.
    const double jitter = rng.uniform(-1e-3, 1e-3) * h_;
    const double psi = 2 * kPi * rng.uniform();
    const Vec3 s = (hit + miss) * 0.5 + (u * std::cos(psi) + v * std::sin(psi)) * jitter;
    double t_in, t_out;
    if (!box_.clip(s, d, &t_in, &t_out)) return false;
    const Vec3 p = s + d * (0.5 * (t_in + t_out));
    const double half = 0.5 * (t_out - t_in);
    return place(kind, theta, p, d, half, half, {1.0, 3.0}, {1.0, 3.0}, {0.2, 0.8}, rng, out);
  }

  const GroundTruth& gt_;
  SurfaceSampler sampler_;
  QuerySetOptions options_;
  Box box_;
  double h_ = 0;
};

}  // namespace

const char* regime_name(Regime r) {
  switch (r) {
    case Regime::far: return "far";
    case Regime::near: return "near";
    case Regime::contact: return "contact";
    case Regime::narrow: return "narrow";
    case Regime::medium: return "medium";
    case Regime::wide: return "wide";
    case Regime::grazing: return "grazing";
    case Regime::in_box: return "in-box";
  }
  return "?";
}

std::optional<Regime> regime_from_name(const std::string& name) {
  for (Regime r : QuerySetOptions{}.regimes) {
    if (name == regime_name(r)) return r;
  }
  return std::nullopt;
}

const char* regime_description(Regime r) {
  switch (r) {
    case Regime::far: return "both ends 1-3 h from the box, 0.5-10 deg";
    case Regime::near: return "one end 0.02-1 h from the box, 0.5-10 deg";
    case Regime::contact: return "one end on the surface, 0.5-10 deg";
    case Regime::narrow: return "ends 0.25-2 h from the box, 0.1-2 deg";
    case Regime::medium: return "ends 0.25-2 h from the box, 2-10 deg";
    case Regime::wide: return "ends 0.25-2 h from the box, 10-30 deg";
    case Regime::grazing: return "centre line at a silhouette, 0.25-5 deg";
    case Regime::in_box: return "one end anywhere in the box, 0.5-10 deg";
  }
  return "?";
}

bool regime_has_kind(Regime r, Kind k) {
  if (k != Kind::p2p) return true;
  return r != Regime::narrow && r != Regime::medium && r != Regime::wide;
}

std::vector<Query> generate_queries(const Mesh& mesh, const GroundTruth& gt,
                                    const QuerySetOptions& options) {
  const Generator gen(mesh, gt, options);
  std::vector<Query> out;
  for (Regime regime : options.regimes) {
    for (int k = 0; k < kKindCount; ++k) {
      const Kind kind = static_cast<Kind>(k);
      if (!regime_has_kind(regime, kind)) continue;
      Rng rng(stream_seed(options.seed, static_cast<uint64_t>(regime) + 1, uint64_t(k) + 1));
      uint32_t made = 0;
      for (uint64_t attempt = 0; made < options.per_group; ++attempt) {
        if (attempt > 1000ull * options.per_group + 1000) {
          throw std::runtime_error(std::string("query sets: could not place ") +
                                   regime_name(regime) + " " + kind_name(kind) + " queries");
        }
        Query q;
        if (gen.make(regime, kind, rng, &q)) {
          out.push_back(q);
          ++made;
        }
      }
    }
  }
  return out;
}

}  // namespace pcso::eval
