#include "coverage_rasterizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace pcso {
namespace {

struct Point2 {
  double x, y;  // level-0 texel units from the extent's corner
};

struct Span {
  double x0, x1;
  uint32_t triangle;  // whose row crossing this is (the depth pass reads its plane)
};

// Adds the exact length of [x0, x1] falling in each unit cell of row `acc` (cells 0..n-1).
void accumulate_span(double x0, double x1, double weight, double* acc, uint32_t n) {
  x0 = std::max(x0, 0.0);
  x1 = std::min(x1, static_cast<double>(n));
  if (!(x1 > x0)) return;
  const uint32_t i0 = std::min(static_cast<uint32_t>(x0), n - 1);
  const uint32_t i1 = std::min(static_cast<uint32_t>(x1), n - 1);
  if (i0 == i1) {
    acc[i0] += weight * (x1 - x0);
    return;
  }
  acc[i0] += weight * ((i0 + 1) - x0);
  for (uint32_t i = i0 + 1; i < i1; ++i) acc[i] += weight;
  acc[i1] += weight * (x1 - i1);
}

// The crossing interval of the horizontal line at `y` with triangle (a, b, c), using a
// half-open rule per edge so a line through a vertex is counted once.
bool triangle_row_span(const Point2& a, const Point2& b, const Point2& c, double y, Span* out) {
  double xs[3];
  int n = 0;
  const Point2* v[3] = {&a, &b, &c};
  for (int e = 0; e < 3; ++e) {
    const Point2& p = *v[e];
    const Point2& q = *v[(e + 1) % 3];
    if ((p.y <= y && y < q.y) || (q.y <= y && y < p.y)) {
      xs[n++] = p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y);
    }
  }
  if (n < 2) return false;
  out->x0 = std::min(xs[0], xs[1]);
  out->x1 = std::max(xs[0], xs[1]);
  return true;
}

// Sorts spans by (x0, x1) into `out`. Spans are short and many (a few per texel), so a
// counting sort on the texel column of x0 followed by insertion sorts of the tiny buckets
// beats a comparison sort several times over.
void sort_spans(const std::vector<Span>& spans, uint32_t columns, std::vector<uint32_t>* start,
                std::vector<Span>* out) {
  auto bucket = [columns](double x) {
    return x <= 0 ? 0u : std::min(static_cast<uint32_t>(x), columns - 1);
  };
  start->assign(size_t(columns) + 1, 0);
  for (const Span& s : spans) ++(*start)[bucket(s.x0) + 1];
  for (uint32_t c = 0; c < columns; ++c) (*start)[c + 1] += (*start)[c];
  out->resize(spans.size());
  std::vector<uint32_t>& fill = *start;  // advanced to each bucket's end, then restored
  for (const Span& s : spans) (*out)[fill[bucket(s.x0)]++] = s;
  auto less = [](const Span& p, const Span& q) {
    return p.x0 < q.x0 || (p.x0 == q.x0 && p.x1 < q.x1);
  };
  uint32_t begin = 0;
  for (uint32_t c = 0; c < columns; ++c) {
    const uint32_t end = fill[c];
    for (uint32_t i = begin + 1; i < end; ++i) {
      const Span v = (*out)[i];
      uint32_t j = i;
      while (j > begin && less(v, (*out)[j - 1])) {
        (*out)[j] = (*out)[j - 1];
        --j;
      }
      (*out)[j] = v;
    }
    begin = end;
  }
}

// Projects every vertex onto the plane and lays the level-0 grid over the extent of the
// vertices that triangles use; on return `uv` holds the projections in texels of that grid.
CoverageImage project_onto_grid(const Mesh& mesh, Vec3 center, const PlaneFrame& plane,
                                uint32_t resolution, std::vector<Point2>& uv) {
  uv.resize(mesh.positions.size());
  double umin = std::numeric_limits<double>::infinity(), vmin = umin;
  double umax = -umin, vmax = -umin;
  std::vector<char> used(mesh.positions.size(), 0);
  for (const auto& t : mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  for (size_t k = 0; k < mesh.positions.size(); ++k) {
    const Vec3 d = mesh.positions[k] - center;
    uv[k] = {dot(d, plane.axis_u), dot(d, plane.axis_v)};
    if (!used[k]) continue;
    umin = std::min(umin, uv[k].x);
    umax = std::max(umax, uv[k].x);
    vmin = std::min(vmin, uv[k].y);
    vmax = std::max(vmax, uv[k].y);
  }
  if (!(umax >= umin)) throw std::invalid_argument("mesh has no triangles to rasterize");

  CoverageImage img;
  const double longer = std::max(umax - umin, vmax - vmin);
  // A mesh seen exactly edge-on everywhere still gets a valid, one-texel-wide grid; texels
  // never shrink below that 1e-30 either, so that they stay normal floats in the file (a view
  // narrower than 1e-30 * resolution, such as a needle seen end-on, covers almost nothing).
  constexpr double kMinTexelSize = 1e-30;
  img.texel_size = std::max(longer / resolution, kMinTexelSize);
  img.origin_u = umin;
  img.origin_v = vmin;
  auto texels_for = [&](double extent) {
    const double n = std::ceil(extent / img.texel_size - 1e-9);
    return static_cast<uint32_t>(std::clamp(n, 1.0, static_cast<double>(resolution)));
  };
  img.width = texels_for(umax - umin);
  img.height = texels_for(vmax - vmin);
  img.texels.assign(size_t(img.width) * img.height, 0.0f);

  const double inv = 1.0 / img.texel_size;
  for (Point2& p : uv) p = {(p.x - umin) * inv, (p.y - vmin) * inv};
  return img;
}

// Triangles bucketed by the first texel row their v-range touches, for the row sweep.
struct RowBuckets {
  std::vector<uint32_t> first_row, last_row;  // per triangle
  std::vector<uint32_t> row_start;            // rows + 1 offsets into by_row
  std::vector<uint32_t> by_row;               // triangle indices, ordered by first row
};

RowBuckets bucket_by_row(const Mesh& mesh, const std::vector<Point2>& uv, uint32_t rows) {
  RowBuckets b;
  b.first_row.resize(mesh.triangles.size());
  b.last_row.resize(mesh.triangles.size());
  b.row_start.assign(rows + 1, 0);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const double y0 = std::min({uv[tri[0]].y, uv[tri[1]].y, uv[tri[2]].y});
    const double y1 = std::max({uv[tri[0]].y, uv[tri[1]].y, uv[tri[2]].y});
    b.first_row[t] = std::min(static_cast<uint32_t>(std::max(0.0, std::floor(y0))), rows - 1);
    b.last_row[t] = std::min(static_cast<uint32_t>(std::max(0.0, std::floor(y1))), rows - 1);
    ++b.row_start[b.first_row[t] + 1];
  }
  for (uint32_t r = 0; r < rows; ++r) b.row_start[r + 1] += b.row_start[r];
  b.by_row.resize(mesh.triangles.size());
  std::vector<uint32_t> fill(b.row_start.begin(), b.row_start.end() - 1);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    b.by_row[fill[b.first_row[t]]++] = static_cast<uint32_t>(t);
  }
  return b;
}

// Adds one sub-row's coverage to `acc`: the union of its spans, so that overlapping layers
// (front and back of a closed mesh) count once. `bucket_start` and `sorted` are scratch.
void accumulate_sub_row(const std::vector<Span>& sub, uint32_t width, double weight,
                        std::vector<uint32_t>* bucket_start, std::vector<Span>* sorted,
                        double* acc) {
  sort_spans(sub, width, bucket_start, sorted);
  Span cur = (*sorted)[0];
  for (size_t k = 1; k < sorted->size(); ++k) {
    if ((*sorted)[k].x0 <= cur.x1) {
      cur.x1 = std::max(cur.x1, (*sorted)[k].x1);
    } else {
      accumulate_span(cur.x0, cur.x1, weight, acc, width);
      cur = (*sorted)[k];
    }
  }
  accumulate_span(cur.x0, cur.x1, weight, acc, width);
}

// The row sweep shared by coverage and depth: for every texel row r, the crossings of each of
// its `supersample` sub-rows (at v = r + (s + 0.5) / supersample) with the triangles that
// reach it, handed to visit(r, spans) with spans[s] the sub-row's crossings.
template <class Visit>
void sweep_rows(const Mesh& mesh, const std::vector<Point2>& uv, uint32_t rows,
                uint32_t supersample, Visit&& visit) {
  const RowBuckets buckets = bucket_by_row(mesh, uv, rows);
  std::vector<uint32_t> active;
  std::vector<std::vector<Span>> spans(supersample);  // per sub-row of the current texel row
  const double weight = 1.0 / supersample;
  for (uint32_t r = 0; r < rows; ++r) {
    active.erase(std::remove_if(active.begin(), active.end(),
                                [&](uint32_t t) { return buckets.last_row[t] < r; }),
                 active.end());
    active.insert(active.end(), buckets.by_row.begin() + buckets.row_start[r],
                  buckets.by_row.begin() + buckets.row_start[r + 1]);
    for (auto& sub : spans) sub.clear();
    // Each triangle visits only the sub-rows its v-range reaches.
    for (uint32_t t : active) {
      const auto& tri = mesh.triangles[t];
      const Point2 &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
      const double y0 = (std::min({a.y, b.y, c.y}) - r) * supersample - 0.5;
      const double y1 = (std::max({a.y, b.y, c.y}) - r) * supersample - 0.5;
      const int64_t s0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(y0)));
      const int64_t s1 = std::min<int64_t>(supersample - 1, static_cast<int64_t>(std::floor(y1)));
      for (int64_t sub = s0; sub <= s1; ++sub) {
        Span sp;
        const double y = r + (static_cast<double>(sub) + 0.5) * weight;
        if (triangle_row_span(a, b, c, y, &sp)) {
          sp.triangle = t;
          spans[static_cast<size_t>(sub)].push_back(sp);
        }
      }
    }
    visit(r, spans);
  }
}

}  // namespace

CoverageImage rasterize_coverage(const Mesh& mesh, Vec3 center, const PlaneFrame& plane,
                                 uint32_t resolution, uint32_t supersample) {
  if (resolution == 0 || supersample == 0) {
    throw std::invalid_argument("resolution and supersample must be at least 1");
  }
  std::vector<Point2> uv;
  CoverageImage img = project_onto_grid(mesh, center, plane, resolution, uv);
  std::vector<double> acc(img.width);
  std::vector<uint32_t> bucket_start;
  std::vector<Span> sorted;
  const double weight = 1.0 / supersample;
  sweep_rows(mesh, uv, img.height, supersample,
             [&](uint32_t r, const std::vector<std::vector<Span>>& spans) {
               std::fill(acc.begin(), acc.end(), 0.0);
               for (const auto& sub : spans) {
                 if (!sub.empty())
                   accumulate_sub_row(sub, img.width, weight, &bucket_start, &sorted, acc.data());
               }
               float* row = img.texels.data() + size_t(r) * img.width;
               for (uint32_t i = 0; i < img.width; ++i) {
                 row[i] = static_cast<float>(std::clamp(acc[i], 0.0, 1.0));
               }
             });
  return img;
}

CoverageImage rasterize_depth_moment(const Mesh& mesh, Vec3 center, const PlaneFrame& plane,
                                     const CoverageImage& coverage, uint32_t supersample) {
  if (supersample == 0) throw std::invalid_argument("supersample must be at least 1");
  std::vector<Point2> uv;
  // The same grid as `coverage` (project_onto_grid is deterministic for the same inputs).
  const uint32_t resolution = std::max(coverage.width, coverage.height);
  CoverageImage img = project_onto_grid(mesh, center, plane, resolution, uv);
  if (img.width != coverage.width || img.height != coverage.height) {
    throw std::invalid_argument("rasterize_depth_moment: coverage is not of this plane's grid");
  }
  // Depth along the normal is affine over each projected triangle: z = z0 + gx x + gy y in
  // texel units of the grid (zero gradient for a triangle seen edge-on, which has no spans).
  struct DepthPlane {
    double z0, gx, gy;
  };
  std::vector<DepthPlane> planes(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Point2 &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
    const double za = dot(mesh.positions[tri[0]] - center, plane.normal);
    const double zb = dot(mesh.positions[tri[1]] - center, plane.normal);
    const double zc = dot(mesh.positions[tri[2]] - center, plane.normal);
    const double e1x = b.x - a.x, e1y = b.y - a.y, e2x = c.x - a.x, e2y = c.y - a.y;
    const double det = e1x * e2y - e2x * e1y;
    double gx = 0, gy = 0;
    if (std::fabs(det) > 1e-12) {
      gx = ((zb - za) * e2y - (zc - za) * e1y) / det;
      gy = ((zc - za) * e1x - (zb - za) * e2x) / det;
    }
    planes[t] = {za - gx * a.x - gy * a.y, gx, gy};
  }
  // Point samples: the sweep's sub-rows times kSubColumns columns per texel. Each keeps the
  // nearest and farthest surface it meets; the texel gets the mean of their middles.
  constexpr uint32_t kSubColumns = 8;
  const uint32_t columns = img.width * kSubColumns;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> near(columns), far(columns), mid_sum(img.width);
  std::vector<uint32_t> count(img.width);
  const double weight = 1.0 / supersample;
  sweep_rows(mesh, uv, img.height, supersample,
             [&](uint32_t r, const std::vector<std::vector<Span>>& spans) {
               std::fill(mid_sum.begin(), mid_sum.end(), 0.0);
               std::fill(count.begin(), count.end(), 0u);
               for (size_t sub = 0; sub < spans.size(); ++sub) {
                 if (spans[sub].empty()) continue;
                 const double y = r + (static_cast<double>(sub) + 0.5) * weight;
                 std::fill(near.begin(), near.end(), inf);
                 std::fill(far.begin(), far.end(), -inf);
                 for (const Span& sp : spans[sub]) {
                   const double k0 = std::ceil(sp.x0 * kSubColumns - 0.5);
                   const double k1 = std::floor(sp.x1 * kSubColumns - 0.5);
                   if (!(k1 >= k0) || k1 < 0 || k0 >= columns) continue;
                   const DepthPlane& d = planes[sp.triangle];
                   const uint32_t first = static_cast<uint32_t>(std::max(k0, 0.0));
                   const uint32_t last = static_cast<uint32_t>(std::min(k1, columns - 1.0));
                   for (uint32_t k = first; k <= last; ++k) {
                     const double x = (k + 0.5) / kSubColumns;
                     const double z = d.z0 + d.gx * x + d.gy * y;
                     near[k] = std::min(near[k], z);
                     far[k] = std::max(far[k], z);
                   }
                 }
                 for (uint32_t k = 0; k < columns; ++k) {
                   if (near[k] > far[k]) continue;  // not covered
                   mid_sum[k / kSubColumns] += 0.5 * (near[k] + far[k]);
                   ++count[k / kSubColumns];
                 }
               }
               float* row = img.texels.data() + size_t(r) * img.width;
               const float* cov = coverage.texels.data() + size_t(r) * img.width;
               for (uint32_t i = 0; i < img.width; ++i) {
                 row[i] = count[i] ? static_cast<float>(cov[i] * mid_sum[i] / count[i]) : 0.0f;
               }
             });
  return img;
}

}  // namespace pcso
