// Internal to the mesh loaders: one reader per file format. load_mesh() (mesh_loader.h) is
// the public entry point; it reads the file once, hashes it, picks a reader by extension and
// validates the result.
//
// Contract of every reader:
// - `bytes` is the whole main file; `file_name` (no directory) starts every error message.
// - The result is a raw triangle soup: polygons fan-triangulated, indices already checked
//   against the vertex count, no other cleaning (validate_mesh() drops degenerate triangles).
// - stats.triangles_read counts the triangles produced; anything else the reader skipped is
//   counted in stats or reported in stats.warnings, never dropped silently.
// - Problems with the input throw InputError. A reader allocates in proportion to the bytes
//   it was given, never to a count claimed by the file, so a lying header fails fast.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "mesh.h"
#include "mesh_loader.h"

namespace pcso::detail {

// source_hash of LoadedMesh: XXH64 (imp_checksum64) of the main file with seed 0, then of
// every further file the load read (glTF external buffers), each seeded with the hash so far.
// A single-file mesh therefore hashes to the plain XXH64 of its bytes (`xxh64sum` agrees).
class SourceHash {
 public:
  void add(const void* data, size_t size);
  uint64_t value() const { return value_; }

 private:
  uint64_t value_ = 0;
  bool first_ = true;
};

// Whole-file read; throws InputError (naming `file_name`) when the file cannot be read or
// holds more than `max_bytes` (checked before anything is read).
std::string read_file_bytes(const std::string& path, const std::string& file_name,
                            uint64_t max_bytes);

Mesh read_obj(const std::string& file_name, std::string_view bytes, LoadStats& stats);
Mesh read_ply(const std::string& file_name, std::string_view bytes, LoadStats& stats);
Mesh read_off(const std::string& file_name, std::string_view bytes, LoadStats& stats);
Mesh read_stl(const std::string& file_name, std::string_view bytes, LoadStats& stats);

// `path` locates external buffers (relative URIs resolve against its directory); an empty
// `path` (a load from memory) refuses them. Each one read is added to `hash`; with the main
// file they must fit in limits.max_file_bytes, and node instancing stops at
// limits.max_triangles (it multiplies triangles without more bytes). `binary` selects .glb.
Mesh read_gltf(const std::string& path, const std::string& file_name, std::string_view bytes,
               bool binary, const LoadLimits& limits, LoadStats& stats, SourceHash& hash);

}  // namespace pcso::detail
