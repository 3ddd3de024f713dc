#include "pcso_writer.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "impostor/impostor.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

uint64_t align_up(uint64_t x) {
  return (x + PCSO_ALIGNMENT - 1) / PCSO_ALIGNMENT * PCSO_ALIGNMENT;
}

void put_vec(float out[3], Vec3 v) {
  out[0] = static_cast<float>(v.x);
  out[1] = static_cast<float>(v.y);
  out[2] = static_cast<float>(v.z);
}

}  // namespace

std::vector<uint8_t> serialize_pcso(const BakedImpostor& imp) {
  if (imp.nodes.size() != 1) {
    throw std::invalid_argument("format " + std::to_string(PCSO_VERSION_MAJOR) + "." +
                                std::to_string(PCSO_VERSION_MINOR) + " holds one node, not " +
                                std::to_string(imp.nodes.size()));
  }
  const BakedNode& root = imp.nodes[0];
  const uint32_t plane_count = static_cast<uint32_t>(root.planes.size());
  if (plane_count == 0) throw std::invalid_argument("impostor has no planes");
  const uint32_t level_count = static_cast<uint32_t>(root.planes[0].levels.size());
  for (const BakedPlane& p : root.planes) {
    if (p.levels.size() != level_count || p.encodings.size() != level_count) {
      throw std::invalid_argument("every plane must have the same level count");
    }
  }

  pcso_file_header header{};
  std::memcpy(header.magic, PCSO_MAGIC, PCSO_MAGIC_SIZE);
  header.version_major = PCSO_VERSION_MAJOR;
  header.version_minor = PCSO_VERSION_MINOR;
  header.header_size = sizeof(pcso_file_header);
  header.plane_count = plane_count;
  header.level_count = level_count;
  header.plane_record_size = sizeof(pcso_plane_record);
  header.level_record_size = sizeof(pcso_level_record);
  header.bake_info_size = sizeof(pcso_bake_info);
  header.planes_offset = sizeof(pcso_file_header);
  header.levels_offset = header.planes_offset + uint64_t(plane_count) * sizeof(pcso_plane_record);
  header.bake_info_offset =
      header.levels_offset + uint64_t(plane_count) * level_count * sizeof(pcso_level_record);
  header.records_size = header.bake_info_offset + sizeof(pcso_bake_info);
  header.payload_offset = align_up(header.records_size);
  put_vec(header.bbox_min, root.bbox_min);
  put_vec(header.bbox_max, root.bbox_max);
  put_vec(header.center, root.center);
  header.kernel_rule = PCSO_KERNEL_GAUSS_POW2;
  header.sigma_scale = static_cast<float>(imp.sigma_scale);
  header.covering_similarity = static_cast<float>(imp.covering_similarity);

  std::vector<pcso_plane_record> planes(plane_count);
  std::vector<pcso_level_record> levels(size_t(plane_count) * level_count);
  std::vector<uint8_t> payload;  // everything from payload_offset on
  for (uint32_t p = 0; p < plane_count; ++p) {
    const BakedPlane& bp = root.planes[p];
    pcso_plane_record& pr = planes[p];
    put_vec(pr.normal, bp.frame.normal);
    put_vec(pr.axis_u, bp.frame.axis_u);
    put_vec(pr.axis_v, bp.frame.axis_v);
    pr.covered_area = static_cast<float>(bp.covered_area);
    for (uint32_t l = 0; l < level_count; ++l) {
      const PyramidLevel& lv = bp.levels[l];
      pcso_level_record& lr = levels[size_t(p) * level_count + l];
      lr.plane = p;
      lr.level = l;
      lr.width = lv.image.width;
      lr.height = lv.image.height;
      lr.encoding = bp.encodings[l];
      lr.origin_u = static_cast<float>(lv.image.origin_u);
      lr.origin_v = static_cast<float>(lv.image.origin_v);
      lr.texel_size = static_cast<float>(lv.image.texel_size);
      lr.blur_radius = static_cast<float>(lv.blur_radius);
      lr.sigma = static_cast<float>(lv.sigma);
      payload.resize(align_up(payload.size()), 0);
      const size_t start = payload.size();
      encode_texels(lv.image.texels, lr.encoding, &payload);
      lr.payload_offset = header.payload_offset + start;
      lr.payload_size = payload.size() - start;
      lr.payload_checksum = imp_checksum64(payload.data() + start, lr.payload_size, 0);
    }
  }
  payload.resize(align_up(payload.size()), 0);
  header.file_size = header.payload_offset + payload.size();

  std::vector<uint8_t> file(header.file_size, 0);
  std::memcpy(file.data() + header.planes_offset, planes.data(),
              planes.size() * sizeof(pcso_plane_record));
  std::memcpy(file.data() + header.levels_offset, levels.data(),
              levels.size() * sizeof(pcso_level_record));
  std::memcpy(file.data() + header.bake_info_offset, &imp.bake_info, sizeof(pcso_bake_info));
  std::memcpy(file.data() + header.payload_offset, payload.data(), payload.size());
  header.records_checksum = 0;
  std::memcpy(file.data(), &header, sizeof header);
  const uint64_t checksum = imp_checksum64(file.data(), header.records_size, 0);
  std::memcpy(file.data() + offsetof(pcso_file_header, records_checksum), &checksum, 8);
  return file;
}

}  // namespace pcso
