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
#include <utility>
#include <vector>

#include "atomic_file.h"
#include "commands.h"
#include "impostor/impostor.hpp"
#include "text_scan.h"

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

inline bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

std::string_view trim(std::string_view s) {
  const char* b = s.data();
  const char* e = b + s.size();
  while (b != e && is_blank(*b)) ++b;
  while (e != b && (is_blank(e[-1]) || e[-1] == '\r')) --e;
  return std::string_view(b, size_t(e - b));
}

// A finite float, the whole field (blanks around it allowed): text_scan's from_chars parser,
// no locale, no allocation; a leading '+' is accepted.
bool parse_float(std::string_view field, float& out) {
  return detail::parse_number(trim(field), out) && std::isfinite(out);
}

constexpr size_t kFields = 9;  // kind,ax,ay,az,ar,bx,by,bz,br

// Splits a line at its commas into `fields` (the first kFields of them); returns how many
// fields the line has.
size_t split_fields(std::string_view line, std::string_view (&fields)[kFields]) {
  size_t count = 0;
  const char* start = line.data();
  const char* const end = start + line.size();
  for (const char* p = start; p != end; ++p) {
    if (*p != ',') continue;
    if (count < kFields) fields[count] = std::string_view(start, size_t(p - start));
    ++count;
    start = p + 1;
  }
  if (count < kFields) fields[count] = std::string_view(start, size_t(end - start));
  return count + 1;
}

enum class ShaftKind { p2p, p2c, c2c };

bool shaft_kind(std::string_view name, ShaftKind& kind) {
  if (name == "p2p") {
    kind = ShaftKind::p2p;
  } else if (name == "p2c") {
    kind = ShaftKind::p2c;
  } else if (name == "c2c") {
    kind = ShaftKind::c2c;
  } else {
    return false;
  }
  return true;
}

// The kind and the eight numbers of a well-formed line in one pass: each number is read
// where the previous field ended (the parser stops at the comma, which no number contains).
// Accepts exactly the lines read_fields accepts, with the same values; false for anything
// else, which read_fields then explains.
bool read_fields_fast(std::string_view content, ShaftKind& kind, float (&v)[8]) {
  const char* p = content.data();
  const char* const end = p + content.size();
  const char* comma = static_cast<const char*>(std::memchr(p, ',', content.size()));
  if (comma == nullptr || !shaft_kind(trim(std::string_view(p, size_t(comma - p))), kind)) {
    return false;
  }
  p = comma + 1;
  for (int i = 0; i < 8; ++i) {
    while (p != end && is_blank(*p)) ++p;
    if (p != end && *p == '+') ++p;
    const auto [next, ec] = detail::float_from_chars(p, end, v[i]);
    if (ec != std::errc() || next == p || !std::isfinite(v[i])) return false;
    p = next;
    while (p != end && (is_blank(*p) || *p == '\r')) ++p;
    if (i < 7) {
      if (p == end || *p != ',') return false;
      ++p;
    }
  }
  return p == end;
}

// Field by field: the kind and the eight numbers, or the message of what is wrong.
std::string read_fields(std::string_view content, ShaftKind& kind, float (&v)[8]) {
  std::string_view fields[kFields];
  const size_t count = split_fields(content, fields);
  if (count != kFields) return "expected 9 fields, got " + std::to_string(count);
  const std::string_view kind_name = trim(fields[0]);
  if (!shaft_kind(kind_name, kind)) {
    return "unknown kind '" + std::string(kind_name) + "' (expected p2p, p2c or c2c)";
  }
  static const char* const kNames[8] = {"ax", "ay", "az", "ar", "bx", "by", "bz", "br"};
  for (int i = 0; i < 8; ++i) {
    if (!parse_float(fields[i + 1], v[i])) {
      return std::string("field ") + kNames[i] + ": '" + std::string(trim(fields[i + 1])) +
             "' is not a finite number";
    }
  }
  return std::string();
}

// The shaft of one query line's content (trimmed, not a comment), or the message of what is
// wrong with it (empty on success).
std::string parse_shaft(std::string_view content, imp_shaft& s) {
  ShaftKind kind = ShaftKind::p2p;
  float v[8];
  if (!read_fields_fast(content, kind, v)) {
    if (std::string message = read_fields(content, kind, v); !message.empty()) return message;
  }
  const float a[3] = {v[0], v[1], v[2]}, b[3] = {v[4], v[5], v[6]};
  const float ar = v[3], br = v[7];
  if (ar < 0.0f || br < 0.0f) return "radii must be >= 0";
  if (kind == ShaftKind::p2p && (ar != 0.0f || br != 0.0f)) {
    return "p2p joins two points: ar and br must be 0 (use p2c or c2c for balls)";
  }
  if (kind == ShaftKind::p2c && ar != 0.0f) {
    return "p2c starts at a point: ar must be 0 (use c2c for two balls)";
  }
  imp_result r;
  if (kind == ShaftKind::p2p) {
    r = imp_shaft_point_to_point(a, b, &s);
  } else if (kind == ShaftKind::p2c) {
    r = imp_shaft_point_to_sphere(a, b, br, &s);
  } else {
    r = imp_shaft_sphere_to_sphere(a, ar, b, br, &s);
  }
  if (r != IMP_OK) return "no shaft between these ends (a and b coincide, or too far apart)";
  return std::string();
}

// ---- scenes ----------------------------------------------------------------------------

impostor::Asset open_asset(const std::string& path) {
  try {
    return impostor::Asset::open_file(path);
  } catch (const impostor::Error& e) {
    throw std::runtime_error(e.what());
  }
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
  std::vector<impostor::Asset> assets;  // each file once
  impostor::Scene scene;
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

// ---- queries and output -----------------------------------------------------------------

// What is queried: one asset (in its object space) or a scene.
struct Target {
  impostor::Asset asset;
  Scene scene;
};

// Parses the input line by line and answers its shafts in chunks as they fill, appending one
// `visibility,flags` line per query to a single output buffer. After the first malformed
// line it only checks the rest: the results are then never used.
class QueryRun {
 public:
  QueryRun(const Target& target, std::string source)
      : target_(target), source_(std::move(source)), visibility_(kChunk), flags_(kChunk) {
    chunk_.reserve(kChunk);
  }

  void add_text(std::string_view text) {
    results_.reserve(results_.size() + text.size() / 4);  // a result is ~1/4 of its line
    detail::LineScanner lines(text);
    for (std::string_view line; lines.next(line);) add_line(line);
    answer_chunk();
  }

  size_t query_count() const { return queries_; }
  size_t error_count() const { return error_count_; }
  const std::vector<std::string>& errors() const { return errors_; }  // the first of them
  const std::string& results() const { return results_; }

 private:
  static constexpr size_t kChunk = 4096;

  void add_line(std::string_view line) {
    ++line_number_;
    const std::string_view content = trim(line);
    if (content.empty() || content[0] == '#') return;
    if (header_ok_ && content.substr(0, 4) == "kind") {  // column names
      header_ok_ = false;
      return;
    }
    header_ok_ = false;
    imp_shaft& s = chunk_.emplace_back();
    if (const std::string message = parse_shaft(content, s); !message.empty()) {
      chunk_.pop_back();
      if (errors_.size() < kMaxReportedErrors) {
        errors_.push_back(source_ + ":" + std::to_string(line_number_) + ": " + message);
      }
      ++error_count_;
      return;
    }
    ++queries_;
    if (chunk_.size() == kChunk) answer_chunk();
  }

  void answer_chunk() {
    const size_t n = chunk_.size();
    if (n == 0 || error_count_ > 0) {
      chunk_.clear();
      return;
    }
    const imp_result r =
        target_.asset ? imp_asset_query_batch(target_.asset.get(), nullptr, chunk_.data(), n,
                                              visibility_.data(), flags_.data())
                      : imp_scene_query_batch(target_.scene.scene.get(), nullptr, chunk_.data(), n,
                                              visibility_.data(), flags_.data());
    if (r != IMP_OK) throw std::runtime_error(std::string("query failed: ") + imp_result_string(r));
    chunk_.clear();
    // "0.123456789,31\n" is at most ~20 bytes.
    const size_t used = results_.size();
    results_.resize(used + n * 24);
    char* p = results_.data() + used;
    char* const end = results_.data() + results_.size();
    for (size_t i = 0; i < n; ++i) {
      // Shortest representation that reads back as the same float.
      p = std::to_chars(p, end, visibility_[i]).ptr;
      *p++ = ',';
      p = std::to_chars(p, end, flags_[i]).ptr;
      *p++ = '\n';
    }
    results_.resize(static_cast<size_t>(p - results_.data()));
  }

  const Target& target_;
  const std::string source_;
  size_t line_number_ = 0;
  bool header_ok_ = true;  // a header line may still come
  std::vector<imp_shaft> chunk_;
  std::vector<float> visibility_;
  std::vector<uint32_t> flags_;
  std::string results_;
  size_t queries_ = 0, error_count_ = 0;
  std::vector<std::string> errors_;  // "FILE:LINE: message", the first kMaxReportedErrors
};

int run_query(const QueryOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  // Open first: a bad asset or scene is one error, reported before any input is read.
  Target target;
  if (is_scene_path(o.target)) {
    target.scene = load_scene(o.target);
  } else {
    target.asset = open_asset(o.target);
  }

  const std::string source = o.in == "-" ? "<stdin>" : o.in;
  QueryRun run(target, source);
  {
    const std::vector<uint8_t> input = read_input(o.in);
    run.add_text(std::string_view(reinterpret_cast<const char*>(input.data()), input.size()));
  }
  if (run.error_count() > 0) {
    for (const std::string& e : run.errors()) std::fprintf(stderr, "%s\n", e.c_str());
    if (run.error_count() > run.errors().size()) {
      std::fprintf(stderr, "%s: ... and %zu more errors\n", source.c_str(),
                   run.error_count() - run.errors().size());
    }
    std::fprintf(stderr, "pcso query: %zu malformed line%s, no results written\n",
                 run.error_count(), run.error_count() == 1 ? "" : "s");
    return 1;
  }

  const std::string& text = run.results();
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
    std::fprintf(stderr, "pcso query: %zu queries in %.3f s\n", run.query_count(), seconds);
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
