#include "asset_list.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>

#include "texel_encoding.h"

namespace pcso::batch {
namespace fs = std::filesystem;

namespace {

// Sorting by `relative` keeps the list independent of directory listing order; the mesh path
// breaks ties between inputs that share a relative path (they collide in assign_outputs).
void sort_assets(std::vector<BatchAsset>& assets) {
  std::sort(assets.begin(), assets.end(), [](const BatchAsset& a, const BatchAsset& b) {
    return a.relative != b.relative ? a.relative < b.relative : a.mesh < b.mesh;
  });
}

uint32_t parse_uint(const std::string& key, const std::string& value) {
  uint32_t n = 0;
  if (!parse_decimal(value, &n)) {
    throw std::invalid_argument(key + " must be a non-negative integer, got '" + value + "'");
  }
  return n;
}

float parse_float(const std::string& key, const std::string& value) {
  errno = 0;
  char* end = nullptr;
  const float f = std::strtof(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || errno == ERANGE) {
    throw std::invalid_argument(key + " must be a number, got '" + value + "'");
  }
  return f;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BatchInputError(path + ": cannot open the manifest");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw BatchInputError(path + ": cannot read the manifest");
  return s.str();
}

// The entry for mesh path `mesh` as written in a manifest in directory `base`.
BatchAsset manifest_entry(const fs::path& base, const std::string& mesh,
                          const BakeSettings& settings) {
  BatchAsset a;
  const fs::path p = fs::path(mesh).is_absolute() ? fs::path(mesh) : base / mesh;
  a.mesh = p.lexically_normal().string();
  a.relative = fs::path(a.mesh).lexically_relative(base.lexically_normal()).generic_string();
  if (a.relative.empty()) a.relative = fs::path(a.mesh).generic_string();
  a.settings = settings;
  return a;
}

// One text line: a path (quoted or not), then key=value tokens, then an optional comment.
std::vector<std::string> split_line(const std::string& line, const std::string& where) {
  std::vector<std::string> tokens;
  size_t i = 0;
  while (i < line.size()) {
    if (std::isspace(static_cast<unsigned char>(line[i]))) {
      ++i;
      continue;
    }
    if (line[i] == '#') break;
    std::string token;
    if (line[i] == '"') {
      const size_t close = line.find('"', i + 1);
      if (close == std::string::npos) throw BatchInputError(where + ": unterminated quote");
      token = line.substr(i + 1, close - i - 1);
      i = close + 1;
    } else {
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) {
        token += line[i++];
      }
    }
    tokens.push_back(token);
  }
  return tokens;
}

std::vector<BatchAsset> read_text_manifest(const std::string& path, const std::string& text,
                                           const fs::path& base, const BakeSettings& defaults) {
  std::vector<BatchAsset> assets;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();  // manifests edited on Windows
    const std::string where = path + ":" + std::to_string(number);
    const std::vector<std::string> tokens = split_line(line, where);
    if (tokens.empty()) continue;
    BatchAsset a = manifest_entry(base, tokens[0], defaults);
    for (size_t t = 1; t < tokens.size(); ++t) {
      const size_t eq = tokens[t].find('=');
      if (eq == std::string::npos || eq == 0) {
        throw BatchInputError(where + ": expected key=value after the mesh path, got '" +
                              tokens[t] + "'");
      }
      const std::string key = tokens[t].substr(0, eq), value = tokens[t].substr(eq + 1);
      try {
        if (key == "output") {
          a.output = value;
        } else {
          apply_setting(a.settings, key, value);
        }
      } catch (const std::invalid_argument& e) {
        throw BatchInputError(where + ": " + e.what());
      }
    }
    assets.push_back(std::move(a));
  }
  return assets;
}

// JSON values reach apply_setting in their text spelling, so both formats share one parser.
std::string json_value_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return v.dump();
  throw std::invalid_argument("must be a number or a string, got " + v.dump());
}

void apply_json_settings(BakeSettings& s, const nlohmann::json& object, const std::string& where,
                         std::string* output) {
  for (const auto& [key, value] : object.items()) {
    if (key == "mesh") continue;
    try {
      if (key == "output" && output) {
        *output = json_value_text(value);
      } else {
        apply_setting(s, key, json_value_text(value));
      }
    } catch (const std::invalid_argument& e) {
      throw BatchInputError(where + ": " + key + ": " + e.what());
    }
  }
}

std::vector<BatchAsset> read_json_manifest(const std::string& path, const std::string& text,
                                           const fs::path& base, BakeSettings defaults) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw BatchInputError(path + ": " + e.what());
  }
  if (!doc.is_object() || !doc.contains("assets") || !doc["assets"].is_array()) {
    throw BatchInputError(path + ": expected an object with an \"assets\" array");
  }
  if (doc.contains("defaults")) {
    if (!doc["defaults"].is_object())
      throw BatchInputError(path + ": \"defaults\" must be an object");
    apply_json_settings(defaults, doc["defaults"], path + ": defaults", nullptr);
  }
  std::vector<BatchAsset> assets;
  const nlohmann::json& list = doc["assets"];
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = path + ": assets[" + std::to_string(i) + "]";
    const nlohmann::json& entry = list[i];
    if (entry.is_string()) {  // a bare path, with the defaults
      assets.push_back(manifest_entry(base, entry.get<std::string>(), defaults));
      continue;
    }
    if (!entry.is_object() || !entry.contains("mesh") || !entry["mesh"].is_string()) {
      throw BatchInputError(where + ": expected an object with a \"mesh\" path");
    }
    BatchAsset a = manifest_entry(base, entry["mesh"].get<std::string>(), defaults);
    apply_json_settings(a.settings, entry, where, &a.output);
    assets.push_back(std::move(a));
  }
  return assets;
}

}  // namespace

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

bool parse_decimal(const std::string& text, uint32_t* out) {
  if (text.empty() || text.size() > 9 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  *out = uint32_t(std::stoul(text));
  return true;
}

bool is_mesh_path(const fs::path& path) {
  const std::string ext = lower_extension(path);
  return ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl" || ext == ".gltf" ||
         ext == ".glb";
}

std::vector<BatchAsset> scan_input(const std::string& path, const BakeSettings& settings) {
  std::error_code ec;
  const fs::path root = fs::path(path).lexically_normal();
  const fs::file_status st = fs::status(root, ec);
  if (ec || !fs::exists(st)) throw BatchInputError(path + ": no such file or directory");
  std::vector<BatchAsset> assets;
  if (fs::is_regular_file(st)) {
    if (!is_mesh_path(root)) {
      throw BatchInputError(path + ": not a mesh file (.obj .ply .off .stl .gltf .glb)");
    }
    assets.push_back({root.string(), root.filename().generic_string(), "", settings, ""});
    return assets;
  }
  if (!fs::is_directory(st)) throw BatchInputError(path + ": neither a file nor a directory");
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
  if (ec) throw BatchInputError(path + ": cannot list: " + ec.message());
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) throw BatchInputError(path + ": cannot list: " + ec.message());
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec) || !is_mesh_path(it->path())) continue;
    assets.push_back({it->path().string(), it->path().lexically_relative(root).generic_string(), "",
                      settings, ""});
  }
  sort_assets(assets);
  return assets;
}

std::vector<BatchAsset> read_manifest(const std::string& manifest_path,
                                      const BakeSettings& defaults) {
  const std::string text = read_text(manifest_path);
  fs::path base = fs::path(manifest_path).parent_path();
  if (base.empty()) base = ".";
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') {
    return read_json_manifest(manifest_path, text, base, defaults);
  }
  return read_text_manifest(manifest_path, text, base, defaults);
}

void apply_setting(BakeSettings& s, const std::string& key, const std::string& value) {
  if (key == "planes") {
    s.planes = parse_uint(key, value);
  } else if (key == "resolution") {
    s.resolution = parse_uint(key, value);
  } else if (key == "levels") {
    s.levels = parse_uint(key, value);
  } else if (key == "supersample") {
    s.supersample = parse_uint(key, value);
  } else if (key == "sigma_scale" || key == "sigma-scale") {
    s.sigma_scale = parse_float(key, value);
  } else if (key == "encoding") {
    s.encoding = encoding_from_name(value);
    if (s.encoding == 0) {
      throw std::invalid_argument("unknown encoding '" + value +
                                  "' (unorm8, unorm16, half, float, bc4)");
    }
  } else {
    throw std::invalid_argument("unknown key '" + key +
                                "' (planes, resolution, levels, encoding, supersample, "
                                "sigma_scale, output)");
  }
}

void assign_outputs(std::vector<BatchAsset>& assets, const std::string& out_dir) {
  const fs::path root(out_dir);
  for (BatchAsset& a : assets) {
    if (!a.output.empty()) {
      const fs::path given(a.output);
      a.output = (given.is_absolute() ? given : root / given).lexically_normal().string();
      continue;
    }
    const fs::path rel(a.relative);
    if (rel.is_absolute() || (!rel.empty() && *rel.begin() == "..")) {
      a.error = a.mesh +
                " lies outside its manifest's directory, so it has no place in the "
                "mirror tree: give it an output";
      continue;
    }
    a.output = (root / rel).replace_extension(".pcso").lexically_normal().string();
  }
  std::map<std::string, std::vector<size_t>> claims;
  for (size_t i = 0; i < assets.size(); ++i) {
    if (!assets[i].output.empty()) claims[assets[i].output].push_back(i);
  }
  for (const auto& [output, owners] : claims) {
    if (owners.size() < 2) continue;
    for (size_t i : owners) {
      std::string others;
      for (size_t j : owners) {
        if (j != i) others += (others.empty() ? "" : ", ") + assets[j].mesh;
      }
      assets[i].error = "output " + output + " is also the output of " + others +
                        "; rename one of them or give each an output in a manifest";
    }
  }
}

}  // namespace pcso::batch
