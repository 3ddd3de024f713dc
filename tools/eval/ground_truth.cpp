#include "ground_truth.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace pcso::eval {

struct GroundTruth::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  // rtcOccluded1 of the ray o + t dir, t in (tnear, tfar). dir need not be unit.
  bool occluded(Vec3 o, Vec3 dir, double tnear, double tfar) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = static_cast<float>(o.x);
    ray.org_y = static_cast<float>(o.y);
    ray.org_z = static_cast<float>(o.z);
    ray.tnear = static_cast<float>(tnear);
    ray.dir_x = static_cast<float>(dir.x);
    ray.dir_y = static_cast<float>(dir.y);
    ray.dir_z = static_cast<float>(dir.z);
    ray.time = 0.0f;
    ray.tfar = static_cast<float>(tfar);
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(scene, &context, &ray);
    return ray.tfar == -std::numeric_limits<float>::infinity();
  }
};

namespace {

[[noreturn]] void embree_failure(RTCDevice device, const char* what) {
  const RTCError code = device ? rtcGetDeviceError(device) : RTC_ERROR_UNKNOWN;
  throw std::runtime_error(std::string("Embree: ") + what + " failed (error " +
                           std::to_string(static_cast<int>(code)) + ")");
}

// The grid of a stratified estimate: per-dimension cell counts (powers of two, split round-
// robin in `order`) whose product is at most rays / 2, and the samples per cell.
struct Strata {
  uint32_t cells[6] = {1, 1, 1, 1, 1, 1};
  uint32_t cell_count = 1;
  uint32_t per_cell = 1;
};

Strata make_strata(uint32_t rays, int dims) {
  Strata s;
  // Dimension order: radius, z, azimuth of B first (p2c), interleaved with A's for c2c, so
  // the radial direction (largest variation of the crossing point) is split first.
  static const int order3[3] = {0, 1, 2};
  static const int order6[6] = {3, 0, 4, 1, 5, 2};  // dims 0..2: A, 3..5: B
  const int* order = dims == 3 ? order3 : order6;
  const uint32_t max_cells = std::max<uint32_t>(1, rays / 2);
  for (int i = 0;; i = (i + 1) % dims) {
    if (uint64_t(s.cell_count) * 2 > max_cells) break;
    s.cells[order[i]] *= 2;
    s.cell_count *= 2;
  }
  s.per_cell = std::max<uint32_t>(1, rays / s.cell_count);
  return s;
}

}  // namespace

GroundTruth::GroundTruth(const Mesh& mesh, int threads) : impl_(std::make_unique<Impl>()) {
  const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) embree_failure(nullptr, "rtcNewDevice");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);

  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!geometry) embree_failure(impl_->device, "rtcNewGeometry");
  rtcSetGeometryBuildQuality(geometry, RTC_BUILD_QUALITY_HIGH);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               mesh.positions.size()));
  auto* indices = static_cast<uint32_t*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(uint32_t), mesh.triangles.size()));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geometry);
    embree_failure(impl_->device, "rtcSetNewGeometryBuffer");
  }
  lo_ = {INFINITY, INFINITY, INFINITY};
  hi_ = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3 p = mesh.positions[i];
    vertices[3 * i + 0] = static_cast<float>(p.x);
    vertices[3 * i + 1] = static_cast<float>(p.y);
    vertices[3 * i + 2] = static_cast<float>(p.z);
  }
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh.triangles[i][k];
      indices[3 * i + k] = v;
      const Vec3 p = mesh.positions[v];
      lo_ = {std::min(lo_.x, p.x), std::min(lo_.y, p.y), std::min(lo_.z, p.z)};
      hi_ = {std::max(hi_.x, p.x), std::max(hi_.y, p.y), std::max(hi_.z, p.z)};
    }
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) {
    embree_failure(impl_->device, "building the scene");
  }
  diagonal_ = length(hi_ - lo_);
  eps_ = 1e-5 * diagonal_;
}

GroundTruth::~GroundTruth() = default;

bool GroundTruth::visible(Vec3 a, Vec3 b) const {
  const Vec3 dir = b - a;
  const double len = length(dir);
  if (!(len > 0)) return true;
  const double e = std::min(0.25, eps_ / len);
  return !impl_->occluded(a, dir, e, 1.0 - e);
}

bool GroundTruth::line_hits(Vec3 p, Vec3 d) const {
  const Vec3 center = (lo_ + hi_) * 0.5;
  const double reach = length(p - center) + diagonal_;
  return impl_->occluded(p - d * reach, d, 0.0, 2.0 * reach);
}

double GroundTruth::first_hit(Vec3 p, Vec3 d, double tmax) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(p.x);
  rh.ray.org_y = static_cast<float>(p.y);
  rh.ray.org_z = static_cast<float>(p.z);
  rh.ray.tnear = 0.0f;
  rh.ray.dir_x = static_cast<float>(d.x);
  rh.ray.dir_y = static_cast<float>(d.y);
  rh.ray.dir_z = static_cast<float>(d.z);
  rh.ray.time = 0.0f;
  rh.ray.tfar = static_cast<float>(tmax);
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? -1.0 : static_cast<double>(rh.ray.tfar);
}

Estimate GroundTruth::reference(const ShaftQuery& q, uint32_t rays, uint64_t seed) const {
  Estimate e;
  if (q.kind == Kind::p2p || rays <= 1) {
    e.value = visible(q.a, q.b) ? 1.0 : 0.0;
    e.rays = 1;
    return e;
  }
  const int dims = q.kind == Kind::p2c ? 3 : 6;
  const Strata s = make_strata(rays, dims);
  Rng rng(seed);
  double sum_means = 0, sum_var = 0;
  uint32_t idx[6] = {0, 0, 0, 0, 0, 0};  // the cell, mixed radix over s.cells
  for (uint32_t cell = 0; cell < s.cell_count; ++cell) {
    uint32_t hits = 0;  // unblocked rays (0/1 samples: the variance follows from the count)
    for (uint32_t j = 0; j < s.per_cell; ++j) {
      double u[6];
      for (int k = 0; k < 6; ++k) u[k] = (idx[k] + rng.uniform()) / s.cells[k];
      // c2c: dims 0..2 place a in A, 3..5 place b in B. p2c: dims 0..2 place b.
      Vec3 a = q.a, b = q.b;
      if (q.kind == Kind::c2c) {
        a = q.a + cube_to_ball(u[0], u[1], u[2]) * q.ra;
        b = q.b + cube_to_ball(u[3], u[4], u[5]) * q.rb;
      } else {
        b = q.b + cube_to_ball(u[0], u[1], u[2]) * q.rb;
      }
      hits += visible(a, b) ? 1u : 0u;
    }
    const double n = s.per_cell;
    const double mean = hits / n;
    sum_means += mean;
    if (s.per_cell > 1) sum_var += mean * (1.0 - mean) * n / (n - 1.0) / n;  // s_h^2 / n
    for (int k = 0; k < dims; ++k) {                                         // next cell
      if (++idx[k] < s.cells[k]) break;
      idx[k] = 0;
    }
  }
  const double cells = s.cell_count;
  e.value = sum_means / cells;
  e.std_error = std::sqrt(sum_var) / cells;
  e.rays = s.cell_count * s.per_cell;
  return e;
}

double GroundTruth::monte_carlo(const ShaftQuery& q, uint32_t n, Rng& rng) const {
  uint32_t unblocked = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 a = q.kind == Kind::c2c ? q.a + uniform_in_ball(rng) * q.ra : q.a;
    const Vec3 b = q.kind == Kind::p2p ? q.b : q.b + uniform_in_ball(rng) * q.rb;
    unblocked += visible(a, b) ? 1u : 0u;
  }
  return n > 0 ? static_cast<double>(unblocked) / n : 1.0;
}

}  // namespace pcso::eval
