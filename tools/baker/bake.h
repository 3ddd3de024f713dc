// Baking: a validated mesh in, the bytes of a .pcso impostor out (format/SPEC.md).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mesh.h"
#include "mesh_loader.h"
#include "pcso_format.h"
#include "pcso_writer.h"

namespace pcso {

struct BakeSettings {
  uint32_t planes = 144;     // plane count P (docs/results.md: why 144 x 64)
  uint32_t resolution = 64;  // level-0 texels along the longer side of each plane's extent
  uint32_t levels = 0;       // levels per plane; 0 = enough for shafts as wide as the object
  uint32_t encoding = PCSO_ENCODING_BC4;  // default_encoding(format_major)
  uint32_t supersample = 16;  // rasterizer sub-rows per texel (coverage is exact along rows)
  float sigma_scale = 0.5f;   // sigma_i = sigma_scale * R_i
  int threads = 0;            // worker threads, 0 = all cores; output does not depend on it
  // A hierarchical impostor: the triangles split top-down until a node holds at most
  // `leaf_triangles` (0: one node, the whole mesh) or is `max_depth` deep; an interior node
  // answers shafts whose footprint radius reaches cutover_fraction x its diagonal.
  uint32_t leaf_triangles = 0;
  uint32_t max_depth = 16;
  float cutover_fraction = 0.25f;
  // Also the mean occluder depth per texel and level (BakedPlane::depth): the file's depth
  // channel (format 2.2; without it the baker writes 2.1), which the EXR view holds too. It
  // moves each plane's read to where the shaft meets the occluders (far-field error down by a
  // quarter to two thirds) but costs about three times the instructions per query and a fifth
  // to a third more bytes. The baker does what this says; the tools' default (`pcso bake`,
  // `pcso batch`, the Python module) measures per asset whether the file without depth meets
  // the accuracy budget and keeps the depth only where it does not (tools/eval/depth_choice.h).
  bool depth = false;
  uint32_t format_major = PCSO_VERSION_MAJOR;  // 2: the node tree; 1: for 1.0 readers
  LoadLimits load_limits;  // what bake_file's mesh may make the loader read (mesh_loader.h)
};

// The default texel encoding of a file format: bc4 in 2.0 (docs/results.md: the same far-field
// accuracy as unorm8 at a third of the bytes), unorm8 in 1.0 (which has no bc4).
inline uint32_t default_encoding(uint32_t format_major) {
  return format_major >= 2 ? PCSO_ENCODING_BC4 : PCSO_ENCODING_UNORM8;
}

// The level count `levels = 0` resolves to for a resolution.
uint32_t default_level_count(uint32_t resolution);

// Bakes `mesh` (already validated) into its node tree, in memory (the planes of every node
// and their pyramids). Deterministic whatever `settings.threads` is.
BakedImpostor bake_nodes(const LoadedMesh& mesh, const BakeSettings& settings);

// Adds the depth channel (BakedPlane::depth) to `impostor`, a bake_nodes of `mesh` with
// `settings` without depth: the result is bake_nodes with settings.depth set, value for value,
// without rasterizing the coverage again (except for the nodes that store no level 0). For
// deciding after the bake whether the depth is worth its cost. Throws std::invalid_argument
// when `impostor` has another node count than the bake of these settings.
void add_depth(const LoadedMesh& mesh, const BakeSettings& settings, BakedImpostor& impostor);

// Bakes `mesh` (already validated) into a complete .pcso file image. Deterministic: the
// same mesh and settings give the same bytes whatever `settings.threads` is.
std::vector<uint8_t> bake_impostor(const LoadedMesh& mesh, const BakeSettings& settings);

struct BakeReport {
  std::string input, output;
  uint64_t triangles = 0, degenerate = 0;
  uint32_t skipped_primitives = 0;
  uint32_t planes = 0, levels = 0;
  uint64_t bytes = 0;
  double seconds = 0;
  float covering_similarity = 0;
};

// The report of a bake of `mesh` (read from `mesh_path`) into the file image `bytes`
// (bake_impostor's output for `settings`), written to `out_path`; `seconds` as measured.
BakeReport bake_report(const std::string& mesh_path, const std::string& out_path,
                       const LoadedMesh& mesh, const BakeSettings& settings,
                       const std::vector<uint8_t>& bytes, double seconds);

// What makes a file image of a mesh and settings: bake_impostor, or a step that decides more
// (tools/eval/depth_choice.h chooses the depth channel by measurement).
using ImpostorBaker =
    std::function<std::vector<uint8_t>(const LoadedMesh& mesh, const BakeSettings& settings)>;

// Bakes `mesh` (already validated: validate_mesh) with `baker` (bake_impostor when empty) and
// writes `out_path` atomically; the report's input is `input_name`. For meshes that come from
// memory (the Python module's numpy arrays) rather than a file. Throws as bake_file.
BakeReport bake_mesh_file(const LoadedMesh& mesh, const std::string& input_name,
                          const std::string& out_path, const BakeSettings& settings,
                          const ImpostorBaker& baker = {});

// Loads, validates and bakes `mesh_path` (with `baker`, bake_impostor when empty), then writes
// `out_path` atomically. Throws InputError (bad mesh) or std::runtime_error (I/O); on any error
// no output file is left.
BakeReport bake_file(const std::string& mesh_path, const std::string& out_path,
                     const BakeSettings& settings, const ImpostorBaker& baker = {});

}  // namespace pcso
