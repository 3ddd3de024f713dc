// Golden files pin format versions 1.0, 2.0, 2.1 and 2.2: files baked by pcso 0.1.0 and committed
// under tests/golden/ must stay readable, with the same values, by every later version of
// libimpostor. A change to the layout bumps the format version and adds new golden files;
// it never edits these. Regenerate nothing here: the values below were read from the files
// when they were made (1.0: `pcso bake tests/golden/golden_source.obj --planes 4 --resolution 16
// [--encoding half]` with pcso 0.1.0 of format 1.0; 2.0: the same command for
// pcso-v2.0-unorm8.pcso, and `... --leaf-triangles 6 --encoding bc4` for
// pcso-v2.0-tree-bc4.pcso; 2.1: that last command again for pcso-v2.1-tree-bc4.pcso; 2.2: the
// same once more, with `--depth`, for
// pcso-v2.2-tree-bc4-depth.pcso).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "impostor/impostor.h"

namespace {

struct GoldenLevel {
  uint32_t plane, level, width, height;
  float origin_u, origin_v, texel_size, blur_radius;
  double texel_sum;  // sum of decoded texels
  double sample;     // imp_level_sample at (u, v) = (0.1, -0.2)
};

const GoldenLevel kUnorm8[] = {
    {0, 0, 13, 16, -1.17942679f, -1.55442679f, 0.194303349f, 0.0f, 110.439218, 0.836356461},
    {0, 1, 15, 18, -1.37373018f, -1.74873018f, 0.194303349f, 0.194303349f, 110.423534, 0.782539368},
    {0, 2, 17, 20, -1.56803346f, -1.94303346f, 0.194303349f, 0.388606697f, 110.454908, 0.707059205},
    {0, 3, 11, 12, -1.95664024f, -2.33164024f, 0.388606697f, 0.777213395f, 27.6117664, 0.684648871},
    {0, 4, 8, 8, -2.73385358f, -3.10885358f, 0.777213395f, 1.55442679f, 6.88235334, 0.539007366},
    {0, 5, 6, 6, -4.28828049f, -4.66328049f, 1.55442679f, 3.10885358f, 1.70980403, 0.204145446},
    {1, 0, 12, 16, -1.17942679f, -1.55442679f, 0.186490849f, 0.0f, 118.831374, 0.676228642},
    {1, 1, 14, 18, -1.36591768f, -1.74091768f, 0.186490849f, 0.186490849f, 118.827455, 0.690289676},
    {1, 2, 16, 20, -1.55240846f, -1.92740846f, 0.186490849f, 0.372981697f, 118.8353, 0.724321723},
    {1, 3, 10, 12, -1.92539024f, -2.30039024f, 0.372981697f, 0.745963395f, 29.6862764, 0.750291228},
    {1, 4, 7, 8, -2.67135358f, -3.04635358f, 0.745963395f, 1.49192679f, 7.41176509, 0.575246632},
    {1, 5, 6, 6, -4.16328049f, -4.53828049f, 1.49192679f, 2.98385358f, 1.85490206, 0.220065787},
    {2, 0, 12, 16, -1.17942679f, -1.55442679f, 0.186490849f, 0.0f, 118.831374, 0.676228642},
    {2, 1, 14, 18, -1.36591768f, -1.74091768f, 0.186490849f, 0.186490849f, 118.827455, 0.690289676},
    {2, 2, 16, 20, -1.55240846f, -1.92740846f, 0.186490849f, 0.372981697f, 118.8353, 0.724321723},
    {2, 3, 10, 12, -1.92539024f, -2.30039024f, 0.372981697f, 0.745963395f, 29.6862764, 0.750291228},
    {2, 4, 7, 8, -2.67135358f, -3.04635358f, 0.745963395f, 1.49192679f, 7.41176509, 0.575246632},
    {2, 5, 6, 6, -4.16328049f, -4.53828049f, 1.49192679f, 2.98385358f, 1.85490206, 0.220065787},
    {3, 0, 13, 16, -1.17942679f, -1.55442679f, 0.194303349f, 0.0f, 110.439218, 0.836356461},
    {3, 1, 15, 18, -1.37373018f, -1.74873018f, 0.194303349f, 0.194303349f, 110.423534, 0.782539368},
    {3, 2, 17, 20, -1.56803346f, -1.94303346f, 0.194303349f, 0.388606697f, 110.454908, 0.707059205},
    {3, 3, 11, 12, -1.95664024f, -2.33164024f, 0.388606697f, 0.777213395f, 27.6117664, 0.684648871},
    {3, 4, 8, 8, -2.73385358f, -3.10885358f, 0.777213395f, 1.55442679f, 6.88235334, 0.539007366},
    {3, 5, 6, 6, -4.28828049f, -4.66328049f, 1.55442679f, 3.10885358f, 1.70980403, 0.204145446}};

const GoldenLevel kHalf[] = {
    {0, 0, 13, 16, -1.17942679f, -1.55442679f, 0.194303349f, 0.0f, 110.436174, 0.837525904},
    {0, 1, 15, 18, -1.37373018f, -1.74873018f, 0.194303349f, 0.194303349f, 110.4345, 0.78212142},
    {0, 2, 17, 20, -1.56803346f, -1.94303346f, 0.194303349f, 0.388606697f, 110.437671, 0.707248092},
    {0, 3, 11, 12, -1.95664024f, -2.33164024f, 0.388606697f, 0.777213395f, 27.6085728, 0.684340239},
    {0, 4, 8, 8, -2.73385358f, -3.10885358f, 0.777213395f, 1.55442679f, 6.89369619, 0.540185928},
    {0, 5, 6, 6, -4.28828049f, -4.66328049f, 1.55442679f, 3.10885358f, 1.72054511, 0.204243064},
    {1, 0, 12, 16, -1.17942679f, -1.55442679f, 0.186490849f, 0.0f, 118.832242, 0.675898075},
    {1, 1, 14, 18, -1.36591768f, -1.74091768f, 0.186490849f, 0.186490849f, 118.83155, 0.689891338},
    {1, 2, 16, 20, -1.55240846f, -1.92740846f, 0.186490849f, 0.372981697f, 118.832785, 0.722793102},
    {1, 3, 10, 12, -1.92539024f, -2.30039024f, 0.372981697f, 0.745963395f, 29.7084746, 0.749755561},
    {1, 4, 7, 8, -2.67135358f, -3.04635358f, 0.745963395f, 1.49192679f, 7.41417569, 0.575655937},
    {1, 5, 6, 6, -4.16328049f, -4.53828049f, 1.49192679f, 2.98385358f, 1.85350466, 0.219159275},
    {2, 0, 12, 16, -1.17942679f, -1.55442679f, 0.186490849f, 0.0f, 118.832242, 0.675898075},
    {2, 1, 14, 18, -1.36591768f, -1.74091768f, 0.186490849f, 0.186490849f, 118.83155, 0.689891338},
    {2, 2, 16, 20, -1.55240846f, -1.92740846f, 0.186490849f, 0.372981697f, 118.832785, 0.722793102},
    {2, 3, 10, 12, -1.92539024f, -2.30039024f, 0.372981697f, 0.745963395f, 29.7084746, 0.749755561},
    {2, 4, 7, 8, -2.67135358f, -3.04635358f, 0.745963395f, 1.49192679f, 7.41417569, 0.575655937},
    {2, 5, 6, 6, -4.16328049f, -4.53828049f, 1.49192679f, 2.98385358f, 1.85350466, 0.219159275},
    {3, 0, 13, 16, -1.17942679f, -1.55442679f, 0.194303349f, 0.0f, 110.436174, 0.837525904},
    {3, 1, 15, 18, -1.37373018f, -1.74873018f, 0.194303349f, 0.194303349f, 110.4345, 0.78212142},
    {3, 2, 17, 20, -1.56803346f, -1.94303346f, 0.194303349f, 0.388606697f, 110.437671, 0.707248092},
    {3, 3, 11, 12, -1.95664024f, -2.33164024f, 0.388606697f, 0.777213395f, 27.6085728, 0.684340239},
    {3, 4, 8, 8, -2.73385358f, -3.10885358f, 0.777213395f, 1.55442679f, 6.89369619, 0.540185928},
    {3, 5, 6, 6, -4.28828049f, -4.66328049f, 1.55442679f, 3.10885358f, 1.72054511, 0.204243064}};

std::string golden(const char* name) {
  return std::string(PCSO_SOURCE_DIR) + "/tests/golden/" + name;
}

void check_golden(const char* name, uint32_t encoding, const GoldenLevel* levels, size_t count) {
  imp_open_options opts = imp_open_options_default();
  opts.flags = IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  char err[256] = "";
  ASSERT_EQ(imp_asset_open_file(golden(name).c_str(), &opts, &asset, err, sizeof err), IMP_OK)
      << err;
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset, &info), IMP_OK);
  EXPECT_EQ(info.version_major, 1u);
  EXPECT_EQ(info.version_minor, 0u);
  EXPECT_EQ(info.plane_count, 4u);
  EXPECT_EQ(info.level_count, 6u);
  EXPECT_EQ(info.triangle_count, 20u);
  EXPECT_EQ(info.source_hash, 0x2c3dab86cf44cd7cull);
  EXPECT_STREQ(info.source_name, "golden_source.obj");
  EXPECT_EQ(info.setting_resolution, 16u);
  EXPECT_EQ(info.setting_encoding, encoding);
  const float lo[3] = {0, 0, 0}, hi[3] = {2, 3, 0.5f};
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(info.bbox_min[c], lo[c]);
    EXPECT_EQ(info.bbox_max[c], hi[c]);
    EXPECT_EQ(info.center[c], 0.5f * (lo[c] + hi[c]));
  }
  EXPECT_FLOAT_EQ(info.sigma_scale, 0.5f);
  ASSERT_EQ(count, size_t(info.plane_count) * info.level_count);
  for (size_t k = 0; k < count; ++k) {
    const GoldenLevel& g = levels[k];
    imp_level_info li;
    ASSERT_EQ(imp_asset_get_level(asset, g.plane, g.level, &li), IMP_OK);
    EXPECT_EQ(li.width, g.width) << k;
    EXPECT_EQ(li.height, g.height) << k;
    EXPECT_EQ(li.encoding, encoding);
    EXPECT_FLOAT_EQ(li.origin_u, g.origin_u) << k;
    EXPECT_FLOAT_EQ(li.origin_v, g.origin_v) << k;
    EXPECT_FLOAT_EQ(li.texel_size, g.texel_size) << k;
    EXPECT_FLOAT_EQ(li.blur_radius, g.blur_radius) << k;
    std::vector<float> row(li.width);
    double sum = 0;
    for (uint32_t y = 0; y < li.height; ++y) {
      ASSERT_EQ(imp_level_decode_row(asset, g.plane, g.level, y, row.data()), IMP_OK);
      for (float v : row) sum += v;
    }
    EXPECT_NEAR(sum, g.texel_sum, 1e-5) << k;
    EXPECT_NEAR(imp_level_sample(asset, g.plane, g.level, 0.1f, -0.2f), g.sample, 1e-6) << k;
  }
  // Queries on the golden file stay well-formed (their values belong to the query algorithm,
  // which may improve; the texels above belong to the format).
  imp_shaft shaft;
  const float a[3] = {0.5f, 1.5f, -5}, b[3] = {0.5f, 1.5f, 5};
  ASSERT_EQ(imp_shaft_point_to_sphere(a, b, 0.3f, &shaft), IMP_OK);
  float visibility = -1;
  uint32_t flags = 0;
  ASSERT_EQ(imp_asset_query(asset, nullptr, &shaft, &visibility, &flags), IMP_OK);
  EXPECT_GE(visibility, 0.0f);
  EXPECT_LT(visibility, 0.5f);  // straight through the thick arm of the L
  imp_asset_close(asset);
}

TEST(GoldenFiles, Version1_0Unorm8StaysReadable) {
  check_golden("pcso-v1.0-unorm8.pcso", IMP_ENCODING_UNORM8, kUnorm8, std::size(kUnorm8));
}

TEST(GoldenFiles, Version1_0HalfStaysReadable) {
  check_golden("pcso-v1.0-half.pcso", IMP_ENCODING_HALF, kHalf, std::size(kHalf));
}

// A node of a 2.0 golden file: its record, and sums over its planes and stored levels of the
// decoded texels and (node 0 only) of imp_level_sample at (u, v) = (0.1, -0.2).
struct GoldenNode {
  uint32_t first_child, child_count, level_begin, level_end;
  uint64_t triangles;
  float cutover_radius;
  double texel_sum, sample_sum;
};

struct GoldenFile2 {
  const char* name;
  uint32_t minor;
  uint64_t file_size, records_checksum;  // the checksum pins every record, payload checksums
                                         // included, so every byte of the file
  uint32_t encoding;
  std::vector<GoldenNode> nodes;
};

imp_asset* open_golden(const char* name) {
  imp_open_options opts = imp_open_options_default();
  opts.flags = IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  char err[256] = "";
  EXPECT_EQ(imp_asset_open_file(golden(name).c_str(), &opts, &asset, err, sizeof err), IMP_OK)
      << err;
  return asset;
}

// Calls f(n, p, l, a's level, b's level) for every level of every node of a (4 planes), both
// read, after checking that the two levels share their grid: size and texel mapping.
template <class F>
void for_each_level_pair(imp_asset* a, imp_asset* b, F f) {
  for (uint32_t n = 0; n < imp_asset_node_count(a); ++n) {
    imp_node_info node{};
    node.struct_size = sizeof node;
    ASSERT_EQ(imp_asset_get_node(a, n, &node), IMP_OK);
    for (uint32_t p = 0; p < 4; ++p) {
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        imp_level_info la, lb;
        ASSERT_EQ(imp_node_get_level(a, n, p, l, &la), IMP_OK);
        ASSERT_EQ(imp_node_get_level(b, n, p, l, &lb), IMP_OK);
        EXPECT_EQ(la.width, lb.width);
        EXPECT_EQ(la.height, lb.height);
        EXPECT_EQ(la.origin_u, lb.origin_u);
        EXPECT_EQ(la.origin_v, lb.origin_v);
        EXPECT_EQ(la.texel_size, lb.texel_size);
        f(n, p, l, la, lb);
      }
    }
  }
}

void check_golden_2(const GoldenFile2& g) {
  imp_asset* asset = open_golden(g.name);
  ASSERT_NE(asset, nullptr);
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset, &info), IMP_OK);
  EXPECT_EQ(info.version_major, 2u);
  EXPECT_EQ(info.version_minor, g.minor);
  EXPECT_EQ(info.file_size, g.file_size);
  EXPECT_EQ(info.records_checksum, g.records_checksum);
  EXPECT_EQ(info.plane_count, 4u);
  EXPECT_EQ(info.level_count, 6u);
  EXPECT_EQ(info.triangle_count, 20u);
  EXPECT_EQ(info.source_hash, 0x2c3dab86cf44cd7cull);
  EXPECT_EQ(info.setting_encoding, g.encoding);
  ASSERT_EQ(imp_asset_node_count(asset), g.nodes.size());
  for (uint32_t n = 0; n < g.nodes.size(); ++n) {
    const GoldenNode& want = g.nodes[n];
    imp_node_info node{};
    node.struct_size = sizeof node;
    ASSERT_EQ(imp_asset_get_node(asset, n, &node), IMP_OK);
    EXPECT_EQ(node.first_child, want.first_child) << n;
    EXPECT_EQ(node.child_count, want.child_count) << n;
    EXPECT_EQ(node.level_begin, want.level_begin) << n;
    EXPECT_EQ(node.level_end, want.level_end) << n;
    EXPECT_EQ(node.triangle_count, want.triangles) << n;
    EXPECT_EQ(node.cutover_radius, want.cutover_radius) << n;
    double sum = 0, samples = 0;
    for (uint32_t p = 0; p < info.plane_count; ++p) {
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        imp_level_info li;
        ASSERT_EQ(imp_node_get_level(asset, n, p, l, &li), IMP_OK);
        EXPECT_EQ(li.encoding, g.encoding);
        std::vector<float> row(li.width);
        for (uint32_t y = 0; y < li.height; ++y) {
          ASSERT_EQ(imp_node_level_decode_row(asset, n, p, l, y, row.data()), IMP_OK);
          for (float v : row) sum += v;
        }
        if (n == 0) samples += imp_level_sample(asset, p, l, 0.1f, -0.2f);
      }
    }
    EXPECT_NEAR(sum, want.texel_sum, 1e-5) << n;
    EXPECT_NEAR(samples, want.sample_sum, 1e-6) << n;
  }
  // Queries stay well-formed (their values belong to the query algorithm).
  imp_shaft shaft;
  const float a[3] = {0.5f, 1.5f, -5}, b[3] = {0.5f, 1.5f, 5};
  ASSERT_EQ(imp_shaft_point_to_sphere(a, b, 0.3f, &shaft), IMP_OK);
  float visibility = -1;
  ASSERT_EQ(imp_asset_query(asset, nullptr, &shaft, &visibility, nullptr), IMP_OK);
  EXPECT_GE(visibility, 0.0f);
  EXPECT_LT(visibility, 0.5f);  // straight through the thick arm of the L
  imp_asset_close(asset);
}

TEST(GoldenFiles, Version2_0Unorm8StaysReadable) {
  check_golden_2({"pcso-v2.0-unorm8.pcso",
                  0,
                  7744,
                  0x76174ae217825475ull,
                  IMP_ENCODING_UNORM8,
                  {{0, 0, 0, 6, 20u, 0.0f, 1525.93731, 14.7804008}}});
}

// The nodes of the 2.0 bc4 tree golden file.
const std::vector<GoldenNode> kBc4Tree = {{1, 2, 2, 6, 20u, 0.910013735f, 608.047092, 8.74964112},
                                          {3, 2, 1, 6, 8u, 0.572821975f, 459.623555, 0},
                                          {5, 2, 2, 6, 12u, 0.910013735f, 463.082379, 0},
                                          {0, 0, 0, 6, 6u, 0.0f, 649.827479, 0},
                                          {0, 0, 0, 5, 2u, 0.0f, 62.596082, 0},
                                          {7, 2, 2, 6, 10u, 0.800390542f, 376.760807, 0},
                                          {0, 0, 0, 5, 2u, 0.0f, 62.5490232, 0},
                                          {9, 2, 2, 6, 8u, 0.800390542f, 376.760807, 0},
                                          {0, 0, 0, 5, 2u, 0.0f, 62.5490232, 0},
                                          {0, 0, 0, 6, 6u, 0.0f, 938.815724, 0},
                                          {0, 0, 0, 6, 2u, 0.0f, 157.984323, 0}};

TEST(GoldenFiles, Version2_0Bc4TreeStaysReadable) {
  check_golden_2(
      {"pcso-v2.0-tree-bc4.pcso", 0, 41216, 0xd8f7abd11ca91c7cull, IMP_ENCODING_BC4, kBc4Tree});
}

// The same tree baked for 2.1: the same nodes; the texel sums of nodes 0, 1, 2, 5 and 7 differ
// from 2.0's (the bc4 encoder's search came after the 2.0 golden file).
TEST(GoldenFiles, Version2_1Bc4TreeStaysReadable) {
  std::vector<GoldenNode> nodes = kBc4Tree;
  nodes[0].texel_sum = 608.431407;
  nodes[0].sample_sum = 8.74504811;
  nodes[1].texel_sum = 458.925515;
  nodes[2].texel_sum = 463.247085;
  nodes[5].texel_sum = 377.074533;
  nodes[7].texel_sum = 377.074533;
  check_golden_2(
      {"pcso-v2.1-tree-bc4.pcso", 1, 30560, 0xc152fa835e27d7e8ull, IMP_ENCODING_BC4, nodes});
}

// The same tree baked for 2.2 with its depth channel (by a later baker than the 2.1 file's, whose
// bc4 blocks differ): the 2.1 file's nodes and level grids, and depth from level 3 up.
TEST(GoldenFiles, Version2_2DepthTreeStaysReadable) {
  std::vector<GoldenNode> nodes = kBc4Tree;
  const double sums[11] = {608.415720, 458.807868, 463.200026, 649.717675, 62.462749, 377.043160,
                           62.415690,  377.043160, 62.415690,  938.776509, 157.890205};
  for (size_t n = 0; n < nodes.size(); ++n) nodes[n].texel_sum = sums[n];
  nodes[0].sample_sum = 8.74504811;
  check_golden_2(
      {"pcso-v2.2-tree-bc4-depth.pcso", 2, 41184, 0x73f2d0ba2956fb61ull, IMP_ENCODING_BC4, nodes});
  imp_asset* v21 = open_golden("pcso-v2.1-tree-bc4.pcso");
  imp_asset* v22 = open_golden("pcso-v2.2-tree-bc4-depth.pcso");
  ASSERT_NE(v21, nullptr);
  ASSERT_NE(v22, nullptr);
  double depth_sum = 0;
  uint32_t depth_levels = 0;
  for_each_level_pair(
      v21, v22,
      [&](uint32_t n, uint32_t p, uint32_t l, const imp_level_info&, const imp_level_info& b) {
        imp_depth_info d;
        const imp_result r = imp_node_get_depth(v22, n, p, l, &d);
        EXPECT_EQ(r, l >= 3 ? IMP_OK : IMP_ERROR_OUT_OF_RANGE) << n << " " << p << " " << l;
        EXPECT_EQ(imp_node_get_depth(v21, n, p, l, &d), IMP_ERROR_OUT_OF_RANGE);
        if (l < 3) return;
        ++depth_levels;
        EXPECT_EQ(d.payload_offset % 8, 0u);
        EXPECT_GE(d.payload_offset, b.payload_offset + b.payload_size);
        std::vector<float> row(b.width);
        for (uint32_t y = 0; y < b.height; ++y) {
          ASSERT_EQ(imp_node_depth_decode_row(v22, n, p, l, y, row.data()), IMP_OK);
          for (float v : row) depth_sum += v;
        }
      });
  EXPECT_EQ(depth_levels, 120u);
  EXPECT_NEAR(depth_sum, 350.674530, 1e-5);
  imp_asset_close(v21);
  imp_asset_close(v22);
}

// 2.1 packs the 2.0 bake tighter (56 B level records, payloads on multiples of 8 in place of
// 64) and changes nothing else in the layout: every level has the 2.0 golden file's size,
// mapping and payload size, at new offsets. (The bytes of the blocks differ: the bc4 encoder's
// search came after the 2.0 golden file.)
TEST(GoldenFiles, Version2_1TreeIsTheVersion2_0TreePackedTighter) {
  imp_asset* v20 = open_golden("pcso-v2.0-tree-bc4.pcso");
  imp_asset* v21 = open_golden("pcso-v2.1-tree-bc4.pcso");
  ASSERT_NE(v20, nullptr);
  ASSERT_NE(v21, nullptr);
  uint64_t moved = 0;
  for_each_level_pair(
      v20, v21,
      [&](uint32_t, uint32_t, uint32_t, const imp_level_info& a, const imp_level_info& b) {
        ASSERT_EQ(a.payload_size, b.payload_size);
        EXPECT_EQ(a.blur_radius, b.blur_radius);
        EXPECT_EQ(a.sigma, b.sigma);
        EXPECT_EQ(b.payload_offset % 8, 0u);
        moved += a.payload_offset != b.payload_offset;
      });
  EXPECT_GT(moved, 0u);
  imp_asset_close(v20);
  imp_asset_close(v21);
}

// The one-node 2.0 golden file holds the 1.0 golden file's payloads byte for byte: the same
// bake in the new container.
TEST(GoldenFiles, Version2_0OneNodeHoldsTheVersion1_0Payloads) {
  imp_asset* v1 = open_golden("pcso-v1.0-unorm8.pcso");
  imp_asset* v2 = open_golden("pcso-v2.0-unorm8.pcso");
  ASSERT_NE(v1, nullptr);
  ASSERT_NE(v2, nullptr);
  for (uint32_t p = 0; p < 4; ++p) {
    for (uint32_t l = 0; l < 6; ++l) {
      imp_level_info a, b;
      ASSERT_EQ(imp_asset_get_level(v1, p, l, &a), IMP_OK);
      ASSERT_EQ(imp_asset_get_level(v2, p, l, &b), IMP_OK);
      ASSERT_EQ(a.payload_size, b.payload_size);
      EXPECT_EQ(std::memcmp(a.payload, b.payload, size_t(a.payload_size)), 0) << p << " " << l;
      EXPECT_EQ(a.origin_u, b.origin_u);
      EXPECT_EQ(a.texel_size, b.texel_size);
    }
  }
  imp_asset_close(v1);
  imp_asset_close(v2);
}

}  // namespace
