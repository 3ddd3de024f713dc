#include "depth_prototype.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcso::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Bilinear between texel centres, zero outside the grid: libimpostor's lookup on float texels.
double bilinear(const CoverageImage& img, double u, double v) {
  const double fx = (u - img.origin_u) / img.texel_size - 0.5;
  const double fy = (v - img.origin_v) / img.texel_size - 0.5;
  if (!(fx > -1.0 && fx < img.width && fy > -1.0 && fy < img.height)) return 0.0;
  const double x0 = std::floor(fx), y0 = std::floor(fy);
  const double ax = fx - x0, ay = fy - y0;
  auto at = [&](double x, double y) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) return 0.0;
    return static_cast<double>(img.at(static_cast<uint32_t>(x), static_cast<uint32_t>(y)));
  };
  const double top = at(x0, y0) + ax * (at(x0 + 1, y0) - at(x0, y0));
  const double bottom = at(x0, y0 + 1) + ax * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
  return top + ay * (bottom - top);
}

// The levels a footprint radius reads (libimpostor's rule): level `lo`, and with weight
// `blend` > 0 level lo + 1; `wide` past the top level's reach.
struct LevelChoice {
  uint32_t lo = 0;
  double blend = 0;
  bool wide = false;
};

LevelChoice choose_levels(const BakedPlane& plane, double width) {
  LevelChoice c;
  const uint32_t top = static_cast<uint32_t>(plane.levels.size()) - 1;
  if (!(width > 0)) return c;
  const PyramidLevel& t = plane.levels[top];
  if (width > std::max(t.blur_radius, 0.5 * t.image.texel_size)) {
    c.wide = true;
    c.lo = top;
    return c;
  }
  uint32_t l = 0;
  while (l < top && plane.levels[l + 1].blur_radius <= width) ++l;
  c.lo = l;
  if (l >= top) return c;
  const double r_lo = plane.levels[l].blur_radius, r_hi = plane.levels[l + 1].blur_radius;
  c.blend = std::max(0.0, (width - r_lo) / (r_hi - r_lo));
  return c;
}

double footprint(const imp_shaft& s, double t) {
  const double w2 = s.c0 + t * (s.c1 + t * s.c2);
  return w2 > 0 ? std::sqrt(w2) : 0.0;
}

// A pyramid (coverage or depth) read at (u, v) through a level choice.
template <class Image>
double read(const std::vector<Image>& levels, const LevelChoice& c, double u, double v,
            const CoverageImage& (*image)(const Image&)) {
  const double lo = bilinear(image(levels[c.lo]), u, v);
  if (c.blend <= 0) return lo;
  return lo + c.blend * (bilinear(image(levels[c.lo + 1]), u, v) - lo);
}

const CoverageImage& coverage_of(const PyramidLevel& l) {
  return l.image;
}
const CoverageImage& itself(const CoverageImage& l) {
  return l;
}

// One candidate plane's coverage (dn = dot(d, n) with |dn| above the threshold).
double plane_coverage(const BakedNode& node, const BakedPlane& plane, const imp_shaft& s, double dn,
                      const DepthSampling& sampling) {
  const Vec3 o{s.origin[0] - node.center.x, s.origin[1] - node.center.y,
               s.origin[2] - node.center.z};
  const Vec3 d{s.dir[0], s.dir[1], s.dir[2]};
  const double on = dot(o, plane.frame.normal);
  double t = -on / dn;
  if (!(t >= s.t0 && t <= s.t1)) return 0.0;
  auto uv_at = [&](double tt, double& u, double& v) {
    const Vec3 x = o + tt * d;
    u = dot(x, plane.frame.axis_u);
    v = dot(x, plane.frame.axis_v);
  };
  double u, v;
  uv_at(t, u, v);
  if (sampling.depth) {
    for (uint32_t k = 0; k < sampling.steps; ++k) {
      LevelChoice at;
      if (k == 0 && sampling.coarse_first) {
        // Between the two levels whose radii bracket the parallax, blended, so that the read
        // moves continuously with the direction.
        const double tangent = std::sqrt(std::max(0.0, 1 - dn * dn)) / std::fabs(dn);
        const double parallax = 0.5 * length(node.bbox_max - node.bbox_min) * tangent;
        // Level 2 at the finest, so that every read is of levels >= 2 (what storing depth
        // from level 2 up would hold).
        const uint32_t top = static_cast<uint32_t>(plane.depth.size()) - 1;
        at.lo = std::min(2u, top);
        while (at.lo < top && plane.levels[at.lo + 1].blur_radius <= parallax) ++at.lo;
        const double r_lo = plane.levels[at.lo].blur_radius;
        if (at.lo < top && parallax > r_lo) {
          at.blend = (parallax - r_lo) / (plane.levels[at.lo + 1].blur_radius - r_lo);
        }
      } else if (sampling.depth_level >= 0) {
        at.lo = std::min<uint32_t>(static_cast<uint32_t>(sampling.depth_level),
                                   static_cast<uint32_t>(plane.depth.size()) - 1);
      } else {
        at = choose_levels(plane, footprint(s, t));
        if (at.lo < sampling.depth_min_level) {
          at.lo = std::min<uint32_t>(sampling.depth_min_level,
                                     static_cast<uint32_t>(plane.depth.size()) - 1);
          at.blend = 0;
        }
        at.wide = false;
      }
      const double z = read(plane.depth, at, u, v, itself);
      t = std::clamp((z - on) / dn, static_cast<double>(s.t0), static_cast<double>(s.t1));
      uv_at(t, u, v);
    }
  }
  const double width = footprint(s, t);
  const LevelChoice c = choose_levels(plane, width);
  if (!c.wide) return read(plane.levels, c, u, v, coverage_of);
  // The wide-shaft rule of libimpostor (query.cpp, wide_coverage).
  const PyramidLevel& top = plane.levels.back();
  const double q = std::max(top.blur_radius, 0.5 * top.image.texel_size) / width;
  const double limit = std::min(1.0, plane.covered_area / (kPi * width * width));
  return q * q * q * q * bilinear(top.image, u, v) + (1 - q * q) * limit;
}

// The faces of the convex hull of the plane normals and their opposites (every direction lies
// in one), by brute force: a triple is a face when no point lies outside its plane. Each
// face keeps the inverse of the matrix of its vertices, whose product with a direction gives
// the direction's (unnormalised) barycentric coordinates.
struct HullFace {
  uint32_t vertex[3];  // index into the points: 2 j is n_j, 2 j + 1 is -n_j
  double inverse[3][3];
};

std::vector<HullFace> hull_of_normals(const BakedNode& node) {
  std::vector<Vec3> points;
  for (const BakedPlane& p : node.planes) {
    points.push_back(p.frame.normal);
    points.push_back(-1.0 * p.frame.normal);
  }
  const uint32_t n = static_cast<uint32_t>(points.size());
  std::vector<HullFace> faces;
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t j = i + 1; j < n; ++j) {
      for (uint32_t k = j + 1; k < n; ++k) {
        const Vec3 a = points[i], b = points[j], c = points[k];
        Vec3 m = cross(b - a, c - a);
        if (length(m) < 1e-12) continue;
        if (dot(m, a) < 0) m = -1.0 * m;
        bool face = true;
        for (uint32_t q = 0; q < n && face; ++q) face = dot(m, points[q] - a) <= 1e-12;
        if (!face) continue;
        HullFace f{{i, j, k}, {}};
        // inverse of the matrix with columns a, b, c: rows are the cross products / det.
        const double det = dot(a, cross(b, c));
        const Vec3 rows[3] = {cross(b, c), cross(c, a), cross(a, b)};
        for (int r = 0; r < 3; ++r) {
          f.inverse[r][0] = rows[r].x / det;
          f.inverse[r][1] = rows[r].y / det;
          f.inverse[r][2] = rows[r].z / det;
        }
        faces.push_back(f);
      }
    }
  }
  return faces;
}

// The face containing d and d's barycentric weights in it (summing to 1).
const HullFace* containing_face(const std::vector<HullFace>& faces, const Vec3& d, double w[3]) {
  for (const HullFace& f : faces) {
    double sum = 0;
    bool inside = true;
    for (int r = 0; r < 3 && inside; ++r) {
      w[r] = f.inverse[r][0] * d.x + f.inverse[r][1] * d.y + f.inverse[r][2] * d.z;
      inside = w[r] >= -1e-9;
      sum += w[r];
    }
    if (!inside || !(sum > 0)) continue;
    for (int r = 0; r < 3; ++r) w[r] = std::max(0.0, w[r]) / sum;
    return &f;
  }
  return nullptr;
}

}  // namespace

std::vector<DepthSampling> depth_sampling_variants() {
  return {{"no depth", false, 0, -1, 0},
          {"1 step", true, 1, -1, 0},
          {"2 steps", true, 2, -1, 0},
          {"1 step L2", true, 1, 2, 0},
          {"2 steps L2", true, 2, 2, 0},
          {"2 steps L3", true, 2, 3, 0},
          {"2 steps >=L2", true, 2, -1, 2},
          {"3 steps >=L2", true, 3, -1, 2},
          {"coarse, L2", true, 2, 2, 0, true},
          {"coarse, L2, L2", true, 3, 2, 0, true},
          {"3 planes, coarse, L2", true, 2, 2, 0, true, true}};
}

ImpostorResult evaluate_depth_sampling(const BakedImpostor& baked, const imp_asset* asset,
                                       const DepthSampling& sampling, const GroundTruthSet& set) {
  if (baked.nodes.size() != 1) throw std::invalid_argument("depth prototype: one node only");
  const BakedNode& node = baked.nodes[0];
  if (sampling.depth && node.planes[0].depth.size() != node.planes[0].levels.size()) {
    throw std::invalid_argument("depth prototype: the bake has no depth");
  }
  float threshold = 0;
  if (imp_asset_similarity_threshold(asset, nullptr, &threshold) != IMP_OK) {
    throw std::runtime_error("depth prototype: no similarity threshold");
  }
  const std::vector<HullFace> faces =
      sampling.barycentric ? hull_of_normals(node) : std::vector<HullFace>{};
  const size_t n = set.queries.size();
  ImpostorResult r;
  r.visibility.resize(n);
  r.flags.resize(n);
  r.group_ns.assign(set.groups.size(), 0.0);
  r.group_query_only_ns.assign(set.groups.size(), 0.0);
  for (size_t i = 0; i < n; ++i) {
    imp_shaft s;
    if (make_shaft(set.queries[i].shaft, &s) != IMP_OK) {
      throw std::runtime_error("depth prototype: query " + std::to_string(i) + " has no shaft");
    }
    float vis = 1;
    uint32_t flags = 0;
    if (imp_asset_query(asset, nullptr, &s, &vis, &flags) != IMP_OK) {
      throw std::runtime_error("depth prototype: libimpostor refused query " + std::to_string(i));
    }
    r.flags[i] = flags;
    r.visibility[i] = vis;
    if (flags & (IMP_FLAG_CULLED | IMP_FLAG_NO_CANDIDATE)) continue;  // libimpostor's answer
    double weighted = 0, weight_sum = 0;
    auto add = [&](const BakedPlane& plane, double w) {
      const double dn = s.dir[0] * plane.frame.normal.x + s.dir[1] * plane.frame.normal.y +
                        s.dir[2] * plane.frame.normal.z;
      weight_sum += w;
      if (std::fabs(dn) >= 1e-8) weighted += w * plane_coverage(node, plane, s, dn, sampling);
    };
    if (sampling.barycentric) {
      double w[3];
      const HullFace* face = containing_face(faces, {s.dir[0], s.dir[1], s.dir[2]}, w);
      for (int v = 0; face != nullptr && v < 3; ++v) add(node.planes[face->vertex[v] / 2], w[v]);
    } else {
      for (const BakedPlane& plane : node.planes) {
        const double sim =
            std::fabs(s.dir[0] * plane.frame.normal.x + s.dir[1] * plane.frame.normal.y +
                      s.dir[2] * plane.frame.normal.z);
        if (sim >= threshold) add(plane, sim - threshold);
      }
    }
    if (weight_sum > 0) r.visibility[i] = 1.0 - std::clamp(weighted / weight_sum, 0.0, 1.0);
  }
  return r;
}

}  // namespace pcso::eval
