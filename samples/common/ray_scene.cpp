#include "ray_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace pcso::samples {

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

[[noreturn]] void embree_failure(RTCDevice device, const char* what) {
  const RTCError code = device ? rtcGetDeviceError(device) : RTC_ERROR_UNKNOWN;
  throw std::runtime_error(std::string("Embree: ") + what + " failed (error " +
                           std::to_string(static_cast<int>(code)) + ")");
}

// Attaches a triangle geometry with `vertex_count` vertices and `triangle_count` triangles
// under `id`, filled by `fill(vertices, indices)`.
template <typename Fill>
void attach_triangles(RTCDevice device, RTCScene scene, uint32_t id, size_t vertex_count,
                      size_t triangle_count, Fill fill) {
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!geometry) embree_failure(device, "rtcNewGeometry");
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertex_count));
  auto* indices = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), triangle_count));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geometry);
    embree_failure(device, "rtcSetNewGeometryBuffer");
  }
  fill(vertices, indices);
  rtcCommitGeometry(geometry);
  rtcAttachGeometryByID(scene, geometry, id);
  rtcReleaseGeometry(geometry);
}

// The mesh's triangles (in the coordinates they have) as geometry `id` of `scene`.
void attach_mesh(RTCDevice device, RTCScene scene, uint32_t id, const Mesh& mesh) {
  attach_triangles(device, scene, id, mesh.positions.size(), mesh.triangles.size(),
                   [&](float* v, uint32_t* idx) {
                     for (size_t i = 0; i < mesh.positions.size(); ++i) {
                       const Vec3 p = mesh.positions[i];
                       v[3 * i + 0] = static_cast<float>(p.x);
                       v[3 * i + 1] = static_cast<float>(p.y);
                       v[3 * i + 2] = static_cast<float>(p.z);
                     }
                     for (size_t i = 0; i < mesh.triangles.size(); ++i) {
                       for (size_t k = 0; k < 3; ++k) idx[3 * i + k] = mesh.triangles[i][k];
                     }
                   });
}

RTCDevice new_device(int threads) {
  const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
  RTCDevice device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!device) embree_failure(nullptr, "rtcNewDevice");
  return device;
}

void commit_scene(RTCDevice device, RTCScene scene) {
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) embree_failure(device, "building the scene");
}

RTCRay make_ray(Vec3 o, Vec3 d, double tnear, double tfar) {
  RTCRay ray;
  ray.org_x = static_cast<float>(o.x);
  ray.org_y = static_cast<float>(o.y);
  ray.org_z = static_cast<float>(o.z);
  ray.tnear = static_cast<float>(tnear);
  ray.dir_x = static_cast<float>(d.x);
  ray.dir_y = static_cast<float>(d.y);
  ray.dir_z = static_cast<float>(d.z);
  ray.time = 0.0f;
  ray.tfar = static_cast<float>(tfar);
  ray.mask = 0xffffffffu;
  ray.id = 0;
  ray.flags = 0;
  return ray;
}

}  // namespace

RayScene::RayScene(const Mesh& world_mesh, double ground_half_size, int threads)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = new_device(threads);
  impl_->scene = rtcNewScene(impl_->device);
  if (!impl_->scene) embree_failure(impl_->device, "rtcNewScene");

  lo_ = {INFINITY, INFINITY, INFINITY};
  hi_ = {-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& p : world_mesh.positions) {
    lo_ = {std::min(lo_.x, p.x), std::min(lo_.y, p.y), std::min(lo_.z, p.z)};
    hi_ = {std::max(hi_.x, p.x), std::max(hi_.y, p.y), std::max(hi_.z, p.z)};
  }
  attach_mesh(impl_->device, impl_->scene, kMesh, world_mesh);
  const float g = static_cast<float>(ground_half_size);
  if (g > 0.0f) {
    attach_triangles(impl_->device, impl_->scene, kGround, 4, 2, [&](float* v, uint32_t* idx) {
      const float corners[12] = {-g, 0, -g, -g, 0, g, g, 0, g, g, 0, -g};  // counter-clockwise
      std::copy(corners, corners + 12, v);                                 // seen from +y
      const uint32_t triangles[6] = {0, 1, 2, 0, 2, 3};
      std::copy(triangles, triangles + 6, idx);
    });
  }
  commit_scene(impl_->device, impl_->scene);
}

RayScene::~RayScene() = default;

RayScene::Hit RayScene::intersect(Vec3 origin, Vec3 dir, double tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray = make_ray(origin, dir, 0.0, tfar);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  Hit hit;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.t = static_cast<double>(rh.ray.tfar);
  hit.geometry = rh.hit.geomID;
  hit.primitive = rh.hit.primID;
  const Vec3 n{rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
  const double len = length(n);
  hit.normal = len > 0 ? n * (1.0 / len) : Vec3{0, 1, 0};
  return hit;
}

namespace {

bool occluded_in(RTCScene scene, Vec3 origin, Vec3 dir, double tnear, double tfar) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray = make_ray(origin, dir, tnear, tfar);
  rtcOccluded1(scene, &context, &ray);
  return ray.tfar == -std::numeric_limits<float>::infinity();
}

}  // namespace

bool RayScene::occluded(Vec3 origin, Vec3 dir, double tnear, double tfar) const {
  return occluded_in(impl_->scene, origin, dir, tnear, tfar);
}

struct InstancedRayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene object = nullptr;  // the mesh's triangles
  RTCScene world = nullptr;   // its instances

  ~Impl() {
    if (world) rtcReleaseScene(world);
    if (object) rtcReleaseScene(object);
    if (device) rtcReleaseDevice(device);
  }
};

InstancedRayScene::InstancedRayScene(const Mesh& object_mesh,
                                     const std::vector<std::array<float, 12>>& transforms,
                                     int threads)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = new_device(threads);
  impl_->object = rtcNewScene(impl_->device);
  impl_->world = rtcNewScene(impl_->device);
  if (!impl_->object || !impl_->world) embree_failure(impl_->device, "rtcNewScene");
  attach_mesh(impl_->device, impl_->object, 0, object_mesh);
  commit_scene(impl_->device, impl_->object);
  for (size_t i = 0; i < transforms.size(); ++i) {
    RTCGeometry instance = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_INSTANCE);
    if (!instance) embree_failure(impl_->device, "rtcNewGeometry");
    rtcSetGeometryInstancedScene(instance, impl_->object);
    rtcSetGeometryTransform(instance, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, transforms[i].data());
    rtcCommitGeometry(instance);
    rtcAttachGeometryByID(impl_->world, instance, static_cast<uint32_t>(i));
    rtcReleaseGeometry(instance);
  }
  commit_scene(impl_->device, impl_->world);
}

InstancedRayScene::~InstancedRayScene() = default;

bool InstancedRayScene::occluded(Vec3 origin, Vec3 dir, double tnear, double tfar) const {
  return occluded_in(impl_->world, origin, dir, tnear, tfar);
}

}  // namespace pcso::samples
