// `pcso query` end to end: the real binary on CSV files and scene JSON, checked against the
// C API it wraps, and its behaviour on malformed input.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "bake.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "testdata.h"

namespace pcso {
namespace {
namespace fs = std::filesystem;

// An asymmetric closed shape: a 2 x 1 x 0.5 box with a 0.5 cube on one corner, baked small.
std::vector<uint8_t> bake_boxes() {
  LoadedMesh m;
  auto add_box = [&](Vec3 lo, Vec3 hi) {
    const uint32_t base = uint32_t(m.mesh.positions.size());
    for (int i = 0; i < 8; ++i) {
      m.mesh.positions.push_back(
          {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    }
    const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      m.mesh.triangles.push_back({base + f[0], base + f[1], base + f[2]});
      m.mesh.triangles.push_back({base + f[0], base + f[2], base + f[3]});
    }
  };
  add_box({-1, -0.5, -0.25}, {1, 0.5, 0.25});
  add_box({0.5, 0.5, -0.25}, {1, 1, 0.25});
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "boxes";
  BakeSettings settings;
  settings.resolution = 64;
  return bake_impostor(m, settings);
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Runs `pcso query ARGS` through the shell; returns its exit status, stderr in *err.
int run_query(const std::string& args, const fs::path& dir, std::string* err = nullptr) {
  const fs::path err_file = dir / "stderr.txt";
  const std::string cmd =
      std::string("'") + PCSO_BINARY + "' query " + args + " 2> '" + err_file.string() + "'";
  const int status = std::system(cmd.c_str());
  if (err != nullptr) *err = slurp(err_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

struct Answer {
  float value;
  uint32_t flags;
};

std::vector<Answer> read_answers(const fs::path& path) {
  std::vector<Answer> out;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    EXPECT_NE(comma, std::string::npos) << line;
    if (comma == std::string::npos) continue;
    // The tool prints the shortest text that reads back as the same float.
    out.push_back({std::strtof(line.substr(0, comma).c_str(), nullptr),
                   uint32_t(std::stoul(line.substr(comma + 1)))});
  }
  return out;
}

struct Query {
  const char* kind;
  std::array<float, 3> a;
  float ar;
  std::array<float, 3> b;
  float br;
};

std::string csv_line(const Query& q) {
  std::ostringstream s;
  s.precision(9);
  s << q.kind << ',' << q.a[0] << ',' << q.a[1] << ',' << q.a[2] << ',' << q.ar << ',' << q.b[0]
    << ',' << q.b[1] << ',' << q.b[2] << ',' << q.br << '\n';
  return s.str();
}

imp_shaft shaft_of(const Query& q) {
  const std::string kind = q.kind;
  if (kind == "p2p") return impostor::Shaft::point_to_point(q.a, q.b);
  if (kind == "p2c") return impostor::Shaft::point_to_sphere(q.a, q.b, q.br);
  return impostor::Shaft::sphere_to_sphere(q.a, q.ar, q.b, q.br);
}

// Shafts along z through the box and beside it, of every kind.
std::vector<Query> sample_queries() {
  std::vector<Query> qs;
  for (float x : {-0.8f, -0.2f, 0.3f, 0.75f, 0.9f, 3.0f}) {
    for (float y : {-0.3f, 0.1f, 0.7f}) {
      qs.push_back({"p2p", {x, y, -4}, 0, {x + 0.1f, y, 5}, 0});
      qs.push_back({"p2c", {x, y, -4}, 0, {x, y - 0.1f, 5}, 0.4f});
      qs.push_back({"c2c", {x, y, -4}, 0.2f, {x - 0.2f, y, 5}, 0.5f});
    }
  }
  qs.push_back({"p2p", {-5, 0.1f, 0.05f}, 0, {5, 0.2f, 0.0f}, 0});  // along x, through the box
  return qs;
}

TEST(QueryCommand, AnswersEveryKindLikeTheCApi) {
  const fs::path dir = test::scratch_dir("query-kinds");
  const std::vector<uint8_t> bytes = bake_boxes();
  write_file_atomic((dir / "boxes.pcso").string(), bytes);
  const std::vector<Query> qs = sample_queries();
  // A header, comments, a blank line, blanks around fields and a CRLF line end: all accepted.
  std::string csv = "kind,ax,ay,az,ar,bx,by,bz,br\n# shafts along z\n\n";
  for (size_t i = 0; i < qs.size(); ++i) {
    std::string line = csv_line(qs[i]);
    if (i == 1) line = " " + line.substr(0, 4) + " " + line.substr(4);
    if (i == 2) line.insert(line.size() - 1, "\r");
    csv += line;
  }
  write_text(dir / "q.csv", csv);
  std::string err;
  ASSERT_EQ(run_query("'" + (dir / "boxes.pcso").string() + "' --in '" + (dir / "q.csv").string() +
                          "' --out '" + (dir / "r.csv").string() + "'",
                      dir, &err),
            0)
      << err;
  const std::vector<Answer> answers = read_answers(dir / "r.csv");
  ASSERT_EQ(answers.size(), qs.size());

  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  int occluded = 0, culled = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    const impostor::Visibility expected = asset.query(shaft_of(qs[i]));
    EXPECT_EQ(answers[i].value, expected.value) << i << ": " << csv_line(qs[i]);
    EXPECT_EQ(answers[i].flags, expected.flags) << i;
    occluded += expected.value < 0.5f;
    culled += (expected.flags & IMP_FLAG_CULLED) != 0;
  }
  EXPECT_GT(occluded, 10);  // the set is not trivial
  EXPECT_GT(culled, 0);

  // The same through standard input and output.
  ASSERT_EQ(run_query("'" + (dir / "boxes.pcso").string() + "' < '" + (dir / "q.csv").string() +
                          "' > '" + (dir / "stdout.csv").string() + "'",
                      dir),
            0);
  EXPECT_EQ(slurp(dir / "stdout.csv"), slurp(dir / "r.csv"));
  fs::remove_all(dir);
}

TEST(QueryCommand, SceneOfTwoInstancesOfOneAssetMatchesTheCApi) {
  const fs::path dir = test::scratch_dir("query-scene");
  const std::vector<uint8_t> bytes = bake_boxes();
  fs::create_directories(dir / "assets");
  write_file_atomic((dir / "assets" / "boxes.pcso").string(), bytes);
  // Two instances one above the other, so shafts along z meet both; the second given with
  // the translate/scale sugar, whose matrix is exact in float.
  const std::array<float, 12> first = {1, 0, 0, 0.25f, 0, 1, 0, 0, 0, 0, 1, -1};
  const std::array<float, 12> second = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 2};
  write_text(dir / "scene.json", R"({"instances": [
    {"asset": "assets/boxes.pcso", "transform": [1, 0, 0, 0.25, 0, 1, 0, 0, 0, 0, 1, -1]},
    {"asset": "assets/../assets/boxes.pcso", "translate": [0, 0, 2], "scale": 2}]})");
  const std::vector<Query> qs = sample_queries();
  std::string csv;
  for (const Query& q : qs) csv += csv_line(q);
  write_text(dir / "q.csv", csv);
  std::string err;
  ASSERT_EQ(run_query("'" + (dir / "scene.json").string() + "' --in '" + (dir / "q.csv").string() +
                          "' --out '" + (dir / "r.csv").string() + "'",
                      dir, &err),
            0)
      << err;
  const std::vector<Answer> answers = read_answers(dir / "r.csv");
  ASSERT_EQ(answers.size(), qs.size());

  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  impostor::Scene scene;
  scene.add(asset, first);
  scene.add(asset, second);
  impostor::Scene lower;  // the first instance alone
  lower.add(asset, first);
  scene.commit();
  lower.commit();
  int through_both = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    const imp_shaft s = shaft_of(qs[i]);
    const impostor::Visibility expected = scene.query(s);
    EXPECT_EQ(answers[i].value, expected.value) << i << ": " << csv_line(qs[i]);
    EXPECT_EQ(answers[i].flags, expected.flags) << i;
    through_both += expected.value < lower.query(s).value - 0.05f;
  }
  EXPECT_GT(through_both, 5);  // the second instance is really there
  fs::remove_all(dir);
}

TEST(QueryCommand, RotationSugarMatchesTheEquivalentTransform) {
  const fs::path dir = test::scratch_dir("query-rotate");
  write_file_atomic((dir / "boxes.pcso").string(), bake_boxes());
  write_text(dir / "sugar.json",
             R"({"instances": [{"asset": "boxes.pcso", "rotate_deg_axis": [90, 0, 0, 1],
                                "translate": [0.5, 0, 0]}]})");
  write_text(dir / "matrix.json",
             R"({"instances": [{"asset": "boxes.pcso",
                                "transform": [0, -1, 0, 0.5, 1, 0, 0, 0, 0, 0, 1, 0]}]})");
  std::string csv;
  for (const Query& q : sample_queries()) csv += csv_line(q);
  write_text(dir / "q.csv", csv);
  for (const char* name : {"sugar", "matrix"}) {
    ASSERT_EQ(run_query("'" + (dir / (std::string(name) + ".json")).string() + "' --in '" +
                            (dir / "q.csv").string() + "' --out '" +
                            (dir / (std::string(name) + ".csv")).string() + "'",
                        dir),
              0);
  }
  const std::vector<Answer> sugar = read_answers(dir / "sugar.csv");
  const std::vector<Answer> matrix = read_answers(dir / "matrix.csv");
  ASSERT_EQ(sugar.size(), matrix.size());
  for (size_t i = 0; i < sugar.size(); ++i) {
    // cos(90 degrees) is 6e-17 in double, not 0: the matrices differ by that much.
    EXPECT_NEAR(sugar[i].value, matrix[i].value, 1e-5f) << i;
  }
  fs::remove_all(dir);
}

TEST(QueryCommand, ReportsEveryMalformedLineByNumberAndWritesNothing) {
  const fs::path dir = test::scratch_dir("query-malformed");
  write_file_atomic((dir / "boxes.pcso").string(), bake_boxes());
  write_text(dir / "bad.csv",
             "kind,ax,ay,az,ar,bx,by,bz,br\n"  // 1
             "p2p,0,0,-5,0,0,0,5,0\n"          // 2 fine
             "p2p,0,0,-5,0,0,0,5\n"            // 3 a field short
             "p2x,0,0,-5,0,0,0,5,0\n"          // 4 unknown kind
             "p2p,0,zero,-5,0,0,0,5,0\n"       // 5 not a number
             "c2c,0,0,-5,-1,0,0,5,0.5\n"       // 6 negative radius
             "p2c,0,0,-5,0,nan,0,5,0.5\n"      // 7 NaN
             "\n"                              // 8 blank
             "p2p,1,2,3,0,1,2,3,0\n"           // 9 a == b
             "p2p,0,0,-5,0.5,0,0,5,0\n"        // 10 a ball on a p2p
             "c2c,0,0,-5,0,0,0,5,1e39\n"       // 11 out of float range
             "p2c,0.5,0,-5,0,0.5,0,5,0.1\n");  // 12 fine
  std::string err;
  const fs::path out = dir / "out.csv";
  EXPECT_EQ(run_query("'" + (dir / "boxes.pcso").string() + "' --in '" +
                          (dir / "bad.csv").string() + "' --out '" + out.string() + "'",
                      dir, &err),
            1);
  EXPECT_FALSE(fs::exists(out)) << "no partial result file";
  for (const char* expected :
       {"bad.csv:3: expected 9 fields, got 8", "bad.csv:4: unknown kind 'p2x'",
        "bad.csv:5: field ay: 'zero' is not a finite number", "bad.csv:6: radii must be >= 0",
        "bad.csv:7: field bx: 'nan' is not a finite number", "bad.csv:9: no shaft",
        "bad.csv:10: p2p joins two points", "bad.csv:11: field br", "8 malformed lines"}) {
    EXPECT_NE(err.find(expected), std::string::npos) << "missing '" << expected << "' in:\n" << err;
  }
  for (const char* fine : {"bad.csv:1:", "bad.csv:2:", "bad.csv:8:", "bad.csv:12:"}) {
    EXPECT_EQ(err.find(fine), std::string::npos) << fine << " reported in:\n" << err;
  }

  // A previous result file is left as it was.
  write_text(out, "previous\n");
  EXPECT_EQ(run_query("'" + (dir / "boxes.pcso").string() + "' --in '" +
                          (dir / "bad.csv").string() + "' --out '" + out.string() + "'",
                      dir),
            1);
  EXPECT_EQ(slurp(out), "previous\n");

  // A bad scene is one error naming the file and the instance.
  write_text(dir / "scene.json",
             R"({"instances": [{"asset": "boxes.pcso", "transform": [1, 2]}]})");
  EXPECT_EQ(
      run_query("'" + (dir / "scene.json").string() + "' --in '" + (dir / "bad.csv").string() + "'",
                dir, &err),
      1);
  EXPECT_NE(err.find("scene.json: instances[0]: \"transform\" must be an array of 12 numbers"),
            std::string::npos)
      << err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pcso
