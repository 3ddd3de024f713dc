// The baker's geometry: plane layout, exact-area silhouettes, the blur pyramid, encodings,
// determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>

#include "atomic_file.h"
#include "bake.h"
#include "coverage_rasterizer.h"
#include "planes.h"
#include "pyramid.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

constexpr double kPi = 3.14159265358979323846;

PlaneFrame face_on_z() {
  return {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
}

void add_quad(Mesh& m, Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  const uint32_t base = static_cast<uint32_t>(m.positions.size());
  m.positions.insert(m.positions.end(), {a, b, c, d});
  m.triangles.push_back({base, base + 1, base + 2});
  m.triangles.push_back({base, base + 2, base + 3});
}

// A closed UV sphere: its silhouette along any axis is (nearly) a disk of radius r.
Mesh uv_sphere(double r, uint32_t rings, uint32_t segments) {
  Mesh m;
  for (uint32_t i = 0; i <= rings; ++i) {
    const double theta = kPi * i / rings;
    for (uint32_t j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      m.positions.push_back({r * std::sin(theta) * std::cos(phi),
                             r * std::sin(theta) * std::sin(phi), r * std::cos(theta)});
    }
  }
  for (uint32_t i = 0; i < rings; ++i) {
    for (uint32_t j = 0; j < segments; ++j) {
      const uint32_t a = i * segments + j, b = i * segments + (j + 1) % segments;
      const uint32_t c = a + segments, d = b + segments;
      if (i != 0) m.triangles.push_back({a, b, d});
      if (i != rings - 1) m.triangles.push_back({a, d, c});
    }
  }
  return m;
}

double image_area(const CoverageImage& img) {
  const double sum = std::accumulate(img.texels.begin(), img.texels.end(), 0.0);
  return sum * img.texel_size * img.texel_size;
}

TEST(Planes, NormalsAreUnitOnTheUpperHemisphereWithOrthonormalFrames) {
  for (uint32_t count : {1u, 8u, 16u, 32u, 64u}) {
    const auto planes = make_planes(count);
    ASSERT_EQ(planes.size(), count);
    for (const PlaneFrame& p : planes) {
      EXPECT_NEAR(length(p.normal), 1.0, 1e-12);
      EXPECT_GE(p.normal.z, 0.0);
      EXPECT_NEAR(length(p.axis_u), 1.0, 1e-12);
      EXPECT_NEAR(dot(p.normal, p.axis_u), 0.0, 1e-12);
      const Vec3 v = cross(p.normal, p.axis_u);
      EXPECT_NEAR(length(v - p.axis_v), 0.0, 1e-12);
    }
  }
}

TEST(Planes, CoveringSimilarityImprovesWithMorePlanes) {
  const double c8 = covering_similarity(make_planes(8), 20000);
  const double c16 = covering_similarity(make_planes(16), 20000);
  const double c64 = covering_similarity(make_planes(64), 20000);
  EXPECT_LT(c8, c16);
  EXPECT_LT(c16, c64);
  EXPECT_GT(c8, 0.5);
  EXPECT_LE(c64, 1.0);
  // One plane along z: the worst direction is perpendicular to it.
  EXPECT_NEAR(covering_similarity({face_on_z()}, 20000), 0.0, 1e-3);
}

TEST(CoverageRasterizer, AxisAlignedSquareFaceOnIsExactInsideOutsideAndAcrossEdges) {
  // Square [0,1]^2 plus a sliver far to the right, so the extent is [0, 2.3] x [0, 1] and the
  // square's right edge u = 1 crosses a texel column at an exact, known fraction.
  Mesh m;
  add_quad(m, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  add_quad(m, {2.2, 0.4, 0}, {2.3, 0.4, 0}, {2.3, 0.41, 0}, {2.2, 0.41, 0});
  const uint32_t supersample = 16;
  const CoverageImage img = rasterize_coverage(m, {0, 0, 0}, face_on_z(), 20, supersample);
  ASSERT_EQ(img.width, 20u);
  EXPECT_NEAR(img.texel_size, 2.3 / 20, 1e-12);
  ASSERT_EQ(img.height, 9u);                 // ceil(1 / 0.115)
  const double edge = 1.0 / img.texel_size;  // 8.6956... texels
  const uint32_t edge_col = static_cast<uint32_t>(edge);
  const double edge_fraction = edge - edge_col;
  for (uint32_t j = 0; j + 1 < img.height; ++j) {  // rows fully inside the square along v
    for (uint32_t i = 0; i < edge_col; ++i) EXPECT_FLOAT_EQ(img.at(i, j), 1.0f) << i << "," << j;
    EXPECT_NEAR(img.at(edge_col, j), edge_fraction, 1e-6) << "row " << j;
    for (uint32_t i = edge_col + 1; i < 19; ++i) EXPECT_EQ(img.at(i, j), 0.0f) << i << "," << j;
  }
  // The top row is crossed by the edge v = 1 running along u: sampled by sub-rows.
  const double top_fraction = (1.0 - (img.height - 1) * img.texel_size) / img.texel_size;
  EXPECT_NEAR(img.at(0, img.height - 1), top_fraction, 1.0 / supersample);
  EXPECT_NEAR(img.at(edge_col, img.height - 1), top_fraction * edge_fraction, 1.0 / supersample);
}

TEST(CoverageRasterizer, OverlappingLayersCountOnce) {
  // Two coincident squares (front and back of a closed shape): coverage stays 1, not 2.
  Mesh m;
  add_quad(m, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  add_quad(m, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1});
  const CoverageImage img = rasterize_coverage(m, {0.5, 0.5, 0.5}, face_on_z(), 16, 8);
  for (float c : img.texels) EXPECT_FLOAT_EQ(c, 1.0f);
  EXPECT_NEAR(image_area(img), 1.0, 1e-9);
}

TEST(CoverageRasterizer, SphereSilhouetteIntegratesToPiRSquared) {
  const double r = 0.75;
  const Mesh sphere = uv_sphere(r, 128, 256);
  for (const PlaneFrame& plane : make_planes(16)) {
    const CoverageImage img = rasterize_coverage(sphere, {0, 0, 0}, plane, 256, 16);
    EXPECT_NEAR(image_area(img) / (kPi * r * r), 1.0, 0.005);
    for (float c : img.texels) {
      ASSERT_GE(c, 0.0f);
      ASSERT_LE(c, 1.0f);
    }
  }
}

// Every blur level conserves the covered area and never raises the maximum.
void expect_pyramid_conserves(const CoverageImage& l0, uint32_t levels) {
  const double area0 = image_area(l0);
  const float max0 = *std::max_element(l0.texels.begin(), l0.texels.end());
  for (uint32_t l = 1; l < levels; ++l) {
    const PyramidLevel lv = blur_level(l0, l, 0.5);
    EXPECT_NEAR(image_area(lv.image) / area0, 1.0, 0.005) << "level " << l;
    const float mx = *std::max_element(lv.image.texels.begin(), lv.image.texels.end());
    EXPECT_LE(mx, max0 + 1e-6f) << "level " << l;
    EXPECT_DOUBLE_EQ(lv.blur_radius, level_radius_texels(l) * l0.texel_size);
    EXPECT_DOUBLE_EQ(lv.image.texel_size, level_stride(l) * l0.texel_size);
    // Padding: the blurred level extends R_i past level 0 on every side.
    EXPECT_NEAR(lv.image.origin_u, l0.origin_u - lv.blur_radius, 1e-12);
    EXPECT_GE(lv.image.width * lv.image.texel_size,
              l0.width * l0.texel_size + 2 * lv.blur_radius - 1e-9);
  }
}

TEST(Pyramid, BlurConservesAreaAndNeverRaisesTheMaximumOnASphere) {
  const Mesh sphere = uv_sphere(1.0, 64, 128);
  const CoverageImage l0 = rasterize_coverage(sphere, {0, 0, 0}, make_planes(16)[5], 128, 16);
  expect_pyramid_conserves(l0, default_level_count(128));
}

TEST(Pyramid, BlurConservesAreaOnAHighFrequencyLattice) {
  Mesh m;  // a 10 x 10 grid of small squares, like a fence seen face-on
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      add_quad(m, {i * 0.1, j * 0.1, 0}, {i * 0.1 + 0.037, j * 0.1, 0},
               {i * 0.1 + 0.037, j * 0.1 + 0.061, 0}, {i * 0.1, j * 0.1 + 0.061, 0});
    }
  }
  const CoverageImage l0 = rasterize_coverage(m, {0.5, 0.5, 0}, face_on_z(), 100, 16);
  expect_pyramid_conserves(l0, default_level_count(100));
}

TEST(Pyramid, LevelSizesFollowThePaperRule) {
  CoverageImage l0;
  l0.width = 256;
  l0.height = 100;
  l0.texel_size = 0.01;
  l0.texels.assign(size_t(256) * 100, 0.5f);
  for (uint32_t l = 1; l < 10; ++l) {
    const PyramidLevel lv = blur_level(l0, l, 0.5);
    const uint32_t s = level_stride(l), pad = 1u << (l - 1);
    EXPECT_EQ(lv.image.width, (256 + 2 * pad + s - 1) / s) << l;
    EXPECT_EQ(lv.image.height, (100 + 2 * pad + s - 1) / s) << l;
  }
  EXPECT_EQ(level_stride(1), 1u);
  EXPECT_EQ(level_stride(2), 1u);
  EXPECT_EQ(level_stride(3), 2u);
  EXPECT_EQ(level_stride(5), 8u);
  EXPECT_EQ(default_level_count(256), 10u);  // top radius 256 texels: the object's own size
}

TEST(TexelEncoding, HalfRoundsToNearestEven) {
  EXPECT_EQ(float_to_half(0.0f), 0x0000);
  EXPECT_EQ(float_to_half(1.0f), 0x3c00);
  EXPECT_EQ(float_to_half(0.5f), 0x3800);
  EXPECT_EQ(float_to_half(-2.0f), 0xc000);
  EXPECT_EQ(float_to_half(65504.0f), 0x7bff);
  EXPECT_EQ(float_to_half(1e6f), 0x7c00);
  EXPECT_EQ(float_to_half(5.960464477539063e-08f), 0x0001);  // smallest subnormal
  EXPECT_EQ(float_to_half(1.0f + 1.0f / 2048), 0x3c00);      // tie, even stays
  EXPECT_EQ(float_to_half(1.0f + 3.0f / 2048), 0x3c02);      // tie, odd rounds up
}

TEST(TexelEncoding, Unorm8QuantizesToNearest) {
  std::vector<uint8_t> out;
  encode_texels({0.0f, 1.0f, 0.5f, 0.2f, -1.0f, 2.0f}, PCSO_ENCODING_UNORM8, &out);
  EXPECT_EQ(out, (std::vector<uint8_t>{0, 255, 128, 51, 0, 255}));
  EXPECT_EQ(encoding_from_name("half"), uint32_t(PCSO_ENCODING_HALF));
  EXPECT_EQ(encoding_from_name("bc7"), 0u);
}

LoadedMesh as_loaded(Mesh m) {
  LoadedMesh l;
  l.mesh = std::move(m);
  l.source_name = "generated";
  return l;
}

// The mean depth of level `level` at texel (i, j): the moment over the coverage.
double mean_depth(const CoverageImage& moment, const CoverageImage& coverage, uint32_t i,
                  uint32_t j) {
  return depth_level(moment, coverage, 0, 0.5).at(i, j);
}

TEST(DepthRasterizer, ATiltedQuadGivesItsDepthAtEveryCoveredTexelCentre) {
  // z = 0.25 + 0.5 x over [0, 1]^2, seen along z from the centre (0.5, 0.5, 0.1): the depth
  // is affine, so the mean over a texel's samples is its value at the texel centre.
  Mesh m;
  add_quad(m, {0, 0, 0.25}, {1, 0, 0.75}, {1, 1, 0.75}, {0, 1, 0.25});
  const Vec3 center{0.5, 0.5, 0.1};
  const CoverageImage cov = rasterize_coverage(m, center, face_on_z(), 16, 8);
  const CoverageImage moment = rasterize_depth_moment(m, center, face_on_z(), cov, 8);
  ASSERT_EQ(moment.width, cov.width);
  ASSERT_EQ(moment.height, cov.height);
  for (uint32_t j = 0; j < cov.height; ++j) {
    for (uint32_t i = 0; i < cov.width; ++i) {
      const double x = cov.origin_u + (i + 0.5) * cov.texel_size + center.x;
      EXPECT_NEAR(mean_depth(moment, cov, i, j), 0.25 + 0.5 * x - center.z, 1e-6) << i << "," << j;
    }
  }
}

TEST(DepthRasterizer, OverlappingLayersGiveTheMiddleOfNearestAndFarthest) {
  // Squares at z = 0 and z = 1 over x in [0, 1], a third at z = 3 over x in [0, 0.5] only:
  // the left half's samples meet 0 and 3 (middle 1.5), the right half's 0 and 1 (0.5).
  Mesh m;
  add_quad(m, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  add_quad(m, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1});
  add_quad(m, {0, 0, 3}, {0.5, 0, 3}, {0.5, 1, 3}, {0, 1, 3});
  const CoverageImage cov = rasterize_coverage(m, {0, 0, 0}, face_on_z(), 16, 8);
  const CoverageImage moment = rasterize_depth_moment(m, {0, 0, 0}, face_on_z(), cov, 8);
  for (uint32_t j = 0; j < cov.height; ++j) {
    EXPECT_NEAR(mean_depth(moment, cov, 2, j), 1.5, 1e-9);
    EXPECT_NEAR(mean_depth(moment, cov, 13, j), 0.5, 1e-9);
  }
}

TEST(DepthPyramid, AQuadAtOneDepthKeepsThatDepthAtEveryLevelWhereItCovers) {
  // Blurring depth x coverage and dividing by blurred coverage gives back a constant depth,
  // also in the padding where the blur spreads coverage; uncovered texels read 0.
  Mesh m;
  add_quad(m, {0, 0, -0.4}, {1, 0, -0.4}, {1, 1, -0.4}, {0, 1, -0.4});
  const CoverageImage l0 = rasterize_coverage(m, {0, 0, 0}, face_on_z(), 32, 8);
  const CoverageImage moment = rasterize_depth_moment(m, {0, 0, 0}, face_on_z(), l0, 8);
  for (uint32_t l = 0; l < 6; ++l) {
    const CoverageImage cov = l == 0 ? l0 : blur_level(l0, l, 0.5).image;
    const CoverageImage depth = depth_level(moment, cov, l, 0.5);
    ASSERT_EQ(depth.width, cov.width);
    for (size_t i = 0; i < depth.texels.size(); ++i) {
      if (cov.texels[i] > 1e-3f) {
        EXPECT_NEAR(depth.texels[i], -0.4, 1e-5) << "level " << l << " texel " << i;
      } else if (cov.texels[i] <= 1e-6f) {
        EXPECT_EQ(depth.texels[i], 0.0f) << "level " << l << " texel " << i;
      }
    }
  }
}

TEST(Bake, DepthIsBakedPerLevelUnlessTurnedOffAndAddsOnlyTheDepthChannel) {
  const LoadedMesh sphere = as_loaded(uv_sphere(1.0, 8, 16));
  BakeSettings s;
  s.planes = 8;
  s.resolution = 16;
  s.encoding = PCSO_ENCODING_UNORM8;  // (format 1.0 below)
  s.depth = false;
  const BakedImpostor plain = bake_nodes(sphere, s);
  s.depth = true;
  const BakedImpostor with_depth = bake_nodes(sphere, s);
  for (size_t p = 0; p < plain.nodes[0].planes.size(); ++p) {
    const BakedPlane& a = plain.nodes[0].planes[p];
    const BakedPlane& b = with_depth.nodes[0].planes[p];
    EXPECT_TRUE(a.depth.empty());
    ASSERT_EQ(b.depth.size(), b.levels.size());
    for (size_t l = 0; l < b.levels.size(); ++l) {
      if (l < PCSO_DEPTH_LEVEL_BEGIN) {
        EXPECT_TRUE(b.depth[l].texels.empty()) << "only the levels the file holds";
        continue;
      }
      EXPECT_EQ(b.depth[l].width, b.levels[l].image.width);
      EXPECT_EQ(b.depth[l].height, b.levels[l].image.height);
      // A sphere of radius 1 about the centre: every mean depth lies within it.
      for (float z : b.depth[l].texels) EXPECT_LE(std::fabs(z), 1.0f + 1e-6f);
    }
  }
  // Without depth the file is 2.1; with it 2.2, and dropping the depth again gives the 2.1
  // file byte for byte. Format 1.0 holds no depth.
  const std::vector<uint8_t> a = serialize_pcso(plain), b = serialize_pcso(with_depth);
  EXPECT_NE(a, b);
  BakedImpostor dropped = with_depth;
  drop_depth(dropped);
  EXPECT_EQ(serialize_pcso(dropped), a);
  // And adding it to the bake without depth gives the bake with depth, value for value.
  BakedImpostor added = plain;
  add_depth(sphere, s, added);
  EXPECT_EQ(serialize_pcso(added), b);
  EXPECT_EQ(serialize_pcso(with_depth, 1), serialize_pcso(plain, 1));
}

TEST(Bake, AddingDepthToAHierarchicalBakeGivesTheBakeWithDepth) {
  const LoadedMesh sphere = as_loaded(uv_sphere(1.0, 12, 24));
  BakeSettings s;
  s.planes = 8;
  s.resolution = 32;
  s.leaf_triangles = 64;
  s.depth = false;
  BakedImpostor added = bake_nodes(sphere, s);
  ASSERT_GT(added.nodes.size(), 1u);
  s.depth = true;
  add_depth(sphere, s, added);
  EXPECT_EQ(serialize_pcso(added), serialize_pcso(bake_nodes(sphere, s)));
  s.leaf_triangles = 0;  // another tree
  EXPECT_THROW(add_depth(sphere, s, added), std::invalid_argument);
}

TEST(Bake, TwoBakesWithDifferentThreadCountsAreByteIdentical) {
  const LoadedMesh sphere = as_loaded(uv_sphere(1.0, 32, 64));
  BakeSettings s;
  s.resolution = 64;
  s.threads = 1;
  const std::vector<uint8_t> one = bake_impostor(sphere, s);
  s.threads = 2;
  const std::vector<uint8_t> two = bake_impostor(sphere, s);
  s.threads = 7;
  const std::vector<uint8_t> seven = bake_impostor(sphere, s);
  EXPECT_EQ(one, two);
  EXPECT_EQ(one, seven);
}

TEST(Bake, BakeMeshFileWritesWhatBakeImpostorReturns) {
  const LoadedMesh sphere = as_loaded(uv_sphere(1.0, 8, 16));
  BakeSettings s;
  s.resolution = 16;
  const std::string out = ::testing::TempDir() + "bake_mesh_file.pcso";
  const BakeReport r = bake_mesh_file(sphere, "arrays", out, s);
  EXPECT_EQ(read_file(out), bake_impostor(sphere, s));
  EXPECT_EQ(r.input, "arrays");
  EXPECT_EQ(r.output, out);
  EXPECT_EQ(r.triangles, sphere.mesh.triangles.size());
  EXPECT_EQ(r.bytes, read_file(out).size());
  std::remove(out.c_str());
}

TEST(Bake, RejectsBadSettings) {
  const LoadedMesh sphere = as_loaded(uv_sphere(1.0, 8, 16));
  BakeSettings s;
  s.planes = 0;
  EXPECT_THROW(bake_impostor(sphere, s), std::invalid_argument);
  s = BakeSettings{};
  s.encoding = 99;
  EXPECT_THROW(bake_impostor(sphere, s), std::invalid_argument);
}

}  // namespace
}  // namespace pcso
