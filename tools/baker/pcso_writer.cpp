#include "pcso_writer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "impostor/impostor.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

uint64_t align_up(uint64_t x, uint64_t alignment) {
  return (x + alignment - 1) / alignment * alignment;
}

void put_vec(float out[3], Vec3 v) {
  out[0] = static_cast<float>(v.x);
  out[1] = static_cast<float>(v.y);
  out[2] = static_cast<float>(v.z);
}

[[noreturn]] void refuse(const std::string& why) {
  throw std::invalid_argument(why);
}

// The full pyramid's level count, after checking that every node has the root's P planes,
// the same number of levels on each, and children inside the table after their parent.
uint32_t check_nodes(const BakedImpostor& imp) {
  if (imp.nodes.empty()) refuse("impostor has no nodes");
  const size_t N = imp.nodes.size();
  const size_t P = imp.nodes[0].planes.size();
  if (P == 0) refuse("impostor has no planes");
  uint64_t level_count = 0;
  for (size_t n = 0; n < N; ++n) {
    const BakedNode& node = imp.nodes[n];
    const std::string name = "node " + std::to_string(n);
    if (node.planes.size() != P) {
      refuse(name + " has " + std::to_string(node.planes.size()) + " planes, node 0 has " +
             std::to_string(P));
    }
    const size_t count = node.planes[0].levels.size();
    if (count == 0) refuse(name + " stores no level");
    for (size_t p = 0; p < P; ++p) {
      const BakedPlane& plane = node.planes[p];
      if (plane.levels.size() != count || plane.encodings.size() != count) {
        refuse(name + ": every plane must have the same level count");
      }
    }
    if (node.child_count != 0 &&
        (node.first_child <= n || uint64_t(node.first_child) + node.child_count > N)) {
      refuse(name + ": children [" + std::to_string(node.first_child) + ", +" +
             std::to_string(node.child_count) + ") must come after it and inside the " +
             std::to_string(N) + " nodes");
    }
    level_count = std::max<uint64_t>(level_count, uint64_t(node.level_begin) + count);
  }
  if (level_count > 0xFFFFFFFFu) refuse("level count overflows 32 bits");
  return static_cast<uint32_t>(level_count);
}

// Does the impostor carry a depth channel (BakedPlane::depth on every plane of every node, one
// image per level)? Refuses a partial one.
bool check_depth(const BakedImpostor& imp) {
  bool any = false, all = true;
  for (const BakedNode& node : imp.nodes) {
    for (const BakedPlane& plane : node.planes) {
      const bool has = !plane.depth.empty();
      any = any || has;
      all = all && has;
      if (has && plane.depth.size() != plane.levels.size()) {
        refuse("a plane's depth channel has " + std::to_string(plane.depth.size()) +
               " levels, its coverage " + std::to_string(plane.levels.size()));
      }
      for (size_t k = 0; has && k < plane.depth.size(); ++k) {
        const CoverageImage &d = plane.depth[k], &c = plane.levels[k].image;
        if (node.level_begin + k < PCSO_DEPTH_LEVEL_BEGIN) continue;  // not written
        if (d.width != c.width || d.height != c.height || d.texels.size() != c.texels.size()) {
          refuse("a depth level's grid differs from its coverage's");
        }
      }
    }
  }
  if (any && !all) refuse("some planes have a depth channel and others not");
  return any;
}

// The depth channel's scale of a plane of a node: half the node box's extent along the normal,
// so that depths from the node's centre lie in [-h, h]; rounded to the float the file holds.
float depth_range(const BakedNode& node, const PlaneFrame& frame) {
  const Vec3 e = node.bbox_max - node.bbox_min;
  const Vec3 n = frame.normal;
  return static_cast<float>(0.5 *
                            (std::fabs(n.x) * e.x + std::fabs(n.y) * e.y + std::fabs(n.z) * e.z));
}

// The texels of a depth payload (SPEC.md, "Depth"): coverage c and mean depth z (0 where
// nothing is covered) to c (1 + z / h) / 2, in [0, c].
std::vector<float> depth_texels(const CoverageImage& coverage, const CoverageImage& depth,
                                float h) {
  std::vector<float> out(coverage.texels.size());
  for (size_t i = 0; i < out.size(); ++i) {
    const double c = std::clamp(static_cast<double>(coverage.texels[i]), 0.0, 1.0);
    const double z =
        h > 0.0f ? std::clamp(depth.texels[i] / static_cast<double>(h), -1.0, 1.0) : 0.0;
    out[i] = static_cast<float>(c * 0.5 * (1.0 + z));
  }
  return out;
}

// What format 1.0 cannot hold.
void check_fits_version_1(const BakedImpostor& imp) {
  if (imp.nodes.size() != 1) {
    refuse("format 1.0 holds one node, this impostor has " + std::to_string(imp.nodes.size()) +
           " (write format 2.0)");
  }
  if (imp.nodes[0].level_begin != 0) refuse("format 1.0 needs every level from level 0");
  for (const BakedPlane& plane : imp.nodes[0].planes) {
    for (uint32_t e : plane.encodings) {
      if (e < PCSO_ENCODING_UNORM8 || e > PCSO_ENCODING_FLOAT) {
        refuse(std::string("encoding ") + encoding_name(e) + " (" + std::to_string(e) +
               ") is not in format 1.0 (unorm8, unorm16, half and float are; write format 2.0)");
      }
    }
  }
}

void fill_level_record(const PyramidLevel& lv, uint32_t plane, uint32_t level, uint32_t encoding,
                       pcso_level_record& lr) {
  lr.plane = plane;
  lr.level = level;
  lr.width = lv.image.width;
  lr.height = lv.image.height;
  lr.encoding = encoding;
  lr.origin_u = static_cast<float>(lv.image.origin_u);
  lr.origin_v = static_cast<float>(lv.image.origin_v);
  lr.texel_size = static_cast<float>(lv.image.texel_size);
  lr.blur_radius = static_cast<float>(lv.blur_radius);
  lr.sigma = static_cast<float>(lv.sigma);
}

void fill_node_record(const BakedNode& node, uint64_t first_level_record, pcso_node_record& nr) {
  put_vec(nr.bbox_min, node.bbox_min);
  put_vec(nr.bbox_max, node.bbox_max);
  put_vec(nr.center, node.center);
  nr.cutover_radius = static_cast<float>(node.cutover_radius);
  nr.first_child = node.child_count != 0 ? node.first_child : 0;
  nr.child_count = node.child_count;
  nr.level_begin = node.level_begin;
  nr.level_end = node.level_begin + static_cast<uint32_t>(node.planes[0].levels.size());
  nr.first_level_record = first_level_record;
  nr.triangle_count = node.triangle_count;
}

// Copies `count` records of `size` bytes each (their structs' size) to `at`.
template <class Record>
void put_records(std::vector<uint8_t>& file, uint64_t at, const std::vector<Record>& records) {
  if (!records.empty())
    std::memcpy(file.data() + at, records.data(), records.size() * sizeof(Record));
}

}  // namespace

void drop_depth(BakedImpostor& impostor) {
  for (BakedNode& node : impostor.nodes) {
    for (BakedPlane& plane : node.planes) {
      plane.depth.clear();
      plane.depth_payloads.clear();
      plane.depth_as_texels = false;
      plane.depth_range = 0;
    }
  }
}

std::vector<uint8_t> serialize_pcso(const BakedImpostor& imp, uint32_t format_major) {
  if (format_major != 1 && format_major != 2) {
    refuse("format " + std::to_string(format_major) + " is not one this baker writes (1 or 2)");
  }
  const uint32_t level_count = check_nodes(imp);
  if (format_major == 1) check_fits_version_1(imp);
  const bool v2 = format_major == 2;
  // 1.0 holds no depth: a depth channel is written in 2.2 only (and dropped for format 1).
  const bool depth = check_depth(imp) && v2;
  const BakedNode& root = imp.nodes[0];
  const uint32_t node_count = static_cast<uint32_t>(imp.nodes.size());
  const uint32_t plane_count = static_cast<uint32_t>(root.planes.size());
  uint64_t level_record_count = 0;
  for (const BakedNode& node : imp.nodes) {
    level_record_count += uint64_t(plane_count) * node.planes[0].levels.size();
  }
  // 2.x files are written as 2.1: packed level records, payloads on multiples of 8.
  const uint64_t level_record_size = v2 ? sizeof(pcso_level_record2_1) : sizeof(pcso_level_record);
  const uint64_t alignment = v2 ? PCSO_ALIGNMENT_2_1 : PCSO_ALIGNMENT;

  pcso_file_header header{};
  std::memcpy(header.magic, PCSO_MAGIC, PCSO_MAGIC_SIZE);
  header.version_major = static_cast<uint16_t>(format_major);
  header.version_minor = !v2     ? PCSO_VERSION_1_MINOR
                         : depth ? PCSO_VERSION_2_MINOR
                                 : PCSO_VERSION_2_MINOR_NO_DEPTH;
  header.header_size = sizeof(pcso_file_header);
  header.plane_count = plane_count;
  header.level_count = level_count;
  header.plane_record_size = sizeof(pcso_plane_record);
  header.level_record_size = static_cast<uint32_t>(level_record_size);
  header.bake_info_size = sizeof(pcso_bake_info);
  header.planes_offset = sizeof(pcso_file_header);
  header.levels_offset = header.planes_offset + uint64_t(plane_count) * sizeof(pcso_plane_record);
  header.bake_info_offset = header.levels_offset + level_record_count * level_record_size;
  header.records_size = header.bake_info_offset + sizeof(pcso_bake_info);
  if (v2) {
    header.node_count = node_count;
    header.node_record_size = sizeof(pcso_node_record);
    header.node_plane_record_size = sizeof(pcso_node_plane_record);
    header.level_record_count = level_record_count;
    header.nodes_offset = header.records_size;
    header.node_planes_offset =
        header.nodes_offset + uint64_t(node_count) * sizeof(pcso_node_record);
    header.records_size = header.node_planes_offset +
                          uint64_t(node_count) * plane_count * sizeof(pcso_node_plane_record);
  }
  if (depth) {
    header.flags = PCSO_FLAG_DEPTH;
    header.depth_record_size = sizeof(pcso_depth_record);
    header.depth_level_begin = std::min<uint32_t>(PCSO_DEPTH_LEVEL_BEGIN, level_count);
    static_assert(PCSO_DEPTH_LEVEL_BEGIN >= 1, "depth from a blurred level");
    header.depth_records_offset = header.records_size;
    header.records_size += level_record_count * sizeof(pcso_depth_record);
  }
  header.payload_offset = align_up(header.records_size, alignment);
  put_vec(header.bbox_min, root.bbox_min);
  put_vec(header.bbox_max, root.bbox_max);
  put_vec(header.center, root.center);
  header.kernel_rule = PCSO_KERNEL_GAUSS_POW2;
  header.sigma_scale = static_cast<float>(imp.sigma_scale);
  header.covering_similarity = static_cast<float>(imp.covering_similarity);

  std::vector<pcso_plane_record> planes(plane_count);
  for (uint32_t p = 0; p < plane_count; ++p) {
    const BakedPlane& bp = root.planes[p];
    put_vec(planes[p].normal, bp.frame.normal);
    put_vec(planes[p].axis_u, bp.frame.axis_u);
    put_vec(planes[p].axis_v, bp.frame.axis_v);
    planes[p].covered_area = static_cast<float>(bp.covered_area);
  }
  std::vector<pcso_level_record> levels(level_record_count);  // 1.0 fields; node by position
  std::vector<pcso_node_record> nodes(node_count);
  std::vector<pcso_node_plane_record> node_planes(size_t(node_count) * plane_count);
  std::vector<pcso_depth_record> depth_records(depth ? level_record_count : 0);
  std::vector<uint8_t> payload;  // everything from payload_offset on
  uint64_t record = 0;
  for (uint32_t n = 0; n < node_count; ++n) {
    const BakedNode& node = imp.nodes[n];
    fill_node_record(node, record, nodes[n]);
    for (uint32_t p = 0; p < plane_count; ++p) {
      const BakedPlane& bp = node.planes[p];
      pcso_node_plane_record& np = node_planes[size_t(n) * plane_count + p];
      np.covered_area = static_cast<float>(bp.covered_area);
      if (depth) np.depth_range = bp.depth_as_texels ? bp.depth_range : depth_range(node, bp.frame);
      // Appends one payload on the alignment; its offset, size and checksum.
      // `given`: the level's entry of BakedPlane::payloads or depth_payloads, if any.
      auto put_payload = [&](const std::vector<float>& texels, const CoverageImage& grid,
                             uint32_t encoding, const std::vector<std::vector<uint8_t>>& given,
                             uint32_t k, uint64_t& offset, uint64_t& size, uint64_t& checksum) {
        payload.resize(align_up(payload.size(), alignment), 0);
        const size_t start = payload.size();
        if (k < given.size() && !given[k].empty()) {
          payload.insert(payload.end(), given[k].begin(), given[k].end());
        } else {
          encode_level(texels, grid.width, grid.height, encoding, &payload);
        }
        offset = header.payload_offset + start;
        size = payload.size() - start;
        checksum = imp_checksum64(payload.data() + start, size, 0);
      };
      for (uint32_t k = 0; k < bp.levels.size(); ++k, ++record) {
        pcso_level_record& lr = levels[record];
        fill_level_record(bp.levels[k], p, node.level_begin + k, bp.encodings[k], lr);
        const CoverageImage& image = bp.levels[k].image;
        put_payload(image.texels, image, lr.encoding, bp.payloads, k, lr.payload_offset,
                    lr.payload_size, lr.payload_checksum);
        if (depth && node.level_begin + k >= header.depth_level_begin) {
          pcso_depth_record& d = depth_records[record];
          put_payload(bp.depth_as_texels ? bp.depth[k].texels
                                         : depth_texels(image, bp.depth[k], np.depth_range),
                      image, lr.encoding, bp.depth_payloads, k, d.payload_offset, d.payload_size,
                      d.payload_checksum);
        }
      }
    }
  }
  payload.resize(align_up(payload.size(), alignment), 0);
  header.file_size = header.payload_offset + payload.size();

  std::vector<uint8_t> file(header.file_size, 0);
  put_records(file, header.planes_offset, planes);
  for (uint64_t i = 0; i < level_record_count; ++i) {
    uint8_t* at = file.data() + header.levels_offset + i * level_record_size;
    if (v2) {
      const pcso_level_record2_1 packed = pcso_level_record_pack(&levels[i]);
      std::memcpy(at, &packed, sizeof packed);
    } else {
      std::memcpy(at, &levels[i], sizeof(pcso_level_record));
    }
  }
  if (v2) {
    put_records(file, header.nodes_offset, nodes);
    put_records(file, header.node_planes_offset, node_planes);
  }
  if (depth) put_records(file, header.depth_records_offset, depth_records);
  std::memcpy(file.data() + header.bake_info_offset, &imp.bake_info, sizeof(pcso_bake_info));
  std::memcpy(file.data() + header.payload_offset, payload.data(), payload.size());
  header.records_checksum = 0;
  std::memcpy(file.data(), &header, sizeof header);
  const uint64_t checksum = imp_checksum64(file.data(), header.records_size, 0);
  std::memcpy(file.data() + offsetof(pcso_file_header, records_checksum), &checksum, 8);
  return file;
}

}  // namespace pcso
