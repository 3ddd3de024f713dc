// libimpostor at the format level: open, validation and rejection, introspection, shafts,
// queries, scenes, threads and the C++ wrapper, on .pcso images built here field by field.
// Building them by hand (not with the baker) gives exact control over every byte: known
// texel values to check queries against, and precise corruptions to check rejections.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "pcso_bytes.h"
#include "pcso_format.h"
#include "testdata.h"

namespace {

// ---------------------------------------------------------------------------------------
// A hand-made .pcso writer (the test's own, independent of the baker)
// ---------------------------------------------------------------------------------------

struct LevelSpec {
  uint32_t width = 0, height = 0, encoding = PCSO_ENCODING_FLOAT;
  float origin_u = 0, origin_v = 0, texel_size = 1, blur_radius = 0, sigma = 0;
  std::vector<float> values;  // row-major, width * height
};

struct PlaneSpec {
  std::array<float, 3> normal{}, axis_u{}, axis_v{};
  float covered_area = 0;
  std::vector<LevelSpec> levels;
};

struct FileSpec {
  std::vector<PlaneSpec> planes;
  std::array<float, 3> bbox_min{-1, -1, -1}, bbox_max{1, 1, 1}, center{0, 0, 0};
  uint16_t version_minor = PCSO_VERSION_1_MINOR;  // these hand-made files are 1.x
  uint32_t plane_record_size = sizeof(pcso_plane_record);
  uint32_t level_record_size = sizeof(pcso_level_record);
  uint32_t bake_info_size = sizeof(pcso_bake_info);
};

uint64_t align64(uint64_t x) {
  return (x + 63) / 64 * 64;
}

uint16_t float_to_half(float f) {  // exact for the values the tests use (k / 16 in [0, 1])
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  const uint32_t sign = (bits >> 16) & 0x8000u;
  const int32_t exponent = int32_t((bits >> 23) & 0xff) - 127 + 15;
  const uint32_t mantissa = bits & 0x7fffffu;
  if ((bits & 0x7fffffffu) == 0) return uint16_t(sign);
  if (exponent <= 0) {  // subnormal half
    const uint32_t m = (mantissa | 0x800000u) >> uint32_t(1 - exponent + 13);
    return uint16_t(sign | m);
  }
  return uint16_t(sign | (uint32_t(exponent) << 10) | (mantissa >> 13));
}

// What the reader must decode from `value` stored in `encoding`.
float quantized(float value, uint32_t encoding) {
  switch (encoding) {
    case PCSO_ENCODING_UNORM8: return float(std::lround(value * 255.0f)) / 255.0f;
    case PCSO_ENCODING_UNORM16: return float(std::lround(value * 65535.0f)) / 65535.0f;
    default: return value;  // HALF: the tests use exactly representable values
  }
}

void encode(const LevelSpec& l, unsigned char* out) {
  for (size_t i = 0; i < l.values.size(); ++i) {
    const float v = l.values[i];
    switch (l.encoding) {
      case PCSO_ENCODING_UNORM8: out[i] = uint8_t(std::lround(v * 255.0f)); break;
      case PCSO_ENCODING_UNORM16: {
        const uint16_t q = uint16_t(std::lround(v * 65535.0f));
        std::memcpy(out + 2 * i, &q, 2);
        break;
      }
      case PCSO_ENCODING_HALF: {
        const uint16_t h = float_to_half(v);
        std::memcpy(out + 2 * i, &h, 2);
        break;
      }
      default: std::memcpy(out + 4 * i, &v, 4);
    }
  }
}

using pcso::test::read_at;
using pcso::test::reseal;
using pcso::test::write_at;

std::vector<uint8_t> build(const FileSpec& spec) {
  const uint32_t P = uint32_t(spec.planes.size());
  const uint32_t L = uint32_t(spec.planes.at(0).levels.size());
  pcso_file_header h{};
  std::memcpy(h.magic, PCSO_MAGIC, PCSO_MAGIC_SIZE);
  h.version_major = 1;
  h.version_minor = spec.version_minor;
  h.header_size = sizeof h;
  h.plane_count = P;
  h.level_count = L;
  h.plane_record_size = spec.plane_record_size;
  h.level_record_size = spec.level_record_size;
  h.bake_info_size = spec.bake_info_size;
  h.planes_offset = sizeof h;
  h.levels_offset = h.planes_offset + uint64_t(P) * spec.plane_record_size;
  h.bake_info_offset = h.levels_offset + uint64_t(P) * L * spec.level_record_size;
  h.records_size = h.bake_info_offset + spec.bake_info_size;
  h.payload_offset = align64(h.records_size);
  for (int i = 0; i < 3; ++i) {
    h.bbox_min[i] = spec.bbox_min[i];
    h.bbox_max[i] = spec.bbox_max[i];
    h.center[i] = spec.center[i];
  }
  h.kernel_rule = PCSO_KERNEL_GAUSS_POW2;
  h.sigma_scale = 0.5f;
  h.covering_similarity = 0.7f;

  uint64_t offset = h.payload_offset;
  std::vector<pcso_level_record> level_records;
  for (uint32_t p = 0; p < P; ++p) {
    for (uint32_t l = 0; l < L; ++l) {
      const LevelSpec& ls = spec.planes[p].levels[l];
      pcso_level_record r{};
      r.plane = p;
      r.level = l;
      r.width = ls.width;
      r.height = ls.height;
      r.encoding = ls.encoding;
      r.origin_u = ls.origin_u;
      r.origin_v = ls.origin_v;
      r.texel_size = ls.texel_size;
      r.blur_radius = ls.blur_radius;
      r.sigma = ls.sigma;
      r.payload_offset = offset;
      r.payload_size = uint64_t(ls.width) * ls.height * pcso_encoding_texel_bytes(ls.encoding);
      offset = align64(offset + r.payload_size);
      level_records.push_back(r);
    }
  }
  h.file_size = offset;
  std::vector<uint8_t> bytes(size_t(h.file_size), 0);
  for (uint32_t p = 0; p < P; ++p) {
    const PlaneSpec& ps = spec.planes[p];
    pcso_plane_record r{};
    for (int i = 0; i < 3; ++i) {
      r.normal[i] = ps.normal[i];
      r.axis_u[i] = ps.axis_u[i];
      r.axis_v[i] = ps.axis_v[i];
    }
    r.covered_area = ps.covered_area;
    write_at(bytes, h.planes_offset + uint64_t(p) * spec.plane_record_size, r);
  }
  for (size_t i = 0; i < level_records.size(); ++i) {
    pcso_level_record& r = level_records[i];
    const LevelSpec& ls = spec.planes[i / L].levels[i % L];
    encode(ls, bytes.data() + r.payload_offset);
    r.payload_checksum = imp_checksum64(bytes.data() + r.payload_offset, size_t(r.payload_size), 0);
    write_at(bytes, h.levels_offset + i * spec.level_record_size, r);
  }
  pcso_bake_info b{};
  std::snprintf(b.source_name, sizeof b.source_name, "%s", "hand-made.obj");
  std::snprintf(b.tool_version, sizeof b.tool_version, "%s", "test_runtime_reader");
  b.source_hash = 0x1234;
  b.triangle_count = 12;
  b.degenerate_count = 1;
  b.skipped_primitives = 2;
  b.setting_planes = P;
  b.setting_resolution = 8;
  b.setting_levels = L;
  b.setting_encoding = PCSO_ENCODING_FLOAT;
  b.setting_supersample = 4;
  write_at(bytes, h.bake_info_offset, b);
  write_at(bytes, 0, h);
  reseal(bytes);
  return bytes;
}

// The reference file: bbox [-1, 1]^3 around the origin; plane 0 faces +z (u = x, v = y),
// plane 1 faces +x (u = y, v = z). Level 0: 8 x 8 texels of 0.25 from -1; level 1: blur
// radius 0.25 (one level-0 texel), padded by one texel: 10 x 10 from -1.25. Every level
// uses a different encoding. Values are multiples of 1/16 (exact in half) shaped so that
// every texel differs, with a zero border as the format promises.
constexpr float kTexel = 0.25f;

float pattern(uint32_t plane, uint32_t level, uint32_t i, uint32_t j, uint32_t w, uint32_t h) {
  if (i == 0 || j == 0 || i + 1 == w || j + 1 == h) return 0.0f;
  return float((i * 5 + j * 3 + plane * 7 + level * 2) % 16 + 1) / 17.0f;
}

FileSpec reference_spec() {
  FileSpec spec;
  const uint32_t encodings[2][2] = {{PCSO_ENCODING_FLOAT, PCSO_ENCODING_UNORM16},
                                    {PCSO_ENCODING_HALF, PCSO_ENCODING_UNORM8}};
  for (uint32_t p = 0; p < 2; ++p) {
    PlaneSpec ps;
    if (p == 0) {
      ps.normal = {0, 0, 1};
      ps.axis_u = {1, 0, 0};
      ps.axis_v = {0, 1, 0};
    } else {
      ps.normal = {1, 0, 0};
      ps.axis_u = {0, 1, 0};
      ps.axis_v = {0, 0, 1};
    }
    for (uint32_t l = 0; l < 2; ++l) {
      LevelSpec ls;
      ls.width = ls.height = l == 0 ? 8 : 10;
      ls.encoding = encodings[p][l];
      ls.origin_u = ls.origin_v = l == 0 ? -1.0f : -1.25f;
      ls.texel_size = kTexel;
      ls.blur_radius = l == 0 ? 0.0f : kTexel;
      ls.sigma = 0.5f * ls.blur_radius;
      for (uint32_t j = 0; j < ls.height; ++j) {
        for (uint32_t i = 0; i < ls.width; ++i) {
          float v = pattern(p, l, i, j, ls.width, ls.height);
          if (ls.encoding == PCSO_ENCODING_HALF) v = std::round(v * 16.0f) / 16.0f;
          ls.values.push_back(v);
        }
      }
      ps.levels.push_back(ls);
    }
    double area = 0;
    for (float v : ps.levels[0].values) area += v;
    ps.covered_area = float(area * kTexel * kTexel);
    spec.planes.push_back(ps);
  }
  return spec;
}

const FileSpec& reference() {
  static const FileSpec spec = reference_spec();
  return spec;
}

const std::vector<uint8_t>& reference_bytes() {
  static const std::vector<uint8_t> bytes = build(reference());
  return bytes;
}

// The test's own bilinear lookup of a level, from the spec's values (the oracle).
float oracle_bilinear(const LevelSpec& l, float u, float v) {
  const double fx = (double(u) - l.origin_u) / l.texel_size - 0.5;
  const double fy = (double(v) - l.origin_v) / l.texel_size - 0.5;
  const double x0 = std::floor(fx), y0 = std::floor(fy);
  const double ax = fx - x0, ay = fy - y0;
  auto texel = [&](double x, double y) -> double {
    if (x < 0 || y < 0 || x >= l.width || y >= l.height) return 0.0;
    return quantized(l.values[size_t(y) * l.width + size_t(x)], l.encoding);
  };
  return float((1 - ay) * ((1 - ax) * texel(x0, y0) + ax * texel(x0 + 1, y0)) +
               ay * ((1 - ax) * texel(x0, y0 + 1) + ax * texel(x0 + 1, y0 + 1)));
}

// Opens a copy of `bytes` that has exactly `size` bytes of storage, so AddressSanitizer
// catches any read past the end.
struct Opened {
  imp_result result;
  std::string message;
};

Opened open_exact(const std::vector<uint8_t>& bytes, size_t size,
                  const imp_open_options* options = nullptr) {
  std::vector<uint8_t> copy(bytes.begin(), bytes.begin() + ptrdiff_t(size));
  copy.shrink_to_fit();
  imp_asset* asset = reinterpret_cast<imp_asset*>(0x1);
  char err[512];
  const imp_result r =
      imp_asset_open_memory(size ? copy.data() : nullptr, size, options, &asset, err, sizeof err);
  EXPECT_EQ(r == IMP_OK, asset != nullptr) << "the handle must be NULL exactly on failure";
  imp_asset_close(asset);
  return {r, err};
}

Opened open_bytes(const std::vector<uint8_t>& bytes, const imp_open_options* options = nullptr) {
  return open_exact(bytes, bytes.size(), options);
}

impostor::Asset open_reference() {
  return impostor::Asset::open_memory(reference_bytes().data(), reference_bytes().size());
}

uint64_t level_record_offset(const std::vector<uint8_t>& bytes, uint32_t p, uint32_t l) {
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  return h.levels_offset + (uint64_t(p) * h.level_count + l) * h.level_record_size;
}

float query(const imp_asset* asset, const imp_shaft& s, uint32_t* flags = nullptr,
            const imp_query_config* config = nullptr) {
  float v = -1;
  EXPECT_EQ(imp_asset_query(asset, config, &s, &v, flags), IMP_OK);
  return v;
}

imp_shaft p2p(std::array<float, 3> a, std::array<float, 3> b) {
  return impostor::Shaft::point_to_point(a, b);
}

// A shaft of constant footprint and envelope radius w along the centre line a -> b.
imp_shaft cylinder(std::array<float, 3> a, std::array<float, 3> b, float w) {
  const float d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const std::array<float, 3> dir = {d[0] / len, d[1] / len, d[2] / len};
  return impostor::Shaft::general(a, dir, 0.0f, len, w, 0.0f, w * w, 0.0f, 0.0f);
}

// ---------------------------------------------------------------------------------------
// Opening and rejection
// ---------------------------------------------------------------------------------------

TEST(RuntimeReader, OpensTheReferenceFile) {
  const Opened o = open_bytes(reference_bytes());
  EXPECT_EQ(o.result, IMP_OK) << o.message;
  EXPECT_EQ(o.message, "");
}

TEST(RuntimeReader, RejectsEveryTruncation) {
  const std::vector<uint8_t>& bytes = reference_bytes();
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  ASSERT_LT(h.records_size, bytes.size());
  std::vector<size_t> lengths;
  for (size_t n = 0; n <= h.records_size; ++n) lengths.push_back(n);
  for (size_t n = size_t(h.records_size) + 1; n < bytes.size(); n += 37) lengths.push_back(n);
  lengths.push_back(bytes.size() - 1);
  for (size_t n : lengths) {
    const Opened o = open_exact(bytes, n);
    ASSERT_EQ(o.result, IMP_ERROR_TRUNCATED) << "length " << n << ": " << o.message;
    ASSERT_FALSE(o.message.empty());
  }
}

TEST(RuntimeReader, TruncationMessageQuotesSizes) {
  const std::vector<uint8_t>& bytes = reference_bytes();
  const Opened o = open_exact(bytes, 1000);
  EXPECT_EQ(o.result, IMP_ERROR_TRUNCATED);
  EXPECT_NE(o.message.find("only 1000 B"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find(std::to_string(bytes.size()) + " B"), std::string::npos) << o.message;
}

TEST(RuntimeReader, RejectsBadMagic) {
  std::vector<uint8_t> bytes = reference_bytes();
  bytes[1] = 'X';
  const Opened o = open_bytes(bytes);
  EXPECT_EQ(o.result, IMP_ERROR_BAD_MAGIC);
  EXPECT_NE(o.message.find("89 58 43 53"), std::string::npos) << o.message;
  // A text-mode transfer (CR LF -> LF) is caught by the magic.
  std::vector<uint8_t> text(bytes.size(), 0);
  const char head[] = "\x89PCSO\n\x1a";
  std::memcpy(text.data(), head, 7);
  EXPECT_EQ(open_bytes(text).result, IMP_ERROR_BAD_MAGIC);
  EXPECT_EQ(open_bytes(std::vector<uint8_t>(300, 'a')).result, IMP_ERROR_BAD_MAGIC);
  EXPECT_EQ(open_bytes(std::vector<uint8_t>{'G'}).result, IMP_ERROR_BAD_MAGIC);
}

TEST(RuntimeReader, RejectsNewerMajorAcceptsNewerMinor) {
  std::vector<uint8_t> bytes = reference_bytes();
  write_at<uint16_t>(bytes, offsetof(pcso_file_header, version_major), PCSO_VERSION_MAJOR + 1);
  Opened o = open_bytes(bytes);  // refused before the checksum is even looked at
  EXPECT_EQ(o.result, IMP_ERROR_UNSUPPORTED_VERSION);
  EXPECT_NE(o.message.find(std::to_string(PCSO_VERSION_MAJOR + 1) + ".0"), std::string::npos)
      << o.message;
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes).result, IMP_ERROR_UNSUPPORTED_VERSION);
  write_at<uint16_t>(bytes, offsetof(pcso_file_header, version_major), 0);
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes).result, IMP_ERROR_UNSUPPORTED_VERSION);

  bytes = reference_bytes();
  write_at<uint16_t>(bytes, offsetof(pcso_file_header, version_minor), 7);
  reseal(bytes);
  o = open_bytes(bytes);
  EXPECT_EQ(o.result, IMP_OK) << o.message;
}

TEST(RuntimeReader, AcceptsLargerRecordsOfAFutureMinor) {
  FileSpec spec = reference();
  spec.version_minor = 3;
  spec.plane_record_size = 96;
  spec.level_record_size = 80;
  spec.bake_info_size = 600;
  const std::vector<uint8_t> bytes = build(spec);
  impostor::Asset grown = impostor::Asset::open_memory(bytes.data(), bytes.size());
  impostor::Asset base = open_reference();
  EXPECT_EQ(grown.info().version_minor, 3u);
  EXPECT_STREQ(grown.info().source_name, "hand-made.obj");
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> pos(-1.2f, 1.2f);
  for (int i = 0; i < 200; ++i) {
    const imp_shaft s = p2p({pos(rng), pos(rng), -4}, {pos(rng), pos(rng), 4});
    EXPECT_EQ(grown.query(s).value, base.query(s).value);
  }
}

TEST(RuntimeReader, FlippedBitInHeaderOrRecordsIsAChecksumError) {
  const std::vector<uint8_t>& original = reference_bytes();
  const pcso_file_header h = read_at<pcso_file_header>(original, 0);
  // Fields checked before the checksum have their own, more specific, codes.
  auto checked_first = [](size_t byte) {
    return byte < 16 /* magic, versions, header_size */ ||
           (byte >= offsetof(pcso_file_header, file_size) &&
            byte < offsetof(pcso_file_header, records_checksum)) ||
           (byte >= offsetof(pcso_file_header, records_size) &&
            byte < offsetof(pcso_file_header, flags));
  };
  std::vector<uint8_t> bytes = original;
  for (size_t byte = 0; byte < h.records_size; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      bytes[byte] = uint8_t(original[byte] ^ (1u << bit));
      const Opened o = open_bytes(bytes);
      if (checked_first(byte)) {
        ASSERT_NE(o.result, IMP_OK) << "byte " << byte << " bit " << bit;
      } else {
        ASSERT_EQ(o.result, IMP_ERROR_CHECKSUM)
            << "byte " << byte << " bit " << bit << ": " << o.message;
      }
      bytes[byte] = original[byte];
    }
  }
}

TEST(RuntimeReader, RejectsPayloadOffsetPastTheEnd) {
  std::vector<uint8_t> bytes = reference_bytes();
  const uint64_t at = level_record_offset(bytes, 1, 1);
  pcso_level_record r = read_at<pcso_level_record>(bytes, at);
  r.payload_offset = align64(bytes.size() - 32);
  write_at(bytes, at, r);
  reseal(bytes);
  const Opened o = open_bytes(bytes);
  EXPECT_EQ(o.result, IMP_ERROR_CORRUPT);
  char expected[160];
  std::snprintf(expected, sizeof expected,
                "level 1 of plane 1: payload [offset 0x%llx, %llu B] ends past the file size %zu B",
                static_cast<unsigned long long>(r.payload_offset),
                static_cast<unsigned long long>(r.payload_size), bytes.size());
  EXPECT_NE(o.message.find(expected), std::string::npos) << o.message;

  r.payload_offset = uint64_t(1) << 62;  // far past, and offset + size must not wrap
  write_at(bytes, at, r);
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes).result, IMP_ERROR_CORRUPT);
  r.payload_offset = ~uint64_t(63);
  write_at(bytes, at, r);
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes).result, IMP_ERROR_CORRUPT);
}

TEST(RuntimeReader, RefusesAbsurdLevelSizeBeforeAllocating) {
  std::vector<uint8_t> bytes = reference_bytes();
  const uint64_t at = level_record_offset(bytes, 0, 0);
  pcso_level_record r = read_at<pcso_level_record>(bytes, at);
  r.width = r.height = 1u << 20;  // 2^40 texels
  r.encoding = PCSO_ENCODING_UNORM8;
  r.payload_size = uint64_t(1) << 40;
  write_at(bytes, at, r);
  reseal(bytes);
  Opened o = open_bytes(bytes);
  EXPECT_EQ(o.result, IMP_ERROR_LIMIT);
  EXPECT_NE(o.message.find("1048576 x 1048576"), std::string::npos) << o.message;

  // With the dimension limit raised, the file size still refuses it.
  imp_open_options options = imp_open_options_default();
  options.max_level_dimension = 1u << 24;
  o = open_bytes(bytes, &options);
  EXPECT_EQ(o.result, IMP_ERROR_CORRUPT);
  EXPECT_NE(o.message.find("ends past the file size"), std::string::npos) << o.message;

  // Even a 2^32 x 2^32 request with a wrapping size stays an error.
  r.width = r.height = 0xffffffffu;
  r.encoding = PCSO_ENCODING_FLOAT;
  r.payload_size = 4;
  write_at(bytes, at, r);
  reseal(bytes);
  options.max_level_dimension = 0xffffffffu;
  EXPECT_EQ(open_bytes(bytes, &options).result, IMP_ERROR_LIMIT);
}

// One corruption of a valid file, resealed so that the field check (not the checksum) sees it.
struct Corruption {
  const char* name;
  imp_result expected;
  void (*apply)(std::vector<uint8_t>&);
};

template <class Edit>
void edit_header(std::vector<uint8_t>& b, Edit edit) {
  pcso_file_header h = read_at<pcso_file_header>(b, 0);
  edit(h);
  write_at(b, 0, h);
}

template <class Edit>
void edit_level(std::vector<uint8_t>& b, uint32_t p, uint32_t l, Edit edit) {
  const uint64_t at = level_record_offset(b, p, l);
  pcso_level_record r = read_at<pcso_level_record>(b, at);
  edit(r);
  write_at(b, at, r);
}

template <class Edit>
void edit_plane(std::vector<uint8_t>& b, uint32_t p, Edit edit) {
  const pcso_file_header h = read_at<pcso_file_header>(b, 0);
  const uint64_t at = h.planes_offset + uint64_t(p) * h.plane_record_size;
  pcso_plane_record r = read_at<pcso_plane_record>(b, at);
  edit(r);
  write_at(b, at, r);
}

const Corruption kCorruptions[] = {
    {"plane count 0", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.plane_count = 0; }); }},
    {"plane count over the limit", IMP_ERROR_LIMIT,
     [](auto& b) { edit_header(b, [](auto& h) { h.plane_count = 5000; }); }},
    {"plane count past the records", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.plane_count = 1000; }); }},
    {"level count over the limit", IMP_ERROR_LIMIT,
     [](auto& b) { edit_header(b, [](auto& h) { h.level_count = 33; }); }},
    {"level count 0", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.level_count = 0; }); }},
    {"small level record", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.level_record_size = 32; }); }},
    {"small header", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.header_size = 128; }); }},
    {"records overlap the header", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.planes_offset = 64; }); }},
    {"plane and level records overlap", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.levels_offset = h.planes_offset + 64; }); }},
    {"bake info past the records", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.bake_info_offset = h.records_size - 8; }); }},
    {"misaligned payload area", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.payload_offset += 8; }); }},
    {"header flags", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.flags = 4; }); }},
    {"unknown kernel rule", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.kernel_rule = 2; }); }},
    {"NaN in the bbox", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.bbox_min[1] = NAN; }); }},
    {"inverted bbox", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.bbox_min[2] = 2.0f; }); }},
    {"centre outside the bbox", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.center[0] = 5.0f; }); }},
    {"negative sigma scale", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.sigma_scale = -0.5f; }); }},
    {"infinite covering similarity", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.covering_similarity = INFINITY; }); }},
    {"file_size beyond the data", IMP_ERROR_TRUNCATED,
     [](auto& b) { edit_header(b, [](auto& h) { h.file_size += 64; }); }},
    {"trailing bytes", IMP_ERROR_CORRUPT, [](auto& b) { b.resize(b.size() + 64, 0); }},
    {"records_size past the file", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_header(b, [](auto& h) { h.records_size = h.file_size + 1; }); }},
    {"non-unit normal", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_plane(b, 1, [](auto& r) { r.normal[0] = 1.01f; }); }},
    {"non-orthogonal axis", IMP_ERROR_CORRUPT,
     [](auto& b) {
       edit_plane(b, 0, [](auto& r) {
         r.axis_u[0] = 0.8f;
         r.axis_u[2] = 0.6f;
       });
     }},
    {"left-handed frame", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_plane(b, 0, [](auto& r) { r.axis_v[1] = -1.0f; }); }},
    {"NaN covered area", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_plane(b, 0, [](auto& r) { r.covered_area = NAN; }); }},
    {"wrong plane index", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.plane = 0; }); }},
    {"wrong level index", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 1, [](auto& r) { r.level = 0; }); }},
    {"unknown encoding", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 1, [](auto& r) { r.encoding = 9; }); }},
    {"empty level", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 1, [](auto& r) { r.width = 0; }); }},
    {"payload size mismatch", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 1, [](auto& r) { r.payload_size -= 2; }); }},
    {"misaligned payload", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 1, [](auto& r) { r.payload_offset += 4; }); }},
    {"payload inside the records", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 0, 0, [](auto& r) { r.payload_offset = 256; }); }},
    {"zero texel size", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.texel_size = 0.0f; }); }},
    {"denormal texel size", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.texel_size = 1e-40f; }); }},
    {"infinite origin", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.origin_u = -INFINITY; }); }},
    {"grid overflowing float", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.texel_size = 1e38f; }); }},
    {"blurred level 0", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 0, [](auto& r) { r.blur_radius = 0.1f; }); }},
    {"decreasing blur radius", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 1, [](auto& r) { r.blur_radius = -0.25f; }); }},
    {"negative sigma", IMP_ERROR_CORRUPT,
     [](auto& b) { edit_level(b, 1, 1, [](auto& r) { r.sigma = -1.0f; }); }},
    {"overlapping payloads exceeding the file", IMP_ERROR_CORRUPT,
     [](auto& b) {
       // Every level claims the last payload's bytes: each fits, together they exceed the file.
       const uint64_t last =
           read_at<pcso_level_record>(b, level_record_offset(b, 1, 1)).payload_offset;
       for (uint32_t p = 0; p < 2; ++p) {
         for (uint32_t l = 0; l < 2; ++l) {
           edit_level(b, p, l, [&](auto& r) {
             r.width = r.height = 10;
             r.encoding = PCSO_ENCODING_UNORM8;
             r.payload_size = 100;
             r.payload_offset = last;
           });
         }
       }
       edit_header(b, [&](auto& h) { h.payload_offset = last - 64 * 3; });
     }},
};

TEST(RuntimeReader, RejectsEachCorruptField) {
  for (const Corruption& c : kCorruptions) {
    std::vector<uint8_t> bytes = reference_bytes();
    c.apply(bytes);
    reseal(bytes);
    const Opened o = open_bytes(bytes);
    EXPECT_EQ(o.result, c.expected) << c.name << ": " << o.message;
    EXPECT_FALSE(o.message.empty()) << c.name;
  }
}

TEST(RuntimeReader, AppliesTheTotalTexelLimit) {
  imp_open_options options = imp_open_options_default();
  options.max_total_texels = 8 * 8 + 10 * 10 + 8 * 8;  // the first three levels fit
  const Opened o = open_bytes(reference_bytes(), &options);
  EXPECT_EQ(o.result, IMP_ERROR_LIMIT);
  EXPECT_NE(o.message.find("level 1 of plane 1"), std::string::npos) << o.message;
  options.max_total_texels += 100;
  EXPECT_EQ(open_bytes(reference_bytes(), &options).result, IMP_OK);
}

TEST(RuntimeReader, OverlappingPayloadsWithinTheFileAreAccepted) {
  // Sharing bytes is odd but harmless to a reader; only their sum is bounded.
  std::vector<uint8_t> bytes = reference_bytes();
  const pcso_level_record first =
      read_at<pcso_level_record>(bytes, level_record_offset(bytes, 0, 1));
  edit_level(bytes, 1, 1, [&](auto& r) { r.payload_offset = first.payload_offset; });
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes).result, IMP_OK);
}

TEST(RuntimeReader, VerifiesPayloadsOnRequest) {
  std::vector<uint8_t> bytes = reference_bytes();
  const pcso_level_record r = read_at<pcso_level_record>(bytes, level_record_offset(bytes, 1, 0));
  bytes[size_t(r.payload_offset + 9)] ^= 0x04;
  EXPECT_EQ(open_bytes(bytes).result, IMP_OK);  // payloads are not read at open by default

  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  const Opened o = open_bytes(bytes, &options);
  EXPECT_EQ(o.result, IMP_ERROR_CHECKSUM);
  EXPECT_NE(o.message.find("level 0 of plane 1"), std::string::npos) << o.message;

  imp_asset* asset = nullptr;
  ASSERT_EQ(imp_asset_open_memory(bytes.data(), bytes.size(), nullptr, &asset, nullptr, 0), IMP_OK);
  char err[256];
  EXPECT_EQ(imp_asset_verify_payloads(asset, err, sizeof err), IMP_ERROR_CHECKSUM);
  imp_asset_close(asset);

  EXPECT_EQ(open_bytes(reference_bytes(), &options).result, IMP_OK);
}

TEST(RuntimeReader, VerifyRejectsNonZeroPadding) {
  // Neither checksum covers the padding after a payload (to the next multiple of 64), so a
  // damaged byte there is what only the padding check catches.
  std::vector<uint8_t> bytes = reference_bytes();
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  std::vector<bool> covered(bytes.size(), false);
  for (uint64_t i = 0; i < h.records_size; ++i) covered[size_t(i)] = true;
  for (uint32_t p = 0; p < 2; ++p) {
    for (uint32_t l = 0; l < 2; ++l) {
      const pcso_level_record r =
          read_at<pcso_level_record>(bytes, level_record_offset(bytes, p, l));
      for (uint64_t i = 0; i < r.payload_size; ++i) covered[size_t(r.payload_offset + i)] = true;
    }
  }
  const auto gap = std::find(covered.begin(), covered.end(), false);
  ASSERT_NE(gap, covered.end()) << "the reference file must have padding";
  bytes[size_t(gap - covered.begin())] = 0x20;
  EXPECT_EQ(open_bytes(bytes).result, IMP_OK);
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  const Opened o = open_bytes(bytes, &options);
  EXPECT_EQ(o.result, IMP_ERROR_CORRUPT);
  EXPECT_NE(o.message.find("not zero"), std::string::npos) << o.message;
  // A file of a newer minor version may keep data there.
  edit_header(bytes, [](auto& hh) { hh.version_minor = PCSO_VERSION_1_MINOR + 1; });
  reseal(bytes);
  EXPECT_EQ(open_bytes(bytes, &options).result, IMP_OK);
}

TEST(RuntimeReader, VerifyRejectsTexelsOutsideTheUnitRange) {
  std::vector<uint8_t> bytes = reference_bytes();
  const uint64_t at = level_record_offset(bytes, 0, 0);  // FLOAT
  pcso_level_record r = read_at<pcso_level_record>(bytes, at);
  write_at(bytes, r.payload_offset + 4 * 9, 1.5f);
  r.payload_checksum = imp_checksum64(bytes.data() + r.payload_offset, size_t(r.payload_size), 0);
  write_at(bytes, at, r);
  reseal(bytes);
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  const Opened o = open_bytes(bytes, &options);
  EXPECT_EQ(o.result, IMP_ERROR_CORRUPT);
  EXPECT_NE(o.message.find("texel (1, 1) = 1.5"), std::string::npos) << o.message;
}

TEST(RuntimeReader, RejectsBadArguments) {
  imp_asset* asset = nullptr;
  EXPECT_EQ(imp_asset_open_memory(nullptr, 10, nullptr, &asset, nullptr, 0),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_open_memory(reference_bytes().data(), reference_bytes().size(), nullptr,
                                  nullptr, nullptr, 0),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_open_file(nullptr, nullptr, &asset, nullptr, 0), IMP_ERROR_INVALID_ARGUMENT);
  imp_open_options options = imp_open_options_default();
  options.struct_size = 0;
  EXPECT_EQ(open_bytes(reference_bytes(), &options).result, IMP_ERROR_INVALID_ARGUMENT);
  options = imp_open_options_default();
  options.unit_tolerance = NAN;
  EXPECT_EQ(open_bytes(reference_bytes(), &options).result, IMP_ERROR_INVALID_ARGUMENT);
  imp_asset_close(nullptr);
  imp_scene_destroy(nullptr);
  // A caller built against an older, shorter options struct: unknown fields get defaults.
  options = imp_open_options_default();
  options.struct_size = offsetof(imp_open_options, max_file_size);
  EXPECT_EQ(open_bytes(reference_bytes(), &options).result, IMP_OK);
}

TEST(RuntimeReader, OpensFilesByPath) {
  const auto dir = pcso::test::scratch_dir("runtime-reader");
  const auto path = dir / "reference.pcso";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(reference_bytes().data()),
              std::streamsize(reference_bytes().size()));
  }
  impostor::Asset asset = impostor::Asset::open_file(path.string());
  EXPECT_EQ(asset.info().file_size, reference_bytes().size());
  const imp_shaft s = p2p({0.3f, -0.2f, -3}, {0.3f, -0.2f, 3});
  EXPECT_EQ(asset.query(s).value, open_reference().query(s).value);

  char err[512];
  imp_asset* a = nullptr;
  const std::string missing = (dir / "missing.pcso").string();
  EXPECT_EQ(imp_asset_open_file(missing.c_str(), nullptr, &a, err, sizeof err), IMP_ERROR_IO);
  EXPECT_NE(std::string(err).find("missing.pcso"), std::string::npos) << err;
  EXPECT_EQ(a, nullptr);
  EXPECT_EQ(imp_asset_open_file(dir.string().c_str(), nullptr, &a, err, sizeof err), IMP_ERROR_IO);

  const auto truncated = dir / "truncated.pcso";
  {
    std::ofstream out(truncated, std::ios::binary);
    out.write(reinterpret_cast<const char*>(reference_bytes().data()), 700);
  }
  EXPECT_EQ(imp_asset_open_file(truncated.string().c_str(), nullptr, &a, err, sizeof err),
            IMP_ERROR_TRUNCATED);
  EXPECT_EQ(std::string(err).rfind(truncated.string(), 0), 0u) << "message names the file: " << err;
  const auto empty = dir / "empty.pcso";
  { std::ofstream out(empty, std::ios::binary); }
  EXPECT_EQ(imp_asset_open_file(empty.string().c_str(), nullptr, &a, err, sizeof err),
            IMP_ERROR_TRUNCATED);
  std::filesystem::remove_all(dir);
}

TEST(RuntimeReader, ErrorBufferIsAlwaysTerminated) {
  std::vector<uint8_t> bytes = reference_bytes();
  bytes[0] = 0;
  char err[8];
  std::memset(err, 'x', sizeof err);
  imp_asset* a = nullptr;
  EXPECT_EQ(imp_asset_open_memory(bytes.data(), bytes.size(), nullptr, &a, err, sizeof err),
            IMP_ERROR_BAD_MAGIC);
  EXPECT_EQ(err[7], '\0');
  EXPECT_EQ(std::strlen(err), 7u);
  EXPECT_STRNE(imp_result_string(IMP_ERROR_CHECKSUM), "unknown imp_result");
  EXPECT_STREQ(imp_result_string(static_cast<imp_result>(13)), "unknown imp_result");
}

// ---------------------------------------------------------------------------------------
// Introspection
// ---------------------------------------------------------------------------------------

TEST(RuntimeReader, ReportsHeaderPlanesAndLevels) {
  impostor::Asset asset = open_reference();
  const imp_asset_info info = asset.info();
  EXPECT_EQ(info.version_major, 1u);
  EXPECT_EQ(info.plane_count, 2u);
  EXPECT_EQ(info.level_count, 2u);
  EXPECT_EQ(info.file_size, reference_bytes().size());
  EXPECT_EQ(info.bbox_min[0], -1.0f);
  EXPECT_EQ(info.bbox_max[2], 1.0f);
  EXPECT_EQ(info.kernel_rule, IMP_KERNEL_GAUSS_POW2);
  EXPECT_EQ(info.sigma_scale, 0.5f);
  EXPECT_STREQ(info.source_name, "hand-made.obj");
  EXPECT_STREQ(info.tool_version, "test_runtime_reader");
  EXPECT_EQ(info.source_hash, 0x1234u);
  EXPECT_EQ(info.triangle_count, 12u);
  EXPECT_EQ(info.degenerate_count, 1u);
  EXPECT_EQ(info.skipped_primitives, 2u);
  EXPECT_EQ(info.setting_supersample, 4u);

  const imp_plane_info plane = asset.plane(1);
  EXPECT_EQ(plane.normal[0], 1.0f);
  EXPECT_EQ(plane.axis_v[2], 1.0f);
  EXPECT_FLOAT_EQ(plane.covered_area, reference().planes[1].covered_area);

  for (uint32_t p = 0; p < 2; ++p) {
    for (uint32_t l = 0; l < 2; ++l) {
      const LevelSpec& spec = reference().planes[p].levels[l];
      const imp_level_info level = asset.level(p, l);
      EXPECT_EQ(level.plane, p);
      EXPECT_EQ(level.level, l);
      EXPECT_EQ(level.width, spec.width);
      EXPECT_EQ(level.encoding, spec.encoding);
      EXPECT_EQ(level.bytes_per_texel, pcso_encoding_texel_bytes(spec.encoding));
      EXPECT_EQ(level.blur_radius, spec.blur_radius);
      EXPECT_EQ(level.origin_u, spec.origin_u);
      EXPECT_EQ(level.payload_size, uint64_t(spec.width) * spec.height * level.bytes_per_texel);
      EXPECT_EQ(imp_checksum64(level.payload, size_t(level.payload_size), 0),
                level.payload_checksum);
      EXPECT_EQ(static_cast<const uint8_t*>(level.payload),
                reference_bytes().data() + level.payload_offset);
    }
  }
  imp_level_info level;
  EXPECT_EQ(imp_asset_get_level(asset.get(), 2, 0, &level), IMP_ERROR_OUT_OF_RANGE);
  EXPECT_EQ(imp_asset_get_level(asset.get(), 0, 2, &level), IMP_ERROR_OUT_OF_RANGE);
  imp_plane_info plane_info;
  EXPECT_EQ(imp_asset_get_plane(asset.get(), 2, &plane_info), IMP_ERROR_OUT_OF_RANGE);
  EXPECT_THROW(asset.plane(7), impostor::Error);
}

TEST(RuntimeReader, DecodesTexelsOfEveryEncoding) {
  impostor::Asset asset = open_reference();
  for (uint32_t p = 0; p < 2; ++p) {
    for (uint32_t l = 0; l < 2; ++l) {
      const LevelSpec& spec = reference().planes[p].levels[l];
      for (uint32_t y = 0; y < spec.height; ++y) {
        const std::vector<float> row = asset.decode_row(p, l, y);
        ASSERT_EQ(row.size(), spec.width);
        for (uint32_t x = 0; x < spec.width; ++x) {
          const float expected = quantized(spec.values[size_t(y) * spec.width + x], spec.encoding);
          ASSERT_FLOAT_EQ(asset.texel(p, l, x, y), expected)
              << p << " " << l << " " << x << " " << y;
          ASSERT_EQ(row[x], asset.texel(p, l, x, y));
        }
      }
      EXPECT_EQ(asset.texel(p, l, spec.width, 0), 0.0f);
      EXPECT_EQ(asset.texel(p, l, 0, spec.height), 0.0f);
    }
  }
  EXPECT_EQ(asset.texel(5, 0, 1, 1), 0.0f);
  EXPECT_EQ(imp_level_texel(nullptr, 0, 0, 1, 1), 0.0f);
  float row[10];
  EXPECT_EQ(imp_level_decode_row(asset.get(), 0, 0, 8, row), IMP_ERROR_OUT_OF_RANGE);
}

TEST(RuntimeReader, HalfDecodingIsExact) {
  // Every binary16 value through a FLOAT-free path: a one-level file of HALF texels.
  FileSpec spec;
  PlaneSpec ps = reference().planes[0];
  ps.levels.resize(1);
  LevelSpec& l = ps.levels[0];
  l.width = 256;
  l.height = 256;
  l.encoding = PCSO_ENCODING_HALF;
  l.values.assign(size_t(l.width) * l.height, 0.0f);
  spec.planes.push_back(ps);
  std::vector<uint8_t> bytes = build(spec);
  const pcso_level_record r = read_at<pcso_level_record>(bytes, level_record_offset(bytes, 0, 0));
  for (uint32_t h = 0; h < 65536; ++h)
    write_at<uint16_t>(bytes, r.payload_offset + 2 * h, uint16_t(h));
  impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  for (uint32_t h = 0; h < 65536; ++h) {
    const float got = asset.texel(0, 0, h % 256, h / 256);
    // Reference: the textbook conversion.
    const uint32_t sign = h >> 15, exponent = (h >> 10) & 31, mantissa = h & 1023;
    double expected;
    if (exponent == 0) {
      expected = std::ldexp(double(mantissa), -24);
    } else if (exponent == 31) {
      expected = mantissa ? NAN : INFINITY;
    } else {
      expected = std::ldexp(1.0 + mantissa / 1024.0, int(exponent) - 15);
    }
    if (sign) expected = -expected;
    if (std::isnan(expected)) {
      ASSERT_TRUE(std::isnan(got)) << h;
    } else {
      ASSERT_EQ(double(got), expected) << std::hex << h;
    }
  }
}

TEST(RuntimeReader, LevelSampleIsBilinearBetweenTexelCentres) {
  impostor::Asset asset = open_reference();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> pos(-1.6f, 1.6f);
  for (int i = 0; i < 2000; ++i) {
    const float u = pos(rng), v = pos(rng);
    for (uint32_t p = 0; p < 2; ++p) {
      for (uint32_t l = 0; l < 2; ++l) {
        ASSERT_NEAR(imp_level_sample(asset.get(), p, l, u, v),
                    oracle_bilinear(reference().planes[p].levels[l], u, v), 1e-5f);
      }
    }
  }
  // At a texel centre the sample is that texel.
  EXPECT_FLOAT_EQ(imp_level_sample(asset.get(), 0, 0, -1 + 2.5f * kTexel, -1 + 3.5f * kTexel),
                  asset.texel(0, 0, 2, 3));
  EXPECT_EQ(imp_level_sample(asset.get(), 0, 0, NAN, 0.0f), 0.0f);
  EXPECT_EQ(imp_level_sample(asset.get(), 0, 0, 1e30f, -1e30f), 0.0f);
}

// ---------------------------------------------------------------------------------------
// Shafts
// ---------------------------------------------------------------------------------------

TEST(RuntimeShaft, ConstructorsBuildTheDocumentedWidths) {
  const float a[3] = {1, 2, 3}, b[3] = {1, 2, 13};
  imp_shaft s;
  ASSERT_EQ(imp_shaft_point_to_point(a, b, &s), IMP_OK);
  EXPECT_EQ(s.t0, 0.0f);
  EXPECT_EQ(s.t1, 10.0f);
  EXPECT_EQ(s.dir[2], 1.0f);
  EXPECT_EQ(s.r0, 0.0f);
  EXPECT_EQ(s.k, 0.0f);
  EXPECT_EQ(s.c0 + s.c1 + s.c2, 0.0f);

  ASSERT_EQ(imp_shaft_point_to_sphere(a, b, 2.0f, &s), IMP_OK);
  EXPECT_EQ(s.r0, 0.0f);
  EXPECT_FLOAT_EQ(s.k, 0.2f);            // rb / D
  for (float t : {0.0f, 2.5f, 10.0f}) {  // footprint = envelope for a cone from a point
    EXPECT_NEAR(std::sqrt(s.c0 + s.c1 * t + s.c2 * t * t), s.r0 + s.k * t, 1e-6f);
  }

  ASSERT_EQ(imp_shaft_sphere_to_sphere(a, 1.0f, b, 3.0f, &s), IMP_OK);
  EXPECT_EQ(s.origin[2], 3.0f);
  EXPECT_FLOAT_EQ(s.r0 + s.k * 10.0f, 3.0f);
  for (float t : {0.0f, 2.5f, 5.0f, 10.0f}) {
    const float tau = t / 10.0f;
    const float expected = std::hypot((1 - tau) * 1.0f, tau * 3.0f);
    EXPECT_NEAR(std::sqrt(s.c0 + s.c1 * t + s.c2 * t * t), expected, 1e-5f) << t;
    EXPECT_LE(std::sqrt(s.c0 + s.c1 * t + s.c2 * t * t), s.r0 + s.k * t + 1e-6f);
  }
  // Equal radii: a cylinder whose mid-span footprint is 0.71 of the envelope.
  ASSERT_EQ(imp_shaft_sphere_to_sphere(a, 2.0f, b, 2.0f, &s), IMP_OK);
  EXPECT_EQ(s.k, 0.0f);
  EXPECT_NEAR(std::sqrt(s.c0 + s.c1 * 5 + s.c2 * 25) / 2.0f, std::sqrt(0.5f), 1e-6f);

  // The larger ball given first: the shaft starts at the smaller one.
  ASSERT_EQ(imp_shaft_sphere_to_sphere(b, 3.0f, a, 1.0f, &s), IMP_OK);
  EXPECT_EQ(s.origin[2], 3.0f);
  EXPECT_EQ(s.dir[2], 1.0f);
}

TEST(RuntimeShaft, DegenerateInputIsAnErrorNeverNaN) {
  const float a[3] = {0, 0, 0}, b[3] = {0, 0, 1};
  const float nan3[3] = {0, NAN, 0}, inf3[3] = {INFINITY, 0, 0};
  imp_shaft s;
  auto check_error = [&](imp_result r) {
    EXPECT_EQ(r, IMP_ERROR_INVALID_ARGUMENT);
    const float* f = s.origin;
    for (int i = 0; i < 3; ++i) EXPECT_FALSE(std::isnan(f[i]));
  };
  check_error(imp_shaft_point_to_point(a, a, &s));
  check_error(imp_shaft_point_to_point(a, nan3, &s));
  check_error(imp_shaft_point_to_point(inf3, b, &s));
  check_error(imp_shaft_point_to_sphere(a, b, -1.0f, &s));
  check_error(imp_shaft_point_to_sphere(a, b, NAN, &s));
  check_error(imp_shaft_point_to_sphere(a, a, 1.0f, &s));
  check_error(imp_shaft_sphere_to_sphere(a, -0.1f, b, 1.0f, &s));
  check_error(imp_shaft_sphere_to_sphere(a, 1.0f, b, INFINITY, &s));
  const float huge_a[3] = {-3e38f, 0, 0}, huge_b[3] = {3e38f, 0, 0};
  check_error(imp_shaft_point_to_point(huge_a, huge_b, &s));  // length overflows float
  const float zero[3] = {0, 0, 0}, unit[3] = {0, 0, 1}, long_dir[3] = {0, 0, 2};
  check_error(imp_shaft_general(a, zero, 0, 1, 0, 0, 0, 0, 0, &s));
  check_error(imp_shaft_general(a, long_dir, 0, 1, 0, 0, 0, 0, 0, &s));
  check_error(imp_shaft_general(a, unit, 1, 1, 0, 0, 0, 0, 0, &s));  // empty interval
  check_error(imp_shaft_general(a, unit, 2, 1, 0, 0, 0, 0, 0, &s));
  check_error(imp_shaft_general(a, unit, 0, 1, -1, 0, 0, 0, 0, &s));        // negative envelope
  check_error(imp_shaft_general(a, unit, 0, 1, 1, -2, 1, 0, 0, &s));        // negative at t1
  ASSERT_EQ(imp_shaft_general(a, unit, 0, 1, 0, 0, 1, -4, 4, &s), IMP_OK);  // (1 - 2t)^2 >= 0
  check_error(imp_shaft_general(a, unit, 0, 1, 0, 0, 0.1f, -4, 4, &s));     // w^2 < 0 mid-way
  check_error(imp_shaft_general(a, unit, 0, 1, 0, NAN, 0, 0, 0, &s));
  EXPECT_EQ(imp_shaft_point_to_point(nullptr, b, &s), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_shaft_point_to_point(a, b, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_shaft_check(nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_THROW(impostor::Shaft::point_to_point({0, 0, 0}, {0, 0, 0}), impostor::Error);

  const float slightly_long[3] = {0, 0, 1.0005f};
  ASSERT_EQ(imp_shaft_general(a, slightly_long, 0, 1, 0, 0, 1, -2, 1, &s), IMP_OK);
  EXPECT_EQ(s.dir[2], 1.0f);
  EXPECT_EQ(imp_shaft_check(&s), IMP_OK);
}

TEST(RuntimeShaft, SphereToSphereIsSymmetricBitForBit) {
  impostor::Asset asset = open_reference();
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> pos(-3.0f, 3.0f), radius(0.0f, 1.5f);
  for (int i = 0; i < 20000; ++i) {
    const float a[3] = {pos(rng), pos(rng), pos(rng)}, b[3] = {pos(rng), pos(rng), pos(rng)};
    float ra = radius(rng), rb = radius(rng);
    if (i % 4 == 0) rb = ra;          // equal radii: the tie is broken by the centres
    if (i % 7 == 0) ra = 0.0f;        // point to cluster
    if (i % 11 == 0) ra = rb = 0.0f;  // point to point
    imp_shaft ab, ba;
    ASSERT_EQ(imp_shaft_sphere_to_sphere(a, ra, b, rb, &ab), IMP_OK);
    ASSERT_EQ(imp_shaft_sphere_to_sphere(b, rb, a, ra, &ba), IMP_OK);
    ASSERT_EQ(std::memcmp(&ab, &ba, sizeof ab), 0);
    uint32_t fab = 0, fba = 0;
    ASSERT_EQ(query(asset.get(), ab, &fab), query(asset.get(), ba, &fba));
    ASSERT_EQ(fab, fba);
  }
}

// ---------------------------------------------------------------------------------------
// Queries
// ---------------------------------------------------------------------------------------

TEST(RuntimeQuery, PointToPointEqualsLevelZeroBilinearAtTheHit) {
  impostor::Asset asset = open_reference();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> pos(-1.1f, 1.1f);
  for (int i = 0; i < 5000; ++i) {
    const float x = pos(rng), y = pos(rng);
    // Along z only plane 0 (normal z) is a candidate; it is met at (x, y, 0): u = x, v = y.
    uint32_t flags = 0;
    const float v = query(asset.get(), p2p({x, y, -5}, {x, y, 5}), &flags);
    ASSERT_NEAR(v, 1.0f - oracle_bilinear(reference().planes[0].levels[0], x, y), 1e-6f);
    const bool over_box = std::fabs(x) <= 1.0f && std::fabs(y) <= 1.0f;
    ASSERT_EQ(flags, over_box ? 0u : IMP_FLAG_CULLED) << x << " " << y;
    // Along x, plane 1 (normal x, u = y, v = z).
    const float w = query(asset.get(), p2p({4, x, y}, {-4, x, y}));
    ASSERT_NEAR(w, 1.0f - oracle_bilinear(reference().planes[1].levels[0], x, y), 1e-6f);
  }
  // The hand-computed value at one point: (0.1, -0.3) lies between the centres of texels
  // 3..4 (u: -0.125, 0.125) and 2..3 (v: -0.375, -0.125), at fractions 0.9 and 0.3.
  const LevelSpec& l0 = reference().planes[0].levels[0];
  auto t = [&](int i, int j) { return l0.values[size_t(j) * 8 + size_t(i)]; };
  const float expected =
      0.7f * (0.1f * t(3, 2) + 0.9f * t(4, 2)) + 0.3f * (0.1f * t(3, 3) + 0.9f * t(4, 3));
  EXPECT_NEAR(query(asset.get(), p2p({0.1f, -0.3f, 3}, {0.1f, -0.3f, -3})), 1.0f - expected, 1e-6f);
}

TEST(RuntimeQuery, InterpolatesLevelsByFootprintRadius) {
  impostor::Asset asset = open_reference();
  const LevelSpec& l0 = reference().planes[0].levels[0];
  const LevelSpec& l1 = reference().planes[0].levels[1];
  for (float w : {0.0f, 0.05f, 0.125f, 0.2f, 0.25f}) {
    const float f = w / kTexel;  // level 1 has blur radius one texel
    const float x = 0.2f, y = 0.35f;
    const float expected = (1 - f) * oracle_bilinear(l0, x, y) + f * oracle_bilinear(l1, x, y);
    uint32_t flags = 0;
    const float v = query(asset.get(), cylinder({x, y, -6}, {x, y, 6}, w), &flags);
    EXPECT_NEAR(v, 1.0f - expected, 2e-6f) << w;
    EXPECT_EQ(flags & IMP_FLAG_WIDER_THAN_PYRAMID, 0u);
  }
  // The envelope rule reads r(t) instead of w(t): a shaft with w = 0 but r = 0.25.
  imp_query_config config = imp_query_config_default();
  config.level_selection = IMP_LEVEL_BY_ENVELOPE;
  const imp_shaft s =
      impostor::Shaft::general({0.2f, 0.35f, -6}, {0, 0, 1}, 0, 12, kTexel, 0, 0, 0, 0);
  EXPECT_NEAR(query(asset.get(), s, nullptr, &config), 1.0f - oracle_bilinear(l1, 0.2f, 0.35f),
              2e-6f);
  EXPECT_NEAR(query(asset.get(), s), 1.0f - oracle_bilinear(l0, 0.2f, 0.35f), 2e-6f);
}

TEST(RuntimeQuery, WideShaftsTendToTheAreaRatio) {
  impostor::Asset asset = open_reference();
  const float area = reference().planes[0].covered_area;
  const float x = 0.1f, y = 0.1f;
  const float top = oracle_bilinear(reference().planes[0].levels[1], x, y);
  // Continuous where the rule takes over (w = R_top = 0.25).
  const float below = query(asset.get(), cylinder({x, y, -20}, {x, y, 20}, kTexel * 0.9999f));
  uint32_t flags = 0;
  const float above =
      query(asset.get(), cylinder({x, y, -20}, {x, y, 20}, kTexel * 1.0001f), &flags);
  EXPECT_NEAR(below, above, 1e-3f);
  EXPECT_NE(flags & IMP_FLAG_WIDER_THAN_PYRAMID, 0u);
  // The documented formula.
  for (float w : {0.3f, 0.5f, 1.0f, 2.0f, 4.0f}) {
    const float q2 = (kTexel / w) * (kTexel / w);
    const float limit = std::min(1.0f, area / (3.14159265f * w * w));
    const float expected = q2 * q2 * top + (1 - q2) * limit;
    EXPECT_NEAR(query(asset.get(), cylinder({x, y, -20}, {x, y, 20}, w)), 1.0f - expected, 1e-5f)
        << w;
  }
  // The ratio to the area limit tends to 1 (1 - q^2 + O(q^4)); the second term of the
  // tolerance is the float resolution of a visibility near 1.
  for (float w : {10.0f, 30.0f}) {
    const float occlusion = 1.0f - query(asset.get(), cylinder({x, y, -400}, {x, y, 400}, w));
    const float limit = area / (3.14159265f * w * w);
    EXPECT_NEAR(occlusion / limit, 1.0f, 2.0f * (kTexel / w) * (kTexel / w) + 2e-7f / limit) << w;
  }
  // The paper's behaviour on request: the top level's value.
  imp_query_config config = imp_query_config_default();
  config.wide_rule = IMP_WIDE_CLAMP_TOP;
  EXPECT_NEAR(query(asset.get(), cylinder({x, y, -20}, {x, y, 20}, 3.0f), nullptr, &config),
              1.0f - top, 1e-6f);
}

TEST(RuntimeQuery, FallsBackWhenNoPlaneIsSimilarEnough) {
  impostor::Asset asset = open_reference();
  // Direction (1, 0, 1)/sqrt(2): both planes have similarity 0.707 < 0.85.
  const float x = 0.2f;
  uint32_t flags = 0;
  const imp_shaft s = p2p({-3 + x, 0.1f, -3}, {3 + x, 0.1f, 3});
  const float v = query(asset.get(), s, &flags);
  EXPECT_NE(flags & IMP_FLAG_NO_CANDIDATE, 0u);
  EXPECT_NE(flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  // Both planes, equal weights, each read where it sees the line's point nearest the centre,
  // (x / 2, 0.1, -x / 2): plane 0 at (x / 2, 0.1), plane 1 at (0.1, -x / 2).
  const float c0 = oracle_bilinear(reference().planes[0].levels[0], 0.5f * x, 0.1f);
  const float c1 = oracle_bilinear(reference().planes[1].levels[0], 0.1f, -0.5f * x);
  EXPECT_NEAR(v, 1.0f - 0.5f * (c0 + c1), 1e-5f);

  imp_query_config config = imp_query_config_default();
  config.fallback_plane_count = 1;
  const float one = query(asset.get(), s, &flags, &config);
  EXPECT_TRUE(std::fabs(one - (1 - c0)) < 1e-5f || std::fabs(one - (1 - c1)) < 1e-5f);
  config.fallback = IMP_FALLBACK_UNOCCLUDED;
  EXPECT_EQ(query(asset.get(), s, &flags, &config), 1.0f);
  EXPECT_NE(flags & IMP_FLAG_NO_CANDIDATE, 0u);
  // A lower threshold makes both planes candidates: same value, no flag.
  config = imp_query_config_default();
  config.similarity_threshold = 0.7f;
  EXPECT_NEAR(query(asset.get(), s, &flags, &config), v, 1e-6f);
  EXPECT_EQ(flags & IMP_FLAG_NO_CANDIDATE, 0u);
}

TEST(RuntimeQuery, AutomaticThresholdFollowsTheCoveringSimilarity) {
  // The reference file's planes cover every direction with similarity 0.7 (header): the
  // automatic threshold stays at its floor, 0.85.
  impostor::Asset asset = open_reference();
  float threshold = -1.0f;
  ASSERT_EQ(imp_asset_similarity_threshold(asset.get(), nullptr, &threshold), IMP_OK);
  EXPECT_FLOAT_EQ(threshold, 0.85f);
  EXPECT_FLOAT_EQ(asset.similarity_threshold(), 0.85f);
  // A dense layout's covering, less the margin for the baker's sampled estimate.
  std::vector<uint8_t> dense = reference_bytes();
  edit_header(dense, [](auto& h) { h.covering_similarity = 0.985f; });
  reseal(dense);
  impostor::Asset dense_asset = impostor::Asset::open_memory(dense.data(), dense.size());
  const imp_asset* opened = dense_asset.get();
  ASSERT_EQ(imp_asset_similarity_threshold(opened, nullptr, &threshold), IMP_OK);
  EXPECT_NEAR(threshold, 0.983f, 1e-6f);
  // A threshold of the caller's own is used as given; a bad one is refused and leaves the
  // output alone, as do a null asset and a null output.
  imp_query_config config = imp_query_config_default();
  config.similarity_threshold = 0.5f;
  ASSERT_EQ(imp_asset_similarity_threshold(opened, &config, &threshold), IMP_OK);
  EXPECT_EQ(threshold, 0.5f);
  config.similarity_threshold = -0.5f;
  EXPECT_EQ(imp_asset_similarity_threshold(opened, &config, &threshold),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(threshold, 0.5f);
  EXPECT_EQ(imp_asset_similarity_threshold(nullptr, nullptr, &threshold),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_similarity_threshold(opened, nullptr, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(threshold, 0.5f);
  EXPECT_THROW(dense_asset.similarity_threshold(&config), impostor::Error);
  // Along z (plane 0 has similarity 1, plane 1 has 0) both thresholds give plane 0 alone.
  const imp_shaft s = p2p({0.1f, -0.3f, 3}, {0.1f, -0.3f, -3});
  float a = -1, b = -1;
  ASSERT_EQ(imp_asset_query(opened, nullptr, &s, &a, nullptr), IMP_OK);
  ASSERT_EQ(imp_asset_query(asset.get(), nullptr, &s, &b, nullptr), IMP_OK);
  EXPECT_EQ(a, b);
}

TEST(RuntimeQuery, AnswersAreContinuousAsAPlaneEntersTheCandidates) {
  // The direction turns from +z (plane 0) towards +x (plane 1) in the xz-plane; at threshold
  // 0.6 plane 1 becomes a candidate at sin(theta) = 0.6 while plane 0 (cos = 0.8) still is
  // one. With the default weights (s_j - T) it enters with weight 0, so the answer moves by
  // no more than the texture does over the step; the paper's weights (s_j) jump there.
  impostor::Asset asset = open_reference();
  const float entry = std::asin(0.6f), step = 2e-4f;
  auto visibility_at = [&](float theta, uint32_t weighting) {
    imp_query_config config = imp_query_config_default();
    config.similarity_threshold = 0.6f;
    config.weighting = weighting;
    // The line meets plane 1 (x = 0) at (u, v) = (0.1, -0.9), on its empty border, and
    // plane 0 (z = 0) near (0.675, 0.1), inside its pattern: their coverages differ.
    const std::array<float, 3> c{0.0f, 0.1f, -0.9f};
    const std::array<float, 3> d{std::sin(theta), 0.0f, std::cos(theta)};
    uint32_t flags = 0;
    const float v = query(
        asset.get(),
        p2p({c[0] - 5 * d[0], c[1], c[2] - 5 * d[2]}, {c[0] + 5 * d[0], c[1], c[2] + 5 * d[2]}),
        &flags, &config);
    EXPECT_EQ(flags & IMP_FLAG_NO_CANDIDATE, 0u) << theta;
    return v;
  };
  const float before = visibility_at(entry - step, IMP_WEIGHT_ABOVE_THRESHOLD);
  const float after = visibility_at(entry + step, IMP_WEIGHT_ABOVE_THRESHOLD);
  EXPECT_LT(std::fabs(after - before), 0.01f) << before << " -> " << after;
  const float jump_before = visibility_at(entry - step, IMP_WEIGHT_SIMILARITY);
  const float jump_after = visibility_at(entry + step, IMP_WEIGHT_SIMILARITY);
  EXPECT_GT(std::fabs(jump_after - jump_before), 0.05f)
      << "the two planes' coverages must differ for this test to say anything";
  // Invalid weightings are refused.
  imp_query_config bad = imp_query_config_default();
  bad.weighting = 2;
  float v = 0;
  const imp_shaft s = p2p({0, 0, -3}, {0, 0, 3});
  EXPECT_EQ(imp_asset_query(asset.get(), &bad, &s, &v, nullptr), IMP_ERROR_INVALID_ARGUMENT);
}

TEST(RuntimeQuery, FlagsTheUnreliableRegimes) {
  impostor::Asset asset = open_reference();
  uint32_t flags = 0;
  EXPECT_EQ(query(asset.get(), p2p({5, 5, -5}, {5, 5, 5}), &flags), 1.0f);
  EXPECT_EQ(flags, IMP_FLAG_CULLED);
  EXPECT_EQ(flags & IMP_FLAG_UNRELIABLE_MASK, 0u);
  query(asset.get(), p2p({0.2f, 0.2f, 0.5f}, {0.2f, 0.2f, 6}), &flags);  // starts inside the box
  EXPECT_NE(flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  // 3 < diagonal 3.46; the ends lie 0.5 off the box, beyond its contact margin (a texel, 0.25).
  query(asset.get(), p2p({0.2f, 0.2f, -1.5f}, {0.2f, 0.2f, 1.5f}), &flags);
  EXPECT_EQ(flags, IMP_FLAG_SHORT_SHAFT) << "a ray's box is not grown: its ends lie outside";
  // An end a texel's fraction off the box is one the impostor cannot tell from an end on it.
  query(asset.get(), p2p({0.2f, 0.2f, -1.2f}, {0.2f, 0.2f, 6}), &flags);
  EXPECT_NE(flags & IMP_FLAG_ENDPOINT_INSIDE, 0u);
  // A shaft that stops before reaching the plane: plane 0 contributes nothing.
  EXPECT_EQ(query(asset.get(), p2p({0.2f, 0.2f, -6}, {0.2f, 0.2f, -0.5f}), &flags), 1.0f);
  EXPECT_EQ(flags & IMP_FLAG_CULLED, 0u);
}

TEST(RuntimeQuery, CullsWithTheGrownBox) {
  impostor::Asset asset = open_reference();
  uint32_t flags = 0;
  // A cone whose centre line passes 1.5 beside the box (x = 2.5): r(t*) = 0.5 at the box,
  // so the box grown by 2 r = 1 (to x = 2) does not reach it...
  query(asset.get(), impostor::Shaft::point_to_sphere({2.5f, 0, -10}, {2.5f, 0, 10}, 1.0f), &flags);
  EXPECT_EQ(flags, IMP_FLAG_CULLED);
  // ...but a wider one (r = 1, grown to x = 3) is examined.
  query(asset.get(), impostor::Shaft::point_to_sphere({2.5f, 0, -10}, {2.5f, 0, 10}, 2.0f), &flags);
  EXPECT_EQ(flags & IMP_FLAG_CULLED, 0u);
}

// A culled shaft answers exactly 1, so the cull must never drop a shaft whose envelope
// reaches the box. Shafts that start at or next to the box and widen across it (a shading
// point on or beside an object, a cone to a light) were the case the box-centre rule got
// wrong: r at the centre's projection is far below r on the box's far side.
TEST(RuntimeQuery, NeverCullsAShaftWhoseEnvelopeReachesTheBox) {
  impostor::Asset asset = open_reference();
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);
  impostor::Scene scene;
  ASSERT_EQ(scene.add(asset, impostor::Scene::identity()), 0u);
  scene.commit();
  std::mt19937 rng(77);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), sym(-1.0f, 1.0f);
  const int n = 20000;
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < n; ++i) {
    // One end within half a box of the box (often inside it), the other 3-20 away in any
    // direction; cones from a point, and frusta that widen or narrow.
    float a[3], b[3];
    float dir[3], len = 0;
    for (int k = 0; k < 3; ++k) {
      const float lo = info.bbox_min[k], hi = info.bbox_max[k], half = 0.5f * (hi - lo);
      a[k] = lo - half + (hi - lo + 2 * half) * unit(rng);
      dir[k] = sym(rng);
      len += dir[k] * dir[k];
    }
    const float dist = 3.0f + 17.0f * unit(rng), scale = dist / std::sqrt(len);
    for (int k = 0; k < 3; ++k) b[k] = a[k] + dir[k] * scale;
    const float rb = dist * std::tan(0.2f * unit(rng) * unit(rng));
    const float ra = i % 3 == 0 ? 0.0f : 0.3f * unit(rng);
    imp_shaft s;
    if (i % 2 == 0) {
      ASSERT_EQ(imp_shaft_sphere_to_sphere(a, ra, b, rb, &s), IMP_OK);
    } else {
      ASSERT_EQ(imp_shaft_sphere_to_sphere(b, rb, a, ra, &s), IMP_OK);  // narrowing along d
    }
    shafts.push_back(s);
  }
  std::vector<float> v(n);
  std::vector<uint32_t> flags(n), scene_flags(n);
  ASSERT_EQ(imp_asset_query_batch(asset.get(), nullptr, shafts.data(), n, v.data(), flags.data()),
            IMP_OK);
  std::vector<float> scene_v(n);
  ASSERT_EQ(imp_scene_query_batch(scene.get(), nullptr, shafts.data(), n, scene_v.data(),
                                  scene_flags.data()),
            IMP_OK);
  int culled = 0, reaching = 0;
  for (int i = 0; i < n; ++i) {
    const imp_shaft& s = shafts[i];
    uint32_t single = 0;
    query(asset.get(), s, &single);
    ASSERT_EQ(single, flags[i]) << i;
    ASSERT_EQ((scene_flags[i] & IMP_FLAG_CULLED) != 0, (flags[i] & IMP_FLAG_CULLED) != 0) << i;
    // Points of the envelope: the centre line's point at t and offsets of 0, r(t) / 2 and
    // r(t) perpendicular to d (a wide disc can hold a slice of the box without its rim
    // meeting it).
    float e1[3], e2[3];
    const float helper[3] = {std::fabs(s.dir[0]) < 0.9f ? 1.0f : 0.0f,
                             std::fabs(s.dir[0]) < 0.9f ? 0.0f : 1.0f, 0.0f};
    e1[0] = s.dir[1] * helper[2] - s.dir[2] * helper[1];
    e1[1] = s.dir[2] * helper[0] - s.dir[0] * helper[2];
    e1[2] = s.dir[0] * helper[1] - s.dir[1] * helper[0];
    const float l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    for (float& x : e1) x /= l1;
    e2[0] = s.dir[1] * e1[2] - s.dir[2] * e1[1];
    e2[1] = s.dir[2] * e1[0] - s.dir[0] * e1[2];
    e2[2] = s.dir[0] * e1[1] - s.dir[1] * e1[0];
    bool reaches = false;
    for (int j = 0; j < 400 && !reaches; ++j) {
      const float t = s.t0 + (s.t1 - s.t0) * (static_cast<float>(j) + 0.5f) / 400.0f;
      const float r = s.r0 + s.k * t;
      for (int q = 0; q < 33 && !reaches; ++q) {
        const float rq = q == 32 ? 0.0f : (q < 16 ? r : 0.5f * r);
        const float phi = 6.2831853f * static_cast<float>(q % 16) / 16.0f, c = std::cos(phi) * rq,
                    sn = std::sin(phi) * rq;
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
          const float x = s.origin[k] + t * s.dir[k] + c * e1[k] + sn * e2[k];
          inside = inside && x > info.bbox_min[k] && x < info.bbox_max[k];
        }
        reaches = inside;
      }
    }
    if (flags[i] & IMP_FLAG_CULLED) {
      ++culled;
      ASSERT_FALSE(reaches) << "shaft " << i << " was culled but its envelope enters the box";
      ASSERT_EQ(v[i], 1.0f);
    }
    if (reaches) ++reaching;
  }
  EXPECT_GT(culled, n / 10) << "the set should exercise the cull";
  EXPECT_GT(reaching, n / 10);
}

TEST(RuntimeQuery, RandomQueriesAreFiniteAndInRange) {
  impostor::Asset asset = open_reference();
  std::mt19937 rng(2024);
  std::uniform_real_distribution<float> pos(-4.0f, 4.0f), radius(0.0f, 3.0f), unit(0.0f, 1.0f);
  const int n = 100000;
  std::vector<imp_shaft> shafts;
  shafts.reserve(n);
  for (int i = 0; i < n; ++i) {
    const float a[3] = {pos(rng), pos(rng), pos(rng)}, b[3] = {pos(rng), pos(rng), pos(rng)};
    const float ra = i % 3 == 0 ? 0.0f : radius(rng) * unit(rng);
    const float rb = i % 5 == 0 ? 0.0f : radius(rng);
    imp_shaft s;
    ASSERT_EQ(imp_shaft_sphere_to_sphere(a, ra, b, rb, &s), IMP_OK);
    shafts.push_back(s);
  }
  std::vector<float> visibility(n, -1.0f);
  std::vector<uint32_t> flags(n, 0xffffffffu);
  ASSERT_EQ(imp_asset_query_batch(asset.get(), nullptr, shafts.data(), shafts.size(),
                                  visibility.data(), flags.data()),
            IMP_OK);
  int occluded = 0;
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(std::isfinite(visibility[i])) << i;
    ASSERT_GE(visibility[i], 0.0f) << i;
    ASSERT_LE(visibility[i], 1.0f) << i;
    ASSERT_EQ(flags[i] & ~0x1fu, 0u);
    if (visibility[i] < 1.0f) ++occluded;
    if (i % 97 == 0) {  // the batch equals single queries
      uint32_t f;
      ASSERT_EQ(query(asset.get(), shafts[i], &f), visibility[i]);
      ASSERT_EQ(f, flags[i]);
    }
  }
  EXPECT_GT(occluded, n / 20) << "the random set should exercise the occluding path";
  // Hand-made shafts that break the invariants still give a finite answer in [0, 1].
  imp_shaft bad = shafts[0];
  bad.dir[0] = NAN;
  float v = -1;
  ASSERT_EQ(imp_asset_query(asset.get(), nullptr, &bad, &v, nullptr), IMP_OK);
  EXPECT_TRUE(v >= 0.0f && v <= 1.0f);
  bad = shafts[1];
  bad.c0 = -1e30f;
  bad.r0 = INFINITY;
  ASSERT_EQ(imp_asset_query(asset.get(), nullptr, &bad, &v, nullptr), IMP_OK);
  EXPECT_TRUE(v >= 0.0f && v <= 1.0f);
}

TEST(RuntimeQuery, RejectsBadQueryArguments) {
  impostor::Asset asset = open_reference();
  const imp_shaft s = p2p({0, 0, -3}, {0, 0, 3});
  float v;
  EXPECT_EQ(imp_asset_query(nullptr, nullptr, &s, &v, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query(asset.get(), nullptr, nullptr, &v, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query(asset.get(), nullptr, &s, nullptr, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  imp_query_config config = imp_query_config_default();
  config.similarity_threshold = 1.5f;
  EXPECT_EQ(imp_asset_query(asset.get(), &config, &s, &v, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  config = imp_query_config_default();
  config.fallback_plane_count = 0;
  EXPECT_EQ(imp_asset_query(asset.get(), &config, &s, &v, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  config = imp_query_config_default();
  config.level_selection = 7;
  EXPECT_EQ(imp_asset_query(asset.get(), &config, &s, &v, nullptr), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query_batch(asset.get(), nullptr, nullptr, 0, nullptr, nullptr), IMP_OK);
  EXPECT_EQ(imp_asset_query_batch(asset.get(), nullptr, nullptr, 3, &v, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
}

// ---------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------

std::array<float, 12> translation(float x, float y, float z) {
  return {1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z};
}

TEST(RuntimeScene, TwoInstancesOneBehindTheOtherMultiply) {
  impostor::Asset asset = open_reference();
  impostor::Scene scene;
  EXPECT_EQ(scene.add(asset, impostor::Scene::identity()), 0u);
  EXPECT_EQ(scene.add(asset, translation(0, 0, 4)), 1u);
  EXPECT_EQ(scene.size(), 2u);
  scene.commit();
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> pos(-1.0f, 1.0f);
  int both = 0;
  for (int i = 0; i < 2000; ++i) {
    const float x = pos(rng), y = pos(rng);
    const imp_shaft s = p2p({x, y, -5}, {x, y, 10});
    const float single = asset.query(s).value;  // the shaft meets the untranslated copy alone
    const impostor::Visibility v = scene.query(s);
    ASSERT_NEAR(v.value, single * single, 1e-6f) << x << " " << y;
    if (single < 1.0f) ++both;
    // Stopping between the two copies sees only the first.
    ASSERT_NEAR(scene.query(p2p({x, y, -5}, {x, y, 2})).value, single, 1e-6f);
  }
  EXPECT_GT(both, 100);
  const impostor::Visibility miss = scene.query(p2p({9, 9, -5}, {9, 9, 10}));
  EXPECT_EQ(miss.value, 1.0f);
  EXPECT_EQ(miss.flags, IMP_FLAG_CULLED);
  impostor::Scene empty;
  empty.commit();
  EXPECT_EQ(empty.query(p2p({0, 0, -5}, {0, 0, 5})).value, 1.0f);
}

TEST(RuntimeScene, TransformsShaftsIntoObjectSpace) {
  impostor::Asset asset = open_reference();
  // Object to world: scale 2, rotate 90 degrees about z (x -> y, y -> -x), translate. A
  // quarter turn keeps the instance's world box the box of the turned corners bit for bit
  // (the bound of the mesh touches every face of the object box), so the scene meets every
  // shaft the asset's own box cull meets; under other turns a shaft between the two boxes is
  // answered 1 by the scene (tests/test_object_bound.cpp).
  const float s = 2.0f;
  const std::array<float, 12> xform = {0, -s, 0, 10, s, 0, 0, -3, 0, 0, s, 1};
  impostor::Scene scene;
  scene.add(asset, xform);
  scene.commit();
  auto to_world = [&](std::array<float, 3> p) {
    return std::array<float, 3>{xform[0] * p[0] + xform[1] * p[1] + xform[2] * p[2] + xform[3],
                                xform[4] * p[0] + xform[5] * p[1] + xform[6] * p[2] + xform[7],
                                xform[8] * p[0] + xform[9] * p[1] + xform[10] * p[2] + xform[11]};
  };
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> pos(-2.5f, 2.5f), radius(0.0f, 0.6f);
  for (int i = 0; i < 3000; ++i) {
    const std::array<float, 3> a = {pos(rng), pos(rng), pos(rng) - 3.0f};
    const std::array<float, 3> b = {pos(rng), pos(rng), pos(rng) + 3.0f};
    const float ra = i % 2 ? radius(rng) : 0.0f, rb = radius(rng);
    const imp_shaft object = impostor::Shaft::sphere_to_sphere(a, ra, b, rb);
    const imp_shaft world =
        impostor::Shaft::sphere_to_sphere(to_world(a), s * ra, to_world(b), s * rb);
    const impostor::Visibility expected = asset.query(object);
    const impostor::Visibility got = scene.query(world);
    ASSERT_NEAR(got.value, expected.value, 2e-4f) << i;
    ASSERT_EQ(got.flags & ~IMP_FLAG_CULLED, expected.flags & ~IMP_FLAG_CULLED) << i;
  }
}

TEST(RuntimeScene, RejectsSingularAndNonFiniteTransforms) {
  impostor::Asset asset = open_reference();
  impostor::Scene scene;
  const float singular[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(imp_scene_add_instance(scene.get(), asset.get(), singular, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  const float nan_xform[12] = {1, 0, 0, NAN, 0, 1, 0, 0, 0, 0, 1, 0};
  EXPECT_EQ(imp_scene_add_instance(scene.get(), asset.get(), nan_xform, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_scene_add_instance(scene.get(), nullptr, nan_xform, nullptr),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(scene.size(), 0u);
  EXPECT_THROW(scene.add(asset, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}), impostor::Error);
}

TEST(RuntimeScene, NonUniformScaleStaysConservativeForCulling) {
  impostor::Asset asset = open_reference();
  impostor::Scene scene;
  scene.add(asset, {4, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0.5f, 0});  // world box x in [-4, 4]
  scene.commit();
  // Whatever the scale, a shaft through the middle of the world box is not culled and a
  // far one is.
  EXPECT_EQ(scene.query(p2p({0.1f, 0.1f, -5}, {0.1f, 0.1f, 5})).flags & IMP_FLAG_CULLED, 0u);
  EXPECT_EQ(scene.query(p2p({3.0f, 0.1f, -5}, {3.0f, 0.1f, 5})).flags & IMP_FLAG_CULLED, 0u);
  EXPECT_EQ(scene.query(p2p({20, 0, -5}, {20, 0, 5})).flags, IMP_FLAG_CULLED);
  // The p2p answer is exact under any affine map: it is the same ray.
  const float u = 0.3f, v = -0.2f;
  const float expected = asset.query(p2p({u, v, -5}, {u, v, 5})).value;
  EXPECT_NEAR(scene.query(p2p({4 * u, v, -5}, {4 * u, v, 5})).value, expected, 1e-5f);
}

TEST(RuntimeScene, ManyThreadsGetTheSameAnswersAsOne) {
  impostor::Asset asset = open_reference();
  impostor::Scene scene;
  for (int i = 0; i < 6; ++i)
    scene.add(asset, translation(float(i % 3) * 1.5f, 0, float(i) * 2.5f));
  scene.commit();
  std::mt19937 rng(99);
  std::uniform_real_distribution<float> pos(-3.0f, 6.0f), radius(0.0f, 1.0f);
  std::vector<imp_shaft> shafts;
  for (int i = 0; i < 20000; ++i) {
    shafts.push_back(impostor::Shaft::sphere_to_sphere({pos(rng), pos(rng), -4}, radius(rng),
                                                       {pos(rng), pos(rng), 18}, radius(rng)));
  }
  std::vector<float> reference_values(shafts.size());
  std::vector<uint32_t> reference_flags(shafts.size());
  scene.query_batch(shafts, reference_values.data(), reference_flags.data());
  const int thread_count = 8;
  std::vector<std::vector<float>> values(thread_count, std::vector<float>(shafts.size()));
  std::vector<std::vector<uint32_t>> flags(thread_count, std::vector<uint32_t>(shafts.size()));
  std::vector<std::thread> threads;
  for (int t = 0; t < thread_count; ++t) {
    threads.emplace_back([&, t] {
      // Half the threads go through the single query, in a different order each.
      for (size_t k = 0; k < shafts.size(); ++k) {
        const size_t i = (k * 7919 + size_t(t) * 131) % shafts.size();
        if (t % 2 == 0) {
          imp_scene_query(scene.get(), nullptr, &shafts[i], &values[t][i], &flags[t][i]);
        } else {
          imp_scene_query_batch(scene.get(), nullptr, &shafts[i], 1, &values[t][i], &flags[t][i]);
        }
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < thread_count; ++t) {
    ASSERT_EQ(std::memcmp(values[t].data(), reference_values.data(), shafts.size() * sizeof(float)),
              0)
        << t;
    ASSERT_EQ(flags[t], reference_flags) << t;
  }
}

// ---------------------------------------------------------------------------------------
// The C++ wrapper
// ---------------------------------------------------------------------------------------

TEST(RuntimeWrapper, RaiiAndExceptions) {
  std::vector<uint8_t> bad = reference_bytes();
  bad[0] = 'x';
  try {
    impostor::Asset::open_memory(bad.data(), bad.size());
    FAIL() << "expected impostor::Error";
  } catch (const impostor::Error& e) {
    EXPECT_EQ(e.code(), IMP_ERROR_BAD_MAGIC);
    EXPECT_NE(std::string(e.what()).find("bad magic"), std::string::npos) << e.what();
  }
  impostor::Asset a = open_reference();
  EXPECT_TRUE(a);
  impostor::Asset b = std::move(a);
  EXPECT_FALSE(a);  // NOLINT(bugprone-use-after-move): moved-from handles are empty
  EXPECT_TRUE(b);
  const impostor::Visibility v =
      b.query(impostor::Shaft::point_to_sphere({0, 0, -5}, {0, 0, 5}, 0.1f));
  EXPECT_GE(v.value, 0.0f);
  EXPECT_LT(v.value, 1.0f);
  EXPECT_TRUE(v.reliable());
  b.verify_payloads();
  impostor::Scene scene;
  scene.add(b, impostor::Scene::identity());
  scene.commit();
  impostor::Scene moved = std::move(scene);
  EXPECT_EQ(moved.query(impostor::Shaft::point_to_sphere({0, 0, -5}, {0, 0, 5}, 0.1f)).value,
            v.value);
  std::vector<imp_shaft> shafts = {impostor::Shaft::point_to_point({0, 0, -5}, {0, 0, 5})};
  float out[1];
  b.query_batch(shafts, out);
  EXPECT_EQ(out[0], b.query(shafts[0]).value);
}

}  // namespace
