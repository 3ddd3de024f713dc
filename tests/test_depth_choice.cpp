// The default depth choice (tools/eval/depth_choice.h): measured per asset, kept on a thin leaf
// card and dropped on a solid sphere, each file byte for byte the bake of the explicit mode;
// format 1.0 gets none; the command line refuses conflicting flags; `pcso batch` keeps what
// the choice wrote.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "bake.h"
#include "batch.h"
#include "depth_choice.h"
#include "generated_meshes.h"
#include "mesh_loader.h"
#include "mesh_validation.h"
#include "pcso_format.h"
#include "run_tool.h"
#include "testdata.h"

namespace pcso::eval {
namespace {
namespace fs = std::filesystem;

// A leaf card: one unit quad, two triangles (what samples/scene's leafcard.obj is).
Mesh leaf_card() {
  Mesh m;
  m.positions = {{-0.5, 0, -0.5}, {0.5, 0, -0.5}, {0.5, 0, 0.5}, {-0.5, 0, 0.5}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

LoadedMesh loaded(Mesh mesh, const std::string& name) {
  LoadedMesh m;
  m.mesh = std::move(mesh);
  m.source_name = name;
  validate_mesh(m.mesh, m.stats, name);
  return m;
}

void write_obj(const fs::path& path, const Mesh& m) {
  std::ofstream out(path);
  for (const Vec3& p : m.positions) out << "v " << p.x << " " << p.y << " " << p.z << "\n";
  for (const auto& t : m.triangles)
    out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
}

pcso_file_header header_of(const std::vector<uint8_t>& bytes) {
  pcso_file_header h;
  EXPECT_GE(bytes.size(), sizeof h);
  std::memcpy(&h, bytes.data(), sizeof h);
  return h;
}

BakeSettings with_depth(bool depth) {
  BakeSettings s;  // the default bake, 144 planes x 64 texels, bc4
  s.depth = depth;
  return s;
}

TEST(DepthChoice, AutoKeepsDepthOnALeafCardAndItIsTheDepthBakeByteForByte) {
  const LoadedMesh card = loaded(leaf_card(), "leafcard");
  const ChosenBake chosen = bake_choosing_depth(card, with_depth(false), DepthMode::automatic);
  EXPECT_TRUE(chosen.choice.measured);
  EXPECT_TRUE(chosen.choice.depth) << chosen.choice.text();
  EXPECT_GT(chosen.choice.rmse_without, chosen.choice.budget) << chosen.choice.text();
  EXPECT_GT(chosen.choice.budget, 0.0);
  EXPECT_EQ(chosen.choice.shafts, 2u * DepthCheckOptions{}.shafts_per_kind);
  EXPECT_EQ(header_of(chosen.bytes).version_minor, PCSO_VERSION_2_MINOR);
  EXPECT_EQ(header_of(chosen.bytes).flags & PCSO_FLAG_DEPTH, PCSO_FLAG_DEPTH);
  EXPECT_TRUE(chosen.bytes == bake_impostor(card, with_depth(true)));
  // The explicit modes ignore settings.depth.
  EXPECT_TRUE(bake_choosing_depth(card, with_depth(false), DepthMode::on).bytes == chosen.bytes);
}

TEST(DepthChoice, AutoDropsDepthOnASolidSphereAndItIsTheBakeWithoutDepthByteForByte) {
  const LoadedMesh sphere = loaded(test::uv_sphere(1.0), "sphere");
  const ChosenBake chosen = bake_choosing_depth(sphere, with_depth(true), DepthMode::automatic);
  EXPECT_TRUE(chosen.choice.measured);
  EXPECT_FALSE(chosen.choice.depth) << chosen.choice.text();
  EXPECT_LE(chosen.choice.rmse_without, chosen.choice.budget) << chosen.choice.text();
  EXPECT_GT(chosen.choice.rmse_without, 0.0);
  EXPECT_EQ(header_of(chosen.bytes).version_minor, PCSO_VERSION_2_MINOR_NO_DEPTH);
  EXPECT_TRUE(chosen.bytes == bake_impostor(sphere, with_depth(false)));
  EXPECT_TRUE(bake_choosing_depth(sphere, with_depth(true), DepthMode::off).bytes == chosen.bytes);
}

TEST(DepthChoice, TheChoiceAndItsBytesDoNotDependOnTheThreadCount) {
  const LoadedMesh card = loaded(leaf_card(), "leafcard");
  BakeSettings s;
  s.planes = 36;
  s.resolution = 32;
  s.leaf_triangles = 1;  // a tree of nodes: add_depth rasterizes the interior nodes again
  s.threads = 1;
  const ChosenBake one = bake_choosing_depth(card, s, DepthMode::automatic);
  s.threads = 3;
  const ChosenBake three = bake_choosing_depth(card, s, DepthMode::automatic);
  EXPECT_TRUE(one.choice.depth) << one.choice.text();
  EXPECT_EQ(one.choice.rmse_without, three.choice.rmse_without);
  EXPECT_EQ(one.choice.budget, three.choice.budget);
  EXPECT_TRUE(one.bytes == three.bytes);
  s.depth = true;
  EXPECT_TRUE(one.bytes == bake_impostor(card, s));
}

TEST(DepthChoice, FormatOneWithAutoIsTheOneZeroFileUnmeasured) {
  const LoadedMesh card = loaded(leaf_card(), "leafcard");
  BakeSettings s;
  s.planes = 16;
  s.resolution = 16;
  s.format_major = 1;
  s.encoding = default_encoding(1);
  const ChosenBake chosen = bake_choosing_depth(card, s, DepthMode::automatic);
  EXPECT_FALSE(chosen.choice.measured);
  EXPECT_FALSE(chosen.choice.depth);
  EXPECT_EQ(header_of(chosen.bytes).version_major, 1);
  EXPECT_EQ(header_of(chosen.bytes).version_minor, PCSO_VERSION_1_MINOR);
  EXPECT_TRUE(chosen.bytes == bake_impostor(card, s));
}

TEST(DepthChoice, ModeNamesRoundTrip) {
  for (DepthMode m : {DepthMode::off, DepthMode::on, DepthMode::automatic}) {
    EXPECT_EQ(depth_mode_from_name(depth_mode_name(m)), m);
  }
  EXPECT_FALSE(depth_mode_from_name("yes").has_value());
}

TEST(DepthChoice, CommandLineReportsTheChoiceAndRefusesConflictingFlags) {
  const fs::path dir = test::scratch_dir("depth-choice-cli");
  write_obj(dir / "card.obj", leaf_card());
  const std::string card = (dir / "card.obj").string();
  std::string out;
  ASSERT_EQ(test::run_pcso_output({"bake", card, "-o", (dir / "a.pcso").string(), "--planes", "16",
                                   "--resolution", "16", "--json"},
                                  &out),
            0)
      << out;
  EXPECT_NE(out.find("\"mode\":\"auto\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"rmse_without_depth\":"), std::string::npos) << out;
  EXPECT_NE(out.find("\"budget\":"), std::string::npos) << out;
  ASSERT_EQ(test::run_pcso_output({"bake", card, "-o", (dir / "b.pcso").string(), "--planes", "16",
                                   "--resolution", "16"},
                                  &out),
            0)
      << out;
  EXPECT_NE(out.find("depth auto: "), std::string::npos) << out;
  EXPECT_NE(out.find("budget"), std::string::npos) << out;
  for (const char* command : {"bake", "batch"}) {
    SCOPED_TRACE(command);
    const std::vector<std::string> base = {command, card, "-o", (dir / "c").string()};
    std::vector<std::string> both = base, old = base;
    both.insert(both.end(), {"--depth", "--no-depth"});
    old.insert(old.end(), {"--format", "1", "--depth"});
    EXPECT_EQ(test::run_pcso_output(both, &out), 2) << out;
    EXPECT_NE(out.find("--no-depth"), std::string::npos) << out;
    EXPECT_EQ(test::run_pcso_output(old, &out), 2) << out;
    EXPECT_NE(out.find("format 1.0 has no depth"), std::string::npos) << out;
  }
  EXPECT_FALSE(fs::exists(dir / "c")) << "nothing written by a refused command";
  fs::remove_all(dir);
}

// With auto a file is current in 2.1 or 2.2, whichever the choice wrote; --no-depth rebakes a
// 2.2 file, --depth keeps a 2.1 file until --upgrade, as it keeps any older minor.
TEST(DepthChoice, BatchKeepsWhatTheChoiceWroteAndRebakesForAnExplicitMode) {
  const fs::path dir = test::scratch_dir("depth-choice-batch");
  const fs::path in = dir / "in", out = dir / "out";
  fs::create_directories(in);
  write_obj(in / "card.obj", leaf_card());
  write_obj(in / "ball.obj", test::uv_sphere(1.0));
  BakeSettings s;
  s.planes = 36;
  auto library = [&] {
    std::vector<batch::BatchAsset> assets = batch::scan_input(in.string(), s);
    batch::assign_outputs(assets, out.string());
    return assets;
  };
  auto run = [&](DepthMode mode, bool upgrade = false) {
    batch::BatchOptions o;
    o.jobs = 2;
    o.threads = 2;
    o.depth = mode;
    o.upgrade = upgrade;
    std::map<std::string, batch::AssetResult> by_name;
    for (const batch::AssetResult& r : batch::run_batch(library(), o).assets) {
      by_name[r.relative] = r;
    }
    return by_name;
  };
  auto r = run(DepthMode::automatic);
  ASSERT_EQ(r["card.obj"].status, batch::AssetStatus::kBaked) << r["card.obj"].error;
  ASSERT_EQ(r["ball.obj"].status, batch::AssetStatus::kBaked) << r["ball.obj"].error;
  EXPECT_EQ(r["card.obj"].format, "2.2");
  EXPECT_TRUE(r["card.obj"].depth.measured && r["card.obj"].depth.depth);
  EXPECT_EQ(r["ball.obj"].format, "2.1");
  EXPECT_TRUE(r["ball.obj"].depth.measured && !r["ball.obj"].depth.depth);
  r = run(DepthMode::automatic);
  EXPECT_EQ(r["card.obj"].status, batch::AssetStatus::kUpToDate);
  EXPECT_EQ(r["ball.obj"].status, batch::AssetStatus::kUpToDate);
  r = run(DepthMode::automatic, true);
  EXPECT_EQ(r["card.obj"].status, batch::AssetStatus::kUpToDate) << "2.2 is not older than 2.1";
  EXPECT_EQ(r["ball.obj"].status, batch::AssetStatus::kUpToDate);
  // --depth: the 2.1 ball is an older minor, kept until --upgrade.
  r = run(DepthMode::on);
  EXPECT_EQ(r["card.obj"].status, batch::AssetStatus::kUpToDate);
  EXPECT_EQ(r["ball.obj"].status, batch::AssetStatus::kUpToDate);
  r = run(DepthMode::on, true);
  EXPECT_EQ(r["ball.obj"].status, batch::AssetStatus::kBaked);
  EXPECT_EQ(r["ball.obj"].reason, "format version 2.1 -> 2.2");
  EXPECT_EQ(r["ball.obj"].format, "2.2");
  EXPECT_FALSE(r["ball.obj"].depth.measured);
  // --no-depth: every 2.2 file is rebaked as 2.1.
  r = run(DepthMode::off);
  EXPECT_EQ(r["card.obj"].status, batch::AssetStatus::kBaked);
  EXPECT_EQ(r["card.obj"].reason, "format version 2.2 -> 2.1");
  EXPECT_EQ(r["ball.obj"].status, batch::AssetStatus::kBaked);
  // A file says nothing of the mode it was baked with: auto keeps the 2.1 card.
  r = run(DepthMode::automatic);
  EXPECT_EQ(r["card.obj"].status, batch::AssetStatus::kUpToDate);
  EXPECT_EQ(r["card.obj"].format, "2.1");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pcso::eval
