// Validation of untrusted .pcso images (format/pcso_format.h, format/SPEC.md).
//
// Order matters for the result codes callers see: identity first (magic, major version), then
// size (a short file is TRUNCATED whatever else is wrong with it), then the records checksum
// (a flipped bit anywhere in the header or records is a CHECKSUM error, not a confusing
// complaint about the field it hit), then every field. All sizes are computed in 64 bits
// with explicit overflow checks; records are copied out with memcpy, so neither a short
// buffer nor an unaligned one is ever dereferenced out of bounds.
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "asset_validate.h"
#include "bc4.h"
#include "checksum.h"
#include "object_bound.h"
#include "query.h"
#include "texel_decode.h"

namespace impostor::detail {
namespace {

// Hard caps, independent of the options: level sides stay exact in float and in the 32-bit
// indices of the sampler.
constexpr uint32_t kMaxLevelDimensionCap = 1u << 24;
// The deepest node a 2.0 tree may have (node 0 at depth 0): a query's descent is bounded.
constexpr uint32_t kMaxNodeDepth = 64;

unsigned long long ull(uint64_t v) {
  return static_cast<unsigned long long>(v);
}

bool finite3(const float v[3]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

double length3(const float v[3]) {
  return std::sqrt(double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]);
}

double dot3(const float a[3], const float b[3]) {
  return double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2];
}

// a * b, or false when it does not fit in 64 bits.
// 2.1 and later minors of major 2: level records of pcso_level_record2_1, payloads packed in
// record order on multiples of 8.
bool packs_payloads(const pcso_file_header& h) {
  return h.version_major == 2 && h.version_minor >= 1;
}

// 2.2 and later minors of major 2 with PCSO_FLAG_DEPTH: a depth channel (depth records, depth
// payloads). The flag in an older file is refused by validate_header_fields.
bool has_depth(const pcso_file_header& h) {
  return h.version_major == 2 && h.version_minor >= 2 && (h.flags & PCSO_FLAG_DEPTH) != 0;
}

size_t level_record_size_known(const pcso_file_header& h) {
  if (h.version_major < 2) return sizeof(pcso_level_record);
  return packs_payloads(h) ? sizeof(pcso_level_record2_1) : sizeof(pcso_level_record2);
}

bool mul_u64(uint64_t a, uint64_t b, uint64_t& out) {
  if (a != 0 && b > std::numeric_limits<uint64_t>::max() / a) return false;
  out = a * b;
  return true;
}

// [offset, offset + size) lies inside [0, limit).
bool range_inside(uint64_t offset, uint64_t size, uint64_t limit) {
  return offset <= limit && size <= limit - offset;
}

bool ranges_overlap(uint64_t a, uint64_t a_size, uint64_t b, uint64_t b_size) {
  return a < b + b_size && b < a + a_size;  // callers pass ranges already inside the file
}

void print_bytes(char* out, size_t out_size, const unsigned char* bytes, size_t n) {
  size_t pos = 0;
  for (size_t i = 0; i < n && pos + 4 < out_size; ++i) {
    pos += static_cast<size_t>(
        std::snprintf(out + pos, out_size - pos, i ? " %02x" : "%02x", bytes[i]));
  }
  if (pos < out_size) out[pos] = '\0';
}

imp_result validate_identity(const imp_asset& a, ErrorSink& err) {
  if (a.size == 0) return err.fail(IMP_ERROR_TRUNCATED, "file is empty (0 B)");
  const size_t n = static_cast<size_t>(std::min<uint64_t>(a.size, PCSO_MAGIC_SIZE));
  if (std::memcmp(a.bytes, PCSO_MAGIC, n) != 0) {
    char seen[64], expected[64];
    print_bytes(seen, sizeof seen, a.bytes, n);
    print_bytes(expected, sizeof expected, reinterpret_cast<const unsigned char*>(PCSO_MAGIC),
                PCSO_MAGIC_SIZE);
    return err.fail(IMP_ERROR_BAD_MAGIC, "bad magic: the file starts with %s, a .pcso file with %s",
                    seen, expected);
  }
  if (a.size < offsetof(pcso_file_header, header_size)) {
    return err.fail(IMP_ERROR_TRUNCATED, "file is %llu B, too short for its version fields",
                    ull(a.size));
  }
  uint16_t major, minor;
  std::memcpy(&major, a.bytes + offsetof(pcso_file_header, version_major), 2);
  std::memcpy(&minor, a.bytes + offsetof(pcso_file_header, version_minor), 2);
  if (major == 0 || major > PCSO_VERSION_MAJOR) {
    return err.fail(IMP_ERROR_UNSUPPORTED_VERSION,
                    "file version %u.%u: this reader supports major versions 1 to %d (any minor)",
                    unsigned(major), unsigned(minor), PCSO_VERSION_MAJOR);
  }
  return IMP_OK;
}

imp_result validate_sizes(const imp_asset& a, const pcso_file_header& h, const OpenLimits& lim,
                          ErrorSink& err) {
  if (h.header_size < sizeof(pcso_file_header)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "header_size %u B is smaller than the version-1 header (%zu B)", h.header_size,
                    sizeof(pcso_file_header));
  }
  if (h.file_size > lim.max_file_size) {
    return err.fail(IMP_ERROR_LIMIT, "the header says the file is %llu B, over the limit of %llu B",
                    ull(h.file_size), ull(lim.max_file_size));
  }
  if (a.size < h.file_size) {
    return err.fail(IMP_ERROR_TRUNCATED,
                    "the header says the file is %llu B but only %llu B are present (truncated)",
                    ull(h.file_size), ull(a.size));
  }
  if (a.size > h.file_size) {
    return err.fail(IMP_ERROR_CORRUPT, "the file is %llu B but its header says %llu B", ull(a.size),
                    ull(h.file_size));
  }
  if (h.header_size > h.file_size) {
    return err.fail(IMP_ERROR_CORRUPT, "header_size %u B exceeds the file size %llu B",
                    h.header_size, ull(h.file_size));
  }
  if (h.records_size < h.header_size || h.records_size > h.file_size) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "records_size %llu B is outside [header_size %u B, file size %llu B]",
                    ull(h.records_size), h.header_size, ull(h.file_size));
  }
  return IMP_OK;
}

imp_result validate_checksum(const imp_asset& a, const pcso_file_header& h, ErrorSink& err) {
  // [0, records_size) with the checksum field read as zero.
  constexpr size_t field = offsetof(pcso_file_header, records_checksum);
  static const unsigned char zeros[8] = {};
  Xxh64Stream stream(0);
  stream.update(a.bytes, field);
  stream.update(zeros, sizeof zeros);
  stream.update(a.bytes + field + 8, static_cast<size_t>(h.records_size - field - 8));
  const uint64_t computed = stream.digest();
  if (computed != h.records_checksum) {
    return err.fail(IMP_ERROR_CHECKSUM,
                    "records checksum 0x%016llx of bytes [0, %llu) does not match the stored "
                    "0x%016llx: the header or the records are corrupt",
                    ull(computed), ull(h.records_size), ull(h.records_checksum));
  }
  return IMP_OK;
}

struct Region {
  const char* name;
  uint64_t offset, size;
};

// The record tables of a file: where each lies and how many records it holds.
struct Tables {
  uint64_t level_records = 0;  // 1.x: P * L; 2.0: level_record_count
  uint64_t node_planes = 0;    // 2.0: N * P
};

imp_result check_record_size(const char* name, uint32_t size, size_t known, ErrorSink& err) {
  if (size < known) {
    return err.fail(IMP_ERROR_CORRUPT, "%s %u B is smaller than %zu B", name, size, known);
  }
  return IMP_OK;
}

// The 2.0 counts and record sizes.
imp_result validate_node_counts(const pcso_file_header& h, const OpenLimits& lim, Tables& t,
                                ErrorSink& err) {
  if (h.node_count == 0) return err.fail(IMP_ERROR_CORRUPT, "node_count is 0");
  if (h.node_count > lim.max_nodes) {
    return err.fail(IMP_ERROR_LIMIT, "node_count %u exceeds the limit %u", h.node_count,
                    lim.max_nodes);
  }
  if (imp_result r =
          check_record_size("node_record_size", h.node_record_size, sizeof(pcso_node_record), err);
      r != IMP_OK)
    return r;
  if (imp_result r = check_record_size("node_plane_record_size", h.node_plane_record_size,
                                       sizeof(pcso_node_plane_record), err);
      r != IMP_OK)
    return r;
  uint64_t most = 0;
  if (!mul_u64(uint64_t(h.node_count) * h.plane_count, h.level_count, most)) {
    return err.fail(IMP_ERROR_CORRUPT, "node, plane and level counts overflow 64 bits");
  }
  if (h.level_record_count == 0 || h.level_record_count > most) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level_record_count %llu is outside [1, nodes %u x planes %u x levels %u]",
                    ull(h.level_record_count), h.node_count, h.plane_count, h.level_count);
  }
  t.level_records = h.level_record_count;
  t.node_planes = uint64_t(h.node_count) * h.plane_count;
  return IMP_OK;
}

imp_result validate_regions(const pcso_file_header& h, const OpenLimits& lim, Tables& t,
                            ErrorSink& err) {
  const bool v2 = h.version_major >= 2;
  if (h.plane_count == 0) return err.fail(IMP_ERROR_CORRUPT, "plane_count is 0");
  if (h.plane_count > lim.max_planes) {
    return err.fail(IMP_ERROR_LIMIT, "plane_count %u exceeds the limit %u", h.plane_count,
                    lim.max_planes);
  }
  if (h.level_count == 0) return err.fail(IMP_ERROR_CORRUPT, "level_count is 0");
  if (h.level_count > lim.max_levels) {
    return err.fail(IMP_ERROR_LIMIT, "level_count %u exceeds the limit %u", h.level_count,
                    lim.max_levels);
  }
  const size_t level_record_known = level_record_size_known(h);
  const struct {
    const char* name;
    uint32_t size;
    size_t known;
  } sizes[3] = {{"plane_record_size", h.plane_record_size, sizeof(pcso_plane_record)},
                {"level_record_size", h.level_record_size, level_record_known},
                {"bake_info_size", h.bake_info_size, sizeof(pcso_bake_info)}};
  for (const auto& size : sizes) {
    if (imp_result r = check_record_size(size.name, size.size, size.known, err); r != IMP_OK)
      return r;
  }
  if (v2) {
    if (imp_result r = validate_node_counts(h, lim, t, err); r != IMP_OK) return r;
  } else {
    t.level_records = uint64_t(h.plane_count) * h.level_count;  // 32-bit counts: fits
  }
  // Counts are 32-bit and limited, record sizes 32-bit, but the limits come from the caller:
  // check every product.
  const bool depth = has_depth(h);
  if (depth) {
    if (imp_result r = check_record_size("depth_record_size", h.depth_record_size,
                                         sizeof(pcso_depth_record), err);
        r != IMP_OK)
      return r;
  }
  uint64_t planes_bytes = 0, levels_bytes = 0, nodes_bytes = 0, node_planes_bytes = 0,
           depth_bytes = 0;
  if (!mul_u64(h.plane_count, h.plane_record_size, planes_bytes) ||
      !mul_u64(t.level_records, h.level_record_size, levels_bytes) ||
      !mul_u64(h.node_count, h.node_record_size, nodes_bytes) ||
      !mul_u64(t.node_planes, h.node_plane_record_size, node_planes_bytes) ||
      (depth && !mul_u64(t.level_records, h.depth_record_size, depth_bytes))) {
    return err.fail(IMP_ERROR_CORRUPT, "record table sizes overflow 64 bits");
  }
  const Region regions[6] = {{"plane records", h.planes_offset, planes_bytes},
                             {"level records", h.levels_offset, levels_bytes},
                             {"bake info", h.bake_info_offset, h.bake_info_size},
                             {"node records", h.nodes_offset, nodes_bytes},
                             {"node-plane records", h.node_planes_offset, node_planes_bytes},
                             {"depth records", h.depth_records_offset, depth_bytes}};
  const int count = depth ? 6 : v2 ? 5 : 3;
  for (int i = 0; i < count; ++i) {
    const Region& r = regions[i];
    if (r.offset < h.header_size || !range_inside(r.offset, r.size, h.records_size)) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s [offset 0x%llx, %llu B] lie outside the records [header_size %u B, "
                      "records_size %llu B]",
                      r.name, ull(r.offset), ull(r.size), h.header_size, ull(h.records_size));
    }
  }
  for (int i = 0; i < count; ++i) {
    for (int j = i + 1; j < count; ++j) {
      if (ranges_overlap(regions[i].offset, regions[i].size, regions[j].offset, regions[j].size)) {
        return err.fail(IMP_ERROR_CORRUPT,
                        "%s [offset 0x%llx, %llu B] overlap %s [offset 0x%llx, %llu B]",
                        regions[i].name, ull(regions[i].offset), ull(regions[i].size),
                        regions[j].name, ull(regions[j].offset), ull(regions[j].size));
      }
    }
  }
  if (h.payload_offset % PCSO_ALIGNMENT_2_1 != 0 || h.payload_offset < h.records_size ||
      h.payload_offset > h.file_size) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "payload_offset 0x%llx must be a multiple of %d in [records_size %llu B, "
                    "file size %llu B]",
                    ull(h.payload_offset), PCSO_ALIGNMENT_2_1, ull(h.records_size),
                    ull(h.file_size));
  }
  return IMP_OK;
}

// A box and the point its planes pass through (the header's, or a node's): finite, ordered,
// the point inside the box within rounding. `what` names it in messages.
imp_result validate_box(const char* what, const float lo[3], const float hi[3],
                        const float center[3], ErrorSink& err) {
  if (!finite3(lo) || !finite3(hi) || !finite3(center)) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: bounding box or centre is not finite", what);
  }
  for (int i = 0; i < 3; ++i) {
    if (!(lo[i] <= hi[i])) {
      return err.fail(IMP_ERROR_CORRUPT, "%s: bbox_min[%d] = %g is above bbox_max[%d] = %g", what,
                      i, double(lo[i]), i, double(hi[i]));
    }
    // The centre is the bbox centre; allow rounding.
    const double slack = 1e-4 * (double(hi[i]) - lo[i]) +
                         1e-6 * std::max(std::fabs(double(lo[i])), std::fabs(double(hi[i])));
    if (center[i] < lo[i] - slack || center[i] > hi[i] + slack) {
      return err.fail(IMP_ERROR_CORRUPT, "%s: center[%d] = %g lies outside the bbox [%g, %g]", what,
                      i, double(center[i]), double(lo[i]), double(hi[i]));
    }
  }
  return IMP_OK;
}

imp_result validate_header_fields(const pcso_file_header& h, ErrorSink& err) {
  // SPEC.md: 0 before 2.2; 2.2 knows PCSO_FLAG_DEPTH.
  const bool v2_2 = h.version_major == 2 && h.version_minor >= 2;
  const uint32_t known = v2_2 ? PCSO_KNOWN_FLAGS : 0u;
  if ((h.flags & ~known) != 0) {
    return err.fail(IMP_ERROR_CORRUPT, "header flags 0x%x: bits 0x%x are unknown in a %u.%u file",
                    h.flags, h.flags & ~known, unsigned(h.version_major),
                    unsigned(h.version_minor));
  }
  if (has_depth(h) && h.depth_level_begin > h.level_count) {
    return err.fail(IMP_ERROR_CORRUPT, "depth_level_begin %u is past level_count %u",
                    h.depth_level_begin, h.level_count);
  }
  if (imp_result r = validate_box("header", h.bbox_min, h.bbox_max, h.center, err); r != IMP_OK)
    return r;
  if (h.kernel_rule != PCSO_KERNEL_GAUSS_POW2) {
    return err.fail(IMP_ERROR_CORRUPT, "unknown kernel_rule %u", h.kernel_rule);
  }
  if (!(std::isfinite(h.sigma_scale) && h.sigma_scale > 0.0f)) {
    return err.fail(IMP_ERROR_CORRUPT, "sigma_scale %g is not a positive finite number",
                    double(h.sigma_scale));
  }
  if (!(h.covering_similarity >= 0.0f && h.covering_similarity <= 1.0001f)) {
    return err.fail(IMP_ERROR_CORRUPT, "covering_similarity %g is outside [0, 1]",
                    double(h.covering_similarity));
  }
  return IMP_OK;
}

imp_result validate_plane(uint32_t p, const pcso_plane_record& r, const OpenLimits& lim,
                          ErrorSink& err) {
  if (!finite3(r.normal) || !finite3(r.axis_u) || !finite3(r.axis_v) ||
      !std::isfinite(r.covered_area)) {
    return err.fail(IMP_ERROR_CORRUPT, "plane %u: a normal, axis or area is not finite", p);
  }
  const double tol = lim.unit_tolerance;
  const struct {
    const char* name;
    const float* v;
  } vectors[3] = {{"normal", r.normal}, {"axis_u", r.axis_u}, {"axis_v", r.axis_v}};
  for (const auto& vec : vectors) {
    const double len = length3(vec.v);
    if (std::fabs(len - 1.0) > tol) {
      return err.fail(IMP_ERROR_CORRUPT, "plane %u: %s (%g, %g, %g) has length %.6f, not 1", p,
                      vec.name, double(vec.v[0]), double(vec.v[1]), double(vec.v[2]), len);
    }
  }
  const double nu = dot3(r.normal, r.axis_u), nv = dot3(r.normal, r.axis_v),
               uv = dot3(r.axis_u, r.axis_v);
  if (std::fabs(nu) > tol || std::fabs(nv) > tol || std::fabs(uv) > tol) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "plane %u: normal and axes are not orthogonal (n.u = %g, n.v = %g, u.v = %g)",
                    p, nu, nv, uv);
  }
  // axis_v = cross(normal, axis_u): the frame is right-handed.
  const double det =
      double(r.normal[0]) *
          (double(r.axis_u[1]) * r.axis_v[2] - double(r.axis_u[2]) * r.axis_v[1]) -
      double(r.normal[1]) *
          (double(r.axis_u[0]) * r.axis_v[2] - double(r.axis_u[2]) * r.axis_v[0]) +
      double(r.normal[2]) * (double(r.axis_u[0]) * r.axis_v[1] - double(r.axis_u[1]) * r.axis_v[0]);
  if (det < 0) {
    return err.fail(IMP_ERROR_CORRUPT, "plane %u: axis_v is not cross(normal, axis_u)", p);
  }
  if (r.covered_area < 0.0f) {
    return err.fail(IMP_ERROR_CORRUPT, "plane %u: covered_area %g is negative", p,
                    double(r.covered_area));
  }
  return IMP_OK;
}

// How messages name a level: "level 3 of plane 2" in a one-node file, "node 5, level 3 of
// plane 2" in a tree.
void name_level(const imp_asset& a, uint32_t node, uint32_t plane, uint32_t level,
                char (&where)[64]) {
  if (a.node_records.size() > 1) {
    std::snprintf(where, sizeof where, "node %u, level %u of plane %u", node, level, plane);
  } else {
    std::snprintf(where, sizeof where, "level %u of plane %u", level, plane);
  }
}

// Where a level record belongs, and its name in messages.
struct LevelPlace {
  uint32_t node, plane, level;
  uint64_t index;  // of the record
  char where[64];
};

// A level's payload fields (the coverage's, or its depth channel's: `what` is "" or "depth "):
// its size for the level's size and encoding, its offset a multiple of 8, the payload in the
// payload area. Dimensions and encoding are checked before.
imp_result validate_payload(const pcso_file_header& h, const char* where, const char* what,
                            const pcso_level_record& r, ErrorSink& err) {
  if (r.encoding == PCSO_ENCODING_BC4) {
    // The exact size depends on the block map, checked with the payload (validate_bc4_map);
    // here, that the map fits and what follows it is whole blocks.
    const uint64_t map = pcso_bc4_map_size(r.width, r.height);  // <= 2^45: no overflow
    if (r.payload_size < map || (r.payload_size - map) % PCSO_BC4_BLOCK_SIZE != 0) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: %sbc4 payload_size %llu B is not the %llu B block map "
                      "of %u x %u texels plus whole %d B blocks",
                      where, what, ull(r.payload_size), ull(map), r.width, r.height,
                      PCSO_BC4_BLOCK_SIZE);
    }
  } else {
    const uint32_t bytes = pcso_encoding_texel_bytes(r.encoding);
    const uint64_t expected = uint64_t(r.width) * r.height * bytes;  // <= 2^50: no overflow
    if (r.payload_size != expected) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: %spayload_size %llu B, but %u x %u texels of %u B "
                      "need %llu B",
                      where, what, ull(r.payload_size), r.width, r.height, bytes, ull(expected));
    }
  }
  if (r.payload_offset % PCSO_ALIGNMENT_2_1 != 0) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: %spayload offset 0x%llx is not a multiple of %d", where,
                    what, ull(r.payload_offset), PCSO_ALIGNMENT_2_1);
  }
  if (r.payload_offset < h.payload_offset) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: %spayload [offset 0x%llx, %llu B] starts before the "
                    "payload area at 0x%llx",
                    where, what, ull(r.payload_offset), ull(r.payload_size), ull(h.payload_offset));
  }
  if (!range_inside(r.payload_offset, r.payload_size, h.file_size)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: %spayload [offset 0x%llx, %llu B] ends past the file "
                    "size %llu B",
                    where, what, ull(r.payload_offset), ull(r.payload_size), ull(h.file_size));
  }
  return IMP_OK;
}

imp_result validate_level(const pcso_file_header& h, const LevelPlace& at,
                          const pcso_level_record2& record, float previous_radius,
                          const OpenLimits& lim, ErrorSink& err) {
  const pcso_level_record& r = record.base;
  const uint32_t l = at.level;
  if (r.plane != at.plane || r.level != at.level || record.node != at.node) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level record %llu says node %u plane %u level %u where node %u plane %u "
                    "level %u belongs",
                    ull(at.index), record.node, r.plane, r.level, at.node, at.plane, at.level);
  }
  if (r.width == 0 || r.height == 0) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: size %u x %u is empty", at.where, r.width, r.height);
  }
  if (r.width > lim.max_level_dimension || r.height > lim.max_level_dimension) {
    return err.fail(IMP_ERROR_LIMIT, "%s: size %u x %u exceeds the limit %u", at.where, r.width,
                    r.height, lim.max_level_dimension);
  }
  if (!pcso_encoding_is_known(r.encoding)) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: unknown encoding %u", at.where, r.encoding);
  }
  if (r.encoding == PCSO_ENCODING_BC4 && h.version_major < 2) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: encoding %u (bc4) is a format 2.0 encoding, in a %u.%u file", at.where,
                    r.encoding, unsigned(h.version_major), unsigned(h.version_minor));
  }
  if (imp_result res = validate_payload(h, at.where, "", r, err); res != IMP_OK) return res;
  const float floats[5] = {r.origin_u, r.origin_v, r.texel_size, r.blur_radius, r.sigma};
  for (float f : floats) {
    if (!std::isfinite(f)) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: a mapping field is not finite (origin %g, %g, "
                      "texel_size %g, blur_radius %g, sigma %g)",
                      at.where, double(r.origin_u), double(r.origin_v), double(r.texel_size),
                      double(r.blur_radius), double(r.sigma));
    }
  }
  // texel_size >= FLT_MIN keeps 1 / texel_size finite.
  if (!(r.texel_size >= FLT_MIN)) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: texel_size %g is not positive", at.where,
                    double(r.texel_size));
  }
  const double end_u = double(r.origin_u) + double(r.width) * r.texel_size;
  const double end_v = double(r.origin_v) + double(r.height) * r.texel_size;
  if (!(std::fabs(end_u) <= FLT_MAX && std::fabs(end_v) <= FLT_MAX)) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: the texel grid overflows float", at.where);
  }
  if (r.sigma < 0.0f) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: sigma %g is negative", at.where, double(r.sigma));
  }
  if (l == 0 && r.blur_radius != 0.0f) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: blur_radius %g, expected 0", at.where,
                    double(r.blur_radius));
  }
  if (r.blur_radius < previous_radius) {
    return err.fail(IMP_ERROR_CORRUPT, "%s: blur_radius %g is below the previous level's %g",
                    at.where, double(r.blur_radius), double(previous_radius));
  }
  return IMP_OK;
}

// A BC4 payload (inside the file, its size checked by validate_level): the block map agrees
// with itself and with the payload size, so a texel fetch needs no checks (bc4.h).
imp_result validate_bc4_map(const unsigned char* payload, const char* where,
                            const pcso_level_record& r, ErrorSink& err) {
  const uint64_t blocks = pcso_bc4_block_count(r.width, r.height);
  const uint64_t groups = pcso_bc4_map_size(r.width, r.height) / sizeof(pcso_bc4_group);
  uint64_t stored = 0;
  for (uint64_t g = 0; g < groups; ++g) {
    pcso_bc4_group group;
    std::memcpy(&group, payload + g * sizeof group, sizeof group);
    const uint64_t in_group =
        std::min<uint64_t>(PCSO_BC4_GROUP_BLOCKS, blocks - g * PCSO_BC4_GROUP_BLOCKS);
    const uint64_t past = in_group == PCSO_BC4_GROUP_BLOCKS ? 0 : ~uint64_t{0} << in_group;
    if ((group.stored & group.full) != 0 || ((group.stored | group.full) & past) != 0 ||
        group.reserved != 0) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: bc4 block group %llu has stored mask 0x%016llx and "
                      "full mask 0x%016llx (reserved %u): a block both stored and full, a bit "
                      "past the %llu blocks, or reserved not 0",
                      where, ull(g), ull(group.stored), ull(group.full), group.reserved,
                      ull(blocks));
    }
    if (group.stored_before != stored) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: bc4 block group %llu says %u stored blocks before "
                      "it, the masks before it have %llu",
                      where, ull(g), group.stored_before, ull(stored));
    }
    stored += popcount64(group.stored);  // <= 2^42 blocks: no overflow
  }
  const uint64_t expected = groups * sizeof(pcso_bc4_group) + stored * PCSO_BC4_BLOCK_SIZE;
  if (r.payload_size != expected) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: bc4 payload_size %llu B, but its block map (%llu B) "
                    "lists %llu stored blocks of %d B: %llu B",
                    where, ull(r.payload_size), ull(groups * sizeof(pcso_bc4_group)), ull(stored),
                    PCSO_BC4_BLOCK_SIZE, ull(expected));
  }
  return IMP_OK;
}

// The candidate table (asset.h): built for plane sets larger than the query's chunk (one
// SSE pass over 32 normals is as cheap as a lookup), at the finest side whose lists fit the
// budget.
constexpr uint32_t kCandidateTableMinPlanes = 33;
constexpr size_t kCandidateTableBudget = 64 * 1024;  // bytes of offsets and lists per asset
constexpr uint32_t kCandidateTableSides[] = {32, 16, 8};
// Slack of the conservative bound, each far above what it covers: kCellMargin (face
// coordinates) the float rounding of the query's cell index, kAngleMargin (radians) the
// double rounding of the cell radius, kDotMargin the float rounding of the query's
// dot(d, n) (a few ulps of 1).
constexpr double kCellMargin = 1e-4;
constexpr double kAngleMargin = 1e-6;
constexpr double kDotMargin = 1e-6;

void normalize3(double v[3]) {
  const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  for (int k = 0; k < 3; ++k) v[k] /= len;
}

// The unit direction at face coordinates (u, v) of cube face `face` (asset.h).
void face_direction(uint32_t face, double u, double v, double out[3]) {
  out[face] = 1.0;
  out[(face + 1) % 3] = u;
  out[(face + 2) % 3] = v;
  normalize3(out);
}

// The lists at `side` cells per face side, or false when they would not fit the budget.
//
// Why a listed superset is enough: the query's similarity is the float dot(d, n) of a
// direction d (|d| <= 1.0001 by kCandidateMaxLength2) and the stored normal n (|n| within
// the open tolerance of 1, not 1), so with n^ = n / |n| and a the angle between the cell
// centre c and the nearer of +-n^, every d within angle r of c has
//   |dot(d, n)| <= 1.0001 |n| cos(max(0, a - r)) + kDotMargin.
// A plane is listed when that bound reaches the threshold T: with
// cos(l) = (T - kDotMargin) / (1.0001 |n|), when a <= r + l, i.e. |dot(c, n^)| >=
// cos(r + l) (cos is decreasing on [0, pi], and r + l < pi). r is the largest angle from c
// to a corner of the cell grown by kCellMargin: a cell is convex in the face plane and the
// angle to c grows outward from c there (its sublevel sets are the ellipses where cones
// about c cut the plane), so no point of the cell is farther than its farthest corner.
bool build_candidate_lists(const imp_asset& a, uint32_t side, const std::vector<double>& cos_l,
                           const std::vector<double>& sin_l,
                           const std::vector<std::array<double, 3>>& unit_normals,
                           CandidateTable& t) {
  const uint32_t P = a.plane_count;
  const size_t cells = size_t(3) * side * side;
  const size_t budget_entries =
      (kCandidateTableBudget - (cells + 1) * sizeof(uint32_t)) / sizeof(uint16_t);
  t.first.assign(cells + 1, 0);
  t.planes.clear();
  t.max_list = 0;
  const double step = 2.0 / side;
  for (uint32_t face = 0; face < 3; ++face) {
    for (uint32_t iv = 0; iv < side; ++iv) {
      for (uint32_t iu = 0; iu < side; ++iu) {
        const double u0 = -1.0 + iu * step - kCellMargin, u1 = -1.0 + (iu + 1) * step + kCellMargin;
        const double v0 = -1.0 + iv * step - kCellMargin, v1 = -1.0 + (iv + 1) * step + kCellMargin;
        double c[3];
        face_direction(face, 0.5 * (u0 + u1), 0.5 * (v0 + v1), c);
        double cos_r = 1.0;
        for (const double cu : {u0, u1}) {
          for (const double cv : {v0, v1}) {
            double corner[3];
            face_direction(face, cu, cv, corner);
            cos_r = std::min(cos_r, c[0] * corner[0] + c[1] * corner[1] + c[2] * corner[2]);
          }
        }
        const double r = std::acos(std::max(-1.0, std::min(1.0, cos_r))) + kAngleMargin;
        const double cr = std::cos(r), sr = std::sin(r);
        const size_t begin = t.planes.size();
        for (uint32_t j = 0; j < P; ++j) {
          if (cos_l[j] > 1.0) continue;  // no direction reaches T with this normal
          const std::array<double, 3>& n = unit_normals[j];
          const double similarity = std::fabs(c[0] * n[0] + c[1] * n[1] + c[2] * n[2]);
          if (similarity >= cr * cos_l[j] - sr * sin_l[j]) {  // cos(r + l)
            if (t.planes.size() == budget_entries) return false;
            t.planes.push_back(static_cast<uint16_t>(j));
          }
        }
        const size_t cell = (size_t(face) * side + iv) * side + iu;
        t.first[cell + 1] = static_cast<uint32_t>(t.planes.size());
        t.max_list = std::max(t.max_list, static_cast<uint32_t>(t.planes.size() - begin));
      }
    }
  }
  return true;
}

void build_candidate_table(imp_asset& a) {
  CandidateTable& t = a.candidates;
  t = CandidateTable{};
  const uint32_t P = a.plane_count;
  if (P < kCandidateTableMinPlanes || P > 65536) return;  // (indices are 16-bit)
  const double T = a.auto_threshold;
  std::vector<double> cos_l(P), sin_l(P);
  std::vector<std::array<double, 3>> unit_normals(P);
  for (uint32_t j = 0; j < P; ++j) {
    const pcso_plane_record& r = a.plane_records[j];
    const double len = length3(r.normal);  // validated: finite, within tolerance of 1
    for (int k = 0; k < 3; ++k) unit_normals[j][size_t(k)] = r.normal[k] / len;
    const double cl = (T - kDotMargin) / (std::sqrt(double(kCandidateMaxLength2)) * len);
    // cl <= 0: every direction may reach T (cos(r + l) <= 0 below); cl > 1: none does.
    cos_l[j] = std::max(cl, 0.0);
    sin_l[j] = cos_l[j] <= 1.0 ? std::sqrt(1.0 - cos_l[j] * cos_l[j]) : 0.0;
  }
  for (const uint32_t side : kCandidateTableSides) {
    if (build_candidate_lists(a, side, cos_l, sin_l, unit_normals, t)) {
      t.side = side;
      t.half_side = 0.5f * static_cast<float>(side);
      t.last = static_cast<float>(side) - 0.5f;
      t.threshold = a.auto_threshold;
      t.first.shrink_to_fit();
      t.planes.shrink_to_fit();
      const size_t entries = t.planes.size() + kCandidatePadding;
      t.normal_x.assign(entries, 0.0f);
      t.normal_y.assign(entries, 0.0f);
      t.normal_z.assign(entries, 0.0f);
      for (size_t i = 0; i < t.planes.size(); ++i) {
        t.normal_x[i] = a.normal_x[t.planes[i]];
        t.normal_y[i] = a.normal_y[t.planes[i]];
        t.normal_z[i] = a.normal_z[t.planes[i]];
      }
      return;
    }
  }
  t = CandidateTable{};
}

std::string bounded_string(const char* chars, size_t capacity) {
  size_t n = 0;
  while (n < capacity && chars[n] != '\0') ++n;
  return std::string(chars, n);
}

// The cull's box, diagonal and first contact margin (unpack_nodes widens it to a texel) of a
// validated box.
void unpack_box(const float lo[3], const float hi[3], const float center[3], Node& node) {
  for (int i = 0; i < 3; ++i) {
    node.box.lo[i] = lo[i];
    node.box.hi[i] = hi[i];
    node.box.center[i] = 0.5f * (lo[i] + hi[i]);
    node.center[i] = center[i];
  }
  const double dx = double(hi[0]) - lo[0], dy = double(hi[1]) - lo[1], dz = double(hi[2]) - lo[2];
  node.diagonal = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz));
  node.contact_margin = 1e-3f * node.diagonal;
}

// The per-asset fields (node 0's) and the automatic threshold, from the validated header.
void unpack_bounds(const pcso_file_header& h, imp_asset& a) {
  for (int i = 0; i < 3; ++i) {
    a.bbox_min[i] = h.bbox_min[i];
    a.bbox_max[i] = h.bbox_max[i];
    a.center[i] = h.center[i];
  }
  Node root{};
  unpack_box(h.bbox_min, h.bbox_max, h.center, root);
  a.box = root.box;
  a.diagonal = root.diagonal;
  a.contact_margin = root.contact_margin;
  a.auto_threshold = impostor::detail::auto_similarity_threshold(h.covering_similarity);
}

// A 1.x file is one node: the header's box, every level, no children.
void single_node_record(const imp_asset& a, pcso_node_record& r) {
  r = pcso_node_record{};
  std::memcpy(r.bbox_min, a.header.bbox_min, sizeof r.bbox_min);
  std::memcpy(r.bbox_max, a.header.bbox_max, sizeof r.bbox_max);
  std::memcpy(r.center, a.header.center, sizeof r.center);
  r.level_begin = 0;
  r.level_end = a.header.level_count;
  r.triangle_count = a.bake.triangle_count;
}

// One node record: its box and its own fields; where it sits in the tree is checked by
// validate_tree.
imp_result validate_node(uint32_t n, const pcso_node_record& r, const pcso_file_header& h,
                         ErrorSink& err) {
  char what[32];
  std::snprintf(what, sizeof what, "node %u", n);
  if (imp_result res = validate_box(what, r.bbox_min, r.bbox_max, r.center, err); res != IMP_OK)
    return res;
  if (n == 0 && (std::memcmp(r.bbox_min, h.bbox_min, sizeof r.bbox_min) != 0 ||
                 std::memcmp(r.bbox_max, h.bbox_max, sizeof r.bbox_max) != 0 ||
                 std::memcmp(r.center, h.center, sizeof r.center) != 0)) {
    return err.fail(IMP_ERROR_CORRUPT, "node 0: box or centre differs from the header's");
  }
  if (!(std::isfinite(r.cutover_radius) && r.cutover_radius >= 0.0f)) {
    return err.fail(IMP_ERROR_CORRUPT, "node %u: cutover_radius %g is not a finite number >= 0", n,
                    double(r.cutover_radius));
  }
  if (!(r.level_begin < r.level_end && r.level_end <= h.level_count)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "node %u: level range [%u, %u) is empty or outside [0, level_count %u]", n,
                    r.level_begin, r.level_end, h.level_count);
  }
  if (r.child_count == 0 && r.first_child != 0) {
    return err.fail(IMP_ERROR_CORRUPT, "node %u: a leaf (child_count 0) with first_child %u", n,
                    r.first_child);
  }
  return IMP_OK;
}

// The tree and the level records' partition: children after their parent and inside the
// table, every node but 0 the child of exactly one node (so no cycle), depth bounded; node
// n's level records follow node n-1's and the last ends at level_record_count.
imp_result validate_tree(const std::vector<pcso_node_record>& nodes, const pcso_file_header& h,
                         uint64_t level_records, ErrorSink& err) {
  constexpr uint32_t kNoParent = 0xFFFFFFFFu;
  const uint32_t N = static_cast<uint32_t>(nodes.size());
  std::vector<uint32_t> parent(N, kNoParent), depth(N, 0);
  uint64_t next_record = 0;
  for (uint32_t n = 0; n < N; ++n) {
    const pcso_node_record& r = nodes[n];
    if (r.first_level_record != next_record) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "node %u: first_level_record %llu, but the nodes before it hold records "
                      "[0, %llu)",
                      n, ull(r.first_level_record), ull(next_record));
    }
    // P <= 2^32, a range <= 2^32: the product fits; the sum stays <= level_records.
    const uint64_t count = uint64_t(h.plane_count) * (r.level_end - r.level_begin);
    if (count > level_records - next_record) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "node %u: level records [%llu, %llu + %llu) run past level_record_count "
                      "%llu",
                      n, ull(next_record), ull(next_record), ull(count), ull(level_records));
    }
    next_record += count;
    if (r.child_count == 0) continue;
    if (r.first_child <= n || uint64_t(r.first_child) + r.child_count > N) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "node %u: children [%u, %u + %u) must come after it and inside the %u "
                      "nodes",
                      n, r.first_child, r.first_child, r.child_count, N);
    }
    for (uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      if (parent[c] != kNoParent) {
        return err.fail(IMP_ERROR_CORRUPT, "node %u is a child of both node %u and node %u", c,
                        parent[c], n);
      }
      parent[c] = n;
      depth[c] = depth[n] + 1;  // final: n's parent comes before n
      if (depth[c] > kMaxNodeDepth) {
        return err.fail(IMP_ERROR_CORRUPT, "node %u lies at depth %u, deeper than %u", c, depth[c],
                        kMaxNodeDepth);
      }
    }
  }
  if (next_record != level_records) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "the nodes hold %llu level records but level_record_count is %llu",
                    ull(next_record), ull(level_records));
  }
  for (uint32_t n = 1; n < N; ++n) {
    if (parent[n] == kNoParent) {
      return err.fail(IMP_ERROR_CORRUPT, "node %u is the child of no node", n);
    }
  }
  return IMP_OK;
}

// Reads and validates the node records (2.0) or makes the one node of a 1.x file.
imp_result unpack_node_records(imp_asset& a, uint64_t level_records, ErrorSink& err) {
  const pcso_file_header& h = a.header;
  if (h.version_major < 2) {
    a.node_records.resize(1);
    single_node_record(a, a.node_records[0]);
    return IMP_OK;
  }
  a.node_records.resize(h.node_count);
  for (uint32_t n = 0; n < h.node_count; ++n) {
    pcso_node_record& r = a.node_records[n];
    std::memcpy(&r, a.bytes + h.nodes_offset + uint64_t(n) * h.node_record_size, sizeof r);
    if (imp_result res = validate_node(n, r, h, err); res != IMP_OK) return res;
  }
  return validate_tree(a.node_records, h, level_records, err);
}

// The covered area of node n on plane p: the node-plane record (2.0) or the plane record; and
// its depth range (2.2 with depth; else 0).
imp_result node_covered_area(const imp_asset& a, uint32_t n, uint32_t p, float& area,
                             float& depth_range, ErrorSink& err) {
  const pcso_file_header& h = a.header;
  area = a.plane_records[p].covered_area;
  depth_range = 0.0f;
  if (h.version_major < 2) return IMP_OK;
  pcso_node_plane_record r;
  const uint64_t index = uint64_t(n) * h.plane_count + p;
  std::memcpy(&r, a.bytes + h.node_planes_offset + index * h.node_plane_record_size, sizeof r);
  if (!(std::isfinite(r.covered_area) && r.covered_area >= 0.0f)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "node %u, plane %u: covered_area %g is not a finite number "
                    ">= 0",
                    n, p, double(r.covered_area));
  }
  if (n == 0 && r.covered_area != area) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "node 0, plane %u: covered_area %g differs from the plane record's %g", p,
                    double(r.covered_area), double(area));
  }
  area = r.covered_area;
  if (!has_depth(h)) return IMP_OK;
  if (!(std::isfinite(r.depth_range) && r.depth_range >= 0.0f)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "node %u, plane %u: depth_range %g is not a finite number >= 0", n, p,
                    double(r.depth_range));
  }
  depth_range = r.depth_range;
  return IMP_OK;
}

// The in-memory node of a validated record; its planes are asset.planes[n * P, (n + 1) * P).
void unpack_node(const pcso_node_record& r, uint32_t n, uint32_t P, Node& node) {
  unpack_box(r.bbox_min, r.bbox_max, r.center, node);
  node.cutover_radius = r.cutover_radius;
  node.first_child = r.first_child;
  node.child_count = r.child_count;
  node.first_plane = n * P;
  node.level_begin = r.level_begin;
  node.level_end = r.level_end;
}

// The query's view of plane p of a node (its levels follow).
void unpack_plane(const pcso_plane_record& pr, float covered_area, uint32_t index,
                  uint64_t first_level, imp_asset& a) {
  detail::Plane& plane = a.planes[index];
  for (int k = 0; k < 3; ++k) {
    plane.frame[k][0] = pr.normal[k];
    plane.frame[k][1] = pr.axis_u[k];
    plane.frame[k][2] = pr.axis_v[k];
    plane.frame[k][3] = 0.0f;
  }
  plane.covered_area = covered_area;
  plane.first_level = static_cast<uint32_t>(first_level);
}

// The query's view of one validated level record: texel mapping in scalar and SIMD forms.
void unpack_level(const imp_asset& a, const pcso_level_record& lr, detail::Level& level) {
  level.texels = a.bytes + lr.payload_offset;
  level.encoding = lr.encoding;
  level.width = static_cast<int32_t>(lr.width);
  level.height = static_cast<int32_t>(lr.height);
  level.origin_u = lr.origin_u;
  level.origin_v = lr.origin_v;
  level.texel_size = lr.texel_size;
  level.inv_texel = 1.0f / lr.texel_size;
  level.width_f = static_cast<float>(lr.width);
  level.height_f = static_cast<float>(lr.height);
  level.last_x = static_cast<float>(lr.width - 1);
  level.last_y = static_cast<float>(lr.height - 1);
  level.offset_u = -lr.origin_u * level.inv_texel - 0.5f;
  level.offset_v = -lr.origin_v * level.inv_texel - 0.5f;
  level.radius = lr.blur_radius;
  level.stride = lr.width;
  level.blocks = nullptr;
  if (lr.encoding == PCSO_ENCODING_BC4) {
    level.stride = (uint64_t{lr.width} + 3) / 4;
    level.blocks = level.texels + pcso_bc4_map_size(lr.width, lr.height);
  }
  const float scale4[4] = {0.0f, level.inv_texel, level.inv_texel, 0.0f};
  const float offset4[4] = {0.0f, level.offset_u, level.offset_v, 0.0f};
  const float last4[4] = {0.0f, level.last_x, level.last_y, 0.0f};
  std::memcpy(level.scale4, scale4, sizeof scale4);
  std::memcpy(level.offset4, offset4, sizeof offset4);
  std::memcpy(level.last4, last4, sizeof last4);
}

// The plane's radii that depend on its unpacked levels (count of them, Plane::levels[k]
// being level level_begin + k of the pyramid).
void finish_plane(uint32_t index, uint32_t count, imp_asset& a) {
  detail::Plane& plane = a.planes[index];
  const detail::Level* levels = &a.levels[plane.first_level];
  const detail::Level& top = levels[count - 1];
  plane.top_radius = top.radius;
  plane.wide_radius = std::max(top.radius, 0.5f * top.texel_size);
  const float radius1 = count > 1 ? levels[1].radius : 0.0f;
  plane.inv_radius1 = radius1 >= FLT_MIN ? 1.0f / radius1 : 0.0f;
  plane.levels = levels;
}

// The plane's depth channel (2.2 with depth): its levels beside the coverage's, from the first
// one at or above depth_level_begin; none when the node stores no such level.
void finish_plane_depth(const Node& node, float depth_range, uint32_t index, imp_asset& a) {
  detail::Plane& plane = a.planes[index];
  plane.depth = nullptr;
  plane.depth_first = 0;
  plane.depth_range = depth_range;
  if (a.depth_levels.empty()) return;
  const uint32_t begin = std::max(node.level_begin, a.header.depth_level_begin);
  if (begin >= node.level_end) return;
  plane.depth = &a.depth_levels[plane.first_level];
  plane.depth_first = begin - node.level_begin;
}

// Running sums over the levels validated so far, checked against the file and the limits.
struct LevelTotals {
  uint64_t payload = 0, texels = 0;
  uint64_t payload_end = 0;  // 2.1: where the last payload ended
};

// Reads one level record into the 2.0 form: the 1.0 fields (1.x, node 0), the 2.0 record, or
// the 2.1 record with the place it stands for (`at`: its node, plane and level).
void read_level_record(const imp_asset& a, const LevelPlace& at, pcso_level_record2& record) {
  const pcso_file_header& h = a.header;
  const unsigned char* bytes = a.bytes + h.levels_offset + at.index * h.level_record_size;
  record = pcso_level_record2{};
  if (!packs_payloads(h)) {
    std::memcpy(&record, bytes, h.version_major < 2 ? sizeof record.base : sizeof record);
    return;
  }
  pcso_level_record2_1 packed;
  std::memcpy(&packed, bytes, sizeof packed);
  record.base = pcso_level_record_unpack(&packed, at.plane, at.level);
  record.node = at.node;
}

// 2.1 payloads follow one another in record order: each starts at or after the end of the one
// before (so no two overlap). `end` is where the previous one ended (0 before the first).
imp_result check_payload_order(const LevelPlace& at, const pcso_level_record& r, uint64_t& end,
                               ErrorSink& err) {
  if (r.payload_offset < end) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: payload [offset 0x%llx, %llu B] starts before the end 0x%llx of the "
                    "previous level's (2.1 payloads follow one another in record order)",
                    at.where, ull(r.payload_offset), ull(r.payload_size), ull(end));
  }
  end = r.payload_offset + r.payload_size;  // validated inside the file: no overflow
  return IMP_OK;
}

// The level's coverage record with its depth record's payload fields: the depth channel has
// the coverage's grid and encoding.
pcso_level_record depth_level_record(const pcso_level_record& coverage,
                                     const pcso_depth_record& d) {
  pcso_level_record r = coverage;
  r.payload_offset = d.payload_offset;
  r.payload_size = d.payload_size;
  r.payload_checksum = d.payload_checksum;
  return r;
}

// The depth record of a validated level (2.2 with depth): zero below depth_level_begin, else
// a payload of the coverage's rules right after the coverage's; unpacked beside the level.
imp_result unpack_depth(const LevelPlace& at, const pcso_level_record& lr, LevelTotals& totals,
                        imp_asset& a, ErrorSink& err) {
  const pcso_file_header& h = a.header;
  pcso_depth_record& d = a.depth_records[at.index];
  std::memcpy(&d, a.bytes + h.depth_records_offset + at.index * h.depth_record_size, sizeof d);
  if (at.level < h.depth_level_begin) {
    if (d.payload_offset != 0 || d.payload_size != 0 || d.payload_checksum != 0) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: depth record [offset 0x%llx, %llu B, checksum 0x%016llx] is not zero "
                      "below depth_level_begin %u",
                      at.where, ull(d.payload_offset), ull(d.payload_size), ull(d.payload_checksum),
                      h.depth_level_begin);
    }
    return IMP_OK;
  }
  const pcso_level_record r = depth_level_record(lr, d);
  if (imp_result res = validate_payload(h, at.where, "depth ", r, err); res != IMP_OK) return res;
  char where[80];
  std::snprintf(where, sizeof where, "%s (depth)", at.where);
  LevelPlace depth_at = at;
  std::memcpy(depth_at.where, where, sizeof depth_at.where);
  depth_at.where[sizeof depth_at.where - 1] = '\0';
  if (imp_result res = check_payload_order(depth_at, r, totals.payload_end, err); res != IMP_OK)
    return res;
  if (r.encoding == PCSO_ENCODING_BC4) {
    if (imp_result res = validate_bc4_map(a.bytes + r.payload_offset, where, r, err); res != IMP_OK)
      return res;
  }
  totals.payload += r.payload_size;  // as the coverage's: no overflow
  if (totals.payload > h.file_size - h.payload_offset) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "%s: payloads so far total %llu B, more than the %llu B of the payload area",
                    where, ull(totals.payload), ull(h.file_size - h.payload_offset));
  }
  unpack_level(a, r, a.depth_levels[at.index]);
  return IMP_OK;
}

// Reads, validates and unpacks the level records of plane p of node n.
imp_result unpack_levels(uint32_t n, uint32_t p, const OpenLimits& lim, LevelTotals& totals,
                         imp_asset& a, ErrorSink& err) {
  const pcso_file_header& h = a.header;
  const pcso_node_record& node = a.node_records[n];
  const uint32_t count = node.level_end - node.level_begin;
  const uint64_t first = node.first_level_record + uint64_t(p) * count;
  float previous_radius = 0.0f;
  for (uint32_t k = 0; k < count; ++k) {
    LevelPlace at{n, p, node.level_begin + k, first + k, {}};
    name_level(a, n, p, at.level, at.where);
    pcso_level_record2& record = a.level_records[at.index];
    read_level_record(a, at, record);
    if (imp_result r = validate_level(h, at, record, previous_radius, lim, err); r != IMP_OK)
      return r;
    const pcso_level_record& lr = record.base;
    if (packs_payloads(h)) {
      if (imp_result r = check_payload_order(at, lr, totals.payload_end, err); r != IMP_OK)
        return r;
    }
    if (lr.encoding == PCSO_ENCODING_BC4) {
      if (imp_result r = validate_bc4_map(a.bytes + lr.payload_offset, at.where, lr, err);
          r != IMP_OK)
        return r;
    }
    previous_radius = lr.blur_radius;
    totals.payload += lr.payload_size;  // each <= file size, at most 2^37 of them: no overflow
    if (totals.payload > h.file_size - h.payload_offset) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s: payloads so far total %llu B, more than the %llu B of the payload "
                      "area",
                      at.where, ull(totals.payload), ull(h.file_size - h.payload_offset));
    }
    totals.texels += uint64_t(lr.width) * lr.height;  // each <= 2^48: no overflow
    if (totals.texels > lim.max_total_texels) {
      return err.fail(IMP_ERROR_LIMIT,
                      "%s: the levels so far hold %llu texels, over the limit of %llu", at.where,
                      ull(totals.texels), ull(lim.max_total_texels));
    }
    unpack_level(a, lr, a.levels[at.index]);
    a.encoding = at.index == 0 || a.encoding == lr.encoding ? lr.encoding : 0u;
    if (has_depth(h)) {
      if (imp_result r = unpack_depth(at, lr, totals, a, err); r != IMP_OK) return r;
    }
  }
  return IMP_OK;
}

// Every node's planes and levels, node by node, plane by plane.
imp_result unpack_nodes(const OpenLimits& lim, imp_asset& a, ErrorSink& err) {
  const uint32_t P = a.plane_count;
  const uint32_t N = static_cast<uint32_t>(a.node_records.size());
  a.nodes.resize(N);
  a.node_bounds.reset(new imp_asset::NodeBound[N]);
  a.planes.resize(size_t(N) * P);
  LevelTotals totals;
  for (uint32_t n = 0; n < N; ++n) {
    const pcso_node_record& nr = a.node_records[n];
    unpack_node(nr, n, P, a.nodes[n]);
    const uint32_t count = nr.level_end - nr.level_begin;
    for (uint32_t p = 0; p < P; ++p) {
      float area = 0.0f, depth_range = 0.0f;
      if (imp_result r = node_covered_area(a, n, p, area, depth_range, err); r != IMP_OK) return r;
      const uint32_t index = n * P + p;
      unpack_plane(a.plane_records[p], area, index, nr.first_level_record + uint64_t(p) * count, a);
      if (imp_result r = unpack_levels(n, p, lim, totals, a, err); r != IMP_OK) return r;
      finish_plane(index, count, a);
      finish_plane_depth(a.nodes[n], depth_range, index, a);
      // An end within a texel of the finest level the node stores is one its impostor
      // cannot tell from an end on the surface: the contact margin is at least that texel.
      Node& node = a.nodes[n];
      node.contact_margin = std::max(node.contact_margin, a.planes[index].levels[0].texel_size);
    }
  }
  a.contact_margin = a.nodes[0].contact_margin;
  return IMP_OK;
}

// Node n's polytope (object_bound.h), from the first level it stores of each plane (of the
// first kBoundPlanes planes: fewer slabs bound the mesh as surely, and the cut's cost grows
// with the slabs times the vertices); empty when it is degenerate.
constexpr uint32_t kBoundPlanes = 256;
MeshBound build_object_bound(const imp_asset& a, uint32_t node) {
  std::vector<Slab> slabs;
  const Node& n = a.nodes[node];
  for (uint32_t p = 0; p < std::min(a.plane_count, kBoundPlanes); ++p) {
    const pcso_plane_record& pr = a.plane_records[p];
    const Level& l = a.planes[n.first_plane + p].levels[0];
    grid_slabs(n.center, pr.axis_u, pr.axis_v, l.origin_u, l.origin_v, l.texel_size,
               uint32_t(l.width), uint32_t(l.height), l.radius, n.diagonal, slabs);
  }
  return bound_mesh(n.box.lo, n.box.hi, slabs);
}

// A BC4 level's texels, one byte each, row-major, into `out` (width x height bytes).
void decode_bc4_level(const Level& level, unsigned char* out) {
  const uint32_t width = uint32_t(level.width), height = uint32_t(level.height);
  for (uint32_t by = 0; by < (height + 3) / 4; ++by) {
    for (uint32_t bx = 0; bx < (width + 3) / 4; ++bx) {
      uint8_t block[16];
      bc4_decode_block(bc4_block(level.texels, level.blocks, uint64_t{by} * level.stride + bx),
                       block);
      const uint32_t columns = std::min(4u, width - 4 * bx);  // partial blocks at the edges
      for (uint32_t y = 4 * by; y < std::min(4 * by + 4, height); ++y) {
        unsigned char* row = out + uint64_t{y} * width + 4 * bx;
        if (columns == 4) {
          std::memcpy(row, block + (y % 4) * 4, 4);
        } else {
          for (uint32_t x = 0; x < columns; ++x) row[x] = block[(y % 4) * 4 + x];
        }
      }
    }
  }
}

// IMP_OPEN_DECODE_BLOCKS: every BC4 level, coverage and depth, decoded into a.decoded, its
// Level turned into a UNORM8 level over the copy (grid and mapping unchanged). The palette
// values are the bytes a UNORM8 level would store for them, and the query reads both kinds of
// byte taps alike, so the answers are the same bit for bit.
void decode_block_levels(imp_asset& a) {
  uint64_t bytes = 0;
  for (const std::vector<Level>* levels : {&a.levels, &a.depth_levels}) {
    for (const Level& l : *levels) {
      if (l.encoding == PCSO_ENCODING_BC4) bytes += uint64_t(l.width) * uint64_t(l.height);
    }
  }
  if (bytes == 0) return;
  a.decoded.reset(new unsigned char[bytes]);  // at most twice max_total_texels
  unsigned char* at = a.decoded.get();
  for (std::vector<Level>* levels : {&a.levels, &a.depth_levels}) {
    for (Level& l : *levels) {
      if (l.encoding != PCSO_ENCODING_BC4) continue;
      decode_bc4_level(l, at);
      l.texels = at;
      l.stride = uint64_t(l.width);
      l.blocks = nullptr;
      l.encoding = PCSO_ENCODING_UNORM8;
      at += uint64_t(l.width) * uint64_t(l.height);
    }
  }
  a.encoding = a.levels[0].encoding;
  for (const Level& l : a.levels) {
    if (l.encoding != a.encoding) a.encoding = 0;
  }
}

}  // namespace

const MeshBound& object_bound(const imp_asset& a, uint32_t node) {
  imp_asset::NodeBound& b = a.node_bounds[node];
  if (b.ready.load(std::memory_order_acquire)) return b.bound;
  std::call_once(b.once, [&a, &b, node] { b.bound = build_object_bound(a, node); });
  b.ready.store(true, std::memory_order_release);
  return b.bound;
}

imp_result resolve_open_options(const imp_open_options* options, OpenLimits& limits,
                                ErrorSink& err) {
  imp_open_options o = imp_open_options_default();
  if (options != nullptr) {
    if (options->struct_size < 2 * sizeof(uint32_t)) {
      return err.fail(IMP_ERROR_INVALID_ARGUMENT,
                      "imp_open_options.struct_size %u is too small; start from "
                      "imp_open_options_default()",
                      options->struct_size);
    }
    // Fields beyond what the caller's header knows keep their defaults.
    std::memcpy(&o, options, std::min<size_t>(options->struct_size, sizeof o));
    o.struct_size = sizeof o;
  }
  if (o.max_planes == 0 || o.max_levels == 0 || o.max_level_dimension == 0) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT,
                    "imp_open_options limits must be positive (max_planes %u, max_levels %u, "
                    "max_level_dimension %u)",
                    o.max_planes, o.max_levels, o.max_level_dimension);
  }
  if (!(o.unit_tolerance >= 0.0f && o.unit_tolerance <= 0.5f)) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT,
                    "imp_open_options.unit_tolerance %g is outside [0, 0.5]",
                    double(o.unit_tolerance));
  }
  limits.flags = o.flags;
  limits.max_planes = o.max_planes;
  limits.max_levels = o.max_levels;
  limits.max_level_dimension = std::min(o.max_level_dimension, kMaxLevelDimensionCap);
  limits.max_file_size =
      o.max_file_size != 0 ? o.max_file_size : imp_open_options_default().max_file_size;
  limits.max_total_texels =
      o.max_total_texels != 0 ? o.max_total_texels : imp_open_options_default().max_total_texels;
  limits.max_nodes = o.max_nodes != 0 ? o.max_nodes : imp_open_options_default().max_nodes;
  limits.unit_tolerance = o.unit_tolerance;
  return IMP_OK;
}

imp_result validate_and_unpack(imp_asset& a, const OpenLimits& lim, ErrorSink& err) {
  if (imp_result r = validate_identity(a, err); r != IMP_OK) return r;
  if (a.size < sizeof(pcso_file_header)) {
    return err.fail(IMP_ERROR_TRUNCATED, "file is %llu B, shorter than the %zu B header",
                    ull(a.size), sizeof(pcso_file_header));
  }
  pcso_file_header& h = a.header;
  std::memcpy(&h, a.bytes, sizeof h);
  Tables tables;
  if (imp_result r = validate_sizes(a, h, lim, err); r != IMP_OK) return r;
  if (imp_result r = validate_checksum(a, h, err); r != IMP_OK) return r;
  if (imp_result r = validate_regions(h, lim, tables, err); r != IMP_OK) return r;
  if (imp_result r = validate_header_fields(h, err); r != IMP_OK) return r;

  const uint32_t P = h.plane_count;
  a.plane_count = P;
  a.level_count = h.level_count;
  unpack_bounds(h, a);
  std::memcpy(&a.bake, a.bytes + h.bake_info_offset, sizeof a.bake);
  a.source_name = bounded_string(a.bake.source_name, PCSO_SOURCE_NAME_SIZE);
  a.tool_version = bounded_string(a.bake.tool_version, PCSO_TOOL_VERSION_SIZE);

  a.plane_records.resize(P);
  const size_t padded = (size_t(P) + 3) / 4 * 4;  // the query reads normals 4 at a time
  a.normal_x.assign(padded, 0.0f);
  a.normal_y.assign(padded, 0.0f);
  a.normal_z.assign(padded, 0.0f);
  for (uint32_t p = 0; p < P; ++p) {
    pcso_plane_record& pr = a.plane_records[p];
    std::memcpy(&pr, a.bytes + h.planes_offset + uint64_t(p) * h.plane_record_size, sizeof pr);
    if (imp_result r = validate_plane(p, pr, lim, err); r != IMP_OK) return r;
    a.normal_x[p] = pr.normal[0];
    a.normal_y[p] = pr.normal[1];
    a.normal_z[p] = pr.normal[2];
  }
  if (imp_result r = unpack_node_records(a, tables.level_records, err); r != IMP_OK) return r;
  a.level_records.resize(tables.level_records);
  a.levels.resize(tables.level_records);
  if (has_depth(h)) {
    a.depth_records.resize(tables.level_records);
    a.depth_levels.resize(tables.level_records);
  }
  if (imp_result r = unpack_nodes(lim, a, err); r != IMP_OK) return r;

  build_candidate_table(a);

  if (lim.flags & IMP_OPEN_VERIFY_PAYLOADS) {
    if (imp_result r = verify_payloads(a, err); r != IMP_OK) return r;
  }
  if (lim.flags & IMP_OPEN_DECODE_BLOCKS) decode_block_levels(a);
  return IMP_OK;
}

namespace {

// SPEC.md: in a file of a minor version this reader knows, every byte after the records that
// no payload covers is zero padding. Neither checksum covers it, so this is what catches a
// damaged or appended-to gap. (A newer minor version may keep data there.)
imp_result verify_padding(const imp_asset& a, ErrorSink& err) {
  const uint16_t known_minor =
      a.header.version_major < 2 ? PCSO_VERSION_1_MINOR : PCSO_VERSION_2_MINOR;
  if (a.header.version_minor > known_minor) return IMP_OK;
  std::vector<std::pair<uint64_t, uint64_t>> covered;  // payload [begin, end)
  covered.reserve(a.level_records.size());
  for (const pcso_level_record2& record : a.level_records) {
    const pcso_level_record& r = record.base;
    covered.emplace_back(r.payload_offset, r.payload_offset + r.payload_size);
  }
  for (const pcso_depth_record& d : a.depth_records) {
    if (d.payload_size != 0)
      covered.emplace_back(d.payload_offset, d.payload_offset + d.payload_size);
  }
  std::sort(covered.begin(), covered.end());
  uint64_t at = a.header.records_size;
  auto check_gap = [&](uint64_t begin, uint64_t end) {
    for (uint64_t i = begin; i < end; ++i) {
      if (a.bytes[i] != 0) {
        return err.fail(IMP_ERROR_CORRUPT,
                        "byte 0x%llx (in padding [0x%llx, 0x%llx) that no payload covers) is "
                        "0x%02x, not zero",
                        ull(i), ull(begin), ull(end), unsigned(a.bytes[i]));
      }
    }
    return IMP_OK;
  };
  for (const auto& [begin, end] : covered) {
    if (begin > at) {
      if (imp_result r = check_gap(at, begin); r != IMP_OK) return r;
    }
    at = std::max(at, end);
  }
  return at < a.size ? check_gap(at, a.size) : IMP_OK;
}

// One payload (a level's coverage, or its depth channel: `what` "" or "depth "): its checksum,
// and half and float texels in [0, 1].
// `payload` is the file's bytes at the record's offset (not the level's texels, which
// IMP_OPEN_DECODE_BLOCKS may have decoded elsewhere).
imp_result verify_payload(const pcso_level_record& r, const unsigned char* payload,
                          const char* where, const char* what, ErrorSink& err) {
  const uint64_t computed = imp_checksum64(payload, static_cast<size_t>(r.payload_size), 0);
  if (computed != r.payload_checksum) {
    return err.fail(IMP_ERROR_CHECKSUM,
                    "%s: %spayload [offset 0x%llx, %llu B] has checksum "
                    "0x%016llx, the record says 0x%016llx",
                    where, what, ull(r.payload_offset), ull(r.payload_size), ull(computed),
                    ull(r.payload_checksum));
  }
  if (r.encoding == PCSO_ENCODING_HALF || r.encoding == PCSO_ENCODING_FLOAT) {
    const uint64_t texels = uint64_t(r.width) * r.height;
    for (uint64_t i = 0; i < texels; ++i) {
      const float value = decode_texel_any(r.encoding, payload, i);
      if (!(value >= 0.0f && value <= 1.0f)) {
        return err.fail(IMP_ERROR_CORRUPT, "%s: %stexel (%llu, %llu) = %g is outside [0, 1]", where,
                        what, ull(i % r.width), ull(i / r.width), double(value));
      }
    }
  }
  return IMP_OK;
}

}  // namespace

imp_result verify_payloads(const imp_asset& a, ErrorSink& err) {
  for (size_t index = 0; index < a.level_records.size(); ++index) {
    const pcso_level_record& r = a.level_records[index].base;
    char where[64];
    name_level(a, a.level_records[index].node, r.plane, r.level, where);
    if (imp_result res = verify_payload(r, a.bytes + r.payload_offset, where, "", err);
        res != IMP_OK)
      return res;
    if (a.depth_records.empty() || a.depth_records[index].payload_size == 0) continue;
    const pcso_level_record d = depth_level_record(r, a.depth_records[index]);
    if (imp_result res = verify_payload(d, a.bytes + d.payload_offset, where, "depth ", err);
        res != IMP_OK)
      return res;
  }
  return verify_padding(a, err);
}

}  // namespace impostor::detail
