// Fuzz harnesses of the mesh loaders, through the baker's front door: load_mesh_from_memory
// (mesh_loader.h) with a file name whose extension picks the reader. An input is either
// refused with an InputError (anything else escaping is a finding) or loads into a mesh that
// keeps load_mesh's promises; that mesh is then baked at a tiny size, and the baker must give
// a .pcso that libimpostor opens with full payload verification: a file the loader accepts
// never makes the baker crash or write an asset the runtime refuses.
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "bake.h"
#include "fuzz_targets.h"
#include "mesh_loader.h"

namespace pcso::fuzz {
namespace {

int load_and_bake(const char* name, const uint8_t* data, size_t size) {
  LoadLimits limits;
  limits.max_triangles = uint64_t(1) << 20;  // a fuzzer's inputs are small; keep bakes quick
  LoadedMesh loaded;
  try {
    loaded = load_mesh_from_memory(name, {reinterpret_cast<const char*>(data), size}, limits);
  } catch (const InputError& e) {
    check(std::string_view(e.what()).substr(0, std::string_view(name).size()) == name,
          "an InputError names the file");
    return 0;
  }
  const Mesh& mesh = loaded.mesh;
  check(!mesh.triangles.empty(), "a loaded mesh has triangles");
  check(loaded.source_name == name, "source_name");
  check(loaded.stats.triangles_read >= mesh.triangles.size(), "triangles_read counts them all");
  check(loaded.stats.triangles_read - mesh.triangles.size() == loaded.stats.degenerate_dropped,
        "every dropped triangle is counted");
  std::vector<char> used(mesh.positions.size(), 0);
  for (const auto& t : mesh.triangles) {
    for (uint32_t v : t) {
      check(v < mesh.positions.size(), "indices in range");
      used[v] = 1;
    }
  }
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    check(is_finite(mesh.positions[i]), "positions finite");
    check(used[i] != 0, "no unreferenced vertex");
  }

  BakeSettings settings;
  settings.planes = 3;
  settings.resolution = 8;
  settings.levels = 3;
  settings.supersample = 2;
  settings.threads = 1;
  std::vector<uint8_t> bytes;
  try {
    bytes = bake_impostor(loaded, settings);
  } catch (const InputError& e) {
    // The baker may refuse what it cannot represent (a mesh beyond float range), by name.
    check(std::string_view(e.what()).substr(0, std::string_view(name).size()) == name,
          "a bake InputError names the file");
    return 0;
  }
  check_opens_verified(bytes, "baked");
  return 0;
}

}  // namespace

int mesh_obj(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.obj", data, size);
}
int mesh_ply(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.ply", data, size);
}
int mesh_off(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.off", data, size);
}
int mesh_stl(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.stl", data, size);
}
int mesh_gltf(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.gltf", data, size);
}
int mesh_glb(const uint8_t* data, size_t size) {
  return load_and_bake("fuzz.glb", data, size);
}

}  // namespace pcso::fuzz
