#include "incremental.h"

#include <cstdio>
#include <filesystem>
#include <system_error>

#include "asset_list.h"
#include "atomic_file.h"
#include "impostor/impostor.hpp"
#include "pcso_format.h"
#include "texel_encoding.h"

namespace pcso::batch {
namespace {

std::string text(uint32_t v) {
  return std::to_string(v);
}
std::string text(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", double(v));
  return buf;
}

template <typename T>
void compare(std::string& out, const char* name, T was, T now) {
  if (was == now) return;
  out += std::string(out.empty() ? "settings changed: " : ", ") + name + " " + text(was) + " -> " +
         text(now);
}

}  // namespace

uint32_t newest_minor(uint32_t major, bool depth) {
  if (major == 1) return PCSO_VERSION_1_MINOR;
  return depth ? PCSO_VERSION_2_MINOR : PCSO_VERSION_2_MINOR_NO_DEPTH;
}

std::string version_text(uint32_t major, uint32_t minor) {
  return std::to_string(major) + "." + std::to_string(minor);
}

bool read_output_record(const std::string& path, bool verify_payloads, OutputRecord* record,
                        std::string* why) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    *why = "new";
    return false;
  }
  imp_open_options options = imp_open_options_default();
  if (verify_payloads) options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_file(path, options);
  } catch (const impostor::Error& e) {
    *why = std::string("existing output does not open: ") + e.what();
    return false;
  }
  imp_asset_info info;
  const imp_result r = imp_asset_get_info(asset.get(), &info);
  if (r == IMP_OK) {
    record->version_major = info.version_major;
    record->version_minor = info.version_minor;
    record->file_size = info.file_size;
    record->source_hash = info.source_hash;
    record->triangle_count = info.triangle_count;
    record->planes = info.setting_planes;
    record->resolution = info.setting_resolution;
    record->levels = info.setting_levels;
    record->encoding = info.setting_encoding;
    record->supersample = info.setting_supersample;
    record->sigma_scale = info.sigma_scale;
  }
  if (r != IMP_OK) {
    *why = std::string("existing output: ") + imp_result_string(r);
    return false;
  }
  return true;
}

std::string stale_reason(const OutputRecord& record, const BakeSettings& settings,
                         eval::DepthMode depth, bool upgrade) {
  const uint32_t major = settings.format_major;
  // The minors asked for, [lowest, minor]: automatic in format 2 writes 2.1 or 2.2.
  const bool either = depth == eval::DepthMode::automatic && major >= 2;
  const uint32_t minor = newest_minor(major, depth == eval::DepthMode::on || either);
  const uint32_t lowest = either ? newest_minor(major, false) : minor;
  const bool older = record.version_major < major ||
                     (record.version_major == major && record.version_minor < lowest);
  const bool current = record.version_major == major && record.version_minor >= lowest &&
                       record.version_minor <= minor;
  const std::string asked =
      version_text(major, lowest) + (either ? " or " + version_text(major, minor) : "");
  if (!current && !(older && !upgrade)) {
    return "format version " + version_text(record.version_major, record.version_minor) + " -> " +
           asked;
  }
  const uint32_t levels =
      settings.levels ? settings.levels : default_level_count(settings.resolution);
  std::string out;
  compare(out, "planes", record.planes, settings.planes);
  compare(out, "resolution", record.resolution, settings.resolution);
  compare(out, "levels", record.levels, levels);
  if (record.encoding != settings.encoding) {
    out += std::string(out.empty() ? "settings changed: " : ", ") + "encoding " +
           encoding_name(record.encoding) + " -> " + encoding_name(settings.encoding);
    // An older file kept for its version is rebaked for the newer format's default encoding,
    // into the newer format: say so, and how to keep it.
    if (older && settings.encoding == default_encoding(major)) {
      out += std::string(" (") + encoding_name(settings.encoding) + " is the default of format " +
             std::to_string(major) + "; this " +
             version_text(record.version_major, record.version_minor) + " file is rebaked as " +
             asked + ", --encoding " + encoding_name(record.encoding) + " would keep it)";
    }
  }
  compare(out, "supersample", record.supersample, settings.supersample);
  // The header stores the float the baker was given, so exact comparison is the right one.
  compare(out, "sigma_scale", record.sigma_scale, settings.sigma_scale);
  return out;
}

std::optional<uint64_t> single_file_source_hash(const std::string& mesh_path, uint64_t max_bytes) {
  const std::string ext = lower_extension(mesh_path);
  if (!is_mesh_path(mesh_path) || ext == ".gltf" || ext == ".glb") return std::nullopt;
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(mesh_path, ec);
  if (ec || size > max_bytes) return std::nullopt;
  try {
    const std::vector<uint8_t> bytes = read_file(mesh_path);
    return imp_checksum64(bytes.data(), bytes.size(), 0);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace pcso::batch
