// Introspection: header, planes, levels and texels of an open asset, for tools (inspect,
// verify, export-exr) that must not depend on the file's encodings.
#include <algorithm>
#include <cstring>

#include "asset.h"
#include "error.h"
#include "sampling.h"

namespace {

// Plane `plane` of node `node`, or nullptr past the ends.
const impostor::detail::Plane* find_plane(const imp_asset* asset, uint32_t node, uint32_t plane) {
  if (asset == nullptr || node >= asset->nodes.size() || plane >= asset->plane_count)
    return nullptr;
  return &asset->planes[asset->nodes[node].first_plane + plane];
}

// The index in asset->levels of pyramid level `level` of plane `plane` of node `node`, or
// false when the node does not store it.
bool find_level_index(const imp_asset* asset, uint32_t node, uint32_t plane, uint32_t level,
                      size_t& index) {
  const impostor::detail::Plane* p = find_plane(asset, node, plane);
  if (p == nullptr) return false;
  const impostor::detail::Node& n = asset->nodes[node];
  if (level < n.level_begin || level >= n.level_end) return false;
  index = size_t(p->first_level) + (level - n.level_begin);
  return true;
}

const impostor::detail::Level* find_level(const imp_asset* asset, uint32_t node, uint32_t plane,
                                          uint32_t level) {
  size_t index = 0;
  return find_level_index(asset, node, plane, level, index) ? &asset->levels[index] : nullptr;
}

}  // namespace

extern "C" imp_result imp_asset_get_info(const imp_asset* asset, imp_asset_info* info) {
  if (asset == nullptr || info == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  const pcso_file_header& h = asset->header;
  const pcso_bake_info& b = asset->bake;
  std::memset(info, 0, sizeof *info);
  info->version_major = h.version_major;
  info->version_minor = h.version_minor;
  info->file_size = h.file_size;
  info->records_checksum = h.records_checksum;
  info->plane_count = h.plane_count;
  info->level_count = h.level_count;
  for (int i = 0; i < 3; ++i) {
    info->bbox_min[i] = h.bbox_min[i];
    info->bbox_max[i] = h.bbox_max[i];
    info->center[i] = h.center[i];
  }
  info->kernel_rule = h.kernel_rule;
  info->sigma_scale = h.sigma_scale;
  info->covering_similarity = h.covering_similarity;
  info->source_name = asset->source_name.c_str();
  info->source_hash = b.source_hash;
  info->triangle_count = b.triangle_count;
  info->degenerate_count = b.degenerate_count;
  info->skipped_primitives = b.skipped_primitives;
  info->setting_planes = b.setting_planes;
  info->setting_resolution = b.setting_resolution;
  info->setting_levels = b.setting_levels;
  info->setting_encoding = b.setting_encoding;
  info->setting_supersample = b.setting_supersample;
  info->tool_version = asset->tool_version.c_str();
  return IMP_OK;
}

extern "C" imp_result imp_node_get_plane(const imp_asset* asset, uint32_t node, uint32_t plane,
                                         imp_plane_info* info) {
  if (asset == nullptr || info == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  const impostor::detail::Plane* p = find_plane(asset, node, plane);
  if (p == nullptr) return IMP_ERROR_OUT_OF_RANGE;
  const pcso_plane_record& r = asset->plane_records[plane];
  for (int i = 0; i < 3; ++i) {
    info->normal[i] = r.normal[i];
    info->axis_u[i] = r.axis_u[i];
    info->axis_v[i] = r.axis_v[i];
  }
  info->covered_area = p->covered_area;
  return IMP_OK;
}

extern "C" imp_result imp_asset_get_plane(const imp_asset* asset, uint32_t plane,
                                          imp_plane_info* info) {
  return imp_node_get_plane(asset, 0, plane, info);
}

extern "C" imp_result imp_node_get_level(const imp_asset* asset, uint32_t node, uint32_t plane,
                                         uint32_t level, imp_level_info* info) {
  if (asset == nullptr || info == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  size_t index = 0;
  if (!find_level_index(asset, node, plane, level, index)) return IMP_ERROR_OUT_OF_RANGE;
  const pcso_level_record& r = asset->level_records[index].base;
  info->plane = r.plane;
  info->level = r.level;
  info->width = r.width;
  info->height = r.height;
  info->encoding = r.encoding;
  info->bytes_per_texel = pcso_encoding_texel_bytes(r.encoding);
  info->origin_u = r.origin_u;
  info->origin_v = r.origin_v;
  info->texel_size = r.texel_size;
  info->blur_radius = r.blur_radius;
  info->sigma = r.sigma;
  info->payload_offset = r.payload_offset;
  info->payload_size = r.payload_size;
  info->payload_checksum = r.payload_checksum;
  info->payload = asset->bytes + r.payload_offset;  // the file's, decoded at open or not
  return IMP_OK;
}

// The depth record index of a level of a node, or false where it has none.
static bool find_depth_index(const imp_asset* asset, uint32_t node, uint32_t plane, uint32_t level,
                             size_t& index) {
  if (!find_level_index(asset, node, plane, level, index)) return false;
  return index < asset->depth_records.size() && asset->depth_records[index].payload_size != 0;
}

extern "C" imp_result imp_node_get_depth(const imp_asset* asset, uint32_t node, uint32_t plane,
                                         uint32_t level, imp_depth_info* info) {
  if (asset == nullptr || info == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  size_t index = 0;
  if (!find_depth_index(asset, node, plane, level, index)) return IMP_ERROR_OUT_OF_RANGE;
  const pcso_depth_record& d = asset->depth_records[index];
  info->depth_range = asset->planes[size_t(node) * asset->plane_count + plane].depth_range;
  info->reserved = 0;
  info->payload_offset = d.payload_offset;
  info->payload_size = d.payload_size;
  info->payload_checksum = d.payload_checksum;
  info->payload = asset->bytes + d.payload_offset;
  return IMP_OK;
}

extern "C" imp_result imp_node_depth_decode_row(const imp_asset* asset, uint32_t node,
                                                uint32_t plane, uint32_t level, uint32_t row,
                                                float* out) {
  if (asset == nullptr || out == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  size_t index = 0;
  if (!find_depth_index(asset, node, plane, level, index)) return IMP_ERROR_OUT_OF_RANGE;
  const impostor::detail::Level& l = asset->depth_levels[index];
  if (row >= uint32_t(l.height)) return IMP_ERROR_OUT_OF_RANGE;
  for (int32_t x = 0; x < l.width; ++x) {
    out[x] = impostor::detail::texel_value(l, static_cast<uint32_t>(x), row);
  }
  return IMP_OK;
}

extern "C" imp_result imp_asset_get_level(const imp_asset* asset, uint32_t plane, uint32_t level,
                                          imp_level_info* info) {
  return imp_node_get_level(asset, 0, plane, level, info);
}

extern "C" uint32_t imp_asset_node_count(const imp_asset* asset) {
  return asset == nullptr ? 0u : static_cast<uint32_t>(asset->nodes.size());
}

extern "C" imp_result imp_asset_get_node(const imp_asset* asset, uint32_t node,
                                         imp_node_info* info) {
  if (asset == nullptr || info == nullptr || info->struct_size < 2 * sizeof(uint32_t))
    return IMP_ERROR_INVALID_ARGUMENT;
  if (node >= asset->node_records.size()) return IMP_ERROR_OUT_OF_RANGE;
  const pcso_node_record& r = asset->node_records[node];
  imp_node_info full{};
  full.struct_size = sizeof full;
  full.first_child = r.first_child;
  full.child_count = r.child_count;
  full.level_begin = r.level_begin;
  full.level_end = r.level_end;
  for (int i = 0; i < 3; ++i) {
    full.bbox_min[i] = r.bbox_min[i];
    full.bbox_max[i] = r.bbox_max[i];
    full.center[i] = r.center[i];
  }
  full.cutover_radius = r.cutover_radius;
  full.triangle_count = r.triangle_count;
  full.first_level_record = r.first_level_record;
  full.contact_margin = asset->nodes[node].contact_margin;
  // Only the fields the caller's struct has.
  const uint32_t size = std::min<uint32_t>(info->struct_size, sizeof full);
  std::memcpy(reinterpret_cast<unsigned char*>(info) + sizeof(uint32_t),
              reinterpret_cast<const unsigned char*>(&full) + sizeof(uint32_t),
              size - sizeof(uint32_t));
  return IMP_OK;
}

extern "C" float imp_level_texel(const imp_asset* asset, uint32_t plane, uint32_t level, uint32_t x,
                                 uint32_t y) {
  const impostor::detail::Level* l = find_level(asset, 0, plane, level);
  if (l == nullptr || x >= uint32_t(l->width) || y >= uint32_t(l->height)) return 0.0f;
  return impostor::detail::texel_value(*l, x, y);
}

extern "C" imp_result imp_node_level_decode_row(const imp_asset* asset, uint32_t node,
                                                uint32_t plane, uint32_t level, uint32_t row,
                                                float* out) {
  if (asset == nullptr || out == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  const impostor::detail::Level* l = find_level(asset, node, plane, level);
  if (l == nullptr || row >= uint32_t(l->height)) return IMP_ERROR_OUT_OF_RANGE;
  for (int32_t x = 0; x < l->width; ++x) {
    out[x] = impostor::detail::texel_value(*l, static_cast<uint32_t>(x), row);
  }
  return IMP_OK;
}

extern "C" imp_result imp_level_decode_row(const imp_asset* asset, uint32_t plane, uint32_t level,
                                           uint32_t row, float* out) {
  return imp_node_level_decode_row(asset, 0, plane, level, row, out);
}

extern "C" float imp_level_sample(const imp_asset* asset, uint32_t plane, uint32_t level, float u,
                                  float v) {
  const impostor::detail::Level* l = find_level(asset, 0, plane, level);
  if (l == nullptr) return 0.0f;
  return impostor::detail::sample_bilinear(*l, u, v);
}
