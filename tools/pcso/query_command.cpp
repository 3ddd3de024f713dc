// `pcso query ASSET_OR_SCENE [--in QUERIES.csv] [--out RESULTS.csv]`: shaft visibility from
// the command line, for scripts and for checking a renderer's numbers.
//
// Input: one query per line, `kind,ax,ay,az,ar,bx,by,bz,br`, kind p2p (ar = br = 0), p2c
// (point a, ball (b, br): ar = 0) or c2c (balls (a, ar) and (b, br)). Blank lines, lines
// whose first non-blank character is `#`, and a header line starting with `kind` before the
// first query are skipped; fields may be padded with blanks; CRLF line ends are accepted.
// Output: one line `visibility,flags` per query, in input order: the visibility in [0, 1]
// printed so that it reads back as the same float, and the reliability flags IMP_FLAG_* of
// impostor.h as a decimal integer (1 culled, 2 no candidate plane, 4 wider than the pyramid,
// 8 end point inside a box, 16 short shaft; any bit of 30 means "unreliable, trace rays").
//
// Every malformed line is reported on standard error as `FILE:LINE: message` (all of them,
// up to a cap), and then the command exits with status 1 without writing any result: a
// result file is either complete or absent (--out is replaced atomically).
//
// ASSET_OR_SCENE is a .pcso (queried in its object space, imp_asset_query_batch) or, when
// its name ends in .json, a scene (imp_scene_query_batch):
//   {"instances": [{"asset": "tree.pcso", "transform": [12 numbers, 3x4 row-major]},
//                  {"asset": "tree.pcso", "translate": [x, y, z], "scale": s or [sx, sy, sz],
//                   "rotate_deg_axis": [degrees, ax, ay, az]}, ...]}
// Asset paths are relative to the JSON file; each file is opened once however many
// instances use it. The sugar composes as world = translate + rotate(scale(p)); an instance
// has either "transform" or the sugar keys (all optional), not both.
#include <array>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "atomic_file.h"
#include "commands.h"
#include "impostor/impostor.h"

namespace pcso::cli {
namespace {

namespace fs = std::filesystem;

struct QueryOptions {
  std::string target;
  std::string in = "-";
  std::string out = "-";
};

constexpr size_t kMaxReportedErrors = 100;

// ---- input -----------------------------------------------------------------------------

// The whole input: the file (or standard input) in memory, parsed in place.
std::vector<uint8_t> read_input(const std::string& path) {
  if (path != "-") return read_file(path);
  std::vector<uint8_t> bytes;
  uint8_t buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, stdin)) > 0) {
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  if (std::ferror(stdin)) throw std::runtime_error("<stdin>: read error");
  return bytes;
}

std::string_view trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

// A finite float, the whole field: std::from_chars (no locale, no allocation); a leading
// '+' is accepted.
bool parse_float(std::string_view field, float& out) {
  std::string_view s = trim(field);
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(out);
}

struct ParsedQueries {
  std::vector<imp_shaft> shafts;
  std::vector<std::string> errors;  // "FILE:LINE: message"
  size_t error_count = 0;
};

// One line (without its '\n'); appends a shaft or an error.
void parse_line(std::string_view line, const std::string& source, size_t number, bool& header_ok,
                ParsedQueries& out) {
  const std::string_view content = trim(line);
  if (content.empty() || content[0] == '#') return;
  auto fail = [&](const std::string& message) {
    if (out.errors.size() < kMaxReportedErrors) {
      out.errors.push_back(source + ":" + std::to_string(number) + ": " + message);
    }
    ++out.error_count;
  };
  if (header_ok && content.substr(0, 4) == "kind") {  // column names
    header_ok = false;
    return;
  }
  header_ok = false;

  std::string_view fields[9];
  size_t count = 0;
  for (size_t start = 0;;) {
    const size_t comma = content.find(',', start);
    const std::string_view field = content.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (count < 9) fields[count] = field;
    ++count;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (count != 9) return fail("expected 9 fields, got " + std::to_string(count));

  const std::string_view kind = trim(fields[0]);
  if (kind != "p2p" && kind != "p2c" && kind != "c2c") {
    return fail("unknown kind '" + std::string(kind) + "' (expected p2p, p2c or c2c)");
  }
  static const char* const kNames[8] = {"ax", "ay", "az", "ar", "bx", "by", "bz", "br"};
  float v[8];
  for (int i = 0; i < 8; ++i) {
    if (!parse_float(fields[i + 1], v[i])) {
      return fail(std::string("field ") + kNames[i] + ": '" + std::string(trim(fields[i + 1])) +
                  "' is not a finite number");
    }
  }
  const float a[3] = {v[0], v[1], v[2]}, b[3] = {v[4], v[5], v[6]};
  const float ar = v[3], br = v[7];
  if (ar < 0.0f || br < 0.0f) return fail("radii must be >= 0");
  if (kind == "p2p" && (ar != 0.0f || br != 0.0f)) {
    return fail("p2p joins two points: ar and br must be 0 (use p2c or c2c for balls)");
  }
  if (kind == "p2c" && ar != 0.0f) {
    return fail("p2c starts at a point: ar must be 0 (use c2c for two balls)");
  }
  imp_shaft s;
  imp_result r;
  if (kind == "p2p") {
    r = imp_shaft_point_to_point(a, b, &s);
  } else if (kind == "p2c") {
    r = imp_shaft_point_to_sphere(a, b, br, &s);
  } else {
    r = imp_shaft_sphere_to_sphere(a, ar, b, br, &s);
  }
  if (r != IMP_OK) return fail("no shaft between these ends (a and b coincide, or too far apart)");
  out.shafts.push_back(s);
}

ParsedQueries parse_queries(std::string_view text, const std::string& source) {
  ParsedQueries out;
  out.shafts.reserve(text.size() / 40 + 1);  // a typical line is 40-80 bytes
  bool header_ok = true;
  size_t number = 0;
  for (size_t start = 0; start < text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    parse_line(text.substr(start, end - start), source, ++number, header_ok, out);
    start = end + 1;
  }
  return out;
}

// ---- scenes ----------------------------------------------------------------------------

struct AssetCloser {
  void operator()(imp_asset* a) const { imp_asset_close(a); }
};
struct SceneDestroyer {
  void operator()(imp_scene* s) const { imp_scene_destroy(s); }
};
using AssetPtr = std::unique_ptr<imp_asset, AssetCloser>;
using ScenePtr = std::unique_ptr<imp_scene, SceneDestroyer>;

AssetPtr open_asset(const std::string& path) {
  imp_asset* asset = nullptr;
  char err[512] = "";
  if (imp_asset_open_file(path.c_str(), nullptr, &asset, err, sizeof err) != IMP_OK) {
    throw std::runtime_error(err[0] != '\0' ? std::string(err) : path + ": cannot open");
  }
  return AssetPtr(asset);
}

bool is_scene_path(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".json";
}

// An instance's object-to-world transform from its JSON object. `where` names it in errors.
std::array<float, 12> instance_transform(const nlohmann::json& inst, const std::string& where) {
  auto numbers = [&](const char* key, size_t n) {
    const nlohmann::json& v = inst.at(key);
    if (!v.is_array() || v.size() != n) {
      throw std::runtime_error(where + ": \"" + key + "\" must be an array of " +
                               std::to_string(n) + " numbers");
    }
    std::vector<double> out;
    for (const auto& x : v) {
      if (!x.is_number()) {
        throw std::runtime_error(where + ": \"" + key + "\" must hold numbers only");
      }
      out.push_back(x.get<double>());
    }
    return out;
  };
  const bool sugar =
      inst.contains("translate") || inst.contains("scale") || inst.contains("rotate_deg_axis");
  std::array<float, 12> m{};
  if (inst.contains("transform")) {
    if (sugar) {
      throw std::runtime_error(where +
                               ": give either \"transform\" or translate/scale/rotate_deg_axis");
    }
    const std::vector<double> t = numbers("transform", 12);
    for (size_t i = 0; i < 12; ++i) m[i] = static_cast<float>(t[i]);
    return m;
  }
  // world = translate + R (S p), in double, rounded once.
  double s[3] = {1, 1, 1}, r[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, t[3] = {0, 0, 0};
  if (inst.contains("scale")) {
    const nlohmann::json& v = inst.at("scale");
    if (v.is_number()) {
      s[0] = s[1] = s[2] = v.get<double>();
    } else {
      const std::vector<double> sv = numbers("scale", 3);
      for (int i = 0; i < 3; ++i) s[i] = sv[size_t(i)];
    }
  }
  if (inst.contains("rotate_deg_axis")) {
    const std::vector<double> ra = numbers("rotate_deg_axis", 4);
    const double len = std::sqrt(ra[1] * ra[1] + ra[2] * ra[2] + ra[3] * ra[3]);
    if (!(len > 0)) throw std::runtime_error(where + ": rotate_deg_axis has a zero axis");
    const double x = ra[1] / len, y = ra[2] / len, z = ra[3] / len;
    const double angle = ra[0] * 3.14159265358979323846 / 180.0;
    const double c = std::cos(angle), sn = std::sin(angle), C = 1 - c;
    const double rot[3][3] = {{c + x * x * C, x * y * C - z * sn, x * z * C + y * sn},
                              {y * x * C + z * sn, c + y * y * C, y * z * C - x * sn},
                              {z * x * C - y * sn, z * y * C + x * sn, c + z * z * C}};
    std::memcpy(r, rot, sizeof r);
  }
  if (inst.contains("translate")) {
    const std::vector<double> tv = numbers("translate", 3);
    for (int i = 0; i < 3; ++i) t[i] = tv[size_t(i)];
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[size_t(4 * i + j)] = static_cast<float>(r[i][j] * s[j]);
    m[size_t(4 * i + 3)] = static_cast<float>(t[i]);
  }
  return m;
}

struct Scene {
  std::vector<AssetPtr> assets;  // each file once
  ScenePtr scene;
};

Scene load_scene(const std::string& path) {
  nlohmann::json doc;
  try {
    const std::vector<uint8_t> bytes = read_file(path);
    doc = nlohmann::json::parse(bytes.begin(), bytes.end());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  if (!doc.is_object() || !doc.contains("instances") || !doc["instances"].is_array()) {
    throw std::runtime_error(path + ": expected an object with an \"instances\" array");
  }
  Scene out;
  imp_scene* scene = nullptr;
  if (imp_scene_create(&scene) != IMP_OK) throw std::runtime_error("out of memory");
  out.scene.reset(scene);
  std::map<std::string, const imp_asset*> opened;  // by normalised path
  const fs::path base = fs::path(path).parent_path();
  size_t index = 0;
  for (const nlohmann::json& inst : doc["instances"]) {
    const std::string where = path + ": instances[" + std::to_string(index++) + "]";
    if (!inst.is_object() || !inst.contains("asset") || !inst["asset"].is_string()) {
      throw std::runtime_error(where + ": expected an object with an \"asset\" path");
    }
    const fs::path asset_path = (base / inst["asset"].get<std::string>()).lexically_normal();
    std::error_code ec;
    const fs::path key_path = fs::weakly_canonical(asset_path, ec);
    const std::string key = ec ? asset_path.string() : key_path.string();
    const imp_asset*& asset = opened[key];
    if (asset == nullptr) {
      out.assets.push_back(open_asset(asset_path.string()));
      asset = out.assets.back().get();
    }
    const std::array<float, 12> xform = instance_transform(inst, where);
    if (imp_scene_add_instance(out.scene.get(), asset, xform.data(), nullptr) != IMP_OK) {
      throw std::runtime_error(where + ": the transform must be finite and invertible");
    }
  }
  if (imp_scene_commit(out.scene.get()) != IMP_OK) {
    throw std::runtime_error(path + ": out of memory building the scene's BVH");
  }
  return out;
}

// ---- output ----------------------------------------------------------------------------

std::string format_results(const std::vector<float>& visibility,
                           const std::vector<uint32_t>& flags) {
  std::string out;
  out.resize(visibility.size() * 24);  // "0.123456789,31\n" is at most ~20 bytes
  char* p = out.data();
  char* const end = out.data() + out.size();
  for (size_t i = 0; i < visibility.size(); ++i) {
    // Shortest representation that reads back as the same float.
    p = std::to_chars(p, end, visibility[i]).ptr;
    *p++ = ',';
    p = std::to_chars(p, end, flags[i]).ptr;
    *p++ = '\n';
  }
  out.resize(static_cast<size_t>(p - out.data()));
  return out;
}

int run_query(const QueryOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  // Open first: a bad asset or scene is one error, reported before any input is read.
  AssetPtr asset;
  Scene scene;
  if (is_scene_path(o.target)) {
    scene = load_scene(o.target);
  } else {
    asset = open_asset(o.target);
  }

  const std::string source = o.in == "-" ? "<stdin>" : o.in;
  const std::vector<uint8_t> input = read_input(o.in);
  const ParsedQueries queries = parse_queries(
      std::string_view(reinterpret_cast<const char*>(input.data()), input.size()), source);
  if (queries.error_count > 0) {
    for (const std::string& e : queries.errors) std::fprintf(stderr, "%s\n", e.c_str());
    if (queries.error_count > queries.errors.size()) {
      std::fprintf(stderr, "%s: ... and %zu more errors\n", source.c_str(),
                   queries.error_count - queries.errors.size());
    }
    std::fprintf(stderr, "pcso query: %zu malformed line%s, no results written\n",
                 queries.error_count, queries.error_count == 1 ? "" : "s");
    return 1;
  }

  const size_t n = queries.shafts.size();
  std::vector<float> visibility(n);
  std::vector<uint32_t> flags(n);
  const imp_result r =
      asset ? imp_asset_query_batch(asset.get(), nullptr, queries.shafts.data(), n,
                                    visibility.data(), flags.data())
            : imp_scene_query_batch(scene.scene.get(), nullptr, queries.shafts.data(), n,
                                    visibility.data(), flags.data());
  if (r != IMP_OK) throw std::runtime_error(std::string("query failed: ") + imp_result_string(r));

  const std::string text = format_results(visibility, flags);
  if (o.out == "-") {
    if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() ||
        std::fflush(stdout) != 0) {
      throw std::runtime_error("<stdout>: write error");
    }
  } else {
    write_file_atomic(o.out, text.data(), text.size());
  }
  if (stderr_is_terminal()) {
    const double seconds = std::chrono::duration<double>(clock::now() - t0).count();
    std::fprintf(stderr, "pcso query: %zu queries in %.3f s\n", n, seconds);
  }
  return 0;
}

}  // namespace

void register_query(CLI::App& app, int* status) {
  auto opts = std::make_shared<QueryOptions>();
  CLI::App* cmd = app.add_subcommand(
      "query", "Shaft visibility against an impostor or a scene, for a CSV file of queries");
  cmd->add_option("target", opts->target, ".pcso asset, or scene .json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--in", opts->in,
                  "Queries, one `kind,ax,ay,az,ar,bx,by,bz,br` per line (default: stdin)");
  cmd->add_option("--out", opts->out,
                  "Results, one `visibility,flags` per line, written atomically (default: "
                  "stdout)");
  cmd->footer(
      "kind: p2p (ar = br = 0), p2c (ar = 0) or c2c; ar, br are ball radii. flags: the "
      "IMP_FLAG_* bits (1 culled, 2 no candidate plane, 4 wider than the pyramid, 8 end "
      "point inside a box, 16 short shaft). Malformed lines are all reported as FILE:LINE "
      "and nothing is written (exit status 1).");
  cmd->callback([opts, status] { *status = run_query(*opts); });
}

}  // namespace pcso::cli
