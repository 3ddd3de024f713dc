// Loading a mesh file into the baker's triangle soup.
#pragma once

#include <string>

#include "mesh.h"

namespace pcso {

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
// the file's size before anything is allocated. Thread-safe: loads may run concurrently.
LoadedMesh load_mesh(const std::string& path);

}  // namespace pcso
