// Baking real files end to end: loaders + baker + writer, read back with libimpostor, and the
// `pcso bake` command's behaviour on bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>

#include "atomic_file.h"
#include "bake.h"
#include "impostor/impostor.h"
#include "mesh_loader.h"
#include "run_tool.h"
#include "testdata.h"

namespace pcso {
namespace {
namespace fs = std::filesystem;

struct AssetCloser {
  void operator()(imp_asset* a) const { imp_asset_close(a); }
};
using AssetPtr = std::unique_ptr<imp_asset, AssetCloser>;

AssetPtr open_bytes(const std::vector<uint8_t>& bytes) {
  imp_asset* asset = nullptr;
  char err[256] = "";
  imp_open_options opts = imp_open_options_default();
  opts.flags = IMP_OPEN_VERIFY_PAYLOADS;
  const imp_result r =
      imp_asset_open_memory(bytes.data(), bytes.size(), &opts, &asset, err, sizeof err);
  EXPECT_EQ(r, IMP_OK) << err;
  return AssetPtr(asset);
}

std::vector<float> level_texels(const imp_asset* a, uint32_t plane, uint32_t level,
                                imp_level_info* info) {
  EXPECT_EQ(imp_asset_get_level(a, plane, level, info), IMP_OK);
  std::vector<float> texels(size_t(info->width) * info->height);
  for (uint32_t y = 0; y < info->height; ++y) {
    EXPECT_EQ(imp_level_decode_row(a, plane, level, y, texels.data() + size_t(y) * info->width),
              IMP_OK);
  }
  return texels;
}

BakeSettings small_settings() {
  BakeSettings s;
  s.resolution = 64;
  return s;
}

std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

TEST(BakeFiles, FuzeInThreeEncodingsBakesToTheSameImpostor) {
  PCSO_REQUIRE_TESTDATA();
  std::vector<std::vector<uint8_t>> bakes;
  for (const char* name : {"meshes/fuze.obj", "meshes/fuze_ascii.ply", "meshes/fuze_binary.ply"}) {
    const LoadedMesh mesh = load_mesh(test::testdata(name).string());
    bakes.push_back(bake_impostor(mesh, small_settings()));
  }
  const AssetPtr ref = open_bytes(bakes[0]);
  imp_asset_info ref_info;
  ASSERT_EQ(imp_asset_get_info(ref.get(), &ref_info), IMP_OK);
  for (size_t k = 1; k < bakes.size(); ++k) {
    const AssetPtr other = open_bytes(bakes[k]);
    imp_asset_info info;
    ASSERT_EQ(imp_asset_get_info(other.get(), &info), IMP_OK);
    EXPECT_EQ(info.triangle_count, ref_info.triangle_count);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(info.bbox_min[c], ref_info.bbox_min[c], 1e-5);
      EXPECT_NEAR(info.bbox_max[c], ref_info.bbox_max[c], 1e-5);
    }
    for (uint32_t p = 0; p < info.plane_count; ++p) {
      for (uint32_t l = 0; l < info.level_count; ++l) {
        imp_level_info a, b;
        const std::vector<float> ta = level_texels(ref.get(), p, l, &a);
        const std::vector<float> tb = level_texels(other.get(), p, l, &b);
        ASSERT_EQ(a.width, b.width);
        ASSERT_EQ(a.height, b.height);
        EXPECT_NEAR(a.texel_size, b.texel_size, 1e-6 * a.texel_size);
        double diff = 0;
        for (size_t i = 0; i < ta.size(); ++i)
          diff = std::max(diff, double(std::abs(ta[i] - tb[i])));
        // Float rounding of the inputs can move an edge across a sub-row sample: one texel
        // changes by at most 1/supersample, plus the unorm8 step.
        EXPECT_LE(diff, 1.0 / 16 + 1.0 / 255) << "plane " << p << " level " << l;
      }
    }
  }
}

TEST(BakeFiles, GltfNodeTransformsGiveTheTransformedBoundingBox) {
  // A unit cube (0..1) placed by a TRS parent (translate (10, 0, 0), scale 2) and a matrix child
  // (translate (0, 5, 0)): world bbox [10, 20] x [10, 12] x [0, 2]... computed below.
  const fs::path dir = test::scratch_dir("gltf-bbox");
  const float v[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                         {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const uint16_t idx[36] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                            2, 3, 7, 2, 7, 6, 1, 2, 6, 1, 6, 5, 0, 4, 7, 0, 7, 3};
  std::vector<uint8_t> buf(sizeof v + sizeof idx);
  std::memcpy(buf.data(), v, sizeof v);
  std::memcpy(buf.data() + sizeof v, idx, sizeof idx);
  std::string b64;
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (size_t i = 0; i < buf.size(); i += 3) {
    uint32_t n = uint32_t(buf[i]) << 16;
    if (i + 1 < buf.size()) n |= uint32_t(buf[i + 1]) << 8;
    if (i + 2 < buf.size()) n |= buf[i + 2];
    b64 += tbl[(n >> 18) & 63];
    b64 += tbl[(n >> 12) & 63];
    b64 += i + 1 < buf.size() ? tbl[(n >> 6) & 63] : '=';
    b64 += i + 2 < buf.size() ? tbl[n & 63] : '=';
  }
  const std::string json = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"translation":[10,0,0],"scale":[2,2,2],"rotation":[0,0,0.7071068,0.7071068],"children":[1]},
             {"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,5,0,1],"mesh":0}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
    "buffers":[{"byteLength":)" +
                           std::to_string(buf.size()) +
                           R"(,"uri":"data:application/octet-stream;base64,)" + b64 + R"("}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":96},{"buffer":0,"byteOffset":96,"byteLength":72}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":8,"type":"VEC3","min":[0,0,0],"max":[1,1,1]},
                 {"bufferView":1,"componentType":5123,"count":36,"type":"SCALAR"}]})";
  const fs::path path = dir / "placed.gltf";
  std::ofstream(path) << json;
  const fs::path out = dir / "placed.pcso";
  bake_file(path.string(), out.string(), small_settings());
  const std::vector<uint8_t> bytes = read_file(out.string());
  const AssetPtr asset = open_bytes(bytes);
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);
  // Child: y += 5 -> [0,1] x [5,6] x [0,1]. Parent: scale 2 -> [0,2] x [10,12] x [0,2]; rotate
  // 90 degrees about z: (x, y) -> (-y, x) -> [-12,-10] x [0,2]; translate x + 10 -> [-2, 0].
  const float lo[3] = {-2, 0, 0}, hi[3] = {0, 2, 2};
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(info.bbox_min[c], lo[c], 1e-5) << c;
    EXPECT_NEAR(info.bbox_max[c], hi[c], 1e-5) << c;
  }
  EXPECT_EQ(info.triangle_count, 12u);
}

TEST(BakeFiles, BakesWithOneAndTwoThreadsAreByteIdenticalOnARealMesh) {
  PCSO_REQUIRE_TESTDATA();
  const LoadedMesh mesh = load_mesh(test::testdata("meshes/spot.obj").string());
  BakeSettings s = small_settings();
  s.threads = 1;
  const std::vector<uint8_t> one = bake_impostor(mesh, s);
  s.threads = 2;
  EXPECT_EQ(one, bake_impostor(mesh, s));
}

// Runs `pcso ARGS`: the exit status; stdout and stderr in the files given.
int run_pcso(const std::vector<std::string>& args, const fs::path& out_file,
             const fs::path& err_file) {
  return test::run_pcso(args, {out_file, err_file, {}}).code;
}

// Runs `pcso bake` and returns its exit status; stderr goes to `err_file`.
int run_pcso_bake(const fs::path& mesh, const fs::path& out_dir, const fs::path& err_file) {
  return run_pcso({"bake", mesh.string(), "-o", out_dir.string() + "/"}, {}, err_file);
}

using test::file_text;

TEST(BakeFiles, EveryMalformedFileIsRejectedByNameOrBakedCorrectly) {
  PCSO_REQUIRE_TESTDATA();
  const fs::path dir = test::scratch_dir("malformed");
  int rejected = 0, baked = 0;
  for (const auto& entry : fs::directory_iterator(test::testdata("malformed"))) {
    const fs::path mesh = entry.path();
    const std::string ext = mesh.extension().string();
    if (ext == ".bin") continue;  // external glTF buffers, not meshes
    const std::string name = mesh.filename().string();
    const fs::path out_dir = dir / mesh.stem();
    fs::create_directories(out_dir);
    const int status = run_pcso_bake(mesh, out_dir, dir / "stderr.txt");
    const std::string err = file_text(dir / "stderr.txt");
    if (status != 0) {
      ++rejected;
      EXPECT_EQ(status, 1) << name << ": " << err;
      EXPECT_NE(err.find(name), std::string::npos) << "message does not name the file: " << err;
      EXPECT_TRUE(files_in(out_dir).empty()) << name << " left output behind";
    } else {
      ++baked;
      const std::vector<std::string> files = files_in(out_dir);
      ASSERT_EQ(files.size(), 1u) << name;
      const std::vector<uint8_t> bytes = read_file((out_dir / files[0]).string());
      const AssetPtr asset = open_bytes(bytes);
      ASSERT_TRUE(asset) << name;
      imp_asset_info info;
      ASSERT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);
      EXPECT_GT(info.triangle_count, 0u) << name;
      for (int c = 0; c < 3; ++c) {
        EXPECT_TRUE(std::isfinite(info.bbox_min[c]) && std::isfinite(info.bbox_max[c])) << name;
      }
    }
  }
  EXPECT_GT(rejected, 10);
  std::printf("malformed corpus: %d rejected, %d baked\n", rejected, baked);
}

TEST(BakeFiles, BakeCommandFailsCleanlyOnAMissingOrUnknownFile) {
  const fs::path dir = test::scratch_dir("bad-input");
  std::ofstream(dir / "mesh.xyz") << "not a mesh\n";
  EXPECT_NE(run_pcso_bake(dir / "mesh.xyz", dir / "out", dir / "err.txt"), 0);
  EXPECT_NE(file_text(dir / "err.txt").find("mesh.xyz"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "out" / "mesh.pcso"));
  EXPECT_NE(run_pcso_bake(dir / "missing.obj", dir / "out", dir / "err.txt"), 0);
  EXPECT_NE(file_text(dir / "err.txt").find("missing.obj"), std::string::npos);
}

// The number after "key": in a JSON line (NaN when absent).
double json_number(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

// The depth channel on the command line: `pcso bake --depth` writes it (2.2), --no-depth leaves
// it out (2.1); inspect shows its bytes, verify checks its payloads.
TEST(BakeFiles, BakeWritesDepthWhenAskedInspectShowsItAndVerifyChecksIt) {
  const fs::path dir = test::scratch_dir("depth-cli");
  std::ofstream(dir / "box.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
                                    "v 1 1 1\nv 0 1 1\nf 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\n"
                                    "f 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";
  const std::string mesh = (dir / "box.obj").string();
  const std::string with = (dir / "with.pcso").string(), without = (dir / "without.pcso").string();
  std::string out;
  ASSERT_EQ(
      test::run_pcso_output(
          {"bake", mesh, "-o", with, "--planes", "16", "--resolution", "16", "--depth"}, &out),
      0)
      << out;
  ASSERT_EQ(test::run_pcso_output(
                {"bake", mesh, "-o", without, "--planes", "16", "--resolution", "16", "--no-depth"},
                &out),
            0)
      << out;
  EXPECT_GT(fs::file_size(with), fs::file_size(without));
  EXPECT_EQ(test::run_pcso_output({"inspect", with}, &out), 0) << out;
  EXPECT_NE(out.find("format 2.2"), std::string::npos) << out;
  EXPECT_NE(out.find("of them the depth channel"), std::string::npos) << out;
  EXPECT_EQ(test::run_pcso_output({"inspect", with, "--json"}, &out), 0) << out;
  EXPECT_NE(out.find("\"depth_payload_bytes\":"), std::string::npos) << out;
  EXPECT_EQ(out.find("\"depth_payload_bytes\":0,"), std::string::npos) << out;
  EXPECT_EQ(test::run_pcso_output({"inspect", without}, &out), 0) << out;
  EXPECT_NE(out.find("format 2.1"), std::string::npos) << out;
  EXPECT_EQ(out.find("depth channel"), std::string::npos) << out;
  EXPECT_EQ(test::run_pcso_output({"verify", with, without}, &out), 0) << out;
  // A flipped byte in the last depth payload's blocks: verify names the depth payload.
  std::vector<uint8_t> bytes = read_file(with);
  pcso_file_header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  ASSERT_EQ(h.flags, PCSO_FLAG_DEPTH);
  pcso_depth_record d;
  std::memcpy(&d, bytes.data() + h.depth_records_offset + (h.level_record_count - 1) * 24,
              sizeof d);
  ASSERT_GT(d.payload_size, 0u);
  bytes[size_t(d.payload_offset + d.payload_size - 1)] ^= 0x10;  // in a stored block
  write_file_atomic(with, bytes);
  EXPECT_EQ(test::run_pcso_output({"verify", with}, &out), 1) << out;
  EXPECT_NE(out.find("depth payload"), std::string::npos) << out;
}

TEST(BakeFiles, UsageErrorsExitWithTwo) {
  const fs::path dir = test::scratch_dir("usage");
  std::ofstream(dir / "tri.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  const fs::path out = dir / "out.txt", err = dir / "err.txt";
  const std::string tri = (dir / "tri.obj").string();
  EXPECT_EQ(run_pcso({"--version"}, out, err), 0);
  EXPECT_EQ(run_pcso({"bake", "--help"}, out, err), 0);
  EXPECT_EQ(run_pcso({}, out, err), 2);
  EXPECT_EQ(run_pcso({"bake"}, out, err), 2);
  EXPECT_EQ(run_pcso({"bake", tri, "--planes", "0"}, out, err), 2);
  EXPECT_NE(file_text(err).find("--planes"), std::string::npos) << file_text(err);
  EXPECT_EQ(run_pcso({"bake", tri, "--no-such-option"}, out, err), 2);
  EXPECT_EQ(run_pcso({"bake", tri, "--target-error", "0.1", "--planes", "16"}, out, err), 2)
      << "the search chooses the plane count itself";
  EXPECT_EQ(run_pcso({"bake", tri, "--max-cone-angle", "5"}, out, err), 2);
  for (const char* bad : {"0", "1.5", "mc", "mc32", "abc"}) {
    EXPECT_EQ(run_pcso({"bake", tri, "--target-error", bad}, out, err), 2) << bad;
    EXPECT_NE(file_text(err).find("mcN with N one of 1, 4, 16, 64"), std::string::npos)
        << file_text(err);
  }
  EXPECT_TRUE(files_in(dir).size() == 3u) << "nothing baked by a refused command";
}

// A two-box shape as OBJ text (24 triangles).
std::string boxes_obj() {
  std::string obj;
  int base = 1;
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) {
    for (int i = 0; i < 8; ++i) {
      obj += "v " + std::to_string(i & 1 ? x1 : x0) + " " + std::to_string(i & 2 ? y1 : y0) + " " +
             std::to_string(i & 4 ? z1 : z0) + "\n";
    }
    const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      obj += "f " + std::to_string(base + f[0]) + " " + std::to_string(base + f[1]) + " " +
             std::to_string(base + f[2]) + " " + std::to_string(base + f[3]) + "\n";
    }
    base += 8;
  };
  box(-1, -0.5, -0.25, 1, 0.5, 0.25);
  box(0.5, 0.5, -0.25, 1, 1, 0.25);
  return obj;
}

TEST(BakeFiles, TargetErrorWritesTheSmallestBakeThatMeetsIt) {
  // A loose target on a simple shape: the search must stop at a bake far smaller than the
  // default one, whose measured far-field RMSE it reports and which is what was written.
  const fs::path dir = test::scratch_dir("target-error");
  std::ofstream(dir / "boxes.obj") << boxes_obj();
  const fs::path out = dir / "out.txt", err = dir / "err.txt", pcso = dir / "boxes.pcso";
  ASSERT_EQ(run_pcso({"bake", (dir / "boxes.obj").string(), "--target-error", "0.15", "--json",
                      "-o", pcso.string()},
                     out, err),
            0)
      << file_text(err);
  const std::string json = file_text(out);
  const double rmse = json_number(json, "rmse"), bytes = json_number(json, "bytes");
  EXPECT_LE(rmse, 0.15) << json;
  EXPECT_GT(json_number(json, "queries"), 100) << json;
  EXPECT_LT(bytes, json_number(json, "default_bytes")) << json;
  const std::vector<uint8_t> file = read_file(pcso.string());
  EXPECT_EQ(double(file.size()), bytes);
  const AssetPtr asset = open_bytes(file);
  ASSERT_TRUE(asset);
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);
  EXPECT_EQ(double(info.plane_count), json_number(json, "planes")) << json;
  EXPECT_EQ(double(info.setting_resolution), json_number(json, "resolution")) << json;
}

TEST(BakeFiles, TargetErrorOfMonteCarloIsMeasuredOnTheSameShafts) {
  // mc4: as good as 4-ray Monte Carlo on the search's far-field shafts, measured there.
  const fs::path dir = test::scratch_dir("target-mc");
  std::ofstream(dir / "boxes.obj") << boxes_obj();
  const fs::path out = dir / "out.txt", err = dir / "err.txt", pcso = dir / "boxes.pcso";
  ASSERT_EQ(run_pcso({"bake", (dir / "boxes.obj").string(), "--target-error", "mc4", "--json", "-o",
                      pcso.string()},
                     out, err),
            0)
      << file_text(err);
  const std::string json = file_text(out);
  EXPECT_NE(json.find("\"target\":\"mc4\""), std::string::npos) << json;
  const double target = json_number(json, "target_rmse");
  EXPECT_GT(target, 0.05) << json;  // 4 rays are far from exact on the boxes' edges
  EXPECT_LT(target, 0.5) << json;
  EXPECT_LE(json_number(json, "rmse"), target) << json;
  EXPECT_EQ(double(read_file(pcso.string()).size()), json_number(json, "bytes"));
}

TEST(BakeFiles, EvalRegimesRestrictTheQuerySetsAndMustIncludeTheFarField) {
  const fs::path dir = test::scratch_dir("eval-regimes");
  std::ofstream(dir / "boxes.obj") << boxes_obj();
  const std::string mesh = (dir / "boxes.obj").string();
  const fs::path out = dir / "out.txt", err = dir / "err.txt", run = dir / "run";
  EXPECT_EQ(run_pcso({"eval", mesh, "--regimes", "far,nearby", "-o", run.string()}, out, err), 2);
  EXPECT_NE(file_text(err).find("'nearby' is not a regime"), std::string::npos) << file_text(err);
  EXPECT_EQ(run_pcso({"eval", mesh, "--regimes", "near", "-o", run.string()}, out, err), 2);
  EXPECT_NE(file_text(err).find("must include far"), std::string::npos) << file_text(err);
  EXPECT_FALSE(fs::exists(run)) << "nothing written by a refused command";
  ASSERT_EQ(run_pcso({"eval", mesh, "--regimes", "far,grazing", "--queries", "4",
                      "--reference-rays", "64", "-q", "-o", run.string()},
                     out, err),
            0)
      << file_text(err);
  const std::string csv = file_text(run / "queries.csv");
  size_t lines = 0, far = 0, grazing = 0;
  for (size_t at = csv.find('\n'); at != std::string::npos && at + 1 < csv.size();
       at = csv.find('\n', at + 1)) {
    ++lines;
    const std::string regime = csv.substr(csv.find(',', at) + 1, 8);
    far += regime.rfind("far,", 0) == 0;
    grazing += regime.rfind("grazing,", 0) == 0;
  }
  EXPECT_EQ(far, 12u) << "4 queries of each kind: p2p, p2c, c2c";
  EXPECT_EQ(grazing, 12u);
  EXPECT_EQ(lines, far + grazing) << csv.substr(0, 400);
}

TEST(BakeFiles, UnreachableTargetErrorWritesNothing) {
  const fs::path dir = test::scratch_dir("target-unreachable");
  std::ofstream(dir / "boxes.obj") << boxes_obj();
  const fs::path out = dir / "out.txt", err = dir / "err.txt", pcso = dir / "boxes.pcso";
  EXPECT_EQ(run_pcso({"bake", (dir / "boxes.obj").string(), "--target-error", "0.000001", "-o",
                      pcso.string()},
                     out, err),
            1);
  const std::string e = file_text(err);
  EXPECT_NE(e.find("boxes.obj: no bake of up to"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(pcso));
}

}  // namespace
}  // namespace pcso
