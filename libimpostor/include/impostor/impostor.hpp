// impostor.hpp -- header-only C++17 wrapper of the libimpostor C API (impostor.h).
//
// RAII handles (impostor::Asset, impostor::Scene), shaft helpers (impostor::Shaft) and an
// exception (impostor::Error) for every non-OK result. No dependency beyond the standard
// library. Thread safety is the C API's: const member functions may be called from any
// number of threads at once.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "impostor/impostor.h"

namespace impostor {

// A failed libimpostor call: what() is the library's message (naming the offending values)
// or the result's name; code() is the imp_result.
class Error : public std::runtime_error {
 public:
  Error(imp_result code, const std::string& message) : std::runtime_error(message), code_(code) {}
  imp_result code() const noexcept { return code_; }

 private:
  imp_result code_;
};

namespace detail {
inline void check(imp_result r, const char* what) {
  if (r != IMP_OK) throw Error(r, std::string(what) + ": " + imp_result_string(r));
}
// For calls that fill a message buffer: the message says more than the result name.
inline void check_message(imp_result r, const char* message_buffer) {
  if (r != IMP_OK) {
    throw Error(r, message_buffer[0] != '\0' ? std::string(message_buffer)
                                             : std::string(imp_result_string(r)));
  }
}
// For the ball-pair queries: a refused pair is named by its index.
inline void check_pairs(imp_result r, size_t bad_pair, size_t count, const char* what) {
  if (r != IMP_OK && bad_pair < count) {
    throw Error(r, std::string(what) + ": pair " + std::to_string(bad_pair) +
                       " builds no shaft (a non-finite value, a negative radius, coincident "
                       "ends, or proportions a float shaft cannot hold)");
  }
  check(r, what);
}
}  // namespace detail

using Vec3 = std::array<float, 3>;

// Shaft constructors; each throws Error(IMP_ERROR_INVALID_ARGUMENT) on degenerate input.
struct Shaft {
  static imp_shaft point_to_point(const Vec3& a, const Vec3& b) {
    imp_shaft s;
    detail::check(imp_shaft_point_to_point(a.data(), b.data(), &s), "imp_shaft_point_to_point");
    return s;
  }
  static imp_shaft point_to_sphere(const Vec3& a, const Vec3& b, float rb) {
    imp_shaft s;
    detail::check(imp_shaft_point_to_sphere(a.data(), b.data(), rb, &s),
                  "imp_shaft_point_to_sphere");
    return s;
  }
  static imp_shaft sphere_to_sphere(const Vec3& a, float ra, const Vec3& b, float rb) {
    imp_shaft s;
    detail::check(imp_shaft_sphere_to_sphere(a.data(), ra, b.data(), rb, &s),
                  "imp_shaft_sphere_to_sphere");
    return s;
  }
  static imp_shaft general(const Vec3& origin, const Vec3& dir, float t0, float t1, float r0,
                           float k, float c0, float c1, float c2) {
    imp_shaft s;
    detail::check(imp_shaft_general(origin.data(), dir.data(), t0, t1, r0, k, c0, c1, c2, &s),
                  "imp_shaft_general");
    return s;
  }
};

// The answer to one query.
struct Visibility {
  float value = 1.0f;  // in [0, 1]
  uint32_t flags = 0;  // IMP_FLAG_*
  float sigma = 0.0f;  // predicted RMS error (query_with_sigma only; 0 otherwise)
  bool reliable() const { return (flags & IMP_FLAG_UNRELIABLE_MASK) == 0; }
};

// An open .pcso impostor. Move-only.
class Asset {
 public:
  Asset() = default;
  explicit Asset(imp_asset* adopted) noexcept : handle_(adopted) {}
  Asset(const Asset&) = delete;
  Asset& operator=(const Asset&) = delete;
  Asset(Asset&& other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}
  Asset& operator=(Asset&& other) noexcept {
    if (this != &other) {
      imp_asset_close(handle_);
      handle_ = std::exchange(other.handle_, nullptr);
    }
    return *this;
  }
  ~Asset() { imp_asset_close(handle_); }

  static Asset open_file(const std::string& path,
                         const imp_open_options& options = imp_open_options_default()) {
    char err[512];
    imp_asset* a = nullptr;
    detail::check_message(imp_asset_open_file(path.c_str(), &options, &a, err, sizeof err), err);
    return Asset(a);
  }
  // The memory must outlive the Asset (it is not copied).
  static Asset open_memory(const void* data, size_t size,
                           const imp_open_options& options = imp_open_options_default()) {
    char err[512];
    imp_asset* a = nullptr;
    detail::check_message(imp_asset_open_memory(data, size, &options, &a, err, sizeof err), err);
    return Asset(a);
  }

  imp_asset* get() const noexcept { return handle_; }
  explicit operator bool() const noexcept { return handle_ != nullptr; }

  imp_asset_info info() const {
    imp_asset_info i;
    detail::check(imp_asset_get_info(handle_, &i), "imp_asset_get_info");
    return i;
  }
  imp_plane_info plane(uint32_t p) const {
    imp_plane_info i;
    detail::check(imp_asset_get_plane(handle_, p, &i), "imp_asset_get_plane");
    return i;
  }
  imp_level_info level(uint32_t p, uint32_t l) const {
    imp_level_info i;
    detail::check(imp_asset_get_level(handle_, p, l, &i), "imp_asset_get_level");
    return i;
  }
  float texel(uint32_t p, uint32_t l, uint32_t x, uint32_t y) const {
    return imp_level_texel(handle_, p, l, x, y);
  }
  std::vector<float> decode_row(uint32_t p, uint32_t l, uint32_t row) const {
    std::vector<float> out(level(p, l).width);
    detail::check(imp_level_decode_row(handle_, p, l, row, out.data()), "imp_level_decode_row");
    return out;
  }
  // Nodes (a 1.x asset has one): node 0 is the whole mesh, the functions above read it.
  uint32_t node_count() const { return imp_asset_node_count(handle_); }
  imp_node_info node(uint32_t n) const {
    imp_node_info i{};
    i.struct_size = sizeof i;
    detail::check(imp_asset_get_node(handle_, n, &i), "imp_asset_get_node");
    return i;
  }
  imp_plane_info node_plane(uint32_t n, uint32_t p) const {
    imp_plane_info i;
    detail::check(imp_node_get_plane(handle_, n, p, &i), "imp_node_get_plane");
    return i;
  }
  imp_level_info node_level(uint32_t n, uint32_t p, uint32_t l) const {
    imp_level_info i;
    detail::check(imp_node_get_level(handle_, n, p, l, &i), "imp_node_get_level");
    return i;
  }
  std::vector<float> node_decode_row(uint32_t n, uint32_t p, uint32_t l, uint32_t row) const {
    std::vector<float> out(node_level(n, p, l).width);
    detail::check(imp_node_level_decode_row(handle_, n, p, l, row, out.data()),
                  "imp_node_level_decode_row");
    return out;
  }
  void verify_payloads() const {
    char err[512];
    detail::check_message(imp_asset_verify_payloads(handle_, err, sizeof err), err);
  }

  // What the query's similarity threshold resolves to for this asset (IMP_SIMILARITY_AUTO).
  float similarity_threshold(const imp_query_config* config = nullptr) const {
    float t = 0.0f;
    detail::check(imp_asset_similarity_threshold(handle_, config, &t),
                  "imp_asset_similarity_threshold");
    return t;
  }

  // Would an end of a shaft with this ball (object space) be flagged IMP_FLAG_ENDPOINT_INSIDE
  // (imp_asset_end_inside)?
  bool end_inside(const Vec3& center, float radius = 0.0f) const {
    int inside = 0;
    detail::check(imp_asset_end_inside(handle_, center.data(), radius, &inside),
                  "imp_asset_end_inside");
    return inside != 0;
  }

  Visibility query(const imp_shaft& shaft, const imp_query_config* config = nullptr) const {
    Visibility v;
    detail::check(imp_asset_query(handle_, config, &shaft, &v.value, &v.flags), "imp_asset_query");
    return v;
  }
  // visibility (and flags, if not null) must hold shafts.size() entries.
  void query_batch(const std::vector<imp_shaft>& shafts, float* visibility,
                   uint32_t* flags = nullptr, const imp_query_config* config = nullptr) const {
    detail::check(
        imp_asset_query_batch(handle_, config, shafts.data(), shafts.size(), visibility, flags),
        "imp_asset_query_batch");
  }
  // imp_asset_query_spheres: count pairs of balls, a and b 3 floats a point, a radius stride
  // of 1 for an array of radii, 0 for ra[0] (rb[0]) everywhere. Throws Error naming the
  // first pair that builds no shaft (the pairs before it are answered).
  void query_spheres(const float* a, const float* ra, size_t ra_stride, const float* b,
                     const float* rb, size_t rb_stride, size_t count, float* visibility,
                     uint32_t* flags = nullptr, const imp_query_config* config = nullptr) const {
    size_t bad = count;
    const imp_result r = imp_asset_query_spheres(handle_, config, a, ra, ra_stride, b, rb,
                                                 rb_stride, count, visibility, flags, &bad);
    detail::check_pairs(r, bad, count, "imp_asset_query_spheres");
  }
  // The same with the predicted error of each answer (imp_asset_query_sigma).
  Visibility query_with_sigma(const imp_shaft& shaft,
                              const imp_query_config* config = nullptr) const {
    Visibility v;
    detail::check(imp_asset_query_sigma(handle_, config, &shaft, &v.value, &v.flags, &v.sigma),
                  "imp_asset_query_sigma");
    return v;
  }
  // sigma (and flags, if not null) must hold shafts.size() entries.
  void query_batch_sigma(const std::vector<imp_shaft>& shafts, float* visibility, float* sigma,
                         uint32_t* flags = nullptr,
                         const imp_query_config* config = nullptr) const {
    detail::check(imp_asset_query_batch_sigma(handle_, config, shafts.data(), shafts.size(),
                                              visibility, flags, sigma),
                  "imp_asset_query_batch_sigma");
  }

 private:
  imp_asset* handle_ = nullptr;
};

// A scene of instances. Move-only. The assets must outlive the scene.
class Scene {
 public:
  Scene() { detail::check(imp_scene_create(&handle_), "imp_scene_create"); }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  Scene(Scene&& other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}
  Scene& operator=(Scene&& other) noexcept {
    if (this != &other) {
      imp_scene_destroy(handle_);
      handle_ = std::exchange(other.handle_, nullptr);
    }
    return *this;
  }
  ~Scene() { imp_scene_destroy(handle_); }

  imp_scene* get() const noexcept { return handle_; }

  // xform: 3x4 row-major object-to-world. Returns the instance id. Uncommits the scene.
  uint32_t add(const Asset& asset, const std::array<float, 12>& xform) {
    uint32_t id = 0;
    detail::check(imp_scene_add_instance(handle_, asset.get(), xform.data(), &id),
                  "imp_scene_add_instance");
    return id;
  }
  static std::array<float, 12> identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0}; }

  // The instance's mask (IMP_MASK_ALL when added); throws Error(IMP_ERROR_OUT_OF_RANGE)
  // for an unknown id. Uncommits the scene.
  void set_mask(uint32_t id, uint32_t mask) {
    detail::check(imp_scene_set_instance_mask(handle_, id, mask), "imp_scene_set_instance_mask");
  }
  // Builds the BVH; required before queries and after any change (add, set_mask).
  void commit() { detail::check(imp_scene_commit(handle_), "imp_scene_commit"); }

  uint32_t size() const noexcept { return imp_scene_instance_count(handle_); }

  // Queries throw Error(IMP_ERROR_SCENE_NOT_COMMITTED) on a scene changed since its commit.

  Visibility query(const imp_shaft& shaft, const imp_query_config* config = nullptr) const {
    Visibility v;
    detail::check(imp_scene_query(handle_, config, &shaft, &v.value, &v.flags), "imp_scene_query");
    return v;
  }
  void query_batch(const std::vector<imp_shaft>& shafts, float* visibility,
                   uint32_t* flags = nullptr, const imp_query_config* config = nullptr) const {
    detail::check(
        imp_scene_query_batch(handle_, config, shafts.data(), shafts.size(), visibility, flags),
        "imp_scene_query_batch");
  }
  // imp_scene_query_spheres; as Asset::query_spheres.
  void query_spheres(const float* a, const float* ra, size_t ra_stride, const float* b,
                     const float* rb, size_t rb_stride, size_t count, float* visibility,
                     uint32_t* flags = nullptr, const imp_query_config* config = nullptr) const {
    size_t bad = count;
    const imp_result r = imp_scene_query_spheres(handle_, config, a, ra, ra_stride, b, rb,
                                                 rb_stride, count, visibility, flags, &bad);
    detail::check_pairs(r, bad, count, "imp_scene_query_spheres");
  }
  // The same with the predicted error of each answer (imp_scene_query_sigma).
  Visibility query_with_sigma(const imp_shaft& shaft,
                              const imp_query_config* config = nullptr) const {
    Visibility v;
    detail::check(imp_scene_query_sigma(handle_, config, &shaft, &v.value, &v.flags, &v.sigma),
                  "imp_scene_query_sigma");
    return v;
  }
  // sigma (and flags, if not null) must hold shafts.size() entries.
  void query_batch_sigma(const std::vector<imp_shaft>& shafts, float* visibility, float* sigma,
                         uint32_t* flags = nullptr,
                         const imp_query_config* config = nullptr) const {
    detail::check(imp_scene_query_batch_sigma(handle_, config, shafts.data(), shafts.size(),
                                              visibility, flags, sigma),
                  "imp_scene_query_batch_sigma");
  }

 private:
  imp_scene* handle_ = nullptr;
};

}  // namespace impostor
