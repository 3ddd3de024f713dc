// `pcso batch` (tools/batch): discovery and manifests, output mapping and collisions,
// sharding, incremental rebuilds, crash safety and failure reporting. The library is tested
// in process; what depends on the real process (exit status, kill -9, concurrent shards) runs
// the `pcso` binary.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "asset_list.h"
#include "atomic_file.h"
#include "batch.h"
#include "batch_report.h"
#include "impostor/impostor.h"
#include "incremental.h"
#include "mesh_loader.h"
#include "pcso_format.h"
#include "run_tool.h"
#include "shard.h"
#include "testdata.h"

namespace pcso::batch {
namespace {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Test meshes: tiny closed boxes, each variant a different shape (so a different hash).

struct Box {
  float v[8][3];
};

Box box(int variant) {
  const float sx = 1.0f + 0.125f * float(variant), sy = 1.0f + 0.0625f * float(variant % 5);
  Box b{};
  for (int i = 0; i < 8; ++i) {
    b.v[i][0] = (i & 1) ? sx : 0.0f;
    b.v[i][1] = (i & 2) ? sy : 0.0f;
    b.v[i][2] = (i & 4) ? 0.5f : 0.0f;
  }
  return b;
}

// The six faces as outward quads over the vertex numbering of box() (bit 0 = x, 1 = y, 2 = z).
constexpr int kQuads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                              {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

void write_box_obj(const fs::path& path, int variant) {
  const Box b = box(variant);
  std::string s = "# box " + std::to_string(variant) + "\n";
  for (const auto& p : b.v) {
    s += "v " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) +
         "\n";
  }
  for (const auto& q : kQuads) {
    s += "f " + std::to_string(q[0] + 1) + " " + std::to_string(q[1] + 1) + " " +
         std::to_string(q[2] + 1) + " " + std::to_string(q[3] + 1) + "\n";
  }
  write_text(path, s);
}

void write_box_off(const fs::path& path, int variant) {
  const Box b = box(variant);
  std::string s = "OFF\n8 6 0\n";
  for (const auto& p : b.v) {
    s += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
  }
  for (const auto& q : kQuads) {
    s += "4 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " + std::to_string(q[2]) +
         " " + std::to_string(q[3]) + "\n";
  }
  write_text(path, s);
}

void write_box_ply(const fs::path& path, int variant) {
  const Box b = box(variant);
  std::string s =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& p : b.v) {
    s += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
  }
  for (const auto& q : kQuads) {
    s += "4 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " + std::to_string(q[2]) +
         " " + std::to_string(q[3]) + "\n";
  }
  write_text(path, s);
}

void write_box_stl(const fs::path& path, int variant) {
  const Box b = box(variant);
  std::string s = "solid box\n";
  auto vertex = [&](int i) {
    return "      vertex " + std::to_string(b.v[i][0]) + " " + std::to_string(b.v[i][1]) + " " +
           std::to_string(b.v[i][2]) + "\n";
  };
  for (const auto& q : kQuads) {
    const int tris[2][3] = {{q[0], q[1], q[2]}, {q[0], q[2], q[3]}};
    for (const auto& t : tris) {
      s += "  facet normal 0 0 0\n    outer loop\n" + vertex(t[0]) + vertex(t[1]) + vertex(t[2]) +
           "    endloop\n  endfacet\n";
    }
  }
  s += "endsolid box\n";
  write_text(path, s);
}

// A box whose last face names a vertex the file does not have.
void write_malformed_obj(const fs::path& path) {
  write_text(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99\n");
}

BakeSettings tiny_settings() {
  BakeSettings s;
  s.resolution = 32;
  s.planes = 8;
  return s;
}

// ---------------------------------------------------------------------------------------------
// Helpers.

using test::file_text;

std::map<std::string, AssetResult> by_relative(const BatchResult& r) {
  std::map<std::string, AssetResult> m;
  for (const AssetResult& a : r.assets) m[a.relative] = a;
  return m;
}

std::vector<BatchAsset> library(const fs::path& in, const fs::path& out,
                                const BakeSettings& settings = tiny_settings()) {
  std::vector<BatchAsset> assets = scan_input(in.string(), settings);
  assign_outputs(assets, out.string());
  return assets;
}

BatchOptions two_jobs() {
  BatchOptions o;
  o.jobs = 2;
  o.threads = 2;
  return o;
}

// Every output opens with every payload checksum verified, and no temporary is left.
void expect_complete_library(const fs::path& out, const std::vector<std::string>& outputs) {
  for (const std::string& path : outputs) {
    imp_open_options options = imp_open_options_default();
    options.flags = IMP_OPEN_VERIFY_PAYLOADS;
    imp_asset* asset = nullptr;
    char err[512] = "";
    EXPECT_EQ(imp_asset_open_file(path.c_str(), &options, &asset, err, sizeof err), IMP_OK)
        << path << ": " << err;
    imp_asset_close(asset);
  }
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos)
        << "temporary left behind: " << e.path();
  }
}

// Starts the real `pcso` with `args`, stdout and stderr to `log`, in an environment without
// any shard variables of the machine running the tests, plus `env`.
pid_t spawn_pcso(const std::vector<std::string>& args, const fs::path& log,
                 const std::vector<std::string>& env = {}) {
  const std::vector<std::string> environment =
      test::environment_without({"SLURM_", "JOB_COMPLETION_INDEX=", "PCSO_SHARD_"}, env);
  return test::spawn_pcso(args, {log, {}, {}}, &environment);
}

// The exit status, or 128 + the signal that ended it.
int wait_exit(pid_t pid) {
  return test::wait_tool(pid).code;
}

int run_pcso(const std::vector<std::string>& args, const fs::path& log,
             const std::vector<std::string>& env = {}) {
  return wait_exit(spawn_pcso(args, log, env));
}

nlohmann::json read_json(const fs::path& p) {
  return nlohmann::json::parse(file_text(p));
}

// ---------------------------------------------------------------------------------------------
// Discovery, manifests, outputs.

TEST(BatchDiscovery, FindsMeshesRecursivelyWhateverTheCaseAndSkipsOtherFiles) {
  const fs::path in = test::scratch_dir("batch-scan");
  write_box_obj(in / "b.obj", 0);
  write_box_obj(in / "sub" / "deeper" / "A.OBJ", 1);
  write_box_ply(in / "sub" / "c.Ply", 2);
  write_text(in / "sub" / "scene.gltf", "{}");
  write_text(in / "sub" / "scene.bin", "buffers are not assets");
  write_text(in / "notes.txt", "not a mesh");
  write_text(in / "old.pcso", "not a mesh either");
  const std::vector<BatchAsset> assets = scan_input(in.string() + "/", tiny_settings());
  std::vector<std::string> rel;
  for (const BatchAsset& a : assets) rel.push_back(a.relative);
  EXPECT_EQ(rel,
            (std::vector<std::string>{"b.obj", "sub/c.Ply", "sub/deeper/A.OBJ", "sub/scene.gltf"}));
  EXPECT_THROW(scan_input((in / "missing").string(), tiny_settings()), BatchInputError);
  EXPECT_THROW(scan_input((in / "notes.txt").string(), tiny_settings()), BatchInputError);
  const std::vector<BatchAsset> one = scan_input((in / "sub" / "c.Ply").string(), tiny_settings());
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].relative, "c.Ply");
}

TEST(BatchDiscovery, OutputsMirrorTheTreeAndCollisionsNameBothInputs) {
  const fs::path in = test::scratch_dir("batch-collide");
  write_box_obj(in / "trees" / "oak.obj", 0);
  write_box_ply(in / "trees" / "oak.ply", 1);  // same stem, same directory: one output
  write_box_obj(in / "rocks" / "rock.obj", 2);
  std::vector<BatchAsset> assets = library(in, "/lib");
  ASSERT_EQ(assets.size(), 3u);
  std::map<std::string, BatchAsset> m;
  for (const BatchAsset& a : assets) m[a.relative] = a;
  EXPECT_EQ(m["rocks/rock.obj"].output, "/lib/rocks/rock.pcso");
  EXPECT_TRUE(m["rocks/rock.obj"].error.empty());
  for (const char* name : {"trees/oak.obj", "trees/oak.ply"}) {
    const std::string other = std::string(name) == "trees/oak.obj" ? "oak.ply" : "oak.obj";
    EXPECT_NE(m[name].error.find("/lib/trees/oak.pcso"), std::string::npos) << m[name].error;
    EXPECT_NE(m[name].error.find(other), std::string::npos) << m[name].error;
  }
  // Both are reported as failed, the third is baked.
  const BatchResult r = run_batch(library(in, in / "out"), two_jobs());
  EXPECT_EQ(r.failed, 2u);
  EXPECT_EQ(r.baked, 1u);
}

TEST(BatchManifest, TextLinesWithSettingsCommentsAndQuotedPaths) {
  const fs::path dir = test::scratch_dir("batch-manifest-text");
  write_text(dir / "library.txt",
             "# the hero assets\n"
             "\n"
             "trees/oak.obj planes=32 resolution=64   # the big one\n"
             "\"with space/rock #1.ply\" encoding=half sigma_scale=0.25\n"
             "  plain.stl\r\n"
             "../elsewhere/x.obj output=special/x.pcso levels=3 supersample=4\n");
  BakeSettings defaults = tiny_settings();
  std::vector<BatchAsset> a = read_manifest((dir / "library.txt").string(), defaults);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_EQ(a[0].mesh, (dir / "trees/oak.obj").string());
  EXPECT_EQ(a[0].relative, "trees/oak.obj");
  EXPECT_EQ(a[0].settings.planes, 32u);
  EXPECT_EQ(a[0].settings.resolution, 64u);
  EXPECT_EQ(a[1].relative, "with space/rock #1.ply");
  EXPECT_EQ(a[1].settings.encoding, uint32_t(PCSO_ENCODING_HALF));
  EXPECT_EQ(a[1].settings.sigma_scale, 0.25f);
  EXPECT_EQ(a[1].settings.planes, defaults.planes);
  EXPECT_EQ(a[2].relative, "plain.stl");
  EXPECT_EQ(a[3].settings.levels, 3u);
  EXPECT_EQ(a[3].settings.supersample, 4u);
  assign_outputs(a, "/lib");
  EXPECT_EQ(a[0].output, "/lib/trees/oak.pcso");
  EXPECT_EQ(a[1].output, "/lib/with space/rock #1.pcso");
  EXPECT_EQ(a[3].output, "/lib/special/x.pcso");  // outside the manifest's directory
  EXPECT_TRUE(a[3].error.empty());
}

TEST(BatchManifest, JsonWithDefaultsAndPerAssetSettings) {
  const fs::path dir = test::scratch_dir("batch-manifest-json");
  write_text(dir / "m.json", R"({
    "defaults": {"planes": 12, "encoding": "unorm16"},
    "assets": [
      {"mesh": "a/one.obj", "planes": 32, "resolution": 48},
      "two.ply",
      {"mesh": "../outside.obj"}
    ]})");
  std::vector<BatchAsset> a = read_manifest((dir / "m.json").string(), tiny_settings());
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[0].relative, "a/one.obj");
  EXPECT_EQ(a[0].settings.planes, 32u);
  EXPECT_EQ(a[0].settings.resolution, 48u);
  EXPECT_EQ(a[0].settings.encoding, uint32_t(PCSO_ENCODING_UNORM16));
  EXPECT_EQ(a[1].settings.planes, 12u);
  EXPECT_EQ(a[1].settings.resolution, 32u);
  assign_outputs(a, "out");
  EXPECT_EQ(a[1].output, "out/two.pcso");
  EXPECT_NE(a[2].error.find("outside"), std::string::npos) << a[2].error;
}

TEST(BatchManifest, SyntaxErrorsNameTheFileAndLine) {
  const fs::path dir = test::scratch_dir("batch-manifest-bad");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"ok.obj\nbad.obj planes=many\n", "bad.txt:2"},
      {"bad.obj colour=red\n", "unknown key 'colour'"},
      {"bad.obj planes\n", "expected key=value"},
      {"\"unterminated.obj planes=3\n", "unterminated quote"},
      {"bad.obj encoding=bc7\n", "unknown encoding 'bc7'"},
      {"bad.obj planes=-3\n", "non-negative integer"},
      {"{\"assets\": [{\"planes\": 3}]}", "assets[0]"},
      {"{\"assets\": [{\"mesh\": \"a.obj\", \"planes\": true}]}", "planes"},
      {"{\"assets\": 3", "bad.txt"},
  };
  for (const auto& [text, expected] : cases) {
    write_text(dir / "bad.txt", text);
    try {
      read_manifest((dir / "bad.txt").string(), tiny_settings());
      ADD_FAILURE() << "accepted: " << text;
    } catch (const BatchInputError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
          << "'" << e.what() << "' does not say '" << expected << "'";
    }
  }
  EXPECT_THROW(read_manifest((dir / "missing.txt").string(), tiny_settings()), BatchInputError);
}

// ---------------------------------------------------------------------------------------------
// Sharding.

TEST(BatchShard, ParsesTheOptionAndReadsSlurmKubernetesAndGenericVariables) {
  auto env_of = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      const auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  const auto none = env_of({});
  Shard s = resolve_shard("", 0, none);
  EXPECT_EQ(s.index, 0u);
  EXPECT_EQ(s.count, 1u);
  s = resolve_shard("2/5", 0, none);
  EXPECT_EQ(s.index, 2u);
  EXPECT_EQ(s.count, 5u);
  for (const char* bad : {"5/5", "1", "a/3", "1/0", "-1/3", "1/3/4"}) {
    EXPECT_THROW(resolve_shard(bad, 0, none), BatchInputError) << bad;
  }
  // --shard wins over the environment.
  s = resolve_shard("1/2", 0,
                    env_of({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_COUNT", "8"}}));
  EXPECT_EQ(s.index, 1u);
  s = resolve_shard("", 0, env_of({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_COUNT", "8"}}));
  EXPECT_EQ(s.index, 3u);
  EXPECT_EQ(s.count, 8u);
  EXPECT_EQ(s.source, "SLURM_ARRAY_TASK_ID");
  // A rerun of some tasks of the array (sbatch --array=3,7) keeps the count it is given.
  s = resolve_shard("", 32,
                    env_of({{"SLURM_ARRAY_TASK_ID", "7"}, {"SLURM_ARRAY_TASK_COUNT", "2"}}));
  EXPECT_EQ(s.index, 7u);
  EXPECT_EQ(s.count, 32u);
  s = resolve_shard("", 0,
                    env_of({{"SLURM_ARRAY_TASK_ID", "7"},
                            {"SLURM_ARRAY_TASK_COUNT", "2"},
                            {"PCSO_SHARD_COUNT", "32"}}));
  EXPECT_EQ(s.count, 32u);
  EXPECT_THROW(
      resolve_shard("", 0, env_of({{"SLURM_ARRAY_TASK_ID", "8"}, {"SLURM_ARRAY_TASK_COUNT", "8"}})),
      BatchInputError);
  EXPECT_THROW(resolve_shard("", 0, env_of({{"SLURM_ARRAY_TASK_ID", "8"}})), BatchInputError);
  s = resolve_shard("", 0, env_of({{"JOB_COMPLETION_INDEX", "4"}, {"PCSO_SHARD_COUNT", "6"}}));
  EXPECT_EQ(s.index, 4u);
  EXPECT_EQ(s.count, 6u);
  s = resolve_shard("", 6, env_of({{"JOB_COMPLETION_INDEX", "4"}}));
  EXPECT_EQ(s.count, 6u);
  EXPECT_THROW(resolve_shard("", 0, env_of({{"JOB_COMPLETION_INDEX", "4"}})), BatchInputError);
  EXPECT_THROW(resolve_shard("", 3, env_of({{"JOB_COMPLETION_INDEX", "4"}})), BatchInputError);
  EXPECT_THROW(
      resolve_shard("", 0, env_of({{"JOB_COMPLETION_INDEX", "x"}, {"PCSO_SHARD_COUNT", "6"}})),
      BatchInputError);
  s = resolve_shard("", 0, env_of({{"PCSO_SHARD_INDEX", "1"}, {"PCSO_SHARD_COUNT", "2"}}));
  EXPECT_EQ(s.index, 1u);
  EXPECT_THROW(resolve_shard("", 4, none), BatchInputError);
}

TEST(BatchShard, EveryAssetIsInExactlyOneShardAndStaysThere) {
  std::vector<std::string> keys;
  for (int i = 0; i < 500; ++i)
    keys.push_back("dir" + std::to_string(i % 7) + "/m" + std::to_string(i) + ".obj");
  for (uint32_t n : {1u, 2u, 3u, 8u}) {
    std::vector<size_t> per_shard(n, 0);
    for (const std::string& k : keys) {
      int owners = 0;
      for (uint32_t i = 0; i < n; ++i) {
        if (in_shard(k, {i, n, ""})) {
          ++owners;
          ++per_shard[i];
        }
      }
      EXPECT_EQ(owners, 1) << k << " in " << n << " shards";
    }
    for (size_t c : per_shard) EXPECT_GT(c, keys.size() / n / 2) << "unbalanced: " << n;
  }
  // The assignment is a function of the key alone (XXH64), not of the list.
  const std::string k = "trees/oak.obj";
  EXPECT_EQ(in_shard(k, {uint32_t(imp_checksum64(k.data(), k.size(), 0) % 4), 4, ""}), true);
}

// ---------------------------------------------------------------------------------------------
// Incremental baking.

TEST(BatchIncremental, SecondRunBakesNoneAndOneChangedMeshRebakesExactlyOne) {
  const fs::path dir = test::scratch_dir("batch-incremental");
  const fs::path in = dir / "in", out = dir / "out";
  write_box_obj(in / "a.obj", 0);
  write_box_off(in / "sub" / "b.off", 1);
  write_box_ply(in / "sub" / "c.ply", 2);
  write_box_stl(in / "d.stl", 3);
  BatchResult r = run_batch(library(in, out), two_jobs());
  EXPECT_EQ(r.baked, 4u);
  EXPECT_EQ(r.failed, 0u) << summary_table(r, {});
  for (const AssetResult& a : r.assets) EXPECT_EQ(a.reason, "new") << a.relative;
  EXPECT_TRUE(fs::exists(out / "sub" / "b.pcso"));

  r = run_batch(library(in, out), two_jobs());
  EXPECT_EQ(r.baked, 0u);
  EXPECT_EQ(r.up_to_date, 4u);
  EXPECT_GT(r.bytes_total, 0u);
  EXPECT_EQ(r.bytes_written, 0u);

  // Touching a file is not a change; its content is.
  fs::last_write_time(in / "a.obj", fs::file_time_type::clock::now());
  write_box_ply(in / "sub" / "c.ply", 7);
  r = run_batch(library(in, out), two_jobs());
  EXPECT_EQ(r.baked, 1u);
  EXPECT_EQ(r.up_to_date, 3u);
  const auto m = by_relative(r);
  EXPECT_EQ(m.at("sub/c.ply").status, AssetStatus::kBaked);
  EXPECT_EQ(m.at("sub/c.ply").reason, "mesh changed");

  // --force rebakes everything.
  BatchOptions force = two_jobs();
  force.force = true;
  r = run_batch(library(in, out), force);
  EXPECT_EQ(r.baked, 4u);
}

TEST(BatchIncremental, ChangedSettingsRebakeEveryAsset) {
  const fs::path dir = test::scratch_dir("batch-settings");
  const fs::path in = dir / "in", out = dir / "out";
  for (int i = 0; i < 3; ++i) write_box_obj(in / ("m" + std::to_string(i) + ".obj"), i);
  EXPECT_EQ(run_batch(library(in, out), two_jobs()).baked, 3u);
  std::vector<std::pair<std::string, BakeSettings>> changes;
  BakeSettings s = tiny_settings();
  s.planes = 9;
  changes.push_back({"planes 8 -> 9", s});
  s = tiny_settings();
  s.resolution = 40;  // also changes the resolved level count
  changes.push_back({"resolution 32 -> 40", s});
  s = tiny_settings();
  s.levels = 3;
  changes.push_back({"levels 7 -> 3", s});
  s = tiny_settings();
  s.encoding = PCSO_ENCODING_HALF;
  changes.push_back({"encoding bc4 -> half", s});
  s = tiny_settings();
  s.supersample = 4;
  changes.push_back({"supersample 16 -> 4", s});
  s = tiny_settings();
  s.sigma_scale = 0.75f;
  changes.push_back({"sigma_scale 0.5 -> 0.75", s});
  for (const auto& [what, settings] : changes) {
    // Bake with the old settings again first, so each change is compared with the defaults.
    run_batch(library(in, out), two_jobs());
    BatchResult r = run_batch(library(in, out, settings), two_jobs());
    EXPECT_EQ(r.baked, 3u) << what;
    for (const AssetResult& a : r.assets) {
      EXPECT_NE(a.reason.find(what), std::string::npos) << "'" << a.reason << "' for " << what;
    }
    EXPECT_EQ(run_batch(library(in, out, settings), two_jobs()).baked, 0u) << what;
  }
  // The level count is compared resolved: levels=0 and levels=7 are the same bake at 32.
  s = tiny_settings();
  s.levels = 0;
  run_batch(library(in, out, s), two_jobs());
  s.levels = default_level_count(s.resolution);
  EXPECT_EQ(run_batch(library(in, out, s), two_jobs()).baked, 0u);
}

// Rewrites the file's minor version (and its records checksum, so that it still opens).
void set_minor_version(const fs::path& path, uint16_t minor) {
  std::vector<uint8_t> bytes = read_file(path.string());
  pcso_file_header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  h.version_minor = minor;
  h.records_checksum = 0;
  std::memcpy(bytes.data(), &h, sizeof h);
  h.records_checksum = imp_checksum64(bytes.data(), size_t(h.records_size), 0);
  std::memcpy(bytes.data(), &h, sizeof h);
  write_file_atomic(path.string(), bytes);
}

int major_version_of(const fs::path& pcso) {
  imp_asset* asset = nullptr;
  EXPECT_EQ(imp_asset_open_file(pcso.c_str(), nullptr, &asset, nullptr, 0), IMP_OK);
  imp_asset_info info{};
  imp_asset_get_info(asset, &info);
  imp_asset_close(asset);
  return int(info.version_major);
}

TEST(BatchIncremental, OlderFormatOutputsAreKeptUntilUpgraded) {
  const fs::path dir = test::scratch_dir("batch-upgrade");
  const fs::path in = dir / "in", out = dir / "out";
  for (int i = 0; i < 2; ++i) write_box_obj(in / ("m" + std::to_string(i) + ".obj"), i);
  // The same settings in both formats (unorm8: 1.0 has no bc4, the 2.0 default).
  BakeSettings v1 = tiny_settings(), v2 = tiny_settings();
  v1.format_major = 1;
  v1.encoding = v2.encoding = PCSO_ENCODING_UNORM8;
  BatchOptions plain = two_jobs();
  plain.depth = eval::DepthMode::off;  // 2.1 (the depth choice has a test of its own)
  ASSERT_EQ(run_batch(library(in, out, v1), plain).baked, 2u);
  EXPECT_EQ(major_version_of(out / "m0.pcso"), 1);
  // 2.1 is asked for: a 1.0 output of the same settings and mesh is still up to date.
  EXPECT_EQ(run_batch(library(in, out, v2), plain).up_to_date, 2u);
  EXPECT_EQ(major_version_of(out / "m0.pcso"), 1);
  BatchOptions upgrade = plain;
  upgrade.upgrade = true;
  BatchResult r = run_batch(library(in, out, v2), upgrade);
  ASSERT_EQ(r.baked, 2u);
  EXPECT_EQ(r.assets[0].reason, "format version 1.0 -> 2.1");
  EXPECT_EQ(major_version_of(out / "m0.pcso"), 2);
  EXPECT_EQ(run_batch(library(in, out, v2), upgrade).up_to_date, 2u);
  // Asking for 1.0 again rebuilds the 2.1 outputs (a newer major is never kept).
  r = run_batch(library(in, out, v1), plain);
  ASSERT_EQ(r.baked, 2u);
  EXPECT_EQ(r.assets[0].reason, "format version 2.1 -> 1.0");
  EXPECT_EQ(major_version_of(out / "m1.pcso"), 1);
  fs::remove_all(dir);
}

// A library baked as 1.0 unorm8 (the 1.0 default), batched again with today's defaults (2.1,
// bc4): the version alone would keep the files, the encoding does not, and the reason says
// both; the results record each output's format and encoding.
TEST(BatchIncremental, A1_0Unorm8LibraryWithTodaysDefaultsSaysWhyItIsRebaked) {
  const fs::path dir = test::scratch_dir("batch-defaults");
  const fs::path in = dir / "in", out = dir / "out";
  for (int i = 0; i < 2; ++i) write_box_obj(in / ("m" + std::to_string(i) + ".obj"), i);
  BakeSettings v1 = tiny_settings();
  v1.format_major = 1;
  v1.encoding = default_encoding(1);
  BatchResult r = run_batch(library(in, out, v1), two_jobs());
  ASSERT_EQ(r.baked, 2u);
  EXPECT_EQ(r.assets[0].format, "1.0");
  EXPECT_EQ(r.assets[0].encoding, "unorm8");
  r = run_batch(library(in, out), two_jobs());  // tiny_settings(): format 2, bc4
  ASSERT_EQ(r.baked, 2u);
  EXPECT_EQ(r.assets[0].reason,
            "settings changed: encoding unorm8 -> bc4 (bc4 is the default of format 2; this 1.0 "
            "file is rebaked as 2.1 or 2.2, --encoding unorm8 would keep it)");
  // The depth was measured (tools/eval/depth_choice.h): the format says what was chosen.
  ASSERT_TRUE(r.assets[0].depth.measured);
  EXPECT_EQ(r.assets[0].format, r.assets[0].depth.depth ? "2.2" : "2.1");
  EXPECT_EQ(r.assets[0].encoding, "bc4");
  EXPECT_EQ(major_version_of(out / "m0.pcso"), 2);
  r = run_batch(library(in, out), two_jobs());
  EXPECT_EQ(r.up_to_date, 2u);
  EXPECT_EQ(r.assets[1].format, r.assets[0].format) << "the same box, moved";
  EXPECT_EQ(r.assets[1].encoding, "bc4");
  // An explicit non-default encoding is a plain settings change.
  BakeSettings half = tiny_settings();
  half.encoding = PCSO_ENCODING_HALF;
  r = run_batch(library(in, out, half), two_jobs());
  EXPECT_EQ(r.assets[0].reason, "settings changed: encoding bc4 -> half");
  fs::remove_all(dir);
}

TEST(BatchIncremental, AnotherFormatVersionOrADamagedOutputIsRebuilt) {
  const fs::path dir = test::scratch_dir("batch-version");
  const fs::path in = dir / "in", out = dir / "out";
  for (int i = 0; i < 3; ++i) write_box_obj(in / ("m" + std::to_string(i) + ".obj"), i);
  ASSERT_EQ(run_batch(library(in, out), two_jobs()).baked, 3u);
  set_minor_version(out / "m0.pcso", PCSO_VERSION_MINOR + 1);
  {
    imp_asset* asset = nullptr;
    ASSERT_EQ(imp_asset_open_file((out / "m0.pcso").c_str(), nullptr, &asset, nullptr, 0), IMP_OK)
        << "the patched file should still be a valid .pcso";
    imp_asset_close(asset);
  }
  fs::resize_file(out / "m1.pcso", fs::file_size(out / "m1.pcso") - 7);
  // A flipped payload byte passes the open (payloads are checked on request) but not
  // --verify-existing.
  {
    imp_asset* asset = nullptr;
    ASSERT_EQ(imp_asset_open_file((out / "m2.pcso").c_str(), nullptr, &asset, nullptr, 0), IMP_OK);
    imp_level_info level;
    ASSERT_EQ(imp_asset_get_level(asset, 0, 0, &level), IMP_OK);
    imp_asset_close(asset);
    std::vector<uint8_t> bytes = read_file((out / "m2.pcso").string());
    bytes[size_t(level.payload_offset + level.payload_size / 2)] ^= 0x5a;
    write_file_atomic((out / "m2.pcso").string(), bytes);
  }

  BatchResult r = run_batch(library(in, out), two_jobs());
  auto m = by_relative(r);
  EXPECT_EQ(m.at("m0.obj").status, AssetStatus::kBaked);
  EXPECT_NE(m.at("m0.obj").reason.find("format version " + std::to_string(PCSO_VERSION_MAJOR) +
                                       "." + std::to_string(PCSO_VERSION_MINOR + 1)),
            std::string::npos)
      << m.at("m0.obj").reason;
  EXPECT_EQ(m.at("m1.obj").status, AssetStatus::kBaked);
  EXPECT_NE(m.at("m1.obj").reason.find("does not open"), std::string::npos)
      << m.at("m1.obj").reason;
  EXPECT_EQ(m.at("m2.obj").status, AssetStatus::kUpToDate);
  BatchOptions verify = two_jobs();
  verify.verify_existing = true;
  r = run_batch(library(in, out), verify);
  m = by_relative(r);
  EXPECT_EQ(m.at("m2.obj").status, AssetStatus::kBaked);
  EXPECT_EQ(r.baked, 1u);
  expect_complete_library(
      out, {(out / "m0.pcso").string(), (out / "m1.pcso").string(), (out / "m2.pcso").string()});
}

TEST(BatchIncremental, TheHashWithoutParsingIsTheLoadersHash) {
  constexpr uint64_t kNoLimit = ~uint64_t(0);
  const fs::path dir = test::scratch_dir("batch-hash");
  write_box_obj(dir / "a.obj", 1);
  write_box_off(dir / "a.off", 2);
  write_box_ply(dir / "a.PLY", 3);
  write_box_stl(dir / "a.stl", 4);
  for (const char* name : {"a.obj", "a.off", "a.PLY", "a.stl"}) {
    const std::string path = (dir / name).string();
    const std::optional<uint64_t> h = single_file_source_hash(path, kNoLimit);
    ASSERT_TRUE(h.has_value()) << name;
    EXPECT_EQ(*h, load_mesh(path).source_hash) << name;
  }
  // A file over the loader's size limit is not read here either.
  EXPECT_FALSE(single_file_source_hash((dir / "a.obj").string(), 10).has_value());
  // glTF may read further files: only the loader knows its hash.
  EXPECT_FALSE(single_file_source_hash((dir / "x.gltf").string(), kNoLimit).has_value());
  EXPECT_FALSE(single_file_source_hash((dir / "x.glb").string(), kNoLimit).has_value());
  EXPECT_FALSE(single_file_source_hash((dir / "missing.obj").string(), kNoLimit).has_value());
}

TEST(BatchIncremental, GltfWithAnExternalBufferIsRebakedWhenOnlyTheBufferChanges) {
  PCSO_REQUIRE_TESTDATA();
  const fs::path dir = test::scratch_dir("batch-gltf");
  const fs::path in = dir / "in", out = dir / "out";
  fs::create_directories(in);
  fs::copy_file(test::testdata("gltf/TestScene.gltf"), in / "TestScene.gltf");
  fs::copy_file(test::testdata("gltf/TestScene.bin"), in / "TestScene.bin");
  ASSERT_EQ(run_batch(library(in, out), two_jobs()).baked, 1u);
  EXPECT_EQ(run_batch(library(in, out), two_jobs()).up_to_date, 1u);
  // Move one vertex a little: the .gltf is unchanged, the bake is not.
  std::vector<uint8_t> bin = read_file((in / "TestScene.bin").string());
  float x;
  std::memcpy(&x, bin.data(), sizeof x);
  x += 0.01f;
  std::memcpy(bin.data(), &x, sizeof x);
  write_file_atomic((in / "TestScene.bin").string(), bin);
  const BatchResult r = run_batch(library(in, out), two_jobs());
  ASSERT_EQ(r.assets.size(), 1u);
  EXPECT_EQ(r.assets[0].status, AssetStatus::kBaked) << r.assets[0].error;
  EXPECT_EQ(r.assets[0].reason, "mesh changed");
}

TEST(BatchRun, OutputBytesDoNotDependOnJobsOrThreads) {
  const fs::path dir = test::scratch_dir("batch-determinism");
  const fs::path in = dir / "in";
  for (int i = 0; i < 5; ++i) write_box_obj(in / ("m" + std::to_string(i) + ".obj"), i);
  BatchOptions one;
  one.jobs = 1;
  one.threads = 1;
  const BatchResult a = run_batch(library(in, dir / "one"), one);
  const BatchResult b = run_batch(library(in, dir / "two"), two_jobs());
  ASSERT_EQ(a.baked, 5u);
  ASSERT_EQ(b.baked, 5u);
  EXPECT_EQ(a.jobs, 1u);
  EXPECT_EQ(b.jobs, 2u);
  for (int i = 0; i < 5; ++i) {
    const std::string name = "m" + std::to_string(i) + ".pcso";
    EXPECT_EQ(read_file((dir / "one" / name).string()), read_file((dir / "two" / name).string()))
        << name;
  }
}

TEST(BatchRun, OnlyTemporariesOfListedOutputsAreRemoved) {
  EXPECT_TRUE(is_temporary_of("oak.pcso.tmp.1234.0", "oak.pcso"));
  EXPECT_TRUE(is_temporary_of("oak.pcso.tmp.1.22", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("oak.pcso.tmp.1234", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("oak.pcso.tmp.12a4.0", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("oak.pcso.tmp.1.0.bak", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("oak.pcso.tmp..0", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("boak.pcso.tmp.1.0", "oak.pcso"));
  EXPECT_FALSE(is_temporary_of("oak.pcso", "oak.pcso"));

  const fs::path dir = test::scratch_dir("batch-tmp");
  const fs::path in = dir / "in", out = dir / "out";
  write_box_obj(in / "oak.obj", 0);
  write_box_obj(in / "sub" / "elm.obj", 1);
  for (const char* name : {"oak.pcso.tmp.4242.0", "oak.exr.tmp.4242.1", "sub/elm.pcso.tmp.7.3",
                           "oak.pcso.tmp.notes", "pine.pcso.tmp.4242.0", "sub/readme.txt"}) {
    write_text(out / name, "x");
  }
  const BatchResult r = run_batch(library(in, out), two_jobs());
  EXPECT_EQ(r.temporaries_removed, 3u);
  EXPECT_FALSE(fs::exists(out / "oak.pcso.tmp.4242.0"));
  EXPECT_FALSE(fs::exists(out / "oak.exr.tmp.4242.1"));
  EXPECT_FALSE(fs::exists(out / "sub" / "elm.pcso.tmp.7.3"));
  // Not ours: a name outside the pattern, and a temporary of an output this run does not own
  // (another shard may be writing it right now).
  EXPECT_TRUE(fs::exists(out / "oak.pcso.tmp.notes"));
  EXPECT_TRUE(fs::exists(out / "pine.pcso.tmp.4242.0"));
  EXPECT_TRUE(fs::exists(out / "sub" / "readme.txt"));
}

TEST(BatchRun, ExrIsWrittenBesideEachOutputAndRestoredWhenMissing) {
  if (!have_exr_support()) GTEST_SKIP() << "built without tools/exr";
  const fs::path dir = test::scratch_dir("batch-exr");
  const fs::path in = dir / "in", out = dir / "out";
  write_box_obj(in / "a.obj", 0);
  write_box_obj(in / "sub" / "b.obj", 1);
  BatchOptions o = two_jobs();
  o.exr = true;
  BakeSettings no_depth = tiny_settings();
  no_depth.depth = false;  // the EXR view holds coverage only
  BatchResult r = run_batch(library(in, out, no_depth), o);
  ASSERT_EQ(r.baked, 2u) << summary_table(r, {});
  EXPECT_TRUE(fs::exists(out / "a.exr"));
  EXPECT_TRUE(fs::exists(out / "sub" / "b.exr"));
  fs::remove(out / "sub" / "b.exr");
  r = run_batch(library(in, out, no_depth), o);
  EXPECT_EQ(r.up_to_date, 2u);
  EXPECT_TRUE(fs::exists(out / "sub" / "b.exr"));
  EXPECT_EQ(by_relative(r).at("sub/b.obj").reason, "EXR missing");
}

TEST(BatchReport, ProgressLineAndDurations) {
  EXPECT_EQ(format_duration(3.25), "3.2s");
  EXPECT_EQ(format_duration(42), "42s");
  EXPECT_EQ(format_duration(65), "1m05s");
  EXPECT_EQ(format_duration(7380), "2h03m");
  const std::string line = progress_line(5, 20, 2.0, "trees/oak.obj", 100);
  EXPECT_NE(line.find("5/20"), std::string::npos) << line;
  EXPECT_NE(line.find("2.5 assets/s"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA 6.0s"), std::string::npos) << line;
  EXPECT_NE(line.find("trees/oak.obj"), std::string::npos) << line;
  EXPECT_LE(progress_line(5, 20, 2.0, std::string(300, 'x'), 60).size(), 60u);
}

// ---------------------------------------------------------------------------------------------
// The `pcso batch` command.

TEST(BatchCommand, MalformedMeshIsReportedWithItsErrorAndTheRestBaked) {
  const fs::path dir = test::scratch_dir("batch-cmd-malformed");
  const fs::path in = dir / "in", out = dir / "out";
  write_box_obj(in / "a.obj", 0);
  write_malformed_obj(in / "broken" / "bad.obj");
  write_box_ply(in / "c.ply", 2);
  write_text(in / "empty.stl", "");
  const int status = run_pcso(
      {"batch", in.string(), "-o", out.string(), "--report", (dir / "report.json").string(),
       "--resolution", "32", "--planes", "8", "--jobs", "2", "--no-depth"},
      dir / "log.txt");
  EXPECT_EQ(status, 1) << file_text(dir / "log.txt");
  const nlohmann::json report = read_json(dir / "report.json");
  EXPECT_EQ(report["totals"]["assets"], 4);
  EXPECT_EQ(report["totals"]["baked"], 2);
  EXPECT_EQ(report["totals"]["failed"], 2);
  std::map<std::string, nlohmann::json> m;
  for (const auto& a : report["assets"]) m[a["relative"].get<std::string>()] = a;
  EXPECT_EQ(m["broken/bad.obj"]["status"], "failed");
  const std::string error = m["broken/bad.obj"]["error"].get<std::string>();
  EXPECT_NE(error.find("bad.obj:5"), std::string::npos) << error;
  EXPECT_EQ(m["empty.stl"]["status"], "failed");
  EXPECT_EQ(m["a.obj"]["status"], "baked");
  EXPECT_TRUE(m["a.obj"]["error"].is_null());
  EXPECT_EQ(m["a.obj"]["triangles"], 12);
  EXPECT_GT(m["a.obj"]["bytes"].get<uint64_t>(), 0u);
  EXPECT_EQ(m["a.obj"]["format"], "2.1");
  EXPECT_EQ(m["a.obj"]["encoding"], "bc4");
  EXPECT_TRUE(m["broken/bad.obj"]["format"].is_null());
  EXPECT_TRUE(m["broken/bad.obj"]["encoding"].is_null());
  EXPECT_EQ(m["c.ply"]["output"], (out / "c.pcso").string());
  EXPECT_FALSE(fs::exists(out / "broken" / "bad.pcso"));
  // The log names the failure and ends with the summary table.
  const std::string log = file_text(dir / "log.txt");
  EXPECT_NE(log.find("failed " + (in / "broken" / "bad.obj").string()), std::string::npos) << log;
  EXPECT_NE(log.find("up-to-date"), std::string::npos) << log;
}

TEST(BatchCommand, KilledBatchRerunsToACompleteVerifiedLibrary) {
  const fs::path dir = test::scratch_dir("batch-cmd-kill");
  const fs::path in = dir / "in", out = dir / "out";
  constexpr int kMeshes = 24;
  std::vector<std::string> outputs;
  for (int i = 0; i < kMeshes; ++i) {
    const std::string name = "d" + std::to_string(i % 3) + "/m" + std::to_string(i);
    write_box_obj(in / (name + ".obj"), i);
    outputs.push_back((out / (name + ".pcso")).string());
  }
  // Left by an earlier killed run: must be gone after the batch.
  write_text(out / "d0" / "m0.pcso.tmp.999999.0", "half a file");
  // One job, and bakes of tens of milliseconds: the run is killed within a millisecond or so
  // of its first output, long before its last.
  const std::vector<std::string> args = {"batch",    in.string(), "-o",           out.string(),
                                         "--jobs",   "1",         "--threads",    "1",
                                         "--planes", "16",        "--resolution", "48"};
  auto count_outputs = [&] {
    int n = 0;
    for (const std::string& o : outputs) n += fs::exists(o) ? 1 : 0;
    return n;
  };
  // Killed twice: right after its first output, then a resumed run half-way through.
  for (const int kill_at : {1, kMeshes / 2}) {
    const pid_t pid = spawn_pcso(args, dir / "killed.txt");
    ASSERT_GT(pid, 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (count_outputs() < kill_at && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ::kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid), 128 + SIGKILL) << "the batch ended before it was killed";
    const int at_kill = count_outputs();
    EXPECT_GE(at_kill, kill_at);
    EXPECT_LT(at_kill, kMeshes) << "the batch finished before it was killed: make it longer";
    std::printf("killed with %d of %d outputs written\n", at_kill, kMeshes);
  }

  EXPECT_EQ(run_pcso(args, dir / "rerun.txt"), 0) << file_text(dir / "rerun.txt");
  expect_complete_library(out, outputs);
  // The rerun baked what was missing and kept what the killed run had finished.
  EXPECT_NE(file_text(dir / "rerun.txt").find("up-to-date"), std::string::npos);
  EXPECT_EQ(run_pcso({"verify", "--quiet", out.string()}, dir / "verify.txt"), 0)
      << file_text(dir / "verify.txt");
  EXPECT_EQ(run_pcso(args, dir / "third.txt"), 0);
  EXPECT_EQ(file_text(dir / "third.txt").find("] baked"), std::string::npos)
      << "a complete library is rebaked: " << file_text(dir / "third.txt");
}

TEST(BatchCommand, ConcurrentShardsCoverEveryAssetExactlyOnce) {
  const fs::path dir = test::scratch_dir("batch-cmd-shards");
  const fs::path in = dir / "in", out = dir / "out";
  constexpr int kMeshes = 30;
  for (int i = 0; i < kMeshes; ++i) {
    write_box_obj(in / ("d" + std::to_string(i % 4)) / ("m" + std::to_string(i) + ".obj"), i);
  }
  const std::vector<std::string> common = {"batch",    in.string(), "-o",           out.string(),
                                           "--planes", "8",         "--resolution", "32",
                                           "--jobs",   "1",         "--threads",    "1"};
  // The same command three ways: --shard, a Slurm array task, a Kubernetes Indexed Job pod.
  auto args_for = [&](int shard, std::vector<std::string> extra) {
    std::vector<std::string> a = common;
    a.push_back("--report");
    a.push_back((dir / ("report" + std::to_string(shard) + ".json")).string());
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const pid_t p0 = spawn_pcso(args_for(0, {"--shard", "0/3"}), dir / "log0.txt");
  const pid_t p1 = spawn_pcso(args_for(1, {}), dir / "log1.txt",
                              {"SLURM_ARRAY_TASK_ID=1", "SLURM_ARRAY_TASK_COUNT=3"});
  const pid_t p2 = spawn_pcso(args_for(2, {}), dir / "log2.txt",
                              {"JOB_COMPLETION_INDEX=2", "PCSO_SHARD_COUNT=3"});
  EXPECT_EQ(wait_exit(p0), 0) << file_text(dir / "log0.txt");
  EXPECT_EQ(wait_exit(p1), 0) << file_text(dir / "log1.txt");
  EXPECT_EQ(wait_exit(p2), 0) << file_text(dir / "log2.txt");
  std::map<std::string, int> seen;
  for (int s = 0; s < 3; ++s) {
    const nlohmann::json report = read_json(dir / ("report" + std::to_string(s) + ".json"));
    EXPECT_EQ(report["shard"]["index"], s);
    EXPECT_EQ(report["shard"]["count"], 3);
    EXPECT_GT(report["assets"].size(), 0u) << "shard " << s << " got nothing";
    for (const auto& a : report["assets"]) {
      EXPECT_EQ(a["status"], "baked");
      ++seen[a["relative"].get<std::string>()];
    }
  }
  EXPECT_EQ(seen.size(), size_t(kMeshes));
  for (const auto& [rel, n] : seen) EXPECT_EQ(n, 1) << rel;
  std::vector<std::string> outputs;
  for (const auto& [rel, n] : seen) {
    outputs.push_back((out / fs::path(rel).replace_extension(".pcso")).string());
  }
  expect_complete_library(out, outputs);
}

TEST(BatchCommand, UsageErrorsExitWith2) {
  const fs::path dir = test::scratch_dir("batch-cmd-usage");
  write_box_obj(dir / "in" / "a.obj", 0);
  write_text(dir / "bad.txt", "a.obj planes=lots\n");
  const std::string in = (dir / "in").string(), out = (dir / "out").string();
  const std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>> cases = {
      {{"batch", in}, {}},                                     // no -o
      {{"batch", "-o", out}, {}},                              // no inputs
      {{"batch", (dir / "missing").string(), "-o", out}, {}},  // no such directory
      {{"batch", in, "-o", out, "--shard", "3/3"}, {}},
      {{"batch", in, "-o", out, "--encoding", "bc9"}, {}},
      {{"batch", "--manifest", (dir / "bad.txt").string(), "-o", out}, {}},
      {{"batch", in, "-o", out}, {"JOB_COMPLETION_INDEX=0"}},  // no count
  };
  for (const auto& [args, env] : cases) {
    EXPECT_EQ(run_pcso(args, dir / "log.txt", env), 2)
        << args.back() << ": " << file_text(dir / "log.txt");
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "a.pcso"));
}

TEST(BatchCommand, ManifestDrivesPerAssetSettings) {
  const fs::path dir = test::scratch_dir("batch-cmd-manifest");
  write_box_obj(dir / "lib" / "a.obj", 0);
  write_box_obj(dir / "lib" / "sub" / "b.obj", 1);
  write_text(dir / "lib" / "assets.json",
             R"({"assets": [{"mesh": "a.obj", "planes": 5}, {"mesh": "sub/b.obj"}]})");
  const fs::path out = dir / "out";
  EXPECT_EQ(run_pcso({"batch", "--manifest", (dir / "lib" / "assets.json").string(), "-o",
                      out.string(), "--resolution", "32", "--planes", "7"},
                     dir / "log.txt"),
            0)
      << file_text(dir / "log.txt");
  for (const auto& [name, planes] :
       std::vector<std::pair<std::string, uint32_t>>{{"a.pcso", 5}, {"sub/b.pcso", 7}}) {
    imp_asset* asset = nullptr;
    ASSERT_EQ(imp_asset_open_file((out / name).c_str(), nullptr, &asset, nullptr, 0), IMP_OK)
        << name;
    imp_asset_info info;
    ASSERT_EQ(imp_asset_get_info(asset, &info), IMP_OK);
    EXPECT_EQ(info.plane_count, planes) << name;
    EXPECT_EQ(info.setting_resolution, 32u) << name;
    imp_asset_close(asset);
  }
}

}  // namespace
}  // namespace pcso::batch
