// The BC4 encoding (PCSO_ENCODING_BC4): the runtime's block decoder against libsquish, the
// baker's encoder (its search against a plain enumeration, its error, the elided blocks),
// the query's lookup against the scalar sampler, baked assets against unorm8 bakes, the
// refusal of corrupt block maps, and the command line on bc4 files.
#include <gtest/gtest.h>
#include <squish.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "asset.h"  // libimpostor/src: the open asset's levels, for the lookup
#include "bake.h"
#include "bc4.h"  // libimpostor/src: the runtime decoder under test
#include "bc4_encoder.h"
#include "every_answer.h"
#include "generated_meshes.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "lanes.h"  // libimpostor/src: the batch's lane wrappers
#include "pcso_bytes.h"
#include "pcso_format.h"
#include "query_lanes.h"  // libimpostor/src: the batch's block of pairs
#include "run_tool.h"
#include "sampling.h"
#include "testdata.h"

// The batch's BC4 decoder in lanes (lanes_bc4.h), compiled here once per instruction set as
// query_lanes.cpp compiles it, with the tests' entry points to each copy.
#if defined(PCSO_INTERNAL_HAVE_LANES)
namespace impostor::detail::sse2_test {
using L = Sse2Lanes;
using F = L::F;
#include "lanes_bc4.h"
}  // namespace impostor::detail::sse2_test

PCSO_INTERNAL_AVX2_BEGIN
namespace impostor::detail::avx2_test {
using L = Avx2Lanes;
using F = L::F;
#include "lanes_bc4.h"
}  // namespace impostor::detail::avx2_test
PCSO_INTERNAL_AVX2_END
#endif

namespace {

namespace fs = std::filesystem;
namespace rt = impostor::detail;
using pcso::Bc4Texels;

// libsquish's decode of a BC4 block. A BC4 block is the alpha half of a DXT5 block, and
// libsquish 1.15's Decompress with kBc4 decodes the colour half instead, so the block goes
// in front of a DXT5 block and its alpha channel is read.
void squish_decode(uint64_t block, uint8_t out[16]) {
  squish::u8 dxt5[16] = {};
  std::memcpy(dxt5, &block, 8);
  squish::u8 rgba[64];
  squish::Decompress(rgba, dxt5, squish::kDxt5);
  for (int i = 0; i < 16; ++i) out[i] = rgba[4 * i + 3];
}

void expect_decoder_matches_squish(uint64_t block) {
  uint8_t ours[16], theirs[16];
  rt::bc4_decode_block(block, ours);
  squish_decode(block, theirs);
  for (uint32_t t = 0; t < 16; ++t) {
    ASSERT_EQ(unsigned(ours[t]), unsigned(theirs[t]))
        << "block 0x" << std::hex << block << std::dec << " texel " << t;
  }
}

TEST(Bc4Decoder, MatchesLibsquishOnRandomBlocks) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200000; ++i) expect_decoder_matches_squish(rng());
}

TEST(Bc4Decoder, MatchesLibsquishForEveryEndpointPairAndCode) {
  // Texel t has code t % 8: every palette entry of both modes (e0 > e1, e0 <= e1, and the
  // equal endpoints of the second) twice per block.
  uint64_t indices = 0;
  for (uint32_t t = 0; t < 16; ++t) indices |= uint64_t{t % 8} << (3 * t);
  for (uint64_t e0 = 0; e0 < 256; ++e0) {
    for (uint64_t e1 = 0; e1 < 256; ++e1) {
      expect_decoder_matches_squish(e0 | e1 << 8 | indices << 16);
      if (HasFatalFailure()) return;
    }
  }
}

// The query's two decoders of a palette entry, the SSE palette of a whole block (from its
// mode's table of terms) and the scalar bc4_value (the border path's), agree on every entry
// of every endpoint pair, both modes.
TEST(Bc4Decoder, ThePaletteOfABlockIsItsTexelsOneByOne) {
  uint64_t indices = 0;
  for (uint32_t t = 0; t < 16; ++t) indices |= uint64_t{t % 8} << (3 * t);
  for (uint64_t e0 = 0; e0 < 256; ++e0) {
    for (uint64_t e1 = 0; e1 < 256; ++e1) {
      const uint64_t block = e0 | e1 << 8 | indices << 16;
      const rt::Bc4Palette palette(block);
      for (uint32_t t = 0; t < 8; ++t) {
        ASSERT_EQ(palette.at(block, t), rt::bc4_value(block, t))
            << "e0 " << e0 << ", e1 " << e1 << ", code " << t;
      }
    }
  }
}

#if defined(PCSO_INTERNAL_HAVE_LANES)
// The lane paths of this CPU: SSE2 always, AVX2 where the library would take it.
bool cpu_has_avx2_path() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt") &&
         __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
}

// bc4_values of lanes [0, n) of low and code (n a multiple of 8) on each path.
void lanes_values_sse2(const int32_t* low, const int32_t* code, int32_t* out, size_t n) {
  namespace t = impostor::detail::sse2_test;
  for (size_t i = 0; i < n; i += t::L::kWidth)
    t::L::store_i(out + i, t::bc4_values(t::L::load_i(low + i), t::L::load_i(code + i)));
}
PCSO_INTERNAL_AVX2_BEGIN
void lanes_values_avx2(const int32_t* low, const int32_t* code, int32_t* out, size_t n) {
  namespace t = impostor::detail::avx2_test;
  for (size_t i = 0; i < n; i += t::L::kWidth)
    t::L::store_i(out + i, t::bc4_values(t::L::load_i(low + i), t::L::load_i(code + i)));
}
PCSO_INTERNAL_AVX2_END

// The batch's decoder in lanes gives bc4_value's entry for every endpoint pair and code, both
// modes, whatever the block word's bits above the endpoints are (its codes).
TEST(Bc4Decoder, TheLanesDecodeEveryEntryOfEveryEndpointPairAsBc4Value) {
  std::mt19937 rng(9);
  std::vector<int32_t> low, code, expected;
  for (uint32_t e0 = 0; e0 < 256; ++e0) {
    for (uint32_t e1 = 0; e1 < 256; ++e1) {
      for (uint32_t c = 0; c < 8; ++c) {
        low.push_back(int32_t(e0 | e1 << 8 | (rng() & 0xffffu) << 16));
        code.push_back(int32_t(c));
        expected.push_back(int32_t(rt::bc4_value(e0 | e1 << 8 | uint64_t{c} << 16, 0)));
      }
    }
  }
  std::vector<int32_t> got(low.size());
  auto check = [&](const char* path) {
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i], expected[i]) << path << ": e0 " << (low[i] & 0xff) << ", e1 "
                                     << (low[i] >> 8 & 0xff) << ", code " << code[i];
    }
  };
  lanes_values_sse2(low.data(), code.data(), got.data(), got.size());
  check("sse2");
  if (!cpu_has_avx2_path()) GTEST_SKIP() << "no AVX2 path on this CPU (SSE2 checked)";
  std::fill(got.begin(), got.end(), -1);
  lanes_values_avx2(low.data(), code.data(), got.data(), got.size());
  check("avx2");
}
#endif

// ---- the encoder ------------------------------------------------------------------------

// The least squared error of any endpoint pair, each texel on its nearest entry: every pair.
uint32_t enumerated_min_error(const Bc4Texels& t) {
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (uint32_t e0 = 0; e0 < 256; ++e0) {
    for (uint32_t e1 = 0; e1 < 256; ++e1) {
      uint32_t error = 0;
      for (uint32_t i = 0; i < 16; ++i) {
        if (!(t.mask >> i & 1u)) continue;
        uint32_t nearest = std::numeric_limits<uint32_t>::max();
        for (uint32_t c = 0; c < 8; ++c) {
          const int d = int(t.q[i]) - int(pcso_bc4_palette(e0, e1, c));
          nearest = std::min(nearest, uint32_t(d * d));
        }
        error += nearest;
      }
      best = std::min(best, error);
    }
  }
  return best;
}

// Blocks of several kinds: noise, noise in a narrow range, ramps, two-valued edges, values
// at and near 0 and 255, some with texels past the level's edge masked off.
std::vector<Bc4Texels> sample_blocks(uint32_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Bc4Texels> out;
  for (uint32_t k = 0; k < count; ++k) {
    Bc4Texels t{};
    const uint32_t kind = k % 5;
    const int lo = int(rng() % 256), span = int(rng() % 256);
    for (uint32_t i = 0; i < 16; ++i) {
      int v = 0;
      switch (kind) {
        case 0: v = int(rng() % 256); break;
        case 1: v = lo + int(rng() % 12); break;
        case 2: v = lo + span * int(i % 4 + i / 4) / 6; break;
        case 3: v = (i % 4) < 2 ? lo : lo + span; break;
        default: v = (rng() % 3 == 0) ? 0 : (rng() % 2 ? 255 : 250 - int(rng() % 20)); break;
      }
      t.q[i] = uint8_t(std::clamp(v, 0, 255));
    }
    t.mask = k % 3 == 2 ? 0x0777u : 0xffffu;  // a corner block: 3 x 3 texels inside
    out.push_back(t);
  }
  return out;
}

TEST(Bc4Encoder, ExhaustiveSearchFindsTheLeastErrorOfAllEndpointPairs) {
  for (const Bc4Texels& t : sample_blocks(25, 11)) {
    uint64_t block = 0;
    ASSERT_TRUE(pcso::bc4_exhaustive_block(t, std::numeric_limits<uint32_t>::max(), &block));
    EXPECT_EQ(pcso::bc4_block_error(block, t), enumerated_min_error(t));
  }
}

TEST(Bc4Encoder, SearchNeverLosesToLibsquishAndStaysWithinTheEndpointBound) {
  for (const Bc4Texels& t : sample_blocks(500, 12)) {
    const uint64_t squish_block = pcso::bc4_squish_block(t);
    const uint32_t squish_error = pcso::bc4_block_error(squish_block, t);
    uint64_t block = squish_block;
    const bool better = pcso::bc4_exhaustive_block(t, squish_error, &block);
    const uint32_t error = pcso::bc4_block_error(block, t);
    EXPECT_EQ(better, error < squish_error);
    EXPECT_LE(error, squish_error);
    // The block with the extremes as endpoints (e0 = max > e1 = min) is one of those searched:
    // each texel within range / 14 of an interpolant, plus 1 for the truncating division.
    int lo = 255, hi = 0, n = 0;
    for (uint32_t i = 0; i < 16; ++i) {
      if (!(t.mask >> i & 1u)) continue;
      lo = std::min(lo, int(t.q[i]));
      hi = std::max(hi, int(t.q[i]));
      ++n;
    }
    const double per_texel = (hi - lo) / 14.0 + 1.0;
    EXPECT_LE(error, uint32_t(n * per_texel * per_texel));
  }
}

TEST(Bc4Encoder, PrunedSearchFromLibsquishsErrorReachesTheEnumeratedLeast) {
  // As the encoder calls it: the bound is libsquish's error, and the pairs the search rules
  // out (by the values' extremes, by how few palette entries can serve them) must never hide
  // a better one.
  for (const Bc4Texels& t : sample_blocks(150, 13)) {
    const uint64_t squish_block = pcso::bc4_squish_block(t);
    const uint32_t squish_error = pcso::bc4_block_error(squish_block, t);
    uint64_t block = squish_block;
    pcso::bc4_exhaustive_block(t, squish_error, &block);
    EXPECT_EQ(pcso::bc4_block_error(block, t), std::min(squish_error, enumerated_min_error(t)));
  }
}

// The payload of a level through the runtime's addressing.
struct Payload {
  std::vector<uint8_t> bytes;
  uint32_t width, height;
  rt::Bc4Grid grid() const {
    return {bytes.data(), bytes.data() + pcso_bc4_map_size(width, height), (width + 3) / 4};
  }
  pcso_bc4_group group(uint64_t g) const {
    pcso_bc4_group out;
    std::memcpy(&out, bytes.data() + g * sizeof out, sizeof out);
    return out;
  }
};

TEST(Bc4Encoder, ElidesUniformBlocksWhichDecodeToExactly0And1) {
  // 22 x 10 texels, 6 x 3 blocks (the last column and row cut by the edge): columns 0-7
  // empty, 8-15 full, the rest a ramp; the edge-cut blocks of the ramp hold 2 x 2 texels.
  Payload p{{}, 22, 10};
  std::vector<float> texels(size_t(p.width) * p.height);
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      texels[size_t(y) * p.width + x] = x < 8 ? 0.0f : x < 16 ? 1.0f : float(x + y) / 40.0f;
    }
  }
  pcso::Bc4Stats stats;
  pcso::encode_bc4(texels, p.width, p.height, &p.bytes, &stats);
  EXPECT_EQ(stats.blocks, 18u);
  EXPECT_EQ(stats.empty, 6u);
  EXPECT_EQ(stats.full, 6u);
  // One group; blocks of columns 0-1 empty, 2-3 full, 4-5 stored, in each of 3 rows.
  ASSERT_EQ(p.bytes.size(), sizeof(pcso_bc4_group) + 6 * PCSO_BC4_BLOCK_SIZE);
  const pcso_bc4_group g = p.group(0);
  EXPECT_EQ(g.stored, 0b110000110000110000u);
  EXPECT_EQ(g.full, 0b001100001100001100u);
  EXPECT_EQ(g.stored_before, 0u);
  EXPECT_EQ(g.reserved, 0u);
  const rt::Bc4Grid grid = p.grid();
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      const uint32_t q = rt::bc4_texel(grid, x, y);
      const int expected = int(std::lround(texels[size_t(y) * p.width + x] * 255.0f));
      if (x < 16) {
        ASSERT_EQ(q, x < 8 ? 0u : 255u) << x << "," << y;
      } else {
        ASSERT_LE(std::abs(int(q) - expected), 2) << x << "," << y;  // a smooth ramp
      }
    }
  }
}

// Blocks within kBc4UniformSteps (2) steps of 0 or of 255 everywhere are elided as empty or
// full; one texel a step further keeps the block stored.
TEST(Bc4Encoder, ElidesBlocksWithinTwoStepsOfUniform) {
  // 16 x 4 texels, four blocks: q in {0, 1, 2}; the same with one 3; q in {253, 254, 255};
  // the same with one 252.
  Payload p{{}, 16, 4};
  std::vector<float> texels(size_t(p.width) * p.height);
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      const uint32_t b = x / 4, i = y * 4 + x % 4;
      int q = b < 2 ? int(i % 3) : 255 - int(i % 3);
      if (i == 5 && b == 1) q = 3;
      if (i == 5 && b == 3) q = 252;
      texels[size_t(y) * p.width + x] = float(q) / 255.0f;
    }
  }
  ASSERT_EQ(pcso::kBc4UniformSteps, 2);
  pcso::Bc4Stats stats;
  pcso::encode_bc4(texels, p.width, p.height, &p.bytes, &stats);
  EXPECT_EQ(stats.blocks, 4u);
  EXPECT_EQ(stats.empty, 1u);
  EXPECT_EQ(stats.full, 1u);
  EXPECT_EQ(stats.nearly_uniform, 2u);
  const pcso_bc4_group g = p.group(0);
  EXPECT_EQ(g.stored, 0b1010u);
  EXPECT_EQ(g.full, 0b0100u);
  ASSERT_EQ(p.bytes.size(), sizeof(pcso_bc4_group) + 2 * PCSO_BC4_BLOCK_SIZE);
  const rt::Bc4Grid grid = p.grid();
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      const uint32_t q = rt::bc4_texel(grid, x, y);
      const int expected = int(std::lround(texels[size_t(y) * p.width + x] * 255.0f));
      if (x < 4) {
        EXPECT_EQ(q, 0u);
      } else if (x >= 8 && x < 12) {
        EXPECT_EQ(q, 255u);
      }
      EXPECT_LE(std::abs(int(q) - expected), pcso::kBc4UniformSteps) << x << "," << y;
    }
  }
}

TEST(Bc4Encoder, IndexesStoredBlocksAcrossGroups) {
  // 52 x 24 texels: 13 x 6 = 78 blocks, two groups; a checkerboard of empty blocks and blocks
  // of values 36 k (k = 0..6), which one palette (e0 = 252, e1 = 0) holds exactly.
  Payload p{{}, 52, 24};
  std::vector<float> texels(size_t(p.width) * p.height);
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      const bool ramp = (x / 4 + y / 4) % 2 == 0;
      texels[size_t(y) * p.width + x] = ramp ? float(36 * (x % 4 + y % 4)) / 255.0f : 0.0f;
    }
  }
  pcso::encode_bc4(texels, p.width, p.height, &p.bytes);
  const pcso_bc4_group g0 = p.group(0), g1 = p.group(1);
  EXPECT_EQ(g1.stored_before, uint32_t(__builtin_popcountll(g0.stored)));
  EXPECT_EQ(g1.stored >> 14, 0u);  // 78 - 64 = 14 blocks in the second group
  const rt::Bc4Grid grid = p.grid();
  for (uint32_t y = 0; y < p.height; ++y) {
    for (uint32_t x = 0; x < p.width; ++x) {
      const int expected = int(std::lround(texels[size_t(y) * p.width + x] * 255.0f));
      ASSERT_EQ(int(rt::bc4_texel(grid, x, y)), expected) << x << "," << y;
    }
  }
}

// ---- baked assets -----------------------------------------------------------------------

pcso::LoadedMesh sphere_and_box() {
  pcso::LoadedMesh m;
  m.mesh = pcso::test::uv_sphere(1.0, {0, 0, 0}, 12, 24);
  const pcso::Mesh box = pcso::test::uv_sphere(0.4, {1.3, 0.2, 0.1}, 6, 8);  // a coarse ball
  const uint32_t base = uint32_t(m.mesh.positions.size());
  for (const pcso::Vec3& v : box.positions) m.mesh.positions.push_back(v);
  for (const auto& t : box.triangles)
    m.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "generated";
  return m;
}

std::vector<uint8_t> bake(uint32_t encoding, uint32_t resolution = 32) {
  pcso::BakeSettings s;
  s.planes = 24;
  s.resolution = resolution;
  s.encoding = encoding;
  s.supersample = 4;
  s.threads = 2;
  s.depth = false;  // the coverage's encoding alone (the depth channel moves the reads)
  return pcso::bake_impostor(sphere_and_box(), s);
}

// Random shafts between points around the object, all three kinds.
std::vector<imp_shaft> random_shafts(uint32_t count) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto around = [&](float r) {
    float p[3];
    float len;
    do {
      for (float& c : p) c = u(rng);
      len = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    } while (len < 0.1f || len > 1.0f);
    return std::array<float, 3>{p[0] / len * r, p[1] / len * r, p[2] / len * r};
  };
  std::vector<imp_shaft> out;
  while (out.size() < count) {
    const auto a = around(4.0f), b = around(4.0f);
    imp_shaft s;
    imp_result r = IMP_OK;
    switch (out.size() % 3) {
      case 0: r = imp_shaft_point_to_point(a.data(), b.data(), &s); break;
      case 1: r = imp_shaft_point_to_sphere(a.data(), b.data(), 0.3f, &s); break;
      default: r = imp_shaft_sphere_to_sphere(a.data(), 0.2f, b.data(), 0.5f, &s); break;
    }
    if (r == IMP_OK) out.push_back(s);
  }
  return out;
}

TEST(Bc4Asset, AnswersLikeTheUnorm8BakeOfTheSameMesh) {
  const std::vector<uint8_t> u8_bytes = bake(PCSO_ENCODING_UNORM8);
  const std::vector<uint8_t> bc4_bytes = bake(PCSO_ENCODING_BC4);
  EXPECT_LT(bc4_bytes.size(), u8_bytes.size());
  const impostor::Asset u8 = impostor::Asset::open_memory(u8_bytes.data(), u8_bytes.size());
  const impostor::Asset bc4 = impostor::Asset::open_memory(bc4_bytes.data(), bc4_bytes.size());
  const std::vector<imp_shaft> shafts = random_shafts(3000);
  std::vector<float> single(shafts.size()), batch(shafts.size()), reference(shafts.size());
  for (size_t i = 0; i < shafts.size(); ++i) {
    ASSERT_EQ(imp_asset_query(bc4.get(), nullptr, &shafts[i], &single[i], nullptr), IMP_OK);
    ASSERT_EQ(imp_asset_query(u8.get(), nullptr, &shafts[i], &reference[i], nullptr), IMP_OK);
  }
  ASSERT_EQ(imp_asset_query_batch(bc4.get(), nullptr, shafts.data(), shafts.size(), batch.data(),
                                  nullptr),
            IMP_OK);
  double sum = 0, worst = 0;
  size_t occluded = 0;
  for (size_t i = 0; i < shafts.size(); ++i) {
    ASSERT_EQ(single[i], batch[i]) << "shaft " << i;  // the batch pipeline, bit for bit
    const double d = std::fabs(double(single[i]) - reference[i]);
    sum += d;
    worst = std::max(worst, d);
    occluded += reference[i] < 0.99f;
  }
  EXPECT_GT(occluded, shafts.size() / 10);  // the shafts do meet the object
  // Cone shafts read blurred levels (smooth blocks, errors of 1-2 / 255); rays read level 0,
  // whose blocks straddle the silhouette's edge, where one block holds 0, 255 and the partial
  // values between.
  EXPECT_LT(sum / double(shafts.size()), 2.0 / 255.0);
  EXPECT_LT(worst, 24.0 / 255.0);
}

TEST(Bc4Asset, TexelsAreTheUnorm8TexelsWithinTheBlockErrorAndUniformOnesExact) {
  const std::vector<uint8_t> u8_bytes = bake(PCSO_ENCODING_UNORM8);
  const std::vector<uint8_t> bc4_bytes = bake(PCSO_ENCODING_BC4);
  const impostor::Asset u8 = impostor::Asset::open_memory(u8_bytes.data(), u8_bytes.size());
  const impostor::Asset bc4 = impostor::Asset::open_memory(bc4_bytes.data(), bc4_bytes.size());
  const imp_asset_info info = bc4.info();
  size_t zeros = 0, ones = 0, texels = 0;
  double squared = 0;
  for (uint32_t p = 0; p < info.plane_count; ++p) {
    for (uint32_t l = 0; l < info.level_count; ++l) {
      const imp_level_info li = bc4.level(p, l);
      EXPECT_EQ(li.encoding, uint32_t(IMP_ENCODING_BC4));
      EXPECT_EQ(li.bytes_per_texel, 0u);
      for (uint32_t y = 0; y < li.height; ++y) {
        const std::vector<float> row = bc4.decode_row(p, l, y);
        for (uint32_t x = 0; x < li.width; ++x) {
          const float a = bc4.texel(p, l, x, y), b = u8.texel(p, l, x, y);
          ASSERT_EQ(a, row[x]);
          const double d = double(a) - b;
          squared += d * d;
          ++texels;
          ASSERT_LE(std::fabs(d), 40.0 / 255.0) << p << " " << l << " " << x << "," << y;
          if (b == 0.0f && a == 0.0f) ++zeros;
          if (b == 1.0f && a == 1.0f) ++ones;
        }
      }
    }
  }
  EXPECT_LT(std::sqrt(squared / double(texels)), 4.0 / 255.0);
  EXPECT_GT(zeros, texels / 8);
  EXPECT_GT(ones, texels / 50);
  char err[256];
  EXPECT_EQ(imp_asset_verify_payloads(bc4.get(), err, sizeof err), IMP_OK) << err;
}

TEST(Bc4Asset, TheQueryLookupEqualsTheScalarSamplerBitForBit) {
  const std::vector<uint8_t> bytes = bake(PCSO_ENCODING_BC4, 45);  // odd sizes: edge blocks
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(-0.1f, 1.1f);
  for (const rt::Level& level : asset.get()->levels) {
    const float w = level.width_f * level.texel_size, h = level.height_f * level.texel_size;
    for (int i = 0; i < 200; ++i) {
      const float u = level.origin_u + unit(rng) * w, v = level.origin_v + unit(rng) * h;
#if defined(__SSE2__)
      const rt::PlanePoint pt = _mm_setr_ps(0.0f, u, v, 0.0f);
#else
      const rt::PlanePoint pt{u, v};
#endif
      ASSERT_EQ(rt::lookup<PCSO_ENCODING_BC4>(level, pt), rt::sample_bilinear(level, u, v));
    }
  }
}

#if defined(PCSO_INTERNAL_HAVE_LANES)
// The batch's BC4 taps (bc4_tap_blocks, then lanes_bc4.h's bc4_taps): for every interior
// lookup of every level, on each lane path, the four taps' texels as the scalar sampler reads
// them (bc4_texel), with the block fetches of both popcounts.
using TapBlocks = uint64_t[4][rt::CandidateBlock::kPairs + rt::CandidateBlock::kPad];

// bc4_taps of lanes [0, width) into taps[tap][lane], on each path.
void lane_taps_sse2(const TapBlocks& blocks, const int32_t* ix, const int32_t* iy,
                    float (*taps)[8]) {
  namespace t = impostor::detail::sse2_test;
  t::F c[4];
  t::bc4_taps(blocks, 0, t::L::load_i(ix), t::L::load_i(iy), c);
  for (int k = 0; k < 4; ++k) t::L::store(taps[k], c[k]);
}
PCSO_INTERNAL_AVX2_BEGIN
void lane_taps_avx2(const TapBlocks& blocks, const int32_t* ix, const int32_t* iy,
                    float (*taps)[8]) {
  namespace t = impostor::detail::avx2_test;
  t::F c[4];
  t::bc4_taps(blocks, 0, t::L::load_i(ix), t::L::load_i(iy), c);
  for (int k = 0; k < 4; ++k) t::L::store(taps[k], c[k]);
}
PCSO_INTERNAL_AVX2_END

template <bool kHardware>
void expect_lane_taps_are_texels(const rt::Level& level, uint32_t width,
                                 void (*lane_taps)(const TapBlocks&, const int32_t*, const int32_t*,
                                                   float (*)[8]),
                                 const char* path) {
  alignas(32) TapBlocks blocks = {};
  alignas(32) int32_t ix[8] = {}, iy[8] = {};
  float taps[4][8];
  uint32_t lane = 0;
  const auto check = [&](uint32_t lanes) {
    lane_taps(blocks, ix, iy, taps);
    for (uint32_t i = 0; i < lanes; ++i) {
      for (uint32_t t = 0; t < 4; ++t) {
        const uint32_t x = uint32_t(ix[i]) + t % 2, y = uint32_t(iy[i]) + t / 2;
        ASSERT_EQ(taps[t][i], float(rt::bc4_texel(rt::bc4_grid(level), x, y)))
            << path << ": tap " << t << " of the lookup at " << ix[i] << "," << iy[i];
      }
    }
  };
  for (uint32_t y = 0; y + 1 < uint32_t(level.height); ++y) {
    for (uint32_t x = 0; x + 1 < uint32_t(level.width); ++x) {
      rt::bc4_tap_blocks<kHardware>(level.texels, level.blocks, level.stride, x, y,
                                    &blocks[0][lane],
                                    rt::CandidateBlock::kPairs + rt::CandidateBlock::kPad);
      ix[lane] = int32_t(x);
      iy[lane] = int32_t(y);
      if (++lane == width) {
        check(width);
        if (::testing::Test::HasFatalFailure()) return;
        lane = 0;
      }
    }
  }
  if (lane > 0) check(lane);  // (lanes past `lane` hold an earlier lookup's)
}

TEST(Bc4Asset, TheBatchsLaneTapsAreTheTexelsOfEveryInteriorLookup) {
  const std::vector<uint8_t> bytes = bake(PCSO_ENCODING_BC4, 45);  // odd sizes: edge blocks
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const bool avx2 = cpu_has_avx2_path();
  for (const rt::Level& level : asset.get()->levels) {
    expect_lane_taps_are_texels<false>(level, 4, lane_taps_sse2, "sse2");
    if (HasFatalFailure()) return;
    // (The hardware popcount is a library call in this baseline code: the same counts.)
    if (avx2) expect_lane_taps_are_texels<true>(level, 8, lane_taps_avx2, "avx2");
    if (HasFatalFailure()) return;
  }
}
#endif

// The depth footprint's gradient reads a cross of four points one texel apart: on BC4 levels
// each block of its 4 x 4 texel window once (bc4_cross), with the four lookups' values.
TEST(Bc4Asset, TheCrossOfFourLookupsEqualsTheLookupsBitForBit) {
  const std::vector<uint8_t> bytes = bake(PCSO_ENCODING_BC4, 45);  // odd sizes: edge blocks
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(-0.1f, 1.1f);
  size_t crosses = 0, points = 0;
  for (const rt::Level& level : asset.get()->levels) {
    const float w = level.width_f * level.texel_size, h = level.height_f * level.texel_size;
    for (int i = 0; i < 200; ++i) {
      const float u = level.origin_u + unit(rng) * w, v = level.origin_v + unit(rng) * h;
#if defined(__SSE2__)
      const rt::PlanePoint pt = _mm_setr_ps(0.0f, u, v, 0.0f);
#else
      const rt::PlanePoint pt{u, v};
#endif
      const float s = level.texel_size;
      const rt::PlanePoint q[4] = {rt::point_plus(pt, s, 0.0f), rt::point_plus(pt, -s, 0.0f),
                                   rt::point_plus(pt, 0.0f, s), rt::point_plus(pt, 0.0f, -s)};
      float cross[4];
      rt::lookup_cross<PCSO_ENCODING_BC4>(level, pt, s, cross);
      for (int k = 0; k < 4; ++k)
        ASSERT_EQ(cross[k], rt::lookup<PCSO_ENCODING_BC4>(level, q[k])) << k;
#if defined(__SSE2__)
      // The shared-block path itself answers nearly every interior cross.
      __m128 f[4];
      bool interior = true;
      for (int k = 0; k < 4; ++k) {
        bool inside;
        f[k] = rt::texel_coordinates(level, q[k], inside);
        interior = interior && inside;
      }
      if (!interior) continue;
      ++points;
      float shared[4];
      if (!rt::bc4_cross(level, f, shared)) continue;
      ++crosses;
      for (int k = 0; k < 4; ++k) ASSERT_EQ(shared[k], cross[k]) << k;
#endif
    }
  }
#if defined(__SSE2__)
  EXPECT_GT(points, 1000u);
  EXPECT_GT(crosses, points * 9 / 10);
#endif
}

// ---- corrupt block maps -----------------------------------------------------------------

const std::vector<uint8_t>& corruptible_bake() {
  static const std::vector<uint8_t> bytes = bake(PCSO_ENCODING_BC4, 48);
  return bytes;
}

struct Corruptible {
  std::vector<uint8_t> bytes = corruptible_bake();
  pcso_file_header header() const {
    pcso_file_header h;
    std::memcpy(&h, bytes.data(), sizeof h);
    return h;
  }
  // Level 0 of plane 0 (48 x 43 texels: 12 x 11 blocks, three groups): level record 0.
  uint64_t last_group() const {
    const pcso_level_record r = record();
    return (pcso_bc4_block_count(r.width, r.height) - 1) / PCSO_BC4_GROUP_BLOCKS;
  }
  pcso_level_record record() const { return pcso::test::level_record_at(bytes, 0).base; }
  void set_record(const pcso_level_record& r) {
    pcso_level_record2 record = pcso::test::level_record_at(bytes, 0);
    record.base = r;
    pcso::test::set_level_record_at(bytes, 0, record);
    pcso::test::reseal(bytes);
  }
  pcso_bc4_group group(uint64_t g) const {
    pcso_bc4_group out;
    std::memcpy(&out, bytes.data() + record().payload_offset + g * sizeof out, sizeof out);
    return out;
  }
  void set_group(uint64_t g, const pcso_bc4_group& v) {
    std::memcpy(bytes.data() + record().payload_offset + g * sizeof v, &v, sizeof v);
  }
  std::string refusal() const {
    imp_asset* a = nullptr;
    char err[512] = "";
    const imp_result r =
        imp_asset_open_memory(bytes.data(), bytes.size(), nullptr, &a, err, sizeof err);
    imp_asset_close(a);
    EXPECT_EQ(r, IMP_ERROR_CORRUPT) << err;
    return err;
  }
};

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(Bc4Refusals, TheBakedFileOpensAndHasSeveralGroupsInItsFirstLevel) {
  Corruptible c;
  const pcso_level_record r = c.record();
  ASSERT_EQ(r.encoding, uint32_t(PCSO_ENCODING_BC4));
  ASSERT_GT(pcso_bc4_block_count(r.width, r.height), 64u);
  EXPECT_NE(c.group(1).stored_before, 0u);
  const impostor::Asset a = impostor::Asset::open_memory(c.bytes.data(), c.bytes.size());
  EXPECT_TRUE(bool(a));
}

TEST(Bc4Refusals, AWrongStoredBeforeCount) {
  Corruptible c;
  pcso_bc4_group g = c.group(1);
  g.stored_before += 1;
  c.set_group(1, g);
  const std::string e = c.refusal();
  EXPECT_TRUE(has(e, "level 0 of plane 0") && has(e, "group 1") && has(e, "stored blocks before"))
      << e;
}

TEST(Bc4Refusals, ABlockBothStoredAndFull) {
  Corruptible c;
  pcso_bc4_group g = c.group(0);
  ASSERT_NE(g.stored, 0u);
  g.full |= g.stored & (~g.stored + 1);  // the lowest stored block
  c.set_group(0, g);
  EXPECT_TRUE(has(c.refusal(), "both stored and full"));
}

TEST(Bc4Refusals, ABitPastTheLastBlock) {
  Corruptible c;
  const pcso_level_record r = c.record();
  const uint64_t blocks = pcso_bc4_block_count(r.width, r.height);
  ASSERT_NE(blocks % PCSO_BC4_GROUP_BLOCKS, 0u);
  pcso_bc4_group g = c.group(c.last_group());
  g.full |= uint64_t{1} << (blocks % PCSO_BC4_GROUP_BLOCKS);  // the first bit past the grid
  c.set_group(c.last_group(), g);
  EXPECT_TRUE(has(c.refusal(), "past the " + std::to_string(blocks) + " blocks"));
}

TEST(Bc4Refusals, AMissingStoredBlock) {
  Corruptible c;
  pcso_bc4_group g = c.group(1);
  ASSERT_NE(g.stored, 0u);
  g.stored &= g.stored - 1;  // one stored block fewer: the next group's count disagrees
  c.set_group(1, g);
  const std::string e = c.refusal();
  EXPECT_TRUE(has(e, "group 2 says")) << e;
}

TEST(Bc4Refusals, APayloadShorterThanItsBlocks) {
  Corruptible c;
  pcso_level_record r = c.record();
  r.payload_size -= PCSO_BC4_BLOCK_SIZE;
  c.set_record(r);
  const std::string e = c.refusal();
  EXPECT_TRUE(has(e, "bc4 payload_size " + std::to_string(r.payload_size)) && has(e, "lists")) << e;
}

TEST(Bc4Refusals, APayloadShorterThanItsBlockMapOrNotWholeBlocks) {
  for (const uint64_t extra : {uint64_t{0}, uint64_t{3}}) {
    Corruptible c;
    pcso_level_record r = c.record();
    const uint64_t map = pcso_bc4_map_size(r.width, r.height);
    r.payload_size = extra == 0 ? map - 8 : map + extra;
    c.set_record(r);
    const std::string e = c.refusal();
    EXPECT_TRUE(has(e, "is not the " + std::to_string(map) + " B block map")) << e;
  }
}

TEST(Bc4Refusals, NonZeroReservedField) {
  Corruptible c;
  pcso_bc4_group g = c.group(0);
  g.reserved = 1;
  c.set_group(0, g);
  EXPECT_TRUE(has(c.refusal(), "reserved 1"));
}

// ---- the command line -------------------------------------------------------------------

// ---- BC4 decoded at open (IMP_OPEN_DECODE_BLOCKS) --------------------------------------

// Shaft ends of every kind that a renderer asks: far and near, ends inside the box and beside
// it, axis-parallel, short, and wider than the pyramid; rays, cones and frusta.
pcso::test::ShaftEnds mixed_ends(uint32_t count) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), radius(0.0f, 0.6f);
  pcso::test::ShaftEnds out;
  for (uint32_t i = 0; i < count; ++i) {
    const float spread = i % 4 == 0 ? 1.2f : 4.0f;  // some ends inside the box
    std::array<float, 3> a = {spread * unit(rng), spread * unit(rng), spread * unit(rng)};
    std::array<float, 3> b = {-a[0] + unit(rng), -a[1] + unit(rng), -a[2] + unit(rng)};
    if (i % 7 == 0) b[i % 3] = a[i % 3];             // an axis-parallel direction
    if (i % 11 == 0) b = {a[0] + 0.3f, a[1], a[2]};  // short
    const bool wide = i % 23 == 2;
    out.a.insert(out.a.end(), a.begin(), a.end());
    out.b.insert(out.b.end(), b.begin(), b.end());
    out.ra.push_back(i % 3 == 2 ? (wide ? 2.5f : radius(rng)) : 0.0f);
    out.rb.push_back(i % 3 == 0 ? 0.0f : (wide ? 2.5f : radius(rng)));
  }
  return out;
}

// Every answer for `ends` from `asset` and a scene of three instances of it (one turned).
std::vector<pcso::test::Answers> every_answer(const impostor::Asset& asset,
                                              const pcso::test::ShaftEnds& ends) {
  impostor::Scene scene;
  scene.add(asset, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0});
  scene.add(asset, {0, -1, 0, 2.5f, 1, 0, 0, 0, 0, 0, 1, 0});
  scene.add(asset, {1, 0, 0, 0, 0, 1, 0, -2.5f, 0, 0, 1, 0.5f});
  scene.commit();
  return pcso::test::every_answer(asset.get(), scene.get(), ends);
}

imp_open_options decode_options() {
  imp_open_options o = imp_open_options_default();
  o.flags |= IMP_OPEN_DECODE_BLOCKS;
  return o;
}

// Opens `bytes` as mapped and decoded and checks that every answer is the same, bit for bit.
void expect_decoded_answers_equal(const std::vector<uint8_t>& bytes) {
  const impostor::Asset mapped = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const impostor::Asset decoded =
      impostor::Asset::open_memory(bytes.data(), bytes.size(), decode_options());
  const pcso::test::ShaftEnds ends = mixed_ends(1500);
  const std::vector<pcso::test::Answers> want = every_answer(mapped, ends);
  const std::vector<pcso::test::Answers> got = every_answer(decoded, ends);
  ASSERT_EQ(want.size(), got.size());
  size_t occluded = 0, flagged = 0;
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_TRUE(got[k] == want[k]) << "entry point " << k;
    for (size_t i = 0; i < ends.size(); ++i) {
      occluded += want[k].visibility[i] < 0.99f;
      flagged += (want[k].flags[i] & IMP_FLAG_UNRELIABLE_MASK) != 0;
    }
  }
  // The shafts meet the object, and some are refused: both sides of the answers are covered.
  EXPECT_GT(occluded, want.size() * ends.size() / 10);
  EXPECT_GT(flagged, 0u);
}

// The settings of a small BC4 bake: `planes` planes of `resolution` texels.
pcso::BakeSettings small_bake(uint32_t planes, uint32_t resolution, uint32_t supersample) {
  pcso::BakeSettings s;
  s.planes = planes;
  s.resolution = resolution;
  s.supersample = supersample;
  s.threads = 2;
  return s;
}

TEST(Bc4Decoded, AnswersEqualTheMappedFileBitForBit) {
  expect_decoded_answers_equal(bake(PCSO_ENCODING_BC4));
}

TEST(Bc4Decoded, AnswersEqualTheMappedFileWithDepth) {
  pcso::BakeSettings s = small_bake(24, 32, 4);
  s.depth = true;
  expect_decoded_answers_equal(pcso::bake_impostor(sphere_and_box(), s));
}

TEST(Bc4Decoded, AnswersEqualTheMappedFileOfATreeOfImpostors) {
  pcso::BakeSettings s = small_bake(16, 32, 2);
  s.leaf_triangles = 64;
  const std::vector<uint8_t> bytes = pcso::bake_impostor(sphere_and_box(), s);
  const impostor::Asset tree = impostor::Asset::open_memory(bytes.data(), bytes.size());
  ASSERT_GT(imp_asset_node_count(tree.get()), 3u);
  expect_decoded_answers_equal(bytes);
}

// Introspection still describes the file (BC4, its payload bytes), and every texel reads
// the same through either asset; verification checks the file's bytes.
TEST(Bc4Decoded, IntrospectionAndVerificationDescribeTheFile) {
  pcso::BakeSettings s = small_bake(8, 30, 2);  // 30: partial blocks at the right and bottom
  s.depth = true;
  const std::vector<uint8_t> bytes = pcso::bake_impostor(sphere_and_box(), s);
  imp_open_options both = decode_options();
  both.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  const impostor::Asset mapped = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const impostor::Asset decoded = impostor::Asset::open_memory(bytes.data(), bytes.size(), both);
  char err[256];
  EXPECT_EQ(imp_asset_verify_payloads(decoded.get(), err, sizeof err), IMP_OK) << err;
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(decoded.get(), &info), IMP_OK);
  size_t depth_levels = 0;
  for (uint32_t p = 0; p < info.plane_count; ++p) {
    for (uint32_t l = 0; l < info.level_count; ++l) {
      imp_level_info a, b;
      ASSERT_EQ(imp_asset_get_level(mapped.get(), p, l, &a), IMP_OK);
      ASSERT_EQ(imp_asset_get_level(decoded.get(), p, l, &b), IMP_OK);
      EXPECT_EQ(b.encoding, uint32_t(IMP_ENCODING_BC4));
      EXPECT_EQ(b.payload, a.payload);
      EXPECT_EQ(b.payload, bytes.data() + b.payload_offset);
      std::vector<float> row_a(a.width), row_b(a.width), depth_a(a.width), depth_b(a.width);
      imp_depth_info da, db;
      const bool depth = imp_node_get_depth(mapped.get(), 0, p, l, &da) == IMP_OK;
      if (depth) {
        ASSERT_EQ(imp_node_get_depth(decoded.get(), 0, p, l, &db), IMP_OK);
        EXPECT_EQ(db.payload, da.payload);
        ++depth_levels;
      }
      for (uint32_t y = 0; y < a.height; ++y) {
        ASSERT_EQ(imp_level_decode_row(mapped.get(), p, l, y, row_a.data()), IMP_OK);
        ASSERT_EQ(imp_level_decode_row(decoded.get(), p, l, y, row_b.data()), IMP_OK);
        EXPECT_EQ(row_a, row_b) << "plane " << p << " level " << l << " row " << y;
        if (!depth) continue;
        ASSERT_EQ(imp_node_depth_decode_row(mapped.get(), 0, p, l, y, depth_a.data()), IMP_OK);
        ASSERT_EQ(imp_node_depth_decode_row(decoded.get(), 0, p, l, y, depth_b.data()), IMP_OK);
        EXPECT_EQ(depth_a, depth_b) << "plane " << p << " level " << l << " row " << y;
      }
    }
  }
  EXPECT_GT(depth_levels, 0u);
}

// The flag leaves files without BC4 levels as they are.
TEST(Bc4Decoded, AUnorm8FileIsUnchanged) {
  const std::vector<uint8_t> bytes = bake(PCSO_ENCODING_UNORM8);
  expect_decoded_answers_equal(bytes);
}

// A damaged file is refused with the flag as without it, before anything is decoded.
TEST(Bc4Decoded, ADamagedPayloadIsRefusedWithTheFlag) {
  std::vector<uint8_t> bytes = bake(PCSO_ENCODING_BC4);
  const impostor::Asset good = impostor::Asset::open_memory(bytes.data(), bytes.size());
  imp_level_info level;
  ASSERT_EQ(imp_asset_get_level(good.get(), 0, 0, &level), IMP_OK);
  bytes[level.payload_offset + level.payload_size - 1] ^= 0x5a;  // a stored block's codes
  imp_open_options o = decode_options();
  o.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  char err[256];
  EXPECT_EQ(imp_asset_open_memory(bytes.data(), bytes.size(), &o, &asset, err, sizeof err),
            IMP_ERROR_CHECKSUM);
  EXPECT_EQ(asset, nullptr);
  EXPECT_TRUE(has(err, "checksum")) << err;
}

TEST(Bc4Tools, BakeVerifyAndInspectHandleTheEncoding) {
  const fs::path dir = pcso::test::scratch_dir("bc4-tools");
  const pcso::Mesh m = pcso::test::uv_sphere(1.0, {0, 0, 0}, 8, 16);
  {
    std::ofstream obj(dir / "ball.obj");
    for (const pcso::Vec3& v : m.positions) obj << "v " << v.x << " " << v.y << " " << v.z << "\n";
    for (const auto& t : m.triangles)
      obj << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  }
  const std::string out = (dir / "ball.pcso").string();
  std::string text;
  ASSERT_EQ(
      pcso::test::run_pcso_output({"bake", (dir / "ball.obj").string(), "-o", out, "--encoding",
                                   "bc4", "--planes", "8", "--resolution", "20"},
                                  &text),
      0)
      << text;
  ASSERT_EQ(pcso::test::run_pcso_output({"verify", out}, &text), 0) << text;
  EXPECT_TRUE(has(text, "OK")) << text;
  ASSERT_EQ(pcso::test::run_pcso_output({"inspect", out}, &text), 0) << text;
  EXPECT_TRUE(has(text, "bc4")) << text;
  EXPECT_NE(pcso::test::run_pcso_output(
                {"bake", (dir / "ball.obj").string(), "-o", out, "--encoding", "bc5"}, &text),
            0);
  EXPECT_TRUE(has(text, "bc4")) << text;  // the error lists the known encodings
  fs::remove_all(dir);
}

}  // namespace
