// Replays what the fuzzers found (tests/fuzz/regressions/<target>/, one file per finding,
// described in docs/robustness.md) through the harnesses' own entry functions, compiled into
// this test with any compiler: a fixed finding that comes back aborts this suite. Each target
// also runs on a few valid inputs, so that a harness that rejects everything is noticed, and
// each finding that has a one-line statement is pinned by a direct test as well.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "bake.h"
#include "fuzz/fuzz_targets.h"
#include "impostor/impostor.h"
#include "mesh_loader.h"
#include "testdata.h"

namespace pcso {
namespace {

namespace fs = std::filesystem;

using Entry = int (*)(const uint8_t*, size_t);

struct Target {
  const char* name;
  Entry entry;
  std::vector<const char*> valid_inputs;  // relative to the source directory
};

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"pcso_reader",
       fuzz::pcso_reader,
       {"tests/golden/pcso-v1.0-half.pcso", "tests/golden/pcso-v1.0-unorm8.pcso",
        "tests/golden/pcso-v2.2-tree-bc4-depth.pcso"}},
      {"mesh_obj", fuzz::mesh_obj, {"tests/golden/golden_source.obj"}},
      {"mesh_ply", fuzz::mesh_ply, {}},
      {"mesh_off", fuzz::mesh_off, {}},
      {"mesh_stl", fuzz::mesh_stl, {}},
      {"mesh_gltf", fuzz::mesh_gltf, {}},
      {"mesh_glb", fuzz::mesh_glb, {}},
      {"exr_import", fuzz::exr_import, {}},
  };
  return all;
}

std::vector<uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class FuzzRegressions : public ::testing::TestWithParam<Target> {};

TEST_P(FuzzRegressions, KeptFindingsAndValidInputsPass) {
  const Target& target = GetParam();
  size_t ran = 0;
  for (const char* relative : target.valid_inputs) {
    const std::vector<uint8_t> bytes = read_bytes(fs::path(PCSO_SOURCE_DIR) / relative);
    ASSERT_FALSE(bytes.empty()) << relative;
    EXPECT_EQ(target.entry(bytes.data(), bytes.size()), 0) << relative;
    ++ran;
  }
  const fs::path dir = fs::path(PCSO_SOURCE_DIR) / "tests/fuzz/regressions" / target.name;
  if (fs::is_directory(dir)) {
    for (const auto& file : fs::directory_iterator(dir)) {
      if (!file.is_regular_file()) continue;
      SCOPED_TRACE(file.path().string());
      const std::vector<uint8_t> bytes = read_bytes(file.path());
      EXPECT_EQ(target.entry(bytes.data(), bytes.size()), 0);  // aborts on a broken invariant
      ++ran;
    }
  }
  // The empty input: every parser must refuse it cleanly.
  EXPECT_EQ(target.entry(nullptr, 0), 0);
  RecordProperty("inputs", int(ran));
}

INSTANTIATE_TEST_SUITE_P(Harnesses, FuzzRegressions, ::testing::ValuesIn(targets()),
                         [](const ::testing::TestParamInfo<Target>& param) {
                           return std::string(param.param.name);
                         });

// --- the findings, one statement each (docs/robustness.md, "Findings") ---------------------

// pcso_reader/shaft-c2-underflow.pcso: for balls 1e25 times smaller than their distance the
// footprint's c2 rounded to 0 in float and the constructor returned a shaft whose w(t)^2 is
// negative, which imp_shaft_check refuses.
TEST(FuzzFindings, SphereToSphereNeverReturnsAShaftItsCheckRefuses) {
  const float a[3] = {0.0078f, 0.0078f, 0.0078f};
  const float b[3] = {2.8f, 3.55e33f, 0.0f};
  imp_shaft s;
  const imp_result r = imp_shaft_sphere_to_sphere(a, 32768.0f, b, 7.8e8f, &s);
  if (r == IMP_OK) {
    EXPECT_EQ(imp_shaft_check(&s), IMP_OK);
  } else {
    EXPECT_EQ(r, IMP_ERROR_INVALID_ARGUMENT);
  }
}

// One right triangle with legs `scale`, shifted by `offset` along x.
LoadedMesh triangle_mesh(double scale, double offset) {
  char obj[256];
  std::snprintf(obj, sizeof obj, "v %.17g 0 0\nv %.17g 0 0\nv %.17g %.17g 0\nf 1 2 3\n", offset,
                offset + scale, offset, scale);
  return load_mesh_from_memory("triangle.obj", obj);
}

// Baked assets must pass libimpostor's full validation.
imp_result open_baked(const LoadedMesh& mesh) {
  BakeSettings settings;
  settings.planes = 3;
  settings.resolution = 8;
  settings.threads = 1;
  const std::vector<uint8_t> bytes = bake_impostor(mesh, settings);
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  const imp_result r =
      imp_asset_open_memory(bytes.data(), bytes.size(), &options, &asset, nullptr, 0);
  imp_asset_close(asset);
  return r;
}

// mesh_obj/coordinates-beyond-float.obj: coordinates finite in double but beyond float range
// were baked into a .pcso whose bounding box is infinite; the baker now refuses them.
TEST(FuzzFindings, BakerRefusesCoordinatesBeyondFloatRange) {
  const LoadedMesh huge =
      load_mesh_from_memory("huge.obj", "v 0 0 0\nv 2e39 0 0\nv 0 1 0\nf 1 2 3\n");
  try {
    open_baked(huge);
    ADD_FAILURE() << "baked a mesh with a coordinate of 2e39";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("huge.obj: a vertex coordinate of magnitude"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(open_baked(triangle_mesh(1e16, 1e17)), IMP_OK);  // large but representable
}

// mesh_obj/extent-below-float-texels.obj: a mesh 1e-40 across got level-0 texels of 1e-41,
// which underflow float's normal range; texels now stop at 1e-30 (the edge-on size).
TEST(FuzzFindings, TinyMeshesBakeToValidAssets) {
  for (double scale : {1e-40, 1e-33, 1e-25}) {
    EXPECT_EQ(open_baked(triangle_mesh(scale, 0.0)), IMP_OK) << scale;
  }
}

}  // namespace
}  // namespace pcso
