// Deciding whether an existing .pcso is still the bake of its mesh. Everything needed is in
// the file itself (format version, bake settings, source hash), so there is no side database
// to lose or to get out of step with the outputs.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "bake.h"
#include "depth_choice.h"

namespace pcso::batch {

// The minor version of format `major` the baker writes (2.2 with depth, 2.1 without), and
// "M.m".
uint32_t newest_minor(uint32_t major, bool depth);
std::string version_text(uint32_t major, uint32_t minor);

// What an existing output says about how it was made.
struct OutputRecord {
  uint32_t version_major = 0, version_minor = 0;
  uint64_t file_size = 0;
  uint64_t source_hash = 0;
  uint64_t triangle_count = 0;
  uint32_t planes = 0, resolution = 0, levels = 0, encoding = 0, supersample = 0;
  float sigma_scale = 0;
};

// Opens `path` with libimpostor (records checksum and every structural check; with
// `verify_payloads` also every payload checksum) and reads its record. Returns false and sets
// `*why` when there is no file or it does not open: such an output is rebuilt.
bool read_output_record(const std::string& path, bool verify_payloads, OutputRecord* record,
                        std::string* why);

// Why `record` was not made with the format version, `settings` and depth mode asked for
// (levels resolved as the baker resolves 0), e.g. "settings changed: planes 16 -> 32"; empty when
// they match. The depth mode asks for a minor: off 2.1, on 2.2, automatic either (the choice
// is a deterministic function of the mesh and the settings compared here, so a file baked
// with them is the file a rebake would write; a file says nothing of the mode it was baked
// with, so a 2.1 or 2.2 file baked with --no-depth or --depth counts as current too). A file of
// an older version than the oldest minor asked for (a 1.0 or 2.0 file when 2.1 is asked for, a
// 2.1 file for --depth) is still up to date unless `upgrade` is set; any other version
// difference (a newer minor, or a newer major than asked for) is stale. The source hash is
// compared separately, since computing it needs the mesh file.
std::string stale_reason(const OutputRecord& record, const BakeSettings& settings,
                         eval::DepthMode depth, bool upgrade = false);

// load_mesh()'s source_hash of `mesh_path` without parsing it, for formats whose hash covers
// the one file alone (OBJ, PLY, OFF, STL): hashing bytes is far cheaper than parsing them.
// nullopt for glTF (external buffers join the hash, so only the loader knows which files it
// read), for a file over `max_bytes` (the loader's LoadLimits::max_file_bytes: it is not read
// into memory here either) and when the file cannot be read; the loader then reports why.
std::optional<uint64_t> single_file_source_hash(const std::string& mesh_path, uint64_t max_bytes);

}  // namespace pcso::batch
