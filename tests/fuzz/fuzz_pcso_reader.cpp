// Fuzz harness of libimpostor's .pcso reader: everything a renderer does with an untrusted
// file. The reader's contract (impostor.h): opening validates everything, and afterwards no
// call reads outside the image, crashes or answers a query with anything but a number in
// [0, 1], whatever the file held.
//
// A mutated file almost always fails the records checksum, which would keep the fuzzer at the
// door; so each input is also opened "resealed": file_size set to the input's size and every
// checksum recomputed, so that mutations reach the field checks, the payload checks and the
// queries. The resealed copy is placed at an odd address, so nothing may assume alignment.
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include "../pcso_bytes.h"
#include "fuzz_targets.h"
#include "impostor/impostor.h"
#include "pcso_format.h"

namespace pcso::fuzz {
namespace {

bool inside(uint64_t offset, uint64_t size, uint64_t limit) {
  return offset <= limit && size <= limit - offset;
}

// Recomputes what a reader checks by checksum, where the fields that locate it are in range.
void reseal(std::vector<uint8_t>& bytes) {
  if (bytes.size() < sizeof(pcso_file_header)) return;
  pcso_file_header h = test::read_at<pcso_file_header>(bytes, 0);
  h.file_size = bytes.size();
  test::write_at(bytes, 0, h);
  // Payload checksums first: they live in the records, which the records checksum covers.
  const uint64_t levels =
      h.version_major >= 2 ? h.level_record_count : uint64_t(h.plane_count) * h.level_count;
  if (h.level_record_size >= test::level_record_layout_size(h) && levels <= (uint64_t(1) << 20) &&
      inside(h.levels_offset, levels * h.level_record_size, bytes.size())) {
    for (uint64_t i = 0; i < levels; ++i) {
      pcso_level_record2 r = test::level_record_at(bytes, i);
      pcso_level_record& base = r.base;
      if (!inside(base.payload_offset, base.payload_size, bytes.size())) continue;
      base.payload_checksum =
          imp_checksum64(bytes.data() + base.payload_offset, size_t(base.payload_size), 0);
      test::set_level_record_at(bytes, i, r);
    }
  }
  constexpr uint64_t field = offsetof(pcso_file_header, records_checksum);
  if (h.records_size < field + 8 || h.records_size > bytes.size()) return;
  test::write_at(bytes, field, uint64_t(0));
  test::write_at(bytes, field, imp_checksum64(bytes.data(), size_t(h.records_size), 0));
}

bool finite_in_unit(float v) {
  return v >= 0.0f && v <= 1.0f;  // NaN fails
}

// Bilinear samples of values in [0, 1]: the lerps and the UNORM scale may round a hair out.
bool sample_in_unit(float v) {
  return v >= -1e-6f && v <= 1.0f + 1e-6f;
}

// Shafts around the asset: through the centre along some plane normals, along the axes and
// the diagonals, from far and from inside the box, as rays, cones and cylinders; plus one
// built from the input's last bytes through the checking constructor.
std::vector<imp_shaft> make_shafts(const imp_asset* asset, const imp_asset_info& info,
                                   const uint8_t* data, size_t size) {
  std::vector<std::array<float, 3>> dirs = {
      {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.57735f, 0.57735f, 0.57735f}, {0.8f, -0.6f, 0}};
  for (uint32_t p = 0; p < info.plane_count && p < 3; ++p) {
    imp_plane_info plane;
    check(imp_asset_get_plane(asset, p, &plane) == IMP_OK, "get_plane of a valid plane");
    dirs.push_back({plane.normal[0], plane.normal[1], plane.normal[2]});
  }
  double diag = 0;
  for (int i = 0; i < 3; ++i) {
    const double e = double(info.bbox_max[i]) - info.bbox_min[i];
    diag += e * e;
  }
  diag = std::sqrt(diag);
  const float reach = std::isfinite(diag) && diag > 1e-20 ? float(std::fmin(diag, 1e30)) : 1.0f;
  const float* c = info.center;
  std::vector<imp_shaft> shafts;
  auto keep = [&](imp_result r, const imp_shaft& s) {
    if (r == IMP_OK) {
      check(imp_shaft_check(&s) == IMP_OK, "a constructed shaft passes imp_shaft_check");
      shafts.push_back(s);
    }
  };
  for (const auto& d : dirs) {
    for (const float distance : {2.0f * reach, 0.25f * reach}) {
      const float a[3] = {c[0] - distance * d[0], c[1] - distance * d[1], c[2] - distance * d[2]};
      const float b[3] = {c[0] + distance * d[0], c[1] + distance * d[1], c[2] + distance * d[2]};
      imp_shaft s;
      keep(imp_shaft_point_to_point(a, b, &s), s);
      keep(imp_shaft_point_to_sphere(a, b, 0.3f * reach, &s), s);
      keep(imp_shaft_sphere_to_sphere(a, 0.1f * reach, b, 0.5f * reach, &s), s);
      keep(imp_shaft_sphere_to_sphere(a, 4.0f * reach, b, 4.0f * reach, &s), s);  // very wide
    }
  }
  if (size >= 13 * sizeof(float)) {
    float f[13];
    std::memcpy(f, data + size - sizeof f, sizeof f);
    imp_shaft s;
    keep(imp_shaft_general(f, f + 3, f[6], f[7], f[8], f[9], f[10], f[11], f[12], &s), s);
    keep(imp_shaft_sphere_to_sphere(f, std::fabs(f[6]), f + 3, std::fabs(f[7]), &s), s);
  }
  return shafts;
}

std::vector<imp_query_config> make_configs() {
  std::vector<imp_query_config> configs(6, imp_query_config_default());
  configs[1].level_selection = IMP_LEVEL_BY_ENVELOPE;
  configs[2].similarity_threshold = 1.0f;  // every query falls back
  configs[2].fallback_plane_count = 8;
  configs[3].similarity_threshold = 1.0f;
  configs[3].fallback = IMP_FALLBACK_UNOCCLUDED;
  configs[4].wide_rule = IMP_WIDE_CLAMP_TOP;
  configs[5].similarity_threshold = 0.0f;  // every plane is a candidate
  return configs;
}

// One level of a node, through the node getters (and node 0's own, for node 0).
void exercise_level(const imp_asset* asset, uint32_t n, uint32_t p, uint32_t l,
                    const uint8_t* image, size_t size, bool verified, std::vector<float>& row) {
  imp_level_info li;
  check(imp_node_get_level(asset, n, p, l, &li) == IMP_OK, "get_level of a valid level");
  check(li.plane == p && li.level == l, "level record position");
  check(li.width >= 1 && li.height >= 1, "level size");
  if (li.encoding != IMP_ENCODING_BC4) {  // BC4 payloads are sized by their block maps
    check(li.bytes_per_texel == 1 || li.bytes_per_texel == 2 || li.bytes_per_texel == 4,
          "bytes per texel");
    check(li.payload_size == uint64_t(li.width) * li.height * li.bytes_per_texel, "payload size");
  }
  check(inside(li.payload_offset, li.payload_size, size), "payload inside the file");
  check(static_cast<const uint8_t*>(li.payload) == image + li.payload_offset, "payload pointer");
  check(std::isfinite(li.texel_size) && li.texel_size > 0, "texel size");
  row.assign(li.width, -1.0f);
  const uint32_t rows[3] = {0, li.height / 2, li.height - 1};
  for (uint32_t y : rows) {
    check(imp_node_level_decode_row(asset, n, p, l, y, row.data()) == IMP_OK, "decode a valid row");
    if (verified) {
      for (float v : row) check(finite_in_unit(v), "verified texels are in [0, 1]");
    }
  }
  check(imp_node_level_decode_row(asset, n, p, l, li.height, row.data()) == IMP_ERROR_OUT_OF_RANGE,
        "decode the row past the end");
  if (n != 0) return;
  check(imp_level_decode_row(asset, p, l, 0, row.data()) == IMP_OK, "node 0's own decode");
  check(imp_level_texel(asset, p, l, li.width, 0) == 0.0f, "texel past the end");
  check(imp_level_texel(asset, p, l, 0, li.height) == 0.0f, "texel past the end");
  const float u_mid = li.origin_u + 0.5f * float(li.width) * li.texel_size;
  const float v_mid = li.origin_v + 0.5f * float(li.height) * li.texel_size;
  const float us[5] = {u_mid, li.origin_u, u_mid + 0.37f * li.texel_size, NAN, INFINITY};
  for (float u : us) {
    const float v = imp_level_sample(asset, p, l, u, v_mid);
    if (verified) check(sample_in_unit(v), "verified samples are in [0, 1]");
  }
}

// Every node (the tree's promises: children after their parent, level ranges inside the
// pyramid), its planes and the levels it stores.
void exercise_levels(const imp_asset* asset, const imp_asset_info& info, const uint8_t* image,
                     size_t size, bool verified) {
  std::vector<float> row;
  const uint32_t nodes = imp_asset_node_count(asset);
  check(nodes >= 1, "at least one node");
  imp_node_info node{};
  node.struct_size = sizeof node;
  for (uint32_t n = 0; n < nodes; ++n) {
    check(imp_asset_get_node(asset, n, &node) == IMP_OK, "get_node of a valid node");
    check(node.level_begin < node.level_end && node.level_end <= info.level_count,
          "node level range");
    check(node.child_count == 0 ||
              (node.first_child > n && uint64_t(node.first_child) + node.child_count <= nodes),
          "children after their parent, inside the table");
    check(std::isfinite(node.cutover_radius) && node.cutover_radius >= 0, "cut-over radius");
    for (uint32_t p = 0; p < info.plane_count; ++p) {
      imp_plane_info plane;
      check(imp_node_get_plane(asset, n, p, &plane) == IMP_OK, "get_plane of a valid plane");
      check(std::isfinite(plane.covered_area) && plane.covered_area >= 0, "covered_area");
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        exercise_level(asset, n, p, l, image, size, verified, row);
      }
      imp_level_info li;
      check(imp_node_get_level(asset, n, p, node.level_end, &li) == IMP_ERROR_OUT_OF_RANGE,
            "level past the node's range");
    }
  }
  check(imp_asset_get_node(asset, nodes, &node) == IMP_ERROR_OUT_OF_RANGE, "node past the end");
  check(imp_asset_get_level(asset, info.plane_count, 0, nullptr) != IMP_OK, "NULL info");
  imp_level_info li;
  check(imp_asset_get_level(asset, info.plane_count, 0, &li) == IMP_ERROR_OUT_OF_RANGE,
        "plane past the end");
  check(imp_asset_get_level(asset, 0, info.level_count, &li) == IMP_ERROR_OUT_OF_RANGE,
        "level past the end");
}

void exercise_queries(const imp_asset* asset, const std::vector<imp_shaft>& shafts) {
  const std::vector<imp_query_config> configs = make_configs();
  std::vector<float> vis(shafts.size());
  std::vector<uint32_t> flags(shafts.size());
  for (const imp_query_config& config : configs) {
    for (size_t i = 0; i < shafts.size(); ++i) {
      float v = -1.0f;
      uint32_t f = 0;
      check(imp_asset_query(asset, &config, &shafts[i], &v, &f) == IMP_OK, "query");
      check(finite_in_unit(v), "query visibility in [0, 1]");
      vis[i] = v;
      flags[i] = f;
    }
    std::vector<float> batch(shafts.size(), -1.0f);
    std::vector<uint32_t> batch_flags(shafts.size());
    check(imp_asset_query_batch(asset, &config, shafts.data(), shafts.size(), batch.data(),
                                batch_flags.data()) == IMP_OK,
          "batch query");
    for (size_t i = 0; i < shafts.size(); ++i) {
      check(batch[i] == vis[i] && batch_flags[i] == flags[i], "batch equals single queries");
    }
  }
  // imp_asset_end_inside is the query's own test: on a one-node asset, a shaft that meets it
  // is flagged ENDPOINT_INSIDE exactly when an end's ball passes it.
  const bool one_node = imp_asset_node_count(asset) == 1;
  for (size_t i = 0; i < shafts.size(); ++i) {
    const imp_shaft& s = shafts[i];
    bool any = false;
    for (const float t : {s.t0, s.t1}) {
      const float r = s.r0 + s.k * t;
      const float p[3] = {s.origin[0] + t * s.dir[0], s.origin[1] + t * s.dir[1],
                          s.origin[2] + t * s.dir[2]};
      int inside = -1;
      const imp_result res = imp_asset_end_inside(asset, p, r > 0.0f ? r : 0.0f, &inside);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]) ||
          !std::isfinite(r)) {
        check(res == IMP_ERROR_INVALID_ARGUMENT, "end_inside refuses a non-finite ball");
        continue;
      }
      check(res == IMP_OK && (inside == 0 || inside == 1), "end_inside answers 0 or 1");
      any = any || inside == 1;
    }
    if (one_node) {
      float v;
      uint32_t f = 0;
      check(imp_asset_query(asset, nullptr, &s, &v, &f) == IMP_OK, "query");
      check(((f & IMP_FLAG_ENDPOINT_INSIDE) != 0) == any || (f & IMP_FLAG_CULLED) != 0,
            "end_inside predicts ENDPOINT_INSIDE");
    }
  }
}

void exercise_scene(const imp_asset* asset, const std::vector<imp_shaft>& shafts) {
  imp_scene* scene = nullptr;
  check(imp_scene_create(&scene) == IMP_OK, "scene create");
  const float transforms[3][12] = {
      {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0},
      {2, 0, 0, 1, 0, 2, 0, -1, 0, 0, 2, 0.5f},   // uniform scale and a shift
      {0, -2, 0, 0, 1, 0, 0, 0, 0, 0, 0.5f, 0}};  // rotation and non-uniform scale
  for (const auto& xform : transforms) {
    imp_scene_add_instance(scene, asset, xform, nullptr);  // may refuse a box that overflows
  }
  check(imp_scene_commit(scene) == IMP_OK, "scene commit");
  std::vector<float> vis(shafts.size(), -1.0f);
  check(imp_scene_query_batch(scene, nullptr, shafts.data(), shafts.size(), vis.data(), nullptr) ==
            IMP_OK,
        "scene batch query");
  for (size_t i = 0; i < shafts.size(); ++i) {
    check(finite_in_unit(vis[i]), "scene visibility in [0, 1]");
    float v = -1.0f;
    check(imp_scene_query(scene, nullptr, &shafts[i], &v, nullptr) == IMP_OK, "scene query");
    check(v == vis[i], "scene batch equals single queries");
  }
  imp_scene_destroy(scene);
}

// IMP_OPEN_DECODE_BLOCKS changes where texels are read, never an answer: every query config's
// batch, with sigma, equals the mapped asset's bit for bit.
void exercise_decoded(const imp_asset* asset, const imp_asset* decoded,
                      const std::vector<imp_shaft>& shafts) {
  const size_t n = shafts.size();
  std::vector<float> v0(n), v1(n), s0(n), s1(n);
  std::vector<uint32_t> f0(n), f1(n);
  for (const imp_query_config& config : make_configs()) {
    check(imp_asset_query_batch_sigma(asset, &config, shafts.data(), n, v0.data(), f0.data(),
                                      s0.data()) == IMP_OK,
          "batch query with sigma");
    check(imp_asset_query_batch_sigma(decoded, &config, shafts.data(), n, v1.data(), f1.data(),
                                      s1.data()) == IMP_OK,
          "batch query with sigma, decoded");
    for (size_t i = 0; i < n; ++i) {
      check(std::memcmp(&v0[i], &v1[i], 4) == 0 && f0[i] == f1[i] &&
                std::memcmp(&s0[i], &s1[i], 4) == 0,
            "decoded levels answer like the mapped ones");
    }
  }
}

// Opens `size` bytes at `image` with and without payload verification, and with its BC4
// levels decoded; returns whether the plain open succeeded.
bool exercise(const uint8_t* image, size_t size, const uint8_t* data, size_t data_size) {
  char err[512];
  imp_open_options options = imp_open_options_default();
  imp_asset* asset = nullptr;
  const imp_result plain = imp_asset_open_memory(image, size, &options, &asset, err, sizeof err);
  check(std::memchr(err, '\0', sizeof err) != nullptr, "error message is NUL-terminated");
  check((plain == IMP_OK) == (asset != nullptr), "a handle exactly on success");
  check(std::strlen(imp_result_string(plain)) > 0, "result string");

  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* verified = nullptr;
  const imp_result full = imp_asset_open_memory(image, size, &options, &verified, err, sizeof err);
  check((full == IMP_OK) == (verified != nullptr), "a handle exactly on success");
  check(full == IMP_OK ? plain == IMP_OK : true, "a verified open implies a plain open");

  options.flags = IMP_OPEN_DECODE_BLOCKS;
  imp_asset* decoded = nullptr;
  const imp_result decode = imp_asset_open_memory(image, size, &options, &decoded, err, sizeof err);
  check(decode == plain, "decoding at open refuses what a plain open refuses, and only that");
  if (asset == nullptr) return false;

  // Verification after the fact agrees with verification at open.
  const imp_result later = imp_asset_verify_payloads(asset, err, sizeof err);
  check((later == IMP_OK) == (full == IMP_OK), "verify_payloads agrees with the open flag");

  imp_asset_info info;
  check(imp_asset_get_info(asset, &info) == IMP_OK, "get_info");
  check(info.file_size == size && info.plane_count >= 1 && info.level_count >= 1, "info counts");
  check(info.source_name != nullptr && info.tool_version != nullptr, "info strings");
  check(std::strlen(info.source_name) <= PCSO_SOURCE_NAME_SIZE, "source_name bounded");
  check(std::strlen(info.tool_version) <= PCSO_TOOL_VERSION_SIZE, "tool_version bounded");

  const imp_asset* target = verified != nullptr ? verified : asset;
  exercise_levels(target, info, image, size, verified != nullptr);
  const std::vector<imp_shaft> shafts = make_shafts(target, info, data, data_size);
  exercise_queries(asset, shafts);
  exercise_decoded(asset, decoded, shafts);
  exercise_scene(asset, shafts);
  imp_asset_close(decoded);
  imp_asset_close(verified);
  imp_asset_close(asset);
  return true;
}

}  // namespace

int pcso_reader(const uint8_t* data, size_t size) {
  exercise(data, size, data, size);
  // The resealed copy, one byte past an aligned start.
  std::vector<uint8_t> resealed(data, data + size);
  reseal(resealed);
  std::vector<uint8_t> shifted(size + 1);
  if (size > 0) std::memcpy(shifted.data() + 1, resealed.data(), size);
  exercise(shifted.data() + 1, size, data, size);
  return 0;
}

}  // namespace pcso::fuzz
