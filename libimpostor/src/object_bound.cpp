// The polytope of object_bound.h: the box cut by half-spaces one at a time, each face a
// convex polygon (Sutherland-Hodgman per face, the cut's own face from the points where the
// faces meet the plane), in doubles.
#include "object_bound.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace impostor::detail {
namespace {

using Face = std::vector<Point3d>;

double dot(const Point3d& a, const Point3d& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

double distance2(const Point3d& a, const Point3d& b) {
  const double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

// `points` less the ones within sqrt(eps2) of one before them.
void drop_near_duplicates(std::vector<Point3d>& points, double eps2) {
  std::sort(points.begin(), points.end());
  std::vector<Point3d> kept;
  for (const Point3d& p : points) {
    bool near = false;
    // Sorted by x: a near point is among the last kept ones with x within eps.
    for (size_t k = kept.size(); k-- > 0 && (p[0] - kept[k][0]) * (p[0] - kept[k][0]) <= eps2;) {
      if (distance2(p, kept[k]) <= eps2) {
        near = true;
        break;
      }
    }
    if (!near) kept.push_back(p);
  }
  points = std::move(kept);
}

// The points of one plane (normal n) in the order of their angle about their centroid: a
// convex polygon's vertices in order.
void order_around(std::vector<Point3d>& points, const Point3d& n) {
  Point3d c{0, 0, 0};
  for (const Point3d& p : points) {
    for (int k = 0; k < 3; ++k) c[k] += p[k];
  }
  for (double& x : c) x /= double(points.size());
  // A unit e1 across n (along the axis n is least along), e2 = n x e1.
  const int least = std::fabs(n[0]) <= std::fabs(n[1]) && std::fabs(n[0]) <= std::fabs(n[2]) ? 0
                    : std::fabs(n[1]) <= std::fabs(n[2])                                     ? 1
                                                                                             : 2;
  Point3d e1{0, 0, 0};
  e1[least] = 1.0;
  const double along = dot(e1, n) / dot(n, n);
  for (int k = 0; k < 3; ++k) e1[k] -= along * n[k];
  const Point3d e2 = {n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2],
                      n[0] * e1[1] - n[1] * e1[0]};
  std::vector<std::pair<double, Point3d>> by_angle;
  by_angle.reserve(points.size());
  for (const Point3d& p : points) {
    const Point3d d = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
    by_angle.emplace_back(std::atan2(dot(d, e2), dot(d, e1)), p);
  }
  std::sort(by_angle.begin(), by_angle.end());
  for (size_t i = 0; i < points.size(); ++i) points[i] = by_angle[i].second;
}

// Cuts the polytope `faces` by dot(n, x) <= d: points within eps of the plane count as on
// it; the new points are clamped into the box (they are in it up to rounding). `distance`:
// scratch space.
void cut(std::vector<Face>& faces, const Point3d& n, double d, double eps, const float lo[3],
         const float hi[3], std::vector<double>& distance) {
  bool outside = false;
  for (size_t i = 0; i < faces.size() && !outside; ++i) {
    for (const Point3d& p : faces[i]) outside = outside || dot(n, p) - d > eps;
  }
  if (!outside) return;
  distance.clear();
  for (const Face& f : faces) {
    for (const Point3d& p : f) distance.push_back(dot(n, p) - d);
  }
  Face cap, kept;
  const double* s = distance.data();  // the distances of the face being cut
  size_t faces_left = 0;
  for (Face& f : faces) {
    const size_t m = f.size();
    bool inside = true;  // strictly: the face stays as it is
    for (size_t i = 0; i < m; ++i) inside = inside && s[i] < -eps;
    if (!inside) {
      kept.clear();
      for (size_t i = 0; i < m; ++i) {
        const Point3d& a = f[i];
        const Point3d& b = f[(i + 1) % m];
        const double sa = s[i], sb = s[(i + 1) % m];
        if (sa <= eps) {
          kept.push_back(a);
          if (sa >= -eps) cap.push_back(a);
        }
        if ((sa < -eps && sb > eps) || (sa > eps && sb < -eps)) {
          const double t = sa / (sa - sb);
          Point3d p;
          for (int k = 0; k < 3; ++k)
            p[k] = std::clamp(a[k] + t * (b[k] - a[k]), double(lo[k]), double(hi[k]));
          kept.push_back(p);
          cap.push_back(p);
        }
      }
      f.swap(kept);
    }
    s += m;
    if (f.size() >= 3) faces[faces_left++].swap(f);
  }
  faces.resize(faces_left);
  drop_near_duplicates(cap, eps * eps);
  if (cap.size() >= 3) {
    order_around(cap, n);
    faces.push_back(std::move(cap));
  }
}

// The box cut by every slab: its vertices, or none when degenerate (bound_mesh).
std::vector<Point3d> cut_box(const float lo[3], const float hi[3], const std::vector<Slab>& slabs) {
  double diagonal2 = 0.0, magnitude = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double side = double(hi[k]) - lo[k];
    diagonal2 += side * side;
    magnitude = std::fmax(magnitude, std::fmax(std::fabs(double(lo[k])), std::fabs(double(hi[k]))));
  }
  const double diagonal = std::sqrt(diagonal2);
  for (int k = 0; k < 3; ++k) {
    if (!(double(hi[k]) - lo[k] >= 1e-9 * diagonal) || !(diagonal > 0.0)) return {};
  }
  const double eps = 1e-12 * (diagonal + magnitude);
  // The box's six faces, each a quadrilateral.
  std::vector<Face> faces;
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      Face f;
      for (int corner = 0; corner < 4; ++corner) {
        Point3d p;
        p[axis] = side ? hi[axis] : lo[axis];
        const bool ua = corner == 1 || corner == 2, ub = corner >= 2;
        p[a] = ua ? hi[a] : lo[a];
        p[b] = ub ? hi[b] : lo[b];
        f.push_back(p);
      }
      faces.push_back(std::move(f));
    }
  }
  std::vector<double> distance;
  for (const Slab& s : slabs) {
    cut(faces, s.axis, s.hi, eps, lo, hi, distance);
    const Point3d minus = {-s.axis[0], -s.axis[1], -s.axis[2]};
    cut(faces, minus, -s.lo, eps, lo, hi, distance);
    if (faces.empty()) return {};
  }
  std::vector<Point3d> vertices;
  for (const Face& f : faces) vertices.insert(vertices.end(), f.begin(), f.end());
  drop_near_duplicates(vertices, eps * eps);
  // Flat (the slabs pinch the box to a plane or less): no bound worth the name.
  for (int k = 0; k < 3; ++k) {
    double v_lo = INFINITY, v_hi = -INFINITY;
    for (const Point3d& p : vertices) {
      v_lo = std::fmin(v_lo, p[k]);
      v_hi = std::fmax(v_hi, p[k]);
    }
    if (!(v_hi - v_lo >= 1e-9 * diagonal)) return {};
  }
  return vertices;
}

// The polytope of `vertices` (inside the box) widened to kCoarseAxes slabs of fixed axes
// (a Fibonacci lattice on the half sphere) and cut again: fewer vertices for every instance
// to carry into the world, still around every vertex of the fine one.
constexpr int kCoarseAxes = 16;
std::vector<Point3d> coarsen(const float lo[3], const float hi[3],
                             const std::vector<Point3d>& vertices) {
  if (vertices.empty()) return {};
  double magnitude = 0.0;
  for (const Point3d& p : vertices) {
    for (double x : p) magnitude = std::fmax(magnitude, std::fabs(x));
  }
  std::vector<Slab> slabs;
  for (int k = 0; k < kCoarseAxes; ++k) {
    const double z = (k + 0.5) / kCoarseAxes;  // the upper half: one axis per slab
    const double r = std::sqrt(1.0 - z * z), phi = k * 2.399963229728653;  // the golden angle
    Slab s{{r * std::cos(phi), r * std::sin(phi), z}, INFINITY, -INFINITY};
    for (const Point3d& p : vertices) {
      s.lo = std::fmin(s.lo, dot(s.axis, p));
      s.hi = std::fmax(s.hi, dot(s.axis, p));
    }
    // Far above the cut's rounding (1e-12), so the coarse polytope holds the fine one.
    s.lo -= 1e-9 * magnitude;
    s.hi += 1e-9 * magnitude;
    slabs.push_back(s);
  }
  return cut_box(lo, hi, slabs);
}

}  // namespace

void grid_slabs(const float center[3], const float axis_u[3], const float axis_v[3], float origin_u,
                float origin_v, float texel_size, uint32_t width, uint32_t height,
                float blur_radius, double reach, std::vector<Slab>& out) {
  auto slab = [&](const float axis[3], float origin, uint32_t texels) {
    Slab s;
    double at_center = 0.0, spread = 0.0;
    for (int k = 0; k < 3; ++k) {
      s.axis[k] = axis[k];
      at_center += double(center[k]) * axis[k];
      spread += std::fabs(double(center[k]) * axis[k]);
    }
    const double first = double(origin), last = first + double(texels) * double(texel_size);
    // The file's floats are the baker's doubles rounded (2^-24 relative): 1e-5 of every
    // magnitude involved is far above that, and far below a texel.
    const double pad = 1e-5 * (reach + spread + std::fabs(first) + std::fabs(last));
    s.lo = at_center + first + double(blur_radius) - pad;
    s.hi = at_center + last - double(blur_radius) + pad;
    out.push_back(s);
  };
  slab(axis_u, origin_u, width);
  slab(axis_v, origin_v, height);
}

MeshBound bound_mesh(const float lo[3], const float hi[3], const std::vector<Slab>& slabs) {
  const std::vector<Point3d> cut = cut_box(lo, hi, slabs);
  MeshBound b;
  if (cut.empty()) return b;
  double magnitude = 0.0, diagonal2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    magnitude = std::fmax(magnitude, std::fmax(std::fabs(double(lo[k])), std::fabs(double(hi[k]))));
    diagonal2 += (double(hi[k]) - lo[k]) * (double(hi[k]) - lo[k]);
  }
  // Far above the cut's rounding (1e-12): a side that a vertex lies on is kept.
  const double on = 1e-9 * (std::sqrt(diagonal2) + magnitude);
  struct Side {
    float n[3], offset;
    double depth;  // how far it cuts into the box
  };
  std::vector<Side> sides;
  auto keep = [&](const Point3d& n, double offset) {
    bool touched = false;
    for (const Point3d& p : cut) touched = touched || dot(n, p) >= offset - on;
    if (!touched) return;
    // Rounded outwards, so the float half-space holds the double one.
    Side h{{float(n[0]), float(n[1]), float(n[2])}, 0.0f, 0.0};
    double shift = 0.0, reach = 0.0;  // what rounding the normal moved the side by in the box
    for (int k = 0; k < 3; ++k) {
      shift += std::fabs(double(h.n[k]) - n[k]) *
               std::fmax(std::fabs(double(lo[k])), std::fabs(double(hi[k])));
      reach += n[k] * double(n[k] > 0.0 ? hi[k] : lo[k]);
    }
    h.offset = std::nextafter(float(offset + shift), INFINITY);
    h.depth = reach - offset;
    sides.push_back(h);
  };
  for (const Slab& s : slabs) {
    keep(s.axis, s.hi);
    keep({-s.axis[0], -s.axis[1], -s.axis[2]}, -s.lo);
  }
  b.vertices = coarsen(lo, hi, cut);
  if (b.vertices.empty()) return b;
  // Deepest cut first: the side that cuts the most off the box is the likeliest to leave a
  // point of the box outside, and ball_in_sides stops at the first four that do.
  std::stable_sort(sides.begin(), sides.end(),
                   [](const Side& x, const Side& y) { return x.depth > y.depth; });
  while (sides.size() % 4 != 0) sides.push_back({{0.0f, 0.0f, 0.0f}, FLT_MAX, 0.0});
  for (const Side& h : sides) {
    b.sides.x.push_back(h.n[0]);
    b.sides.y.push_back(h.n[1]);
    b.sides.z.push_back(h.n[2]);
    b.sides.offset.push_back(h.offset);
  }
  return b;
}

bool ball_in_sides(const HalfSpaces& sides, const float p[3], float grow) {
  const size_t n = sides.size();
#if defined(__SSE2__)
  const __m128 px = _mm_set1_ps(p[0]), py = _mm_set1_ps(p[1]), pz = _mm_set1_ps(p[2]);
  const __m128 g = _mm_set1_ps(grow);
  for (size_t i = 0; i < n; i += 4) {
    const __m128 d = _mm_sub_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_loadu_ps(&sides.x[i]), px),
                                                      _mm_mul_ps(_mm_loadu_ps(&sides.y[i]), py)),
                                           _mm_mul_ps(_mm_loadu_ps(&sides.z[i]), pz)),
                                _mm_loadu_ps(&sides.offset[i]));
    if (_mm_movemask_ps(_mm_cmpgt_ps(d, g)) != 0) return false;
  }
#else
  for (size_t i = 0; i < n; ++i) {
    const float d = sides.x[i] * p[0] + sides.y[i] * p[1] + sides.z[i] * p[2] - sides.offset[i];
    if (d > grow) return false;
  }
#endif
  return true;
}

}  // namespace impostor::detail
