// Format 2.0: the node table written by serialize_pcso and read by libimpostor. Trees are
// real bakes of parts of a mesh (node_trees.h); every new field is corrupted in turn and the
// file must be refused with a message that names the file and the field's fault.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "node_trees.h"
#include "pcso_bytes.h"
#include "pcso_format.h"
#include "pcso_writer.h"

namespace {

namespace fs = std::filesystem;
using pcso::BakedImpostor;

using pcso::test::level_record_at;
using pcso::test::read_at;
using pcso::test::reseal;
using pcso::test::set_level_record_at;
using pcso::test::write_at;

// Edits the header of `bytes` and reseals.
void edit_header(std::vector<uint8_t>& bytes, const std::function<void(pcso_file_header&)>& edit) {
  pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  edit(h);
  write_at(bytes, 0, h);
  reseal(bytes);
}

struct Opened {
  imp_result result;
  std::string message;
};

// Opens `bytes` from a file (so the message names it) with `options`.
Opened open_as_file(const std::vector<uint8_t>& bytes, const std::string& name,
                    imp_open_options options = imp_open_options_default()) {
  const fs::path path = fs::path(::testing::TempDir()) / name;
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  imp_asset* asset = nullptr;
  char err[512] = "";
  options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  const imp_result r = imp_asset_open_file(path.c_str(), &options, &asset, err, sizeof err);
  imp_asset_close(asset);
  fs::remove(path);
  return {r, err};
}

const std::vector<uint8_t>& tree_bytes() {
  static const std::vector<uint8_t> bytes = pcso::serialize_pcso(pcso::test::two_sphere_tree());
  return bytes;
}

uint64_t node_offset(const std::vector<uint8_t>& bytes, uint32_t n) {
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  return h.nodes_offset + uint64_t(n) * h.node_record_size;
}

// A copy of the tree file with node n's record edited by `edit`, resealed.
std::vector<uint8_t> with_node(uint32_t n, const std::function<void(pcso_node_record&)>& edit) {
  std::vector<uint8_t> bytes = tree_bytes();
  pcso_node_record r = read_at<pcso_node_record>(bytes, node_offset(bytes, n));
  edit(r);
  write_at(bytes, node_offset(bytes, n), r);
  reseal(bytes);
  return bytes;
}

std::vector<uint8_t> with_header(const std::function<void(pcso_file_header&)>& edit) {
  std::vector<uint8_t> bytes = tree_bytes();
  edit_header(bytes, edit);
  return bytes;
}

void expect_refused(const std::vector<uint8_t>& bytes, imp_result code, const std::string& words,
                    imp_open_options options = imp_open_options_default()) {
  const std::string name =
      "refused-" + std::to_string(imp_checksum64(bytes.data(), bytes.size(), 0)) + ".pcso";
  const Opened o = open_as_file(bytes, name, options);
  EXPECT_EQ(o.result, code) << o.message;
  EXPECT_NE(o.message.find(name + ": "), std::string::npos) << o.message;
  EXPECT_NE(o.message.find(words), std::string::npos)
      << "expected \"" << words << "\" in: " << o.message;
}

TEST(Format2, TreeRoundTripsThroughTheReader) {
  const BakedImpostor imp = pcso::test::two_sphere_tree();
  const std::vector<uint8_t> bytes = pcso::serialize_pcso(imp);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  asset.verify_payloads();
  const imp_asset_info info = asset.info();
  EXPECT_EQ(info.version_major, 2u);
  EXPECT_EQ(info.version_minor, 1u);  // the baker writes the newest minor: 2.1
  EXPECT_EQ(info.level_count, 5u);
  ASSERT_EQ(asset.node_count(), 3u);
  for (uint32_t n = 0; n < 3; ++n) {
    const pcso::BakedNode& baked = imp.nodes[n];
    const imp_node_info node = asset.node(n);
    EXPECT_EQ(node.first_child, n == 0 ? 1u : 0u);
    EXPECT_EQ(node.child_count, n == 0 ? 2u : 0u);
    EXPECT_EQ(node.level_begin, baked.level_begin);
    EXPECT_EQ(node.level_end, 5u);
    EXPECT_EQ(node.triangle_count, baked.triangle_count);
    EXPECT_EQ(node.cutover_radius, float(baked.cutover_radius));
    EXPECT_EQ(node.center[0], float(baked.center.x));
    EXPECT_EQ(node.bbox_min[1], float(baked.bbox_min.y));
    for (uint32_t p = 0; p < info.plane_count; ++p) {
      const pcso::BakedPlane& plane = baked.planes[p];
      EXPECT_EQ(asset.node_plane(n, p).covered_area, float(plane.covered_area));
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        const pcso::PyramidLevel& level = plane.levels[l - node.level_begin];
        const imp_level_info li = asset.node_level(n, p, l);
        ASSERT_EQ(li.width, level.image.width);
        ASSERT_EQ(li.height, level.image.height);
        EXPECT_EQ(li.level, l);
        EXPECT_EQ(li.blur_radius, float(level.blur_radius));
        for (uint32_t y = 0; y < li.height; ++y) {
          const std::vector<float> row = asset.node_decode_row(n, p, l, y);
          for (uint32_t x = 0; x < li.width; ++x) {
            const float baked_value = level.image.texels[size_t(y) * li.width + x];
            EXPECT_NEAR(row[x], baked_value, 0.5 / 255 + 1e-6);
          }
        }
      }
    }
  }
  // Levels a node does not store are out of range, for nodes and for node 0's own getters.
  imp_level_info li;
  EXPECT_EQ(imp_node_get_level(asset.get(), 0, 0, 1, &li), IMP_ERROR_OUT_OF_RANGE);
  EXPECT_EQ(imp_asset_get_level(asset.get(), 0, 1, &li), IMP_ERROR_OUT_OF_RANGE);
  EXPECT_EQ(imp_asset_get_level(asset.get(), 0, 2, &li), IMP_OK);
  EXPECT_EQ(imp_node_get_level(asset.get(), 3, 0, 0, &li), IMP_ERROR_OUT_OF_RANGE);
  imp_node_info ni{};
  ni.struct_size = sizeof ni;
  EXPECT_EQ(imp_asset_get_node(asset.get(), 3, &ni), IMP_ERROR_OUT_OF_RANGE);
  ni.struct_size = 0;
  EXPECT_EQ(imp_asset_get_node(asset.get(), 0, &ni), IMP_ERROR_INVALID_ARGUMENT);
}

TEST(Format2, ShortNodeInfoGetsOnlyItsFields) {
  const impostor::Asset asset =
      impostor::Asset::open_memory(tree_bytes().data(), tree_bytes().size());
  struct {
    imp_node_info info;
    uint32_t guard;
  } out;
  std::memset(&out, 0xAB, sizeof out);
  out.info.struct_size = offsetof(imp_node_info, level_begin);  // knows two fields only
  ASSERT_EQ(imp_asset_get_node(asset.get(), 0, &out.info), IMP_OK);
  EXPECT_EQ(out.info.first_child, 1u);
  EXPECT_EQ(out.info.child_count, 2u);
  uint32_t untouched;
  std::memcpy(&untouched, &out.info.level_begin, 4);
  EXPECT_EQ(untouched, 0xABABABABu);
}

TEST(Format2, OneNodeFilesAreTheSameInBothVersions) {
  BakedImpostor imp = pcso::test::two_sphere_tree();
  imp.nodes.resize(1);
  const pcso::Mesh both = pcso::test::merged(pcso::test::uv_sphere(1.0, {-2, 0, 0}, 8, 16),
                                             pcso::test::uv_sphere(1.0, {2, 0, 0}, 8, 16));
  imp.nodes[0] = pcso::test::bake_test_node(both, pcso::make_planes(8), 16, 0, 5);
  const std::vector<uint8_t> v1 = pcso::serialize_pcso(imp, 1);
  const std::vector<uint8_t> v2 = pcso::serialize_pcso(imp, 2);
  const impostor::Asset a1 = impostor::Asset::open_memory(v1.data(), v1.size());
  const impostor::Asset a2 = impostor::Asset::open_memory(v2.data(), v2.size());
  EXPECT_EQ(a1.info().version_major, 1u);
  EXPECT_EQ(a2.info().version_major, 2u);
  ASSERT_EQ(a1.node_count(), 1u);
  ASSERT_EQ(a2.node_count(), 1u);
  EXPECT_EQ(a1.node(0).level_end, 5u);
  EXPECT_EQ(a1.node(0).triangle_count, a2.node(0).triangle_count);
  for (uint32_t p = 0; p < 8; ++p) {
    for (uint32_t l = 0; l < 5; ++l) {
      const imp_level_info l1 = a1.level(p, l), l2 = a2.level(p, l);
      ASSERT_EQ(l1.payload_size, l2.payload_size);
      EXPECT_EQ(std::memcmp(l1.payload, l2.payload, size_t(l1.payload_size)), 0);
    }
  }
  imp_shaft shaft = impostor::Shaft::point_to_sphere({-2, 0, -5}, {-2, 0.2f, 5}, 0.3f);
  EXPECT_EQ(a1.query(shaft).value, a2.query(shaft).value);
}

TEST(Format2, Version1RefusesWhatItCannotHold) {
  const BakedImpostor tree = pcso::test::two_sphere_tree();
  try {
    pcso::serialize_pcso(tree, 1);
    ADD_FAILURE() << "a three-node tree was written as 1.0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("format 1.0 holds one node"), std::string::npos)
        << e.what();
  }
  BakedImpostor coarse = tree;
  coarse.nodes.resize(1);
  coarse.nodes[0].child_count = 0;
  EXPECT_THROW(pcso::serialize_pcso(coarse, 1), std::invalid_argument);  // no level 0
  BakedImpostor newer = pcso::test::two_sphere_tree(8, 16, 5);
  newer.nodes.resize(1);
  newer.nodes[0].child_count = 0;
  newer.nodes[0].level_begin = 0;
  newer.nodes[0].planes[0].encodings[0] = PCSO_ENCODING_FLOAT + 1;
  try {
    pcso::serialize_pcso(newer, 1);
    ADD_FAILURE() << "an encoding newer than 1.0's was written as 1.0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not in format 1.0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(pcso::serialize_pcso(tree, 3), std::invalid_argument);
  BakedImpostor bad_children = tree;
  bad_children.nodes[0].child_count = 3;  // [1, 4) past the three nodes
  EXPECT_THROW(pcso::serialize_pcso(bad_children), std::invalid_argument);
}

TEST(Format2, RejectsChildrenBeforeTheirParent) {
  expect_refused(with_node(0, [](pcso_node_record& r) { r.first_child = 0; }), IMP_ERROR_CORRUPT,
                 "node 0: children [0, 0 + 2) must come after it");
  // A node that names itself or an earlier node (a cycle) is refused the same way.
  expect_refused(with_node(1,
                           [](pcso_node_record& r) {
                             r.first_child = 1;
                             r.child_count = 1;
                           }),
                 IMP_ERROR_CORRUPT, "node 1: children [1, 1 + 1) must come after it");
}

TEST(Format2, RejectsChildrenOutsideTheTable) {
  expect_refused(with_node(0, [](pcso_node_record& r) { r.child_count = 3; }), IMP_ERROR_CORRUPT,
                 "inside the 3 nodes");
  expect_refused(with_node(0, [](pcso_node_record& r) { r.child_count = 0xFFFFFFFFu; }),
                 IMP_ERROR_CORRUPT, "inside the 3 nodes");
}

TEST(Format2, RejectsANodeWithTwoParentsOrNone) {
  expect_refused(with_node(1,
                           [](pcso_node_record& r) {
                             r.first_child = 2;
                             r.child_count = 1;
                           }),
                 IMP_ERROR_CORRUPT, "node 2 is a child of both node 0 and node 1");
  expect_refused(with_node(0, [](pcso_node_record& r) { r.child_count = 1; }), IMP_ERROR_CORRUPT,
                 "node 2 is the child of no node");
  expect_refused(with_node(2, [](pcso_node_record& r) { r.first_child = 1; }), IMP_ERROR_CORRUPT,
                 "node 2: a leaf (child_count 0) with first_child 1");
}

TEST(Format2, RejectsTreesDeeperThanTheLimit) {
  // A chain: node n's only child is node n + 1.
  BakedImpostor chain = pcso::test::two_sphere_tree(2, 4, 1);
  const pcso::BakedNode leaf = chain.nodes[1];
  chain.nodes.assign(67, leaf);
  for (uint32_t n = 0; n + 1 < chain.nodes.size(); ++n) {
    chain.nodes[n].first_child = n + 1;
    chain.nodes[n].child_count = 1;
  }
  chain.bake_info.triangle_count = leaf.triangle_count;
  std::vector<uint8_t> bytes = pcso::serialize_pcso(chain);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "node 65 lies at depth 65, deeper than 64");
  chain.nodes.resize(65);
  chain.nodes[64].child_count = 0;
  chain.nodes[64].first_child = 0;
  bytes = pcso::serialize_pcso(chain);
  EXPECT_EQ(open_as_file(bytes, "chain64.pcso").result, IMP_OK);
}

TEST(Format2, RejectsBadLevelRanges) {
  expect_refused(with_node(1, [](pcso_node_record& r) { r.level_end = 6; }), IMP_ERROR_CORRUPT,
                 "node 1: level range [0, 6) is empty or outside [0, level_count 5]");
  expect_refused(with_node(1, [](pcso_node_record& r) { r.level_begin = r.level_end; }),
                 IMP_ERROR_CORRUPT, "node 1: level range [5, 5) is empty");
  // A range that does not match the records that follow: the partition breaks.
  expect_refused(with_node(1, [](pcso_node_record& r) { r.level_begin = 1; }), IMP_ERROR_CORRUPT,
                 "node 2: first_level_record");
  expect_refused(with_node(2, [](pcso_node_record& r) { r.first_level_record += 1; }),
                 IMP_ERROR_CORRUPT, "node 2: first_level_record");
  expect_refused(with_header([](pcso_file_header& h) { h.level_record_count -= 1; }),
                 IMP_ERROR_CORRUPT, "run past level_record_count");
}

// The 2.0 golden tree (a 2.0 level record names its node, plane and level; a 2.1 record's
// position says them, so only a 2.0 file can disagree).
std::vector<uint8_t> golden_2_0_tree() {
  std::ifstream in(std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v2.0-tree-bc4.pcso",
                   std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Format2, RejectsLevelRecordsOfAnotherNode) {
  std::vector<uint8_t> bytes = golden_2_0_tree();
  ASSERT_FALSE(bytes.empty());
  const pcso_node_record n1 = read_at<pcso_node_record>(bytes, node_offset(bytes, 1));
  pcso_level_record2 r = level_record_at(bytes, n1.first_level_record);
  r.node = 2;
  set_level_record_at(bytes, n1.first_level_record, r);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "says node 2 plane 0 level 1 where node 1 plane 0");
  // The level is the pyramid's index, not the rank in the node's range.
  bytes = golden_2_0_tree();
  r = level_record_at(bytes, 0);
  EXPECT_EQ(r.base.level, 2u);
  r.base.level = 0;
  set_level_record_at(bytes, 0, r);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT,
                 "says node 0 plane 0 level 0 where node 0 plane 0 level 2");
  // A 2.0 file keeps its 80 B records.
  bytes = golden_2_0_tree();
  edit_header(bytes, [](pcso_file_header& h) { h.level_record_size = 64; });
  expect_refused(bytes, IMP_ERROR_CORRUPT, "level_record_size 64 B is smaller than 80 B");
}

// 2.1 payloads follow one another in record order on multiples of 8: one that starts inside
// the one before is refused, whatever the checksums say; offsets that are multiples of 8 but
// not of 64 are what the baker writes.
TEST(Format2, Version2_1PayloadsArePackedInRecordOrder) {
  std::vector<uint8_t> bytes = tree_bytes();
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  ASSERT_EQ(h.level_record_size, sizeof(pcso_level_record2_1));
  uint64_t unaligned_to_64 = 0;
  for (uint64_t i = 0; i < h.level_record_count; ++i) {
    const pcso_level_record r = level_record_at(bytes, i).base;
    EXPECT_EQ(r.payload_offset % PCSO_ALIGNMENT_2_1, 0u) << i;
    if (i + 1 < h.level_record_count) {
      EXPECT_EQ(level_record_at(bytes, i + 1).base.payload_offset,
                (r.payload_offset + r.payload_size + 7) / 8 * 8)
          << i;
    }
    unaligned_to_64 += r.payload_offset % PCSO_ALIGNMENT != 0;
  }
  EXPECT_GT(unaligned_to_64, 0u);
  pcso_level_record2 second = level_record_at(bytes, 1);
  second.base.payload_offset -= PCSO_ALIGNMENT_2_1;
  set_level_record_at(bytes, 1, second);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "before the end 0x");
  bytes = tree_bytes();
  pcso_level_record2 first = level_record_at(bytes, 0);
  first.base.payload_offset += 4;
  set_level_record_at(bytes, 0, first);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "payload offset 0x");
  expect_refused(with_header([](pcso_file_header& hh) { hh.level_record_size = 48; }),
                 IMP_ERROR_CORRUPT, "level_record_size 48 B is smaller than 56 B");
}

TEST(Format2, RejectsCountsOverTheLimits) {
  imp_open_options options = imp_open_options_default();
  options.max_nodes = 2;
  expect_refused(tree_bytes(), IMP_ERROR_LIMIT, "node_count 3 exceeds the limit 2", options);
  expect_refused(with_header([](pcso_file_header& h) { h.node_count = 0; }), IMP_ERROR_CORRUPT,
                 "node_count is 0");
  expect_refused(with_header([](pcso_file_header& h) { h.node_count = 70000; }), IMP_ERROR_LIMIT,
                 "node_count 70000 exceeds the limit 65536");
  expect_refused(with_header([](pcso_file_header& h) { h.level_record_count = 0; }),
                 IMP_ERROR_CORRUPT, "level_record_count 0 is outside");
  expect_refused(with_header([](pcso_file_header& h) { h.level_record_count = uint64_t(1) << 40; }),
                 IMP_ERROR_CORRUPT, "is outside [1, nodes 3 x planes 8 x levels 5]");
  expect_refused(with_header([](pcso_file_header& h) { h.node_count = 4; }), IMP_ERROR_CORRUPT,
                 "lie outside the records");
}

TEST(Format2, RejectsBadRecordSizesAndRegions) {
  expect_refused(with_header([](pcso_file_header& h) { h.node_record_size = 64; }),
                 IMP_ERROR_CORRUPT, "node_record_size 64 B is smaller than 128 B");
  expect_refused(with_header([](pcso_file_header& h) { h.node_plane_record_size = 4; }),
                 IMP_ERROR_CORRUPT, "node_plane_record_size 4 B is smaller than 8 B");
  expect_refused(with_header([](pcso_file_header& h) { h.nodes_offset = h.bake_info_offset; }),
                 IMP_ERROR_CORRUPT, "overlap");
  expect_refused(with_header([](pcso_file_header& h) { h.node_planes_offset = h.records_size; }),
                 IMP_ERROR_CORRUPT, "node-plane records");
}

TEST(Format2, RejectsBadNodeFields) {
  expect_refused(with_node(1, [](pcso_node_record& r) { r.cutover_radius = -1; }),
                 IMP_ERROR_CORRUPT, "node 1: cutover_radius -1");
  expect_refused(with_node(1, [](pcso_node_record& r) { r.cutover_radius = NAN; }),
                 IMP_ERROR_CORRUPT, "node 1: cutover_radius");
  expect_refused(with_node(2, [](pcso_node_record& r) { r.bbox_min[1] = 5; }), IMP_ERROR_CORRUPT,
                 "node 2: bbox_min[1] = 5 is above");
  expect_refused(with_node(2, [](pcso_node_record& r) { r.center[0] = 100; }), IMP_ERROR_CORRUPT,
                 "node 2: center[0] = 100 lies outside");
  expect_refused(with_node(1, [](pcso_node_record& r) { r.bbox_max[2] = INFINITY; }),
                 IMP_ERROR_CORRUPT, "node 1: bounding box or centre is not finite");
  expect_refused(with_node(0, [](pcso_node_record& r) { r.bbox_max[2] += 1; }), IMP_ERROR_CORRUPT,
                 "node 0: box or centre differs from the header's");
}

TEST(Format2, RejectsBadCoveredAreas) {
  std::vector<uint8_t> bytes = tree_bytes();
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  const uint64_t node1_plane3 =
      h.node_planes_offset + (1 * h.plane_count + 3) * h.node_plane_record_size;
  write_at(bytes, node1_plane3, -2.0f);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "node 1, plane 3: covered_area -2");
  bytes = tree_bytes();
  const float area = read_at<float>(bytes, h.node_planes_offset);
  write_at(bytes, h.node_planes_offset, area * 2);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "node 0, plane 0: covered_area");
}

TEST(Format2, FlippedNodeBytesAreChecksumErrors) {
  std::vector<uint8_t> bytes = tree_bytes();
  bytes[node_offset(bytes, 1) + offsetof(pcso_node_record, child_count)] ^= 1;
  expect_refused(bytes, IMP_ERROR_CHECKSUM, "records checksum");
}

TEST(Format2, LevelMessagesNameTheNode) {
  std::vector<uint8_t> bytes = tree_bytes();
  const pcso_node_record n2 = read_at<pcso_node_record>(bytes, node_offset(bytes, 2));
  pcso_level_record2 r = level_record_at(bytes, n2.first_level_record + 1);
  r.base.width = 0;
  set_level_record_at(bytes, n2.first_level_record + 1, r);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT, "node 2, level 1 of plane 0: size 0 x");
}

TEST(Format2, Bc4LevelsAreRefusedInVersion1Files) {
  BakedImpostor imp = pcso::test::two_sphere_tree();
  imp.nodes.resize(1);
  imp.nodes[0] = pcso::test::bake_test_node(pcso::test::uv_sphere(1.0, {0, 0, 0}, 8, 16),
                                            pcso::make_planes(8), 16, 0, 5);
  std::vector<uint8_t> bytes = pcso::serialize_pcso(imp, 1);
  const pcso_file_header h = read_at<pcso_file_header>(bytes, 0);
  pcso_level_record r = read_at<pcso_level_record>(bytes, h.levels_offset);
  r.encoding = PCSO_ENCODING_BC4;
  write_at(bytes, h.levels_offset, r);
  reseal(bytes);
  expect_refused(bytes, IMP_ERROR_CORRUPT,
                 "level 0 of plane 0: encoding 5 (bc4) is a format 2.0 encoding, in a 1.0 file");
}

TEST(Format2, EveryTruncationIsRefused) {
  const std::vector<uint8_t>& bytes = tree_bytes();
  for (size_t n = 0; n < bytes.size(); n += 97) {
    imp_asset* asset = nullptr;
    EXPECT_NE(imp_asset_open_memory(bytes.data(), n, nullptr, &asset, nullptr, 0), IMP_OK) << n;
    EXPECT_EQ(asset, nullptr);
  }
}

}  // namespace
