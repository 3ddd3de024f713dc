#include "mesh_validation.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "text_scan.h"

namespace pcso {
namespace {

bool is_degenerate(const Mesh& mesh, const std::array<uint32_t, 3>& t) {
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return true;
  const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
  const Vec3 n = cross(b - a, c - a);
  // Exactly zero only: a sliver still occludes its share of a texel, and a tolerance would
  // depend on the mesh's scale. Collinear points with exact coordinates give exact zeros.
  return n.x == 0 && n.y == 0 && n.z == 0;
}

}  // namespace

void validate_mesh(Mesh& mesh, LoadStats& stats, const std::string& file_name) {
  const size_t vertex_count = mesh.positions.size();
  if (vertex_count > std::numeric_limits<uint32_t>::max()) {
    throw InputError(file_name + ": " + std::to_string(vertex_count) +
                     " vertices, more than 32-bit indices can address");
  }
  if (mesh.triangles.empty()) {
    std::string what = file_name + ": no triangles";
    if (stats.primitives_skipped > 0) {
      what += " (" + std::to_string(stats.primitives_skipped) +
              " point, line or attribute-less primitives skipped)";
    }
    throw InputError(what);
  }

  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (uint32_t index : mesh.triangles[i]) {
      if (index >= vertex_count) {
        throw InputError(file_name + ": triangle " + std::to_string(i) + ": vertex index " +
                         std::to_string(index) + " out of range (" + std::to_string(vertex_count) +
                         " vertices)");
      }
    }
  }
  for (size_t i = 0; i < vertex_count; ++i) {
    const Vec3 p = mesh.positions[i];
    if (!is_finite(p)) {
      throw InputError(file_name + ": vertex " + std::to_string(i) +
                       " has a non-finite position (" + detail::format_number(p.x) + ", " +
                       detail::format_number(p.y) + ", " + detail::format_number(p.z) + ")");
    }
  }

  // Drop degenerate triangles in place, keeping order.
  size_t kept = 0;
  for (const auto& t : mesh.triangles) {
    if (!is_degenerate(mesh, t)) mesh.triangles[kept++] = t;
  }
  const size_t dropped = mesh.triangles.size() - kept;
  stats.degenerate_dropped += dropped;
  mesh.triangles.resize(kept);
  if (mesh.triangles.empty()) {
    throw InputError(file_name + ": no triangles left (all " + std::to_string(dropped) +
                     " triangles have zero area)");
  }

  // Remove unreferenced vertices, keeping the order of the others.
  constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
  std::vector<uint32_t> remap(vertex_count, kUnused);
  for (const auto& t : mesh.triangles) {
    for (uint32_t index : t) remap[index] = 0;
  }
  uint32_t next = 0;
  for (size_t i = 0; i < vertex_count; ++i) {
    if (remap[i] == kUnused) continue;
    remap[i] = next;
    mesh.positions[next++] = mesh.positions[i];
  }
  if (next != vertex_count) {
    stats.warnings.push_back(file_name + ": " + std::to_string(vertex_count - next) + " of " +
                             std::to_string(vertex_count) +
                             " vertices are not used by any triangle; removed");
    mesh.positions.resize(next);
    for (auto& t : mesh.triangles) {
      for (uint32_t& index : t) index = remap[index];
    }
  }
}

}  // namespace pcso
