// Loading a mesh file into the baker's triangle soup.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "mesh.h"

namespace pcso {

// What one mesh may make the loader read and keep. The defaults are far above any mesh an
// impostor needs, and they bound the loader's memory: every reader allocates in proportion to
// the bytes it was given (docs/robustness.md measures the multiple), so a file that claims
// 10^9 triangles in a small file fails on its claim, and one that really holds them fails on
// its size, before it is read.
struct LoadLimits {
  // Bytes of the main file plus every glTF external buffer it reads (default 2 GiB).
  uint64_t max_file_bytes = uint64_t(1) << 31;
  // Triangles after triangulation and glTF instancing (default 2^26, about 67 million).
  uint64_t max_triangles = uint64_t(1) << 26;
};

// Loads the mesh at `path`, picking the parser by extension (case-insensitive):
//   .obj            Wavefront OBJ (v and f records; polygons fan-triangulated)
//   .ply            PLY 1.0, ASCII and binary (both endiannesses); faces and tristrips
//   .off            Object File Format, ASCII (OFF, COFF, NOFF, STOFF variants)
//   .stl            STL, ASCII and binary
//   .gltf / .glb    glTF 2.0: the default scene, with node transforms applied
// and then validates it (validate_mesh): the result has at least one triangle, every index in
// range, every position finite, no zero-area triangle and no unreferenced vertex.
//
// source_name is the file name without its directory; source_hash is imp_checksum64 (XXH64)
// of the file's bytes with seed 0, chained over any further file the load read (glTF external
// buffers, each seeded with the hash so far).
//
// Throws InputError, whose what() starts with the file name (and the line for text formats),
// for every problem with the input, including an unknown extension and failures inside
// third-party parsers. Safe for untrusted input: sizes claimed by a file are checked against
// the file's size before anything is allocated, and `limits` are enforced. Thread-safe: loads
// may run concurrently.
LoadedMesh load_mesh(const std::string& path, const LoadLimits& limits = {});

// load_mesh() of a file held in memory: `bytes` is the whole content of a file called `name`,
// whose extension picks the parser and whose file name (without directory) becomes
// source_name. Nothing is read from disk: a .gltf must carry its buffers as data URIs (a .glb
// in its BIN chunk); a reference to an external buffer fails the load. For callers that hold
// the bytes already, and for the fuzz harnesses (tests/fuzz/).
LoadedMesh load_mesh_from_memory(const std::string& name, std::string_view bytes,
                                 const LoadLimits& limits = {});

}  // namespace pcso
