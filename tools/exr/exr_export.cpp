// .pcso -> multi-part EXR: one scanline part per plane and level (and per depth channel), typed
// `pcso/...` attributes (exr_schema.h), written in memory and then atomically to disk.
#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfIntAttribute.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfVecAttribute.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <exception>

#include "atomic_file.h"
#include "exr_layers.h"
#include "exr_schema.h"
#include "impostor/impostor.hpp"
#include "pcso_format.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

namespace s = exr_schema;

// An Imf::OStream into a byte vector, so the file reaches the disk through write_file_atomic.
class MemoryOStream : public Imf::OStream {
 public:
  explicit MemoryOStream(const std::string& name) : Imf::OStream(name.c_str()) {}

  void write(const char c[], int n) override {
    const size_t count = static_cast<size_t>(n);
    if (position_ + count > bytes_.size()) bytes_.resize(position_ + count);
    std::memcpy(bytes_.data() + position_, c, count);
    position_ += count;
  }
  uint64_t tellp() override { return position_; }
  void seekp(uint64_t pos) override { position_ = static_cast<size_t>(pos); }

  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
  size_t position_ = 0;
};

Imath::V3f v3f(const float v[3]) {
  return Imath::V3f(v[0], v[1], v[2]);
}

std::string hex64(uint64_t value) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016" PRIx64, value);
  return buffer;
}

// A bc4 payload's bytes as pcso/bc4Payload: two lower-case hex digits a byte.
void add_bc4_payload(Imf::Header& h, uint32_t encoding, const void* payload, uint64_t size) {
  if (encoding != PCSO_ENCODING_BC4) return;
  static const char kDigits[] = "0123456789abcdef";
  const auto* bytes = static_cast<const uint8_t*>(payload);
  std::string text(2 * size, '0');
  for (uint64_t i = 0; i < size; ++i) {
    text[2 * i] = kDigits[bytes[i] >> 4];
    text[2 * i + 1] = kDigits[bytes[i] & 15];
  }
  h.insert(s::kBc4Payload, Imf::StringAttribute(text));
}

Imf::Compression to_imf(ExrCompression c) {
  switch (c) {
    case ExrCompression::kNone: return Imf::NO_COMPRESSION;
    case ExrCompression::kPiz: return Imf::PIZ_COMPRESSION;
    case ExrCompression::kZip: break;
  }
  return Imf::ZIP_COMPRESSION;
}

// HALF resolves every unorm8 step (re-quantizing gives back the same byte; BC4 decodes to
// the same 8-bit steps) and holds half levels bit for bit; unorm16 and float levels need FLOAT.
Imf::PixelType channel_type(uint32_t encoding, bool all_float) {
  if (all_float) return Imf::FLOAT;
  return encoding == PCSO_ENCODING_UNORM8 || encoding == PCSO_ENCODING_BC4 ||
                 encoding == PCSO_ENCODING_HALF
             ? Imf::HALF
             : Imf::FLOAT;
}

void add_file_attributes(Imf::Header& h, const imp_asset_info& info) {
  h.insert(s::kFormatVersion,
           Imf::V2iAttribute(Imath::V2i(int(info.version_major), int(info.version_minor))));
  h.insert(s::kPlaneCount, Imf::IntAttribute(int(info.plane_count)));
  h.insert(s::kLevelCount, Imf::IntAttribute(int(info.level_count)));
  h.insert(s::kBboxMin, Imf::V3fAttribute(v3f(info.bbox_min)));
  h.insert(s::kBboxMax, Imf::V3fAttribute(v3f(info.bbox_max)));
  h.insert(s::kCenter, Imf::V3fAttribute(v3f(info.center)));
  h.insert(s::kKernelRule, Imf::StringAttribute(info.kernel_rule == IMP_KERNEL_GAUSS_POW2
                                                    ? s::kKernelGaussPow2
                                                    : std::to_string(info.kernel_rule)));
  h.insert(s::kSigmaScale, Imf::FloatAttribute(info.sigma_scale));
  h.insert(s::kCoveringSimilarity, Imf::FloatAttribute(info.covering_similarity));
  h.insert(s::kSourceName, Imf::StringAttribute(info.source_name));
  h.insert(s::kSourceHash, Imf::StringAttribute(hex64(info.source_hash)));
  h.insert(s::kTriangleCount, Imf::StringAttribute(std::to_string(info.triangle_count)));
  h.insert(s::kDegenerateCount, Imf::StringAttribute(std::to_string(info.degenerate_count)));
  h.insert(s::kSkippedPrimitives, Imf::IntAttribute(int(info.skipped_primitives)));
  h.insert(s::kSettingPlanes, Imf::IntAttribute(int(info.setting_planes)));
  h.insert(s::kSettingResolution, Imf::IntAttribute(int(info.setting_resolution)));
  h.insert(s::kSettingLevels, Imf::IntAttribute(int(info.setting_levels)));
  h.insert(s::kSettingEncoding, Imf::StringAttribute(encoding_name(info.setting_encoding)));
  h.insert(s::kSettingSupersample, Imf::IntAttribute(int(info.setting_supersample)));
  h.insert(s::kToolVersion, Imf::StringAttribute(info.tool_version));
}

void add_level_attributes(Imf::Header& h, const imp_plane_info& plane,
                          const imp_level_info& level) {
  h.insert(s::kPlane, Imf::IntAttribute(int(level.plane)));
  h.insert(s::kLevel, Imf::IntAttribute(int(level.level)));
  h.insert(s::kNormal, Imf::V3fAttribute(v3f(plane.normal)));
  h.insert(s::kAxisU, Imf::V3fAttribute(v3f(plane.axis_u)));
  h.insert(s::kAxisV, Imf::V3fAttribute(v3f(plane.axis_v)));
  h.insert(s::kCoveredArea, Imf::FloatAttribute(plane.covered_area));
  h.insert(s::kOrigin, Imf::V2fAttribute(Imath::V2f(level.origin_u, level.origin_v)));
  h.insert(s::kTexelSize, Imf::FloatAttribute(level.texel_size));
  h.insert(s::kBlurRadius, Imf::FloatAttribute(level.blur_radius));
  h.insert(s::kSigma, Imf::FloatAttribute(level.sigma));
  h.insert(s::kEncoding, Imf::StringAttribute(encoding_name(level.encoding)));
  h.insert(s::kPayloadChecksum, Imf::StringAttribute(hex64(level.payload_checksum)));
}

// What a 2.0 node record says, on every part of the node.
void add_node_attributes(Imf::Header& h, uint32_t n, const imp_node_info& node) {
  h.insert(s::kNode, Imf::IntAttribute(int(n)));
  h.insert(s::kNodeBboxMin, Imf::V3fAttribute(v3f(node.bbox_min)));
  h.insert(s::kNodeBboxMax, Imf::V3fAttribute(v3f(node.bbox_max)));
  h.insert(s::kNodeCenter, Imf::V3fAttribute(v3f(node.center)));
  h.insert(s::kNodeFirstChild, Imf::IntAttribute(int(node.first_child)));
  h.insert(s::kNodeChildCount, Imf::IntAttribute(int(node.child_count)));
  h.insert(s::kNodeLevelBegin, Imf::IntAttribute(int(node.level_begin)));
  h.insert(s::kNodeLevelEnd, Imf::IntAttribute(int(node.level_end)));
  h.insert(s::kNodeCutoverRadius, Imf::FloatAttribute(node.cutover_radius));
  h.insert(s::kNodeTriangleCount, Imf::StringAttribute(std::to_string(node.triangle_count)));
}

void check(imp_result r, const std::string& what) {
  if (r != IMP_OK) throw ExrError(what + ": " + imp_result_string(r));
}

// One part to write: a level of a plane of a node, its coverage or (`depth`) its depth channel.
struct PartSpec {
  uint32_t node, plane, level;
  bool depth;
};

// Every part, in file order: node-major, then plane-major, then level (the order of the
// .pcso's level records), each level's depth part (if it has one) right after its coverage.
std::vector<PartSpec> list_parts(const imp_asset* asset, const imp_asset_info& info,
                                 std::vector<imp_node_info>& nodes) {
  std::vector<PartSpec> parts;
  nodes.assign(imp_asset_node_count(asset), imp_node_info{});
  for (uint32_t n = 0; n < nodes.size(); ++n) {
    nodes[n].struct_size = sizeof(imp_node_info);
    check(imp_asset_get_node(asset, n, &nodes[n]), "imp_asset_get_node");
    for (uint32_t p = 0; p < info.plane_count; ++p) {
      for (uint32_t l = nodes[n].level_begin; l < nodes[n].level_end; ++l) {
        parts.push_back({n, p, l, false});
        imp_depth_info depth;
        if (imp_node_get_depth(asset, n, p, l, &depth) == IMP_OK) parts.push_back({n, p, l, true});
      }
    }
  }
  return parts;
}

// The first level with a depth channel, as the file header's depth_level_begin: the lowest
// level of any depth part (the writer gives every level from there up one), else level_count.
uint32_t depth_level_begin(const std::vector<PartSpec>& parts, uint32_t level_count) {
  uint32_t begin = level_count;
  for (const PartSpec& part : parts) {
    if (part.depth) begin = std::min(begin, part.level);
  }
  return begin;
}

// A part's pixels: channel Y, and Z for a depth part.
struct PartPixels {
  std::vector<float> y, z;
};

// Row by row, the decoded texels of a level (`depth`: of its depth channel).
std::vector<float> decode_level(const imp_asset* asset, const PartSpec& part,
                                const imp_level_info& level, const std::string& exr_path) {
  std::vector<float> texels(size_t(level.width) * level.height);
  for (uint32_t y = 0; y < level.height; ++y) {
    float* row = texels.data() + size_t(y) * level.width;
    if (part.depth) {
      check(imp_node_depth_decode_row(asset, part.node, part.plane, part.level, y, row),
            exr_path + ": imp_node_depth_decode_row");
    } else {
      check(imp_node_level_decode_row(asset, part.node, part.plane, part.level, y, row),
            exr_path + ": imp_node_level_decode_row");
    }
  }
  return texels;
}

// Writes `values` of channel `name` (HALF or FLOAT in `header`) into `frame`; HALF channels
// get a half copy in `halves` (OpenEXR converts pixel types when reading, not when writing).
void insert_slice(const Imf::Header& header, const char* name, std::vector<float>& values,
                  size_t width, std::vector<Imath::half>& halves, Imf::FrameBuffer& frame) {
  if (header.channels().findChannel(name)->type == Imf::HALF) {
    halves.assign(values.begin(), values.end());  // rounded to nearest even
    frame.insert(name, Imf::Slice(Imf::HALF, reinterpret_cast<char*>(halves.data()),
                                  sizeof(Imath::half), sizeof(Imath::half) * width));
  } else {
    frame.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data()), sizeof(float),
                                  sizeof(float) * width));
  }
}

}  // namespace

bool exr_compression_from_name(const std::string& name, ExrCompression* out) {
  if (name == "zip")
    *out = ExrCompression::kZip;
  else if (name == "piz")
    *out = ExrCompression::kPiz;
  else if (name == "none")
    *out = ExrCompression::kNone;
  else
    return false;
  return true;
}

std::string exr_part_name(uint32_t plane, uint32_t level) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "plane%02u.level%u", plane, level);
  return buffer;
}

std::string exr_part_name(uint32_t node, uint32_t plane, uint32_t level) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "node%03u.plane%02u.level%u", node, plane, level);
  return buffer;
}

std::string exr_depth_part_name(const std::string& coverage_part) {
  return coverage_part + s::kDepthSuffix;
}

ExrExportReport export_exr(const imp_asset* asset, const std::string& exr_path,
                           const ExrExportOptions& options) {
  imp_asset_info info;
  check(imp_asset_get_info(asset, &info), exr_path + ": imp_asset_get_info");
  std::vector<imp_node_info> nodes;
  const std::vector<PartSpec> parts = list_parts(asset, info, nodes);
  const uint32_t part_count = static_cast<uint32_t>(parts.size());
  const bool v2 = info.version_major >= 2;
  // The display window is shared by every part of a multi-part file: the smallest box that
  // holds every level.
  Imath::Box2i display(Imath::V2i(0, 0), Imath::V2i(0, 0));
  for (const PartSpec& part : parts) {
    imp_level_info level;
    check(imp_node_get_level(asset, part.node, part.plane, part.level, &level),
          exr_path + ": imp_node_get_level");
    display.extendBy(Imath::V2i(int(level.width) - 1, int(level.height) - 1));
  }

  std::vector<Imf::Header> headers;
  std::vector<PartPixels> pixels;
  headers.reserve(part_count);
  pixels.reserve(part_count);
  for (const PartSpec& part : parts) {
    const uint32_t n = part.node, p = part.plane, l = part.level;
    imp_plane_info plane;
    check(imp_node_get_plane(asset, n, p, &plane), exr_path + ": imp_node_get_plane");
    imp_level_info level;
    check(imp_node_get_level(asset, n, p, l, &level), exr_path + ": imp_node_get_level");
    const int w = static_cast<int>(level.width), h = static_cast<int>(level.height);
    // The data window is the level's grid: pixel (x, y) is texel (x, y).
    Imf::Header header(display, Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(w - 1, h - 1)), 1.0f,
                       Imath::V2f(0, 0), 1.0f, Imf::INCREASING_Y, to_imf(options.compression));
    const std::string name = v2 ? exr_part_name(n, p, l) : exr_part_name(p, l);
    header.setType(Imf::SCANLINEIMAGE);
    header.channels().insert(s::kChannel,
                             Imf::Channel(channel_type(level.encoding, options.all_float)));
    PartPixels texels;
    texels.y = decode_level(asset, part, level, exr_path);
    if (part.depth) {
      // The depth part: which level it belongs to, the scale of its texels, its payload.
      imp_depth_info depth;
      check(imp_node_get_depth(asset, n, p, l, &depth), exr_path + ": imp_node_get_depth");
      header.setName(exr_depth_part_name(name));
      header.channels().insert(s::kDepthChannel, Imf::Channel(Imf::FLOAT));
      header.insert(s::kNode, Imf::IntAttribute(int(n)));
      header.insert(s::kPlane, Imf::IntAttribute(int(p)));
      header.insert(s::kLevel, Imf::IntAttribute(int(l)));
      header.insert(s::kDepthRange, Imf::FloatAttribute(depth.depth_range));
      header.insert(s::kPayloadChecksum, Imf::StringAttribute(hex64(depth.payload_checksum)));
      add_bc4_payload(header, level.encoding, depth.payload, depth.payload_size);
      // The coverage part, just before, holds the level's coverage decoded.
      const std::vector<float>& coverage = pixels.back().y;
      texels.z.resize(texels.y.size());
      for (size_t i = 0; i < texels.z.size(); ++i) {
        texels.z[i] = exr_texel_depth(texels.y[i], coverage[i], depth.depth_range);
      }
    } else {
      header.setName(name);
      add_level_attributes(header, plane, level);
      add_bc4_payload(header, level.encoding, level.payload, level.payload_size);
      if (v2) add_node_attributes(header, n, nodes[n]);
    }
    if (headers.empty()) {
      add_file_attributes(header, info);
      if (v2) header.insert(s::kNodeCount, Imf::IntAttribute(int(nodes.size())));
      // Format 2.2 is written with depth only; its levels may all lie below the first with it.
      const uint32_t begin = depth_level_begin(parts, info.level_count);
      if (begin < info.level_count || (v2 && info.version_minor >= 2)) {
        header.insert(s::kDepthLevelBegin, Imf::IntAttribute(int(begin)));
      }
    }
    headers.push_back(header);
    pixels.push_back(std::move(texels));
  }

  MemoryOStream stream(exr_path);
  try {
    Imf::MultiPartOutputFile file(stream, headers.data(), static_cast<int>(headers.size()));
    for (uint32_t i = 0; i < part_count; ++i) {
      Imf::OutputPart part(file, static_cast<int>(i));
      const Imath::Box2i window = headers[i].dataWindow();
      const size_t width = size_t(window.max.x) + 1;
      std::vector<Imath::half> halves;
      Imf::FrameBuffer frame;
      insert_slice(headers[i], s::kChannel, pixels[i].y, width, halves, frame);
      if (!pixels[i].z.empty()) {
        std::vector<Imath::half> unused;  // Z is FLOAT
        insert_slice(headers[i], s::kDepthChannel, pixels[i].z, width, unused, frame);
      }
      part.setFrameBuffer(frame);
      part.writePixels(window.max.y + 1);
    }
  } catch (const std::exception& e) {
    throw ExrError(exr_path + ": cannot write the EXR: " + e.what());
  }
  try {
    write_file_atomic(exr_path, stream.bytes());
  } catch (const std::exception& e) {
    throw ExrError(e.what());
  }
  ExrExportReport report;
  report.parts = part_count;
  report.bytes = stream.bytes().size();
  return report;
}

ExrExportReport export_exr_file(const std::string& pcso_path, const std::string& exr_path,
                                const ExrExportOptions& options) {
  imp_open_options open = imp_open_options_default();
  open.flags |= IMP_OPEN_VERIFY_PAYLOADS;  // never export a damaged payload
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_file(pcso_path, open);
  } catch (const impostor::Error& e) {
    throw ExrError(e.what());
  }
  return export_exr(asset.get(), exr_path, options);
}

}  // namespace pcso
