// What a batch bakes: one entry per mesh, found by walking directories or read from a
// manifest, each with its output path in the mirror tree and its bake settings.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "bake.h"

namespace pcso::batch {

// A problem with the batch's own inputs (a missing directory, a manifest syntax error): the
// command reports it as a usage error (exit status 2) before anything is baked. Per-mesh
// problems are never thrown: they become failed entries of the report.
class BatchInputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct BatchAsset {
  std::string mesh;      // path of the mesh file, as it is opened
  std::string relative;  // mesh path relative to its input root, '/'-separated: the shard key
  std::string output;    // .pcso path; empty until assign_outputs() (or a manifest output=)
  BakeSettings settings;
  std::string error;  // non-empty: the entry cannot be baked as listed (reported as failed)
};

// The extension of `path` in lower case, with its dot (".obj").
std::string lower_extension(const std::filesystem::path& path);

// True for the mesh extensions load_mesh() reads (.obj .ply .off .stl .gltf .glb, any case).
bool is_mesh_path(const std::filesystem::path& path);

// A directory is walked recursively for mesh files (glTF .bin buffers and other files are
// not assets); `relative` is the path below the directory. A file is one asset whose
// `relative` is its file name. Entries come out sorted by `relative`, so every run and every
// shard sees the same list whatever order the file system lists them in. Throws
// BatchInputError when the path does not exist or is a file of another type.
std::vector<BatchAsset> scan_input(const std::string& path, const BakeSettings& settings);

// Reads a manifest. JSON when the first non-blank character is '{':
//   {"defaults": {"planes": 32}, "assets": [{"mesh": "trees/oak.obj", "resolution": 128}]}
// otherwise text, one mesh per line with optional key=value settings, '#' comments and
// double quotes around a path that contains blanks or '#':
//   trees/oak.obj planes=32 resolution=128   # the hero tree
// Keys: planes resolution levels encoding supersample sigma_scale (settings, defaulting to
// `defaults` and the manifest's "defaults") and output (the .pcso path, relative to the
// output directory). Mesh paths are relative to the manifest's directory, and so is
// `relative` (an entry outside that directory needs an explicit output). Values are checked
// for syntax here (BatchInputError naming the file and line or entry); their ranges are
// checked by the baker, so an out-of-range value fails that asset alone.
std::vector<BatchAsset> read_manifest(const std::string& manifest_path,
                                      const BakeSettings& defaults);

// Parses a plain decimal number, digits only (no sign, blank or exponent), below 10^9: the
// strict reading of manifest values and shard variables, where a typo must stop the batch
// rather than bake the wrong thing. False for anything else.
bool parse_decimal(const std::string& text, uint32_t* out);

// Sets one setting from its manifest spelling ("planes", "32"). Throws std::invalid_argument
// for an unknown key or a value that is not a number (or not an encoding name).
void apply_setting(BakeSettings& settings, const std::string& key, const std::string& value);

// Gives every entry without one its output path, `out_dir/<relative dir>/<stem>.pcso`, and
// marks every entry whose output another entry also claims as failed, naming the others, so
// that both are reported rather than one silently overwriting the other. Run it on the whole
// list, before sharding: every shard then agrees on which entries collide.
void assign_outputs(std::vector<BatchAsset>& assets, const std::string& out_dir);

}  // namespace pcso::batch
