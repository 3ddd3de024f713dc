// The baker's in-memory mesh: an indexed triangle soup in object space, plus what loading
// it found. Every loader produces this; validation and baking consume it.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "vec3.h"

namespace pcso {

struct Mesh {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
};

// What a load saw, so that no triangle is lost silently.
struct LoadStats {
  uint64_t triangles_read = 0;      // triangles produced by the parser (after triangulation)
  uint64_t degenerate_dropped = 0;  // zero-area triangles removed by validation
  uint32_t primitives_skipped = 0;  // glTF points/lines primitives (not occluders)
  std::vector<std::string> warnings;
};

struct LoadedMesh {
  Mesh mesh;
  LoadStats stats;
  std::string source_name;   // file name (no directory) of the mesh
  uint64_t source_hash = 0;  // imp_checksum64 over the bytes of every file the load read
};

// A problem with an input file. what() names the file (and the line for text formats):
// "teapot.obj:12: face index 40 out of range (file has 38 vertices)".
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace pcso
