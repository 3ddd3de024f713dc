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
#include "checksum.h"
#include "query.h"
#include "texel_decode.h"

namespace impostor::detail {
namespace {

// Hard caps, independent of the options: level sides stay exact in float and in the 32-bit
// indices of the sampler.
constexpr uint32_t kMaxLevelDimensionCap = 1u << 24;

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
                    "file version %u.%u: this reader supports major version %d (any minor)",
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

imp_result validate_regions(const pcso_file_header& h, const OpenLimits& lim, ErrorSink& err) {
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
  if (h.plane_record_size < sizeof(pcso_plane_record)) {
    return err.fail(IMP_ERROR_CORRUPT, "plane_record_size %u B is smaller than %zu B",
                    h.plane_record_size, sizeof(pcso_plane_record));
  }
  if (h.level_record_size < sizeof(pcso_level_record)) {
    return err.fail(IMP_ERROR_CORRUPT, "level_record_size %u B is smaller than %zu B",
                    h.level_record_size, sizeof(pcso_level_record));
  }
  if (h.bake_info_size < sizeof(pcso_bake_info)) {
    return err.fail(IMP_ERROR_CORRUPT, "bake_info_size %u B is smaller than %zu B",
                    h.bake_info_size, sizeof(pcso_bake_info));
  }
  // Counts are 32-bit and limited, record sizes 32-bit: the products fit in 64 bits, but the
  // limits come from the caller, so check anyway.
  uint64_t planes_bytes, level_count_total, levels_bytes;
  if (!mul_u64(h.plane_count, h.plane_record_size, planes_bytes) ||
      !mul_u64(h.plane_count, h.level_count, level_count_total) ||
      !mul_u64(level_count_total, h.level_record_size, levels_bytes)) {
    return err.fail(IMP_ERROR_CORRUPT, "record table sizes overflow 64 bits");
  }
  const Region regions[3] = {{"plane records", h.planes_offset, planes_bytes},
                             {"level records", h.levels_offset, levels_bytes},
                             {"bake info", h.bake_info_offset, h.bake_info_size}};
  for (const Region& r : regions) {
    if (r.offset < h.header_size || !range_inside(r.offset, r.size, h.records_size)) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "%s [offset 0x%llx, %llu B] lie outside the records [header_size %u B, "
                      "records_size %llu B]",
                      r.name, ull(r.offset), ull(r.size), h.header_size, ull(h.records_size));
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      if (ranges_overlap(regions[i].offset, regions[i].size, regions[j].offset, regions[j].size)) {
        return err.fail(IMP_ERROR_CORRUPT,
                        "%s [offset 0x%llx, %llu B] overlap %s [offset 0x%llx, %llu B]",
                        regions[i].name, ull(regions[i].offset), ull(regions[i].size),
                        regions[j].name, ull(regions[j].offset), ull(regions[j].size));
      }
    }
  }
  if (h.payload_offset % PCSO_ALIGNMENT != 0 || h.payload_offset < h.records_size ||
      h.payload_offset > h.file_size) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "payload_offset 0x%llx must be a multiple of %d in [records_size %llu B, "
                    "file size %llu B]",
                    ull(h.payload_offset), PCSO_ALIGNMENT, ull(h.records_size), ull(h.file_size));
  }
  return IMP_OK;
}

imp_result validate_header_fields(const pcso_file_header& h, ErrorSink& err) {
  if (h.flags != 0) {  // SPEC.md: 0 in version 1
    return err.fail(IMP_ERROR_CORRUPT, "header flags 0x%x, expected 0", h.flags);
  }
  if (!finite3(h.bbox_min) || !finite3(h.bbox_max) || !finite3(h.center)) {
    return err.fail(IMP_ERROR_CORRUPT, "bounding box or centre is not finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (!(h.bbox_min[i] <= h.bbox_max[i])) {
      return err.fail(IMP_ERROR_CORRUPT, "bbox_min[%d] = %g is above bbox_max[%d] = %g", i,
                      double(h.bbox_min[i]), i, double(h.bbox_max[i]));
    }
    // The centre is the bbox centre; allow rounding.
    const double slack =
        1e-4 * (double(h.bbox_max[i]) - h.bbox_min[i]) +
        1e-6 * std::max(std::fabs(double(h.bbox_min[i])), std::fabs(double(h.bbox_max[i])));
    if (h.center[i] < h.bbox_min[i] - slack || h.center[i] > h.bbox_max[i] + slack) {
      return err.fail(IMP_ERROR_CORRUPT, "center[%d] = %g lies outside the bbox [%g, %g]", i,
                      double(h.center[i]), double(h.bbox_min[i]), double(h.bbox_max[i]));
    }
  }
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

imp_result validate_level(const pcso_file_header& h, uint32_t p, uint32_t l,
                          const pcso_level_record& r, float previous_radius, const OpenLimits& lim,
                          ErrorSink& err) {
  if (r.plane != p || r.level != l) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level record %llu says plane %u level %u where plane %u level %u belongs",
                    ull(uint64_t(p) * h.level_count + l), r.plane, r.level, p, l);
  }
  if (r.width == 0 || r.height == 0) {
    return err.fail(IMP_ERROR_CORRUPT, "level %u of plane %u: size %u x %u is empty", l, p, r.width,
                    r.height);
  }
  if (r.width > lim.max_level_dimension || r.height > lim.max_level_dimension) {
    return err.fail(IMP_ERROR_LIMIT, "level %u of plane %u: size %u x %u exceeds the limit %u", l,
                    p, r.width, r.height, lim.max_level_dimension);
  }
  const uint32_t bytes = pcso_encoding_texel_bytes(r.encoding);
  if (bytes == 0) {
    return err.fail(IMP_ERROR_CORRUPT, "level %u of plane %u: unknown encoding %u", l, p,
                    r.encoding);
  }
  const uint64_t expected = uint64_t(r.width) * r.height * bytes;  // <= 2^50: no overflow
  if (r.payload_size != expected) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level %u of plane %u: payload_size %llu B, but %u x %u texels of %u B "
                    "need %llu B",
                    l, p, ull(r.payload_size), r.width, r.height, bytes, ull(expected));
  }
  if (r.payload_offset % PCSO_ALIGNMENT != 0) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level %u of plane %u: payload offset 0x%llx is not a multiple of %d", l, p,
                    ull(r.payload_offset), PCSO_ALIGNMENT);
  }
  if (r.payload_offset < h.payload_offset) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level %u of plane %u: payload [offset 0x%llx, %llu B] starts before the "
                    "payload area at 0x%llx",
                    l, p, ull(r.payload_offset), ull(r.payload_size), ull(h.payload_offset));
  }
  if (!range_inside(r.payload_offset, r.payload_size, h.file_size)) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level %u of plane %u: payload [offset 0x%llx, %llu B] ends past the file "
                    "size %llu B",
                    l, p, ull(r.payload_offset), ull(r.payload_size), ull(h.file_size));
  }
  const float floats[5] = {r.origin_u, r.origin_v, r.texel_size, r.blur_radius, r.sigma};
  for (float f : floats) {
    if (!std::isfinite(f)) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "level %u of plane %u: a mapping field is not finite (origin %g, %g, "
                      "texel_size %g, blur_radius %g, sigma %g)",
                      l, p, double(r.origin_u), double(r.origin_v), double(r.texel_size),
                      double(r.blur_radius), double(r.sigma));
    }
  }
  // texel_size >= FLT_MIN keeps 1 / texel_size finite.
  if (!(r.texel_size >= FLT_MIN)) {
    return err.fail(IMP_ERROR_CORRUPT, "level %u of plane %u: texel_size %g is not positive", l, p,
                    double(r.texel_size));
  }
  const double end_u = double(r.origin_u) + double(r.width) * r.texel_size;
  const double end_v = double(r.origin_v) + double(r.height) * r.texel_size;
  if (!(std::fabs(end_u) <= FLT_MAX && std::fabs(end_v) <= FLT_MAX)) {
    return err.fail(IMP_ERROR_CORRUPT, "level %u of plane %u: the texel grid overflows float", l,
                    p);
  }
  if (r.sigma < 0.0f) {
    return err.fail(IMP_ERROR_CORRUPT, "level %u of plane %u: sigma %g is negative", l, p,
                    double(r.sigma));
  }
  if (l == 0 && r.blur_radius != 0.0f) {
    return err.fail(IMP_ERROR_CORRUPT, "level 0 of plane %u: blur_radius %g, expected 0", p,
                    double(r.blur_radius));
  }
  if (r.blur_radius < previous_radius) {
    return err.fail(IMP_ERROR_CORRUPT,
                    "level %u of plane %u: blur_radius %g is below the previous level's %g", l, p,
                    double(r.blur_radius), double(previous_radius));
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

// The box, its diagonal and the automatic threshold, from the validated header.
void unpack_bounds(const pcso_file_header& h, imp_asset& a) {
  for (int i = 0; i < 3; ++i) {
    a.bbox_min[i] = h.bbox_min[i];
    a.bbox_max[i] = h.bbox_max[i];
    a.center[i] = h.center[i];
    a.box.lo[i] = h.bbox_min[i];
    a.box.hi[i] = h.bbox_max[i];
    a.box.center[i] = 0.5f * (h.bbox_min[i] + h.bbox_max[i]);
  }
  const double dx = double(h.bbox_max[0]) - h.bbox_min[0],
               dy = double(h.bbox_max[1]) - h.bbox_min[1],
               dz = double(h.bbox_max[2]) - h.bbox_min[2];
  a.diagonal = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz));
  a.contact_margin = 1e-3f * a.diagonal;
  a.auto_threshold = impostor::detail::auto_similarity_threshold(h.covering_similarity);
}

// A 1.x file is one node: the whole asset, its levels [0, L).
void unpack_single_node(imp_asset& a) {
  detail::Node n{};
  n.box = a.box;
  for (int i = 0; i < 3; ++i) n.center[i] = a.center[i];
  n.diagonal = a.diagonal;
  n.contact_margin = a.contact_margin;
  n.level_begin = 0;
  n.level_end = a.level_count;
  a.nodes.assign(1, n);
}

// The query's view of one validated plane record (its levels follow).
void unpack_plane(const pcso_plane_record& pr, uint32_t p, uint32_t L, imp_asset& a) {
  detail::Plane& plane = a.planes[p];
  for (int k = 0; k < 3; ++k) {
    plane.frame[k][0] = pr.normal[k];
    plane.frame[k][1] = pr.axis_u[k];
    plane.frame[k][2] = pr.axis_v[k];
    plane.frame[k][3] = 0.0f;
  }
  plane.covered_area = pr.covered_area;
  plane.first_level = p * L;
  a.normal_x[p] = pr.normal[0];
  a.normal_y[p] = pr.normal[1];
  a.normal_z[p] = pr.normal[2];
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
  const float scale4[4] = {0.0f, level.inv_texel, level.inv_texel, 0.0f};
  const float offset4[4] = {0.0f, level.offset_u, level.offset_v, 0.0f};
  const float last4[4] = {0.0f, level.last_x, level.last_y, 0.0f};
  std::memcpy(level.scale4, scale4, sizeof scale4);
  std::memcpy(level.offset4, offset4, sizeof offset4);
  std::memcpy(level.last4, last4, sizeof last4);
}

// The plane's radii that depend on its unpacked levels.
void finish_plane(uint32_t p, uint32_t L, imp_asset& a) {
  detail::Plane& plane = a.planes[p];
  const detail::Level& top = a.levels[size_t(p) * L + L - 1];
  plane.top_radius = top.radius;
  plane.wide_radius = std::max(top.radius, 0.5f * top.texel_size);
  const float radius1 = L > 1 ? a.levels[size_t(p) * L + 1].radius : 0.0f;
  plane.inv_radius1 = radius1 >= FLT_MIN ? 1.0f / radius1 : 0.0f;
  plane.levels = &a.levels[size_t(p) * L];
}

// Running sums over the levels validated so far, checked against the file and the limits.
struct LevelTotals {
  uint64_t payload = 0, texels = 0;
};

// Reads, validates and unpacks the level records of plane p.
imp_result unpack_levels(uint32_t p, const OpenLimits& lim, LevelTotals& totals, imp_asset& a,
                         ErrorSink& err) {
  const pcso_file_header& h = a.header;
  const uint32_t L = h.level_count;
  float previous_radius = 0.0f;
  for (uint32_t l = 0; l < L; ++l) {
    const uint64_t index = uint64_t(p) * L + l;
    pcso_level_record& lr = a.level_records[index];
    std::memcpy(&lr, a.bytes + h.levels_offset + index * h.level_record_size, sizeof lr);
    if (imp_result r = validate_level(h, p, l, lr, previous_radius, lim, err); r != IMP_OK)
      return r;
    previous_radius = lr.blur_radius;
    totals.payload += lr.payload_size;  // each <= file size, at most 2^37 of them: no overflow
    if (totals.payload > h.file_size - h.payload_offset) {
      return err.fail(IMP_ERROR_CORRUPT,
                      "level %u of plane %u: payloads so far total %llu B, more than the %llu B "
                      "of the payload area",
                      l, p, ull(totals.payload), ull(h.file_size - h.payload_offset));
    }
    totals.texels += uint64_t(lr.width) * lr.height;  // each <= 2^48: no overflow
    if (totals.texels > lim.max_total_texels) {
      return err.fail(IMP_ERROR_LIMIT,
                      "level %u of plane %u: the levels so far hold %llu texels, over the "
                      "limit of %llu",
                      l, p, ull(totals.texels), ull(lim.max_total_texels));
    }
    unpack_level(a, lr, a.levels[index]);
    a.encoding = (p == 0 && l == 0) || a.encoding == lr.encoding ? lr.encoding : 0u;
  }
  return IMP_OK;
}

}  // namespace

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
  if (imp_result r = validate_sizes(a, h, lim, err); r != IMP_OK) return r;
  if (imp_result r = validate_checksum(a, h, err); r != IMP_OK) return r;
  if (imp_result r = validate_regions(h, lim, err); r != IMP_OK) return r;
  if (imp_result r = validate_header_fields(h, err); r != IMP_OK) return r;

  const uint32_t P = h.plane_count, L = h.level_count;
  a.plane_count = P;
  a.level_count = L;
  unpack_bounds(h, a);

  a.plane_records.resize(P);
  a.planes.resize(P);
  const size_t padded = (size_t(P) + 3) / 4 * 4;  // the query reads normals 4 at a time
  a.normal_x.assign(padded, 0.0f);
  a.normal_y.assign(padded, 0.0f);
  a.normal_z.assign(padded, 0.0f);
  a.level_records.resize(size_t(P) * L);
  a.levels.resize(size_t(P) * L);
  LevelTotals totals;
  for (uint32_t p = 0; p < P; ++p) {
    pcso_plane_record& pr = a.plane_records[p];
    std::memcpy(&pr, a.bytes + h.planes_offset + uint64_t(p) * h.plane_record_size, sizeof pr);
    if (imp_result r = validate_plane(p, pr, lim, err); r != IMP_OK) return r;
    unpack_plane(pr, p, L, a);
    if (imp_result r = unpack_levels(p, lim, totals, a, err); r != IMP_OK) return r;
    finish_plane(p, L, a);
  }

  unpack_single_node(a);
  build_candidate_table(a);

  std::memcpy(&a.bake, a.bytes + h.bake_info_offset, sizeof a.bake);
  a.source_name = bounded_string(a.bake.source_name, PCSO_SOURCE_NAME_SIZE);
  a.tool_version = bounded_string(a.bake.tool_version, PCSO_TOOL_VERSION_SIZE);

  if (lim.flags & IMP_OPEN_VERIFY_PAYLOADS) return verify_payloads(a, err);
  return IMP_OK;
}

namespace {

// SPEC.md: in a file of a minor version this reader knows, every byte after the records that
// no payload covers is zero padding. Neither checksum covers it, so this is what catches a
// damaged or appended-to gap. (A newer minor version may keep data there.)
imp_result verify_padding(const imp_asset& a, ErrorSink& err) {
  if (a.header.version_minor > PCSO_VERSION_MINOR) return IMP_OK;
  std::vector<std::pair<uint64_t, uint64_t>> covered;  // payload [begin, end)
  covered.reserve(a.level_records.size());
  for (const pcso_level_record& r : a.level_records) {
    covered.emplace_back(r.payload_offset, r.payload_offset + r.payload_size);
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

}  // namespace

imp_result verify_payloads(const imp_asset& a, ErrorSink& err) {
  for (size_t index = 0; index < a.level_records.size(); ++index) {
    const pcso_level_record& r = a.level_records[index];
    const detail::Level& level = a.levels[index];
    const uint64_t computed = imp_checksum64(level.texels, static_cast<size_t>(r.payload_size), 0);
    if (computed != r.payload_checksum) {
      return err.fail(IMP_ERROR_CHECKSUM,
                      "level %u of plane %u: payload [offset 0x%llx, %llu B] has checksum "
                      "0x%016llx, the record says 0x%016llx",
                      r.level, r.plane, ull(r.payload_offset), ull(r.payload_size), ull(computed),
                      ull(r.payload_checksum));
    }
    if (r.encoding == PCSO_ENCODING_HALF || r.encoding == PCSO_ENCODING_FLOAT) {
      const uint64_t texels = uint64_t(r.width) * r.height;
      for (uint64_t i = 0; i < texels; ++i) {
        const float value = decode_texel_any(r.encoding, level.texels, i);
        if (!(value >= 0.0f && value <= 1.0f)) {
          return err.fail(IMP_ERROR_CORRUPT,
                          "level %u of plane %u: texel (%llu, %llu) = %g is outside [0, 1]",
                          r.level, r.plane, ull(i % r.width), ull(i / r.width), double(value));
        }
      }
    }
  }
  return verify_padding(a, err);
}

}  // namespace impostor::detail
