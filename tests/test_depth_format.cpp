// Format 2.2: the depth channel written by serialize_pcso and read by libimpostor. Real bakes
// with depth (one node and a tree, unorm8 and bc4); every new field is corrupted in turn and the
// image must be refused with a message that names the field's fault.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "bake.h"
#include "generated_meshes.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "pcso_bytes.h"
#include "pcso_format.h"

namespace {

using pcso::test::read_at;
using pcso::test::reseal;
using pcso::test::write_at;

std::vector<uint8_t> bake(uint32_t encoding, uint32_t leaf_triangles = 0, bool depth = true) {
  pcso::BakeSettings s;
  s.planes = 8;
  s.resolution = 16;
  s.levels = 5;
  s.encoding = encoding;
  s.leaf_triangles = leaf_triangles;
  s.depth = depth;
  return pcso::bake_impostor(pcso::test::two_balls(0.3, {1, 0, 0}, {-1, 0.5, 0.2}, 8, 16), s);
}

const std::vector<uint8_t>& unorm8() {
  static const std::vector<uint8_t> b = bake(PCSO_ENCODING_UNORM8);
  return b;
}
const std::vector<uint8_t>& bc4_tree() {
  static const std::vector<uint8_t> b = bake(PCSO_ENCODING_BC4, 100);
  return b;
}

struct Opened {
  imp_result result;
  std::string message;
};

Opened open(const std::vector<uint8_t>& bytes) {
  imp_open_options options = imp_open_options_default();
  options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  char err[512] = "";
  const imp_result r =
      imp_asset_open_memory(bytes.data(), bytes.size(), &options, &asset, err, sizeof err);
  imp_asset_close(asset);
  return {r, err};
}

void expect_refused(const std::vector<uint8_t>& bytes, imp_result code, const std::string& words) {
  const Opened o = open(bytes);
  EXPECT_EQ(o.result, code) << o.message;
  EXPECT_NE(o.message.find(words), std::string::npos)
      << "expected \"" << words << "\" in: " << o.message;
}

pcso_file_header header(const std::vector<uint8_t>& bytes) {
  return read_at<pcso_file_header>(bytes, 0);
}

std::vector<uint8_t> with_header(const std::vector<uint8_t>& original,
                                 const std::function<void(pcso_file_header&)>& edit) {
  std::vector<uint8_t> bytes = original;
  pcso_file_header h = header(bytes);
  edit(h);
  write_at(bytes, 0, h);
  reseal(bytes);
  return bytes;
}

uint64_t depth_record_offset(const std::vector<uint8_t>& bytes, uint64_t index) {
  const pcso_file_header h = header(bytes);
  return h.depth_records_offset + index * h.depth_record_size;
}

std::vector<uint8_t> with_depth_record(const std::vector<uint8_t>& original, uint64_t index,
                                       const std::function<void(pcso_depth_record&)>& edit) {
  std::vector<uint8_t> bytes = original;
  pcso_depth_record d = read_at<pcso_depth_record>(bytes, depth_record_offset(bytes, index));
  edit(d);
  write_at(bytes, depth_record_offset(bytes, index), d);
  reseal(bytes);
  return bytes;
}

// The first level record with a depth payload (plane 0, level depth_level_begin of node 0).
uint64_t first_depth_record(const std::vector<uint8_t>& bytes) {
  const pcso_file_header h = header(bytes);
  const pcso_node_record root = read_at<pcso_node_record>(bytes, h.nodes_offset);
  return h.depth_level_begin > root.level_begin ? h.depth_level_begin - root.level_begin : 0;
}

TEST(DepthFormat, BakesOpenAndReportTheirDepth) {
  for (const std::vector<uint8_t>* bytes : {&unorm8(), &bc4_tree()}) {
    const pcso_file_header h = header(*bytes);
    EXPECT_EQ(h.version_minor, 2u);
    EXPECT_EQ(h.flags, PCSO_FLAG_DEPTH);
    EXPECT_EQ(h.depth_record_size, sizeof(pcso_depth_record));
    EXPECT_EQ(h.depth_level_begin, 3u);
    const Opened o = open(*bytes);
    ASSERT_EQ(o.result, IMP_OK) << o.message;
    const impostor::Asset asset = impostor::Asset::open_memory(bytes->data(), bytes->size());
    uint32_t with_depth = 0;
    for (uint32_t n = 0; n < asset.node_count(); ++n) {
      imp_node_info node{};
      node.struct_size = sizeof node;
      ASSERT_EQ(imp_asset_get_node(asset.get(), n, &node), IMP_OK);
      for (uint32_t p = 0; p < 8; ++p) {
        for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
          imp_depth_info d;
          const imp_result r = imp_node_get_depth(asset.get(), n, p, l, &d);
          if (l < h.depth_level_begin) {
            EXPECT_EQ(r, IMP_ERROR_OUT_OF_RANGE);
            continue;
          }
          ASSERT_EQ(r, IMP_OK);
          ++with_depth;
          EXPECT_GT(d.depth_range, 0.0f);
          imp_level_info li;
          ASSERT_EQ(imp_node_get_level(asset.get(), n, p, l, &li), IMP_OK);
          // Premultiplied: a texel's depth value is at most its coverage (to quantisation).
          std::vector<float> depth(li.width), coverage(li.width);
          for (uint32_t y = 0; y < li.height; ++y) {
            ASSERT_EQ(imp_node_depth_decode_row(asset.get(), n, p, l, y, depth.data()), IMP_OK);
            ASSERT_EQ(imp_node_level_decode_row(asset.get(), n, p, l, y, coverage.data()), IMP_OK);
            for (uint32_t x = 0; x < li.width; ++x) {
              EXPECT_LE(depth[x], coverage[x] + 0.05f) << n << " " << p << " " << l;
            }
          }
        }
      }
    }
    EXPECT_GT(with_depth, 0u);
  }
  // Without depth: 2.1, no depth anywhere.
  const std::vector<uint8_t> plain = bake(PCSO_ENCODING_UNORM8, 0, false);
  EXPECT_EQ(header(plain).version_minor, 1u);
  const impostor::Asset asset = impostor::Asset::open_memory(plain.data(), plain.size());
  imp_depth_info d;
  EXPECT_EQ(imp_node_get_depth(asset.get(), 0, 0, 4, &d), IMP_ERROR_OUT_OF_RANGE);
}

TEST(DepthFormat, RejectsBadHeaderFields) {
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.flags = 3; }), IMP_ERROR_CORRUPT,
                 "bits 0x2 are unknown in a 2.2 file");
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.version_minor = 1; }),
                 IMP_ERROR_CORRUPT, "bits 0x1 are unknown in a 2.1 file");
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.depth_record_size = 16; }),
                 IMP_ERROR_CORRUPT, "depth_record_size 16 B is smaller than 24 B");
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.depth_level_begin = 6; }),
                 IMP_ERROR_CORRUPT, "depth_level_begin 6 is past level_count 5");
  expect_refused(
      with_header(unorm8(), [](pcso_file_header& h) { h.depth_records_offset = h.levels_offset; }),
      IMP_ERROR_CORRUPT, "overlap");
  expect_refused(
      with_header(unorm8(), [](pcso_file_header& h) { h.depth_records_offset = h.records_size; }),
      IMP_ERROR_CORRUPT, "depth records");
  expect_refused(
      with_header(unorm8(), [](pcso_file_header& h) { h.depth_records_offset = ~uint64_t{0}; }),
      IMP_ERROR_CORRUPT, "depth records");
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.depth_record_size = ~0u; }),
                 IMP_ERROR_CORRUPT, "depth records");
  // A level below depth_level_begin must have no depth, one at or above it must: moving the
  // boundary makes the records disagree.
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.depth_level_begin = 4; }),
                 IMP_ERROR_CORRUPT, "is not zero below depth_level_begin 4");
  expect_refused(with_header(unorm8(), [](pcso_file_header& h) { h.depth_level_begin = 2; }),
                 IMP_ERROR_CORRUPT, "level 2 of plane 0: depth payload_size 0 B");
}

TEST(DepthFormat, RejectsBadDepthRanges) {
  for (const float bad : {-1.0f, NAN, INFINITY}) {
    std::vector<uint8_t> bytes = unorm8();
    const pcso_file_header h = header(bytes);
    const uint64_t at = h.node_planes_offset + 3 * h.node_plane_record_size +
                        offsetof(pcso_node_plane_record, depth_range);
    write_at(bytes, at, bad);
    reseal(bytes);
    expect_refused(bytes, IMP_ERROR_CORRUPT, "node 0, plane 3: depth_range");
  }
}

TEST(DepthFormat, RejectsBadDepthPayloadFields) {
  const uint64_t i = first_depth_record(unorm8());
  expect_refused(with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_size -= 1; }),
                 IMP_ERROR_CORRUPT, "level 3 of plane 0: depth payload_size");
  expect_refused(
      with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_offset += 4; }),
      IMP_ERROR_CORRUPT, "depth payload offset 0x");
  // Over its own level's coverage payload, and over the next level's.
  expect_refused(
      with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_offset -= 8; }),
      IMP_ERROR_CORRUPT, "(depth): payload [offset 0x");
  expect_refused(
      with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_offset += 8; }),
      IMP_ERROR_CORRUPT, "before the end 0x");
  expect_refused(
      with_depth_record(unorm8(), i,
                        [](pcso_depth_record& d) { d.payload_offset = uint64_t{1} << 62; }),
      IMP_ERROR_CORRUPT, "depth payload [offset 0x4000000000000000");
  expect_refused(with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_offset = 8; }),
                 IMP_ERROR_CORRUPT, "starts before the payload area");
  expect_refused(with_depth_record(unorm8(), 1, [](pcso_depth_record& d) { d.payload_size = 8; }),
                 IMP_ERROR_CORRUPT, "is not zero below depth_level_begin 3");
  expect_refused(
      with_depth_record(unorm8(), i, [](pcso_depth_record& d) { d.payload_checksum ^= 1; }),
      IMP_ERROR_CHECKSUM, "level 3 of plane 0: depth payload [offset");
}

TEST(DepthFormat, RejectsACorruptDepthPayload) {
  // A flipped texel: the payload checksum (on verification).
  std::vector<uint8_t> bytes = unorm8();
  const pcso_depth_record d =
      read_at<pcso_depth_record>(bytes, depth_record_offset(bytes, first_depth_record(bytes)));
  bytes[size_t(d.payload_offset + d.payload_size / 2)] ^= 0x40;
  expect_refused(bytes, IMP_ERROR_CHECKSUM, "depth payload");
  // A bc4 depth payload's block map: a reserved field set (resealed checksum).
  bytes = bc4_tree();
  const uint64_t i = first_depth_record(bytes);
  const pcso_depth_record b = read_at<pcso_depth_record>(bytes, depth_record_offset(bytes, i));
  pcso_bc4_group g = read_at<pcso_bc4_group>(bytes, b.payload_offset);
  g.reserved = 1;
  write_at(bytes, b.payload_offset, g);
  pcso_depth_record fixed = b;
  fixed.payload_checksum = imp_checksum64(bytes.data() + b.payload_offset, b.payload_size, 0);
  write_at(bytes, depth_record_offset(bytes, i), fixed);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "(depth): bc4 block group 0");
  // A byte in the padding after a depth payload (one whose size is not a multiple of 8).
  bytes = unorm8();
  uint64_t gap = 0;
  for (uint64_t r = 0; r < header(bytes).level_record_count && gap == 0; ++r) {
    const pcso_depth_record dr = read_at<pcso_depth_record>(bytes, depth_record_offset(bytes, r));
    if (dr.payload_size % 8 != 0) gap = dr.payload_offset + dr.payload_size;
  }
  ASSERT_NE(gap, 0u) << "no depth payload followed by padding";
  bytes[size_t(gap)] = 1;
  expect_refused(bytes, IMP_ERROR_CORRUPT, "not zero");
}

TEST(DepthFormat, EveryTruncationIsRefused) {
  const std::vector<uint8_t>& full = bc4_tree();
  for (size_t size = 0; size < full.size(); size += 97) {
    const std::vector<uint8_t> part(full.begin(), full.begin() + static_cast<ptrdiff_t>(size));
    EXPECT_NE(open(part).result, IMP_OK) << size;
  }
}

}  // namespace
