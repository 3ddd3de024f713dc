// Multi-part EXR -> .pcso: every part and attribute checked (names, types, sizes against the
// kernel rule, texel values), then the one writer, serialize_pcso, and libimpostor's own
// validation of the result. Every OpenEXR exception becomes an ExrError naming the file.
#include <IexBaseExc.h>
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputPart.h>
#include <ImfIntAttribute.h>
#include <ImfMultiPartInputFile.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfVecAttribute.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "exr_layers.h"
#include "exr_schema.h"
#include "impostor/impostor.hpp"
#include "pcso_format.h"
#include "pcso_writer.h"
#include "pyramid.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

namespace s = exr_schema;

// What a file may declare before anything is allocated for it; libimpostor's defaults.
constexpr int kMaxPlanes = 1024;
constexpr int kMaxLevels = 32;
constexpr int kMaxNodes = 65536;
constexpr int kMaxDimension = 65536;
constexpr uint64_t kMaxTotalTexels = uint64_t(1) << 30;
constexpr uint64_t kMaxFileSize = uint64_t(1) << 33;  // 2^30 float texels and headers
// Texels declared per byte of file. Lossless EXR compression packs at most ~520 half texels
// into a byte (ZIP: deflate's 1032:1 on 2-byte texels; PIZ and RLE pack fewer), so a file
// declaring more is a decompression bomb, refused before its texels are allocated.
constexpr uint64_t kMaxTexelsPerFileByte = 1024;

// The file's bytes as an Imf::IStream: one read of the file, and a read past the end fails
// at once (as OpenEXR's own streams do, with Iex::InputExc).
class MemoryIStream : public Imf::IStream {
 public:
  MemoryIStream(const std::string& name, const std::vector<uint8_t>& bytes)
      : Imf::IStream(name.c_str()), bytes_(bytes) {}

  bool read(char c[], int n) override {
    if (n < 0 || position_ > bytes_.size() || size_t(n) > bytes_.size() - position_) {
      throw Iex::InputExc("Early end of file: " + std::to_string(n) + " bytes requested at " +
                          std::to_string(position_) + " of " + std::to_string(bytes_.size()));
    }
    std::memcpy(c, bytes_.data() + position_, size_t(n));
    position_ += size_t(n);
    return position_ < bytes_.size();
  }
  uint64_t tellg() override { return position_; }
  void seekg(uint64_t pos) override { position_ = static_cast<size_t>(pos); }

 private:
  const std::vector<uint8_t>& bytes_;
  size_t position_ = 0;
};

// The bytes OpenEXR 3.1 reads for a value of each fixed-size attribute type, whatever size
// the file declares for it.
const std::map<std::string, uint32_t>& fixed_value_sizes() {
  static const std::map<std::string, uint32_t> sizes = {
      {"box2i", 16},      {"box2f", 16},    {"chromaticities", 32},
      {"compression", 1}, {"double", 8},    {"deepImageState", 1},
      {"envmap", 1},      {"float", 4},     {"int", 4},
      {"keycode", 28},    {"lineOrder", 1}, {"m33f", 36},
      {"m33d", 72},       {"m44f", 64},     {"m44d", 128},
      {"rational", 8},    {"tiledesc", 9},  {"timecode", 8},
      {"v2i", 8},         {"v2f", 8},       {"v2d", 16},
      {"v3i", 12},        {"v3f", 12},      {"v3d", 24}};
  return sizes;
}

// Walks the header attributes (name, type, int32 size, value) of every part the way OpenEXR
// 3.1 will read them, and refuses what would make its reader allocate more than the file
// holds, before OpenEXR sees the file. OpenEXR allocates an attribute's declared size up
// front, and it reads a known type by its own rule, not by the declared size (a v3f is 12
// bytes, a chlist runs to its terminator): a value whose declared size disagrees with its
// type would make OpenEXR read the rest of the header out of step with this walk, and one
// flipped byte could then cost gigabytes and seconds. So every size must lie inside the file
// and agree with its type, names must fit the file's name length, and the chunk offset tables
// that the parts' chunkCount attributes announce must fit in the file as well.
void check_headers(const std::string& path, const std::vector<uint8_t>& b) {
  auto fail = [&](const std::string& what) {
    throw ExrError(path + ": not a valid OpenEXR file: " + what);
  };
  static const uint8_t kMagic[4] = {0x76, 0x2f, 0x31, 0x01};
  if (b.size() < 8 || std::memcmp(b.data(), kMagic, 4) != 0) fail("no OpenEXR magic number");
  const bool multipart = (b[5] & 0x10) != 0;              // version flag 0x1000
  const size_t max_name = (b[5] & 0x04) != 0 ? 255 : 31;  // long names: flag 0x400
  size_t pos = 8;
  auto c_string = [&](const std::string& what, size_t end) {
    const size_t start = pos;
    while (pos < end && b[pos] != 0 && pos - start < max_name) ++pos;
    if (pos >= end || b[pos] != 0) {
      fail(what + " at byte " + std::to_string(start) +
           " is not a NUL-terminated name of at most " + std::to_string(max_name) + " characters");
    }
    return std::string(reinterpret_cast<const char*>(b.data() + start), pos++ - start);
  };
  auto i32 = [&](size_t at) {
    int32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
  };
  uint64_t offset_table_bytes = 0;
  for (int part = 0;; ++part) {
    if (pos >= b.size()) fail("the headers end past the end of the file");
    if (b[pos] == 0) {  // an empty header ends a multi-part list
      if (part == 0) fail("part 0 has an empty header");
      break;
    }
    while (true) {
      if (pos >= b.size()) fail("part " + std::to_string(part) + "'s header is not terminated");
      if (b[pos] == 0) {
        ++pos;
        break;
      }
      const std::string name = c_string("an attribute name", b.size());
      const std::string type = c_string("the type of attribute " + name, b.size());
      if (pos + 4 > b.size()) fail("attribute " + name + " has no size");
      const int32_t size = i32(pos);
      pos += 4;
      const std::string what = "attribute " + name + " of part " + std::to_string(part);
      if (size < 0 || uint64_t(size) > b.size() - pos) {
        fail(what + " declares " + std::to_string(size) + " bytes, past the end of the file (" +
             std::to_string(b.size()) + " bytes)");
      }
      const size_t value = pos, end = pos + size_t(size);
      auto wrong_size = [&](const std::string& why) {
        fail(what + " (" + type + ") declares " + std::to_string(size) + " bytes, " + why);
      };
      const auto fixed = fixed_value_sizes().find(type);
      if (fixed != fixed_value_sizes().end() && uint32_t(size) != fixed->second) {
        wrong_size("but a " + type + " has " + std::to_string(fixed->second));
      } else if (type == "chlist") {  // {name, int type, 4 bytes, 2 x int sampling}..., NUL
        while (true) {
          if (pos >= end) wrong_size("but its channel list runs past them");
          if (b[pos] == 0) break;
          c_string("a channel name in " + what, end);
          if (end - pos < 16) wrong_size("but its channel list runs past them");
          pos += 16;
        }
        if (pos + 1 != end) wrong_size("but its channel list ends at byte " + std::to_string(pos));
      } else if (type == "preview") {  // int width, int height, RGBA8 pixels
        const uint64_t w = size >= 8 ? uint32_t(i32(value)) : 0;
        const uint64_t h = size >= 8 ? uint32_t(i32(value + 4)) : 0;
        if (size < 8 || i32(value) < 0 || i32(value + 4) < 0 || 8 + 4 * w * h != uint64_t(size)) {
          wrong_size("which does not match its preview's width and height");
        }
      } else if (type == "stringvector") {  // {int length, chars}...
        while (pos < end) {
          const int32_t length = end - pos >= 4 ? i32(pos) : -1;
          if (length < 0 || uint64_t(length) > end - pos - 4) {
            wrong_size("but the string at byte " + std::to_string(pos) + " runs past them");
          }
          pos += 4 + size_t(length);
        }
      } else if (type == "floatvector" && size % 4 != 0) {
        wrong_size("which is not a whole number of floats");
      } else if (type == "idmanifest" && size < 8) {
        wrong_size("but an idmanifest has at least 8");
      } else if (name == "chunkCount" && type == "int") {
        // A part's chunk offset table: one 8-byte offset per chunk, all of them in the file.
        const int32_t chunks = i32(value);
        if (chunks < 0) fail(what + " is negative (" + std::to_string(chunks) + ")");
        offset_table_bytes += 8 * uint64_t(chunks);
        if (offset_table_bytes > b.size()) {
          fail("the parts' chunkCount attributes announce " + std::to_string(offset_table_bytes) +
               " bytes of chunk offsets, more than the file's " + std::to_string(b.size()) +
               " bytes");
        }
      }
      pos = end;
    }
    if (!multipart) break;
  }
}

// Reads one part's attributes, naming the file and the part in every error.
class PartReader {
 public:
  PartReader(const std::string& file, const std::string& part, const Imf::Header& header)
      : file_(file), part_(part), header_(header) {}

  [[noreturn]] void fail(const std::string& message) const {
    throw ExrError(file_ + ": part " + part_ + ": " + message);
  }

  bool has(const char* name) const { return header_.find(name) != header_.end(); }

  // The value of attribute `name`, which must exist with type T.
  template <class T>
  const T& get(const char* name) const {
    const Imf::Header::ConstIterator it = header_.find(name);
    if (it == header_.end()) fail(std::string("attribute ") + name + " is missing");
    const auto* typed = dynamic_cast<const Imf::TypedAttribute<T>*>(&it.attribute());
    if (typed == nullptr) {
      fail(std::string("attribute ") + name + " has type " + it.attribute().typeName() +
           ", expected " + Imf::TypedAttribute<T>::staticTypeName());
    }
    return typed->value();
  }

  float finite_float(const char* name) const {
    const float v = get<float>(name);
    if (!std::isfinite(v)) fail(std::string("attribute ") + name + " is not finite");
    return v;
  }

  Vec3 finite_v3(const char* name) const {
    const Imath::V3f& v = get<Imath::V3f>(name);
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      fail(std::string("attribute ") + name + " is not finite");
    }
    return {v.x, v.y, v.z};
  }

  uint32_t count(const char* name, int lo, int hi) const {
    const int v = get<int>(name);
    if (v < lo || v > hi) {
      fail(std::string("attribute ") + name + " = " + std::to_string(v) + " is outside [" +
           std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return static_cast<uint32_t>(v);
  }

  uint64_t u64(const char* name, int base) const {
    const std::string& text = get<std::string>(name);
    const char* first = text.data();
    const char* last = text.data() + text.size();
    if (base == 16 && text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
      first += 2;
    }
    uint64_t v = 0;
    const auto [end, ec] = std::from_chars(first, last, v, base);
    if (first == last || ec != std::errc() || end != last) {
      fail(std::string("attribute ") + name + " = \"" + text + "\" is not a 64-bit " +
           (base == 16 ? "hexadecimal" : "decimal") + " number");
    }
    return v;
  }

  uint32_t encoding(const char* name) const {
    const std::string& text = get<std::string>(name);
    const uint32_t e = encoding_from_name(text);
    if (e == 0) {
      fail(std::string("attribute ") + name + " = \"" + text +
           "\" is not an encoding (unorm8, unorm16, half, float, bc4)");
    }
    return e;
  }

  // A string of two hexadecimal digits a byte, as its bytes.
  std::vector<uint8_t> hex_bytes(const char* name) const {
    const std::string& text = get<std::string>(name);
    if (text.empty() || text.size() % 2 != 0) {
      fail(std::string("attribute ") + name + " must be a non-empty even number of " +
           "hexadecimal digits, got " + std::to_string(text.size()));
    }
    auto digit = [](char c) {
      return c >= '0' && c <= '9'   ? c - '0'
             : c >= 'a' && c <= 'f' ? c - 'a' + 10
             : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                    : -1;
    };
    std::vector<uint8_t> bytes(text.size() / 2);
    for (size_t i = 0; i < text.size(); ++i) {
      const int d = digit(text[i]);
      if (d < 0) {
        fail(std::string("attribute ") + name + " has a character other than a hexadecimal " +
             "digit at " + std::to_string(i));
      }
      bytes[i / 2] = static_cast<uint8_t>(i % 2 == 0 ? d << 4 : bytes[i / 2] | d);
    }
    return bytes;
  }

  void string_into(const char* name, char* dst, size_t size) const {
    const std::string& text = get<std::string>(name);
    if (text.size() >= size || std::memchr(text.data(), '\0', text.size()) != nullptr) {
      fail(std::string("attribute ") + name + " must be at most " + std::to_string(size - 1) +
           " bytes without NUL, got " + std::to_string(text.size()));
    }
    std::memset(dst, 0, size);
    std::memcpy(dst, text.data(), text.size());
  }

 private:
  const std::string& file_;
  std::string part_;
  const Imf::Header& header_;
};

bool near(double a, double b, double tolerance) {
  return std::fabs(a - b) <= tolerance;
}

std::string size_text(uint32_t w, uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

// What the first part says the file holds.
struct FileShape {
  uint32_t major = 1;  // the format version to write back
  uint32_t plane_count = 0, level_count = 0;
  bool depth = false;              // 2.2 with depth: the first part has pcso/depthLevelBegin
  uint32_t depth_level_begin = 0;  // then the first level with a depth channel
};

// The file-wide header and bake record, from the first part.
void read_file_attributes(const PartReader& r, BakedImpostor& imp, FileShape* shape) {
  const Imath::V2i& version = r.get<Imath::V2i>(s::kFormatVersion);
  if (version.x < 1 || version.x > PCSO_VERSION_MAJOR) {
    r.fail("attribute " + std::string(s::kFormatVersion) + " = (" + std::to_string(version.x) +
           ", " + std::to_string(version.y) + "): this tool reads format major versions 1 to " +
           std::to_string(PCSO_VERSION_MAJOR));
  }
  shape->major = static_cast<uint32_t>(version.x);
  shape->plane_count = r.count(s::kPlaneCount, 1, kMaxPlanes);
  shape->level_count = r.count(s::kLevelCount, 1, kMaxLevels);
  if (r.has(s::kDepthLevelBegin)) {
    if (shape->major < 2) {
      r.fail("attribute " + std::string(s::kDepthLevelBegin) + " declares a depth channel, " +
             "which format 1 does not have");
    }
    // The one writer puts the channel on every level from PCSO_DEPTH_LEVEL_BEGIN up.
    const uint32_t begin = r.count(s::kDepthLevelBegin, 0, int(shape->level_count));
    const uint32_t want = std::min<uint32_t>(PCSO_DEPTH_LEVEL_BEGIN, shape->level_count);
    if (begin != want) {
      r.fail("attribute " + std::string(s::kDepthLevelBegin) + " = " + std::to_string(begin) +
             ", but this tool writes the depth channel from level " + std::to_string(want) +
             " of " + std::to_string(shape->level_count));
    }
    shape->depth = true;
    shape->depth_level_begin = begin;
  }
  imp.nodes.resize(shape->major >= 2 ? r.count(s::kNodeCount, 1, kMaxNodes) : 1);
  BakedNode& root = imp.nodes.at(0);
  root.bbox_min = r.finite_v3(s::kBboxMin);
  root.bbox_max = r.finite_v3(s::kBboxMax);
  root.center = r.finite_v3(s::kCenter);
  root.triangle_count = r.u64(s::kTriangleCount, 10);
  const std::string& rule = r.get<std::string>(s::kKernelRule);
  if (rule != s::kKernelGaussPow2) {
    r.fail("attribute " + std::string(s::kKernelRule) + " = \"" + rule +
           "\" is not a known kernel rule (" + s::kKernelGaussPow2 + ")");
  }
  imp.sigma_scale = r.finite_float(s::kSigmaScale);
  if (!(imp.sigma_scale > 0)) r.fail("attribute " + std::string(s::kSigmaScale) + " must be > 0");
  imp.covering_similarity = r.finite_float(s::kCoveringSimilarity);

  pcso_bake_info& b = imp.bake_info;
  r.string_into(s::kSourceName, b.source_name, sizeof b.source_name);
  b.source_hash = r.u64(s::kSourceHash, 16);
  b.triangle_count = r.u64(s::kTriangleCount, 10);
  b.degenerate_count = r.u64(s::kDegenerateCount, 10);
  constexpr int kIntMax = 0x7fffffff;
  b.skipped_primitives = r.count(s::kSkippedPrimitives, 0, kIntMax);
  b.setting_planes = r.count(s::kSettingPlanes, 0, kIntMax);
  b.setting_resolution = r.count(s::kSettingResolution, 0, kIntMax);
  b.setting_levels = r.count(s::kSettingLevels, 0, kIntMax);
  b.setting_encoding = r.encoding(s::kSettingEncoding);
  b.setting_supersample = r.count(s::kSettingSupersample, 0, kIntMax);
  r.string_into(s::kToolVersion, b.tool_version, sizeof b.tool_version);
}

// A 2.0 node's record, from one of its parts; returns the end of its level range.
uint32_t read_node_attributes(const PartReader& r, uint32_t n, uint32_t level_count,
                              BakedNode& node) {
  if (r.count(s::kNode, 0, kMaxNodes) != n) {
    r.fail("attribute " + std::string(s::kNode) + " = " + std::to_string(r.get<int>(s::kNode)) +
           ", but the part's name says node " + std::to_string(n));
  }
  node.bbox_min = r.finite_v3(s::kNodeBboxMin);
  node.bbox_max = r.finite_v3(s::kNodeBboxMax);
  node.center = r.finite_v3(s::kNodeCenter);
  node.first_child = r.count(s::kNodeFirstChild, 0, kMaxNodes);
  node.child_count = r.count(s::kNodeChildCount, 0, kMaxNodes);
  node.level_begin = r.count(s::kNodeLevelBegin, 0, int(level_count) - 1);
  node.cutover_radius = r.finite_float(s::kNodeCutoverRadius);
  node.triangle_count = r.u64(s::kNodeTriangleCount, 10);
  return r.count(s::kNodeLevelEnd, int(node.level_begin) + 1, int(level_count));
}

// A part's layout: a scanline image with a single-sampled Y channel over [0, w) x [0, h).
void read_part_layout(const PartReader& r, const Imf::Header& h, uint32_t* width,
                      uint32_t* height) {
  if (h.hasType() && h.type() != Imf::SCANLINEIMAGE) {
    r.fail("has type " + h.type() + ", expected " + Imf::SCANLINEIMAGE +
           " (tiled and deep parts are not read)");
  }
  if (!h.hasType() && h.hasTileDescription()) r.fail("is tiled, expected scanlines");
  const Imath::Box2i& window = h.dataWindow();
  if (window.min.x != 0 || window.min.y != 0) {
    r.fail("data window starts at (" + std::to_string(window.min.x) + ", " +
           std::to_string(window.min.y) + "), expected (0, 0)");
  }
  const int64_t w = int64_t(window.max.x) + 1, hh = int64_t(window.max.y) + 1;
  if (w < 1 || hh < 1 || w > kMaxDimension || hh > kMaxDimension) {
    r.fail("data window is " + std::to_string(w) + "x" + std::to_string(hh) +
           " texels, each side must be in [1, " + std::to_string(kMaxDimension) + "]");
  }
  const Imf::Channel* y = h.channels().findChannel(s::kChannel);
  if (y == nullptr) r.fail(std::string("has no channel ") + s::kChannel);
  if (y->type != Imf::HALF && y->type != Imf::FLOAT) {
    r.fail(std::string("channel ") + s::kChannel + " is uint, expected half or float");
  }
  if (y->xSampling != 1 || y->ySampling != 1) {
    r.fail(std::string("channel ") + s::kChannel + " is subsampled, expected 1x1 sampling");
  }
  *width = static_cast<uint32_t>(w);
  *height = static_cast<uint32_t>(hh);
}

// A level's mapping, checked against the kernel rule and level 0 of its plane (`l0`; nullptr
// for a node that does not store level 0, whose levels libimpostor's checks alone cover).
void read_level_attributes(const PartReader& r, uint32_t p, uint32_t l,
                           const CoverageImage* l0_image, PyramidLevel& level, uint32_t* encoding) {
  if (r.count(s::kPlane, 0, kMaxPlanes) != p || r.count(s::kLevel, 0, kMaxLevels) != l) {
    r.fail("attributes " + std::string(s::kPlane) + " and " + s::kLevel + " say plane " +
           std::to_string(r.get<int>(s::kPlane)) + " level " +
           std::to_string(r.get<int>(s::kLevel)) + ", but the part's name says " + "plane " +
           std::to_string(p) + " level " + std::to_string(l));
  }
  const Imath::V2f& origin = r.get<Imath::V2f>(s::kOrigin);
  if (!std::isfinite(origin.x) || !std::isfinite(origin.y)) {
    r.fail("attribute " + std::string(s::kOrigin) + " is not finite");
  }
  CoverageImage& img = level.image;
  img.origin_u = origin.x;
  img.origin_v = origin.y;
  img.texel_size = r.finite_float(s::kTexelSize);
  level.blur_radius = r.finite_float(s::kBlurRadius);
  level.sigma = r.finite_float(s::kSigma);
  *encoding = r.encoding(s::kEncoding);
  if (!(img.texel_size > 0)) r.fail("attribute " + std::string(s::kTexelSize) + " must be > 0");
  if (l == 0) {
    if (level.blur_radius != 0) {
      r.fail("attribute " + std::string(s::kBlurRadius) + " must be 0 at level 0");
    }
    return;
  }
  if (l0_image == nullptr) return;
  // PCSO_KERNEL_GAUSS_POW2 (format/SPEC.md): padded by R_l level-0 texels, strided by s_l.
  const CoverageImage& l0 = *l0_image;
  const uint32_t pad = static_cast<uint32_t>(level_radius_texels(l));
  const uint32_t stride = level_stride(l);
  const uint32_t want_w = (l0.width + 2 * pad + stride - 1) / stride;
  const uint32_t want_h = (l0.height + 2 * pad + stride - 1) / stride;
  if (img.width != want_w || img.height != want_h) {
    r.fail("data window is " + size_text(img.width, img.height) + " texels, but the kernel rule " +
           "gives " + size_text(want_w, want_h) + " from level 0 (" +
           size_text(l0.width, l0.height) + ")");
  }
  const double t0 = l0.texel_size, radius = pad * t0;
  const double tolerance = 1e-4 * t0 * stride;
  if (!near(img.texel_size, stride * t0, tolerance)) {
    r.fail("attribute " + std::string(s::kTexelSize) + " = " + std::to_string(img.texel_size) +
           ", but the kernel rule gives " + std::to_string(stride * t0));
  }
  if (!near(level.blur_radius, radius, tolerance)) {
    r.fail("attribute " + std::string(s::kBlurRadius) + " = " + std::to_string(level.blur_radius) +
           ", but the kernel rule gives " + std::to_string(radius));
  }
  if (!near(img.origin_u, l0.origin_u - radius, tolerance) ||
      !near(img.origin_v, l0.origin_v - radius, tolerance)) {
    r.fail("attribute " + std::string(s::kOrigin) + " is not level 0's origin minus the blur " +
           "radius " + std::to_string(radius));
  }
}

void read_texels(const PartReader& r, Imf::MultiPartInputFile& file, int index,
                 CoverageImage& img) {
  img.texels.assign(size_t(img.width) * img.height, 0.0f);
  Imf::InputPart part(file, index);
  Imf::FrameBuffer frame;
  frame.insert(s::kChannel, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(img.texels.data()),
                                       sizeof(float), sizeof(float) * img.width));
  part.setFrameBuffer(frame);
  part.readPixels(0, static_cast<int>(img.height) - 1);
  for (uint32_t y = 0; y < img.height; ++y) {
    for (uint32_t x = 0; x < img.width; ++x) {
      const float v = img.texels[size_t(y) * img.width + x];
      if (!(v >= 0.0f && v <= 1.0f)) {  // NaN fails too
        r.fail("texel (" + std::to_string(x) + ", " + std::to_string(y) + ") = " +
               std::to_string(v) + (std::isfinite(v) ? " is outside [0, 1]" : " is not finite"));
      }
    }
  }
}

// The file's bytes, refused before reading when it is larger than any impostor needs.
std::vector<uint8_t> read_exr_bytes(const std::string& path) {
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  if (!ec && file_size > kMaxFileSize) {
    throw ExrError(path + ": " + std::to_string(file_size) + " bytes is more than an impostor " +
                   "needs; refusing to import");
  }
  try {
    return read_file(path);
  } catch (const std::exception& e) {
    throw ExrError(e.what());
  }
}

using PartIndex = std::map<std::string, int>;  // part number by name

PartIndex index_parts(const std::string& path, const Imf::MultiPartInputFile& file) {
  PartIndex index;
  for (int i = 0; i < file.parts(); ++i) {
    const Imf::Header& h = file.header(i);
    if (!h.hasName()) {
      throw ExrError(path + ": part " + std::to_string(i) +
                     " has no name (pcso export-exr names them planePP.levelL)");
    }
    if (!index.emplace(h.name(), i).second) {
      throw ExrError(path + ": two parts are named " + h.name());
    }
  }
  return index;
}

// Which parts a file holds: per node, the levels it stores (1.x: one node, every level), and
// (2.x) the part each node's record was read from.
struct Layout {
  bool v2 = false;
  uint32_t plane_count = 0, level_count = 0;  // level_count: the full pyramid's
  std::vector<uint32_t> level_begin, level_end;
  std::vector<std::string> node_part;
  bool depth = false;  // 2.2 with depth: levels from depth_begin up have a depth part
  uint32_t depth_begin = 0;

  std::string name(uint32_t n, uint32_t p, uint32_t l) const {
    return v2 ? exr_part_name(n, p, l) : exr_part_name(p, l);
  }
  bool has_depth(uint32_t l) const { return depth && l >= depth_begin; }
  std::string depth_name(uint32_t n, uint32_t p, uint32_t l) const {
    return exr_depth_part_name(name(n, p, l));
  }
  template <class F>
  void for_each(F&& f) const {
    for (uint32_t n = 0; n < level_begin.size(); ++n) {
      for (uint32_t p = 0; p < plane_count; ++p) {
        for (uint32_t l = level_begin[n]; l < level_end[n]; ++l) f(n, p, l);
      }
    }
  }
};

bool is_depth_part(const std::string& name) {
  const std::string suffix = s::kDepthSuffix;
  return name.size() > suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The layout the first part declares, with every 2.0 node's record read from its first part.
Layout read_layout(const std::string& path, const Imf::MultiPartInputFile& file,
                   const PartIndex& index, const FileShape& shape, BakedImpostor& imp) {
  Layout layout;
  layout.v2 = shape.major >= 2;
  layout.plane_count = shape.plane_count;
  layout.level_count = shape.level_count;
  layout.depth = shape.depth;
  layout.depth_begin = shape.depth_level_begin;
  const uint32_t N = static_cast<uint32_t>(imp.nodes.size());
  for (uint32_t n = 0; n < N; ++n) {
    uint32_t begin = 0, end = shape.level_count;
    if (layout.v2) {
      // Any coverage part of the node carries its record; the first in name order will do
      // (depth parts carry none).
      const std::string prefix = exr_part_name(n, 0, 0).substr(0, 8);  // "nodeNNN."
      auto it = index.lower_bound(prefix);
      while (it != index.end() && it->first.compare(0, prefix.size(), prefix) == 0 &&
             is_depth_part(it->first)) {
        ++it;
      }
      if (it == index.end() || it->first.compare(0, prefix.size(), prefix) != 0) {
        throw ExrError(path + ": node " + std::to_string(n) + " has no part (the first part " +
                       "declares " + std::to_string(N) + " nodes)");
      }
      const PartReader r(path, it->first, file.header(it->second));
      end = read_node_attributes(r, n, shape.level_count, imp.nodes[n]);
      begin = imp.nodes[n].level_begin;
      layout.node_part.push_back(it->first);
    }
    layout.level_begin.push_back(begin);
    layout.level_end.push_back(end);
  }
  return layout;
}

// Exactly the parts that the layout declares.
void check_part_names(const std::string& path, const PartIndex& index, const Layout& layout) {
  const std::string first = layout.name(0, 0, layout.level_begin[0]);
  const std::string shape = std::to_string(layout.plane_count) + " planes x " +
                            (layout.v2 ? std::to_string(layout.level_begin.size()) + " nodes"
                                       : std::to_string(layout.level_end[0]) + " levels");
  const std::string depth_begin = std::to_string(layout.depth_begin);
  std::set<std::string> expected;
  layout.for_each([&](uint32_t n, uint32_t p, uint32_t l) {
    const std::string name = layout.name(n, p, l);
    if (index.count(name) == 0) {
      throw ExrError(path + ": part " + name + " is missing (" + first + " declares " + shape +
                     ")");
    }
    expected.insert(name);
    if (!layout.has_depth(l)) return;
    const std::string depth = layout.depth_name(n, p, l);
    if (index.count(depth) == 0) {
      throw ExrError(path + ": part " + depth + " is missing (" + first + " declares a depth " +
                     "channel from level " + depth_begin + ": each level from there up has a " +
                     "depth part)");
    }
    expected.insert(depth);
  });
  if (index.size() != expected.size()) {
    for (const auto& entry : index) {
      if (expected.count(entry.first) != 0) continue;
      std::string why = first + " declares " + shape;
      if (is_depth_part(entry.first)) {
        why = !layout.depth
                  ? first + " declares no depth channel (no attribute " + s::kDepthLevelBegin + ")"
                  : "a depth part belongs to a level from " + depth_begin +
                        " up that the file holds; " + first + " declares " + shape;
      }
      throw ExrError(path + ": unexpected part " + entry.first + " (" + why + ")");
    }
  }
}

// The plane's attributes are on every level; they must agree with its first level's (part
// `first`; `is_first` when r reads that part).
void read_plane_attributes(const PartReader& r, const std::string& first, bool is_first,
                           BakedPlane& plane) {
  const Vec3 normal = r.finite_v3(s::kNormal), axis_u = r.finite_v3(s::kAxisU),
             axis_v = r.finite_v3(s::kAxisV);
  const double area = r.finite_float(s::kCoveredArea);
  if (is_first) {
    plane.frame = {normal, axis_u, axis_v};
    plane.covered_area = area;
    return;
  }
  const PlaneFrame& f = plane.frame;
  auto same = [](Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; };
  const char* differs = !same(normal, f.normal)      ? s::kNormal
                        : !same(axis_u, f.axis_u)    ? s::kAxisU
                        : !same(axis_v, f.axis_v)    ? s::kAxisV
                        : area != plane.covered_area ? s::kCoveredArea
                                                     : nullptr;
  if (differs != nullptr) {
    r.fail(std::string("attribute ") + differs + " differs from " + first +
           "'s: a plane's attributes must be the same on all its levels");
  }
}

// Every part of a 2.x node carries the node's record; it must agree with the record read
// from the part `first` (node n's first part in name order, whose record is `node`, levels
// up to `level_end`).
void check_node_attributes(const PartReader& r, uint32_t n, uint32_t level_count,
                           const std::string& first, const BakedNode& node, uint32_t level_end) {
  BakedNode here;
  const uint32_t end = read_node_attributes(r, n, level_count, here);
  auto same = [](Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; };
  const char* differs = !same(here.bbox_min, node.bbox_min)          ? s::kNodeBboxMin
                        : !same(here.bbox_max, node.bbox_max)        ? s::kNodeBboxMax
                        : !same(here.center, node.center)            ? s::kNodeCenter
                        : here.first_child != node.first_child       ? s::kNodeFirstChild
                        : here.child_count != node.child_count       ? s::kNodeChildCount
                        : here.level_begin != node.level_begin       ? s::kNodeLevelBegin
                        : end != level_end                           ? s::kNodeLevelEnd
                        : here.cutover_radius != node.cutover_radius ? s::kNodeCutoverRadius
                        : here.triangle_count != node.triangle_count ? s::kNodeTriangleCount
                                                                     : nullptr;
  if (differs != nullptr) {
    r.fail(std::string("attribute ") + differs + " differs from " + first +
           "'s: a node's attributes must be the same on all its parts");
  }
}

// A depth part's attributes and layout: node n's level l of plane p, on the grid of its
// coverage `coverage`. Returns the depth range.
float read_depth_part(const PartReader& r, const Imf::Header& h, uint32_t n, uint32_t p, uint32_t l,
                      const CoverageImage& coverage, CoverageImage& depth) {
  read_part_layout(r, h, &depth.width, &depth.height);
  if (depth.width != coverage.width || depth.height != coverage.height) {
    r.fail("data window is " + size_text(depth.width, depth.height) + " texels, but the " +
           "level's coverage is " + size_text(coverage.width, coverage.height) + " (a depth " +
           "channel lies on its level's grid)");
  }
  if (r.count(s::kNode, 0, kMaxNodes) != n || r.count(s::kPlane, 0, kMaxPlanes) != p ||
      r.count(s::kLevel, 0, kMaxLevels) != l) {
    r.fail("attributes " + std::string(s::kNode) + ", " + s::kPlane + " and " + s::kLevel +
           " say node " + std::to_string(r.get<int>(s::kNode)) + " plane " +
           std::to_string(r.get<int>(s::kPlane)) + " level " +
           std::to_string(r.get<int>(s::kLevel)) + ", but the part's name says node " +
           std::to_string(n) + " plane " + std::to_string(p) + " level " + std::to_string(l));
  }
  const float range = r.finite_float(s::kDepthRange);
  if (!(range >= 0)) r.fail("attribute " + std::string(s::kDepthRange) + " must be >= 0");
  if (const Imf::Channel* z = h.channels().findChannel(s::kDepthChannel)) {
    if ((z->type != Imf::HALF && z->type != Imf::FLOAT) || z->xSampling != 1 || z->ySampling != 1) {
      r.fail(std::string("channel ") + s::kDepthChannel + " must be half or float, 1x1 sampled");
    }
  }
  depth.origin_u = coverage.origin_u;
  depth.origin_v = coverage.origin_v;
  depth.texel_size = coverage.texel_size;
  return range;
}

// Layouts and attributes of every part before any pixel is read: the sizes are bounded.
void read_part_headers(const std::string& path, const Imf::MultiPartInputFile& file,
                       const PartIndex& index, size_t file_bytes, const Layout& layout,
                       BakedImpostor& imp) {
  for (uint32_t n = 0; n < imp.nodes.size(); ++n) {
    imp.nodes[n].planes.resize(layout.plane_count);
    for (BakedPlane& plane : imp.nodes[n].planes) {
      plane.levels.resize(layout.level_end[n] - layout.level_begin[n]);
      plane.encodings.resize(plane.levels.size());
      if (layout.depth) {  // the texels as they are; levels below depth_begin stay empty
        plane.depth.resize(plane.levels.size());
        plane.depth_as_texels = true;
      }
    }
  }
  uint64_t total_texels = 0;
  auto count_texels = [&](const CoverageImage& img) {
    total_texels += uint64_t(img.width) * img.height;
    if (total_texels > kMaxTotalTexels) {
      throw ExrError(path + ": more than " + std::to_string(kMaxTotalTexels) +
                     " texels in all; refusing to import");
    }
    if (total_texels > kMaxTexelsPerFileByte * file_bytes) {
      throw ExrError(path + ": the parts declare at least " + std::to_string(total_texels) +
                     " texels in a file of " + std::to_string(file_bytes) + " bytes, more than " +
                     std::to_string(kMaxTexelsPerFileByte) +
                     " per byte (no lossless EXR compression packs that densely); refusing " +
                     "to import");
    }
  };
  layout.for_each([&](uint32_t n, uint32_t p, uint32_t l) {
    const uint32_t begin = layout.level_begin[n], k = l - begin;
    BakedPlane& plane = imp.nodes[n].planes[p];
    const std::string name = layout.name(n, p, l);
    const Imf::Header& h = file.header(index.at(name));
    const PartReader r(path, name, h);
    if (layout.v2 && name != layout.node_part[n]) {
      check_node_attributes(r, n, layout.level_count, layout.node_part[n], imp.nodes[n],
                            layout.level_end[n]);
    }
    CoverageImage& img = plane.levels[k].image;
    read_part_layout(r, h, &img.width, &img.height);
    read_plane_attributes(r, layout.name(n, p, begin), k == 0, plane);
    read_level_attributes(r, p, l, begin == 0 ? &plane.levels[0].image : nullptr, plane.levels[k],
                          &plane.encodings[k]);
    count_texels(img);
    // A bc4 level's exported blocks, kept where they still decode to the texels.
    auto kept_payload = [&](const PartReader& part, std::vector<std::vector<uint8_t>>& kept) {
      if (plane.encodings[k] != PCSO_ENCODING_BC4 || !part.has(s::kBc4Payload)) return;
      kept.resize(plane.levels.size());
      kept[k] = part.hex_bytes(s::kBc4Payload);
    };
    kept_payload(r, plane.payloads);
    if (!layout.has_depth(l)) return;
    const std::string depth = layout.depth_name(n, p, l);
    const PartReader depth_reader(path, depth, file.header(index.at(depth)));
    kept_payload(depth_reader, plane.depth_payloads);
    const float range =
        read_depth_part(depth_reader, file.header(index.at(depth)), n, p, l, img, plane.depth[k]);
    if (k > 0 && layout.has_depth(l - 1) && range != plane.depth_range) {
      depth_reader.fail("attribute " + std::string(s::kDepthRange) + " differs from " +
                        layout.depth_name(n, p, l - 1) +
                        "'s: a plane's depth range is the same on " + "all its levels");
    }
    plane.depth_range = range;
    count_texels(plane.depth[k]);
  });
}

// A depth part's Z channel, where it has one, must be the depth its Y channel gives with the
// level's coverage (exr_texel_depth): Z is for viewing, import writes Y. Within h / 256, more
// than the rounding of Y and the coverage to half gives (at most h / 512).
void check_depth_channel(const PartReader& r, Imf::MultiPartInputFile& file, int index,
                         const CoverageImage& coverage, const CoverageImage& depth, float range) {
  if (file.header(index).channels().findChannel(s::kDepthChannel) == nullptr) return;
  std::vector<float> z(depth.texels.size());
  Imf::InputPart part(file, index);
  Imf::FrameBuffer frame;
  frame.insert(s::kDepthChannel, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(z.data()),
                                            sizeof(float), sizeof(float) * depth.width));
  part.setFrameBuffer(frame);
  part.readPixels(0, static_cast<int>(depth.height) - 1);
  const float tolerance = range / 256.0f;
  for (uint32_t y = 0; y < depth.height; ++y) {
    for (uint32_t x = 0; x < depth.width; ++x) {
      const size_t i = size_t(y) * depth.width + x;
      const float want = exr_texel_depth(depth.texels[i], coverage.texels[i], range);
      if (!(std::fabs(z[i] - want) <= tolerance)) {  // NaN fails too
        r.fail("channel " + std::string(s::kDepthChannel) + " at texel (" + std::to_string(x) +
               ", " + std::to_string(y) + ") = " + std::to_string(z[i]) + ", but channel " +
               s::kChannel + " and the coverage give the depth " + std::to_string(want) + ": " +
               s::kDepthChannel + " shows the depth, import reads " + s::kChannel +
               " (edit Y, then recompute Z or delete it)");
      }
    }
  }
}

void read_all_texels(const std::string& path, Imf::MultiPartInputFile& file, const PartIndex& index,
                     const Layout& layout, BakedImpostor& imp) {
  auto read = [&](const std::string& name, const std::function<void(const PartReader&)>& f) {
    const PartReader r(path, name, file.header(index.at(name)));
    try {
      f(r);
    } catch (const ExrError&) {
      throw;
    } catch (const std::exception& e) {
      r.fail(std::string("cannot read the pixels: ") + e.what());
    }
  };
  layout.for_each([&](uint32_t n, uint32_t p, uint32_t l) {
    BakedPlane& plane = imp.nodes[n].planes[p];
    const uint32_t k = l - layout.level_begin[n];
    const std::string name = layout.name(n, p, l);
    read(name,
         [&](const PartReader& r) { read_texels(r, file, index.at(name), plane.levels[k].image); });
    if (!layout.has_depth(l)) return;
    const std::string depth = layout.depth_name(n, p, l);
    read(depth, [&](const PartReader& r) {
      read_texels(r, file, index.at(depth), plane.depth[k]);
      check_depth_channel(r, file, index.at(depth), plane.levels[k].image, plane.depth[k],
                          plane.depth_range);
    });
  });
}

// Does the payload of node n, plane p, level l (`depth`: its depth channel) in `asset` decode
// to `texels` at the 8-bit steps a BC4 payload decodes to?
bool decodes_to(const imp_asset* asset, uint32_t n, uint32_t p, uint32_t l, bool depth,
                const std::vector<float>& texels) {
  imp_level_info level;
  if (imp_node_get_level(asset, n, p, l, &level) != IMP_OK) return false;
  if (uint64_t(level.width) * level.height != texels.size()) return false;
  std::vector<float> row(level.width);
  for (uint32_t y = 0; y < level.height; ++y) {
    const imp_result r = depth ? imp_node_depth_decode_row(asset, n, p, l, y, row.data())
                               : imp_node_level_decode_row(asset, n, p, l, y, row.data());
    if (r != IMP_OK) return false;
    for (uint32_t x = 0; x < level.width; ++x) {
      if (quantize_unorm8(row[x]) != quantize_unorm8(texels[size_t(y) * level.width + x])) {
        return false;
      }
    }
  }
  return true;
}

// The kept bc4 payloads (BakedPlane::payloads, depth_payloads) of the file `bytes` serialized:
// each stays only where it decodes to the texels the EXR holds, so that an edited level, or a
// payload that does not decode, is encoded from its texels instead. True when any was dropped
// (every one, when the file does not open).
bool drop_stale_payloads(const std::vector<uint8_t>& bytes, BakedImpostor& imp) {
  bool any = false;
  for (const BakedNode& node : imp.nodes) {
    for (const BakedPlane& plane : node.planes) {
      any = any || !plane.payloads.empty() || !plane.depth_payloads.empty();
    }
  }
  if (!any) return false;
  imp_open_options open = imp_open_options_default();
  open.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_memory(bytes.data(), bytes.size(), open);
  } catch (const impostor::Error&) {
    // Some kept payload breaks the file: every level is encoded from its texels.
  }
  bool dropped = false;
  for (uint32_t n = 0; n < imp.nodes.size(); ++n) {
    BakedNode& node = imp.nodes[n];
    for (uint32_t p = 0; p < node.planes.size(); ++p) {
      BakedPlane& plane = node.planes[p];
      auto check = [&](std::vector<std::vector<uint8_t>>& kept, bool depth) {
        for (uint32_t k = 0; k < kept.size(); ++k) {
          if (kept[k].empty()) continue;
          const std::vector<float>& texels =
              depth ? plane.depth[k].texels : plane.levels[k].image.texels;
          if (asset && decodes_to(asset.get(), n, p, node.level_begin + k, depth, texels)) {
            continue;
          }
          kept[k].clear();
          dropped = true;
        }
      };
      check(plane.payloads, false);
      check(plane.depth_payloads, true);
    }
  }
  return dropped;
}

// The part with the file-wide attributes: plane00.level0 (1.x), else the file's first part,
// which must be one of node 0's (2.0).
std::string first_part(const std::string& path, const Imf::MultiPartInputFile& file,
                       const PartIndex& index) {
  const std::string v1 = exr_part_name(0, 0);
  if (index.count(v1) != 0) return v1;
  const std::string name = file.parts() > 0 ? file.header(0).name() : "";
  if (name.rfind("node000.plane00.", 0) != 0 || is_depth_part(name)) {
    throw ExrError(path + ": part " + v1 + " (a 1.x export) or node000.plane00.levelL first (a " +
                   "2.0 export) is missing (is this an EXR written by pcso export-exr?)");
  }
  return name;
}

std::vector<uint8_t> convert(const std::string& path) {
  // OpenEXR's own guard against absurd windows in untrusted headers (process-wide, and far
  // above anything pcso writes); our limits below are checked before any pixel is read.
  Imf::Header::setMaxImageSize(kMaxDimension, kMaxDimension);
  const std::vector<uint8_t> exr_bytes = read_exr_bytes(path);
  check_headers(path, exr_bytes);
  MemoryIStream stream(path, exr_bytes);
  std::unique_ptr<Imf::MultiPartInputFile> file;
  try {
    file = std::make_unique<Imf::MultiPartInputFile>(stream);
  } catch (const std::exception& e) {
    throw ExrError(path + ": not a readable OpenEXR file: " + e.what());
  }

  const PartIndex index = index_parts(path, *file);
  const std::string first = first_part(path, *file, index);
  BakedImpostor imp;
  FileShape shape;
  read_file_attributes(PartReader(path, first, file->header(index.at(first))), imp, &shape);
  if ((shape.major >= 2) != (first != exr_part_name(0, 0))) {
    throw ExrError(path + ": part " + first + " declares format " + std::to_string(shape.major) +
                   ", whose parts are named " +
                   (shape.major >= 2 ? "nodeNNN.planePP.levelL" : "planePP.levelL"));
  }
  const Layout layout = read_layout(path, *file, index, shape, imp);
  check_part_names(path, index, layout);
  read_part_headers(path, *file, index, exr_bytes.size(), layout, imp);
  read_all_texels(path, *file, index, layout, imp);

  auto serialize = [&] {
    try {
      return serialize_pcso(imp, shape.major);
    } catch (const std::invalid_argument& e) {
      throw ExrError(path + ": " + e.what());
    }
  };
  std::vector<uint8_t> bytes = serialize();
  if (drop_stale_payloads(bytes, imp)) bytes = serialize();
  // The last word is libimpostor's: the file it will be asked to open must pass.
  imp_open_options open = imp_open_options_default();
  open.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  try {
    impostor::Asset::open_memory(bytes.data(), bytes.size(), open);
  } catch (const impostor::Error& e) {
    throw ExrError(path + ": the converted asset is not valid: " + e.what());
  }
  return bytes;
}

}  // namespace

std::vector<uint8_t> pcso_from_exr(const std::string& exr_path) {
  try {
    return convert(exr_path);
  } catch (const ExrError&) {
    throw;
  } catch (const std::exception& e) {
    throw ExrError(exr_path + ": " + e.what());
  } catch (...) {
    throw ExrError(exr_path + ": unknown error while reading the EXR");
  }
}

uint64_t import_exr_file(const std::string& exr_path, const std::string& pcso_path) {
  const std::vector<uint8_t> bytes = pcso_from_exr(exr_path);
  try {
    write_file_atomic(pcso_path, bytes);
  } catch (const std::exception& e) {
    throw ExrError(e.what());
  }
  return bytes.size();
}

}  // namespace pcso
