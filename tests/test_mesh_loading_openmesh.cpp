// Differential test: our mesh readers against OpenMesh's on the shared test meshes that
// OpenMesh reads correctly. (We do not bake through OpenMesh's readers: on our corpus it
// mis-reads binary PLY face lists with extra properties, ignores PLY tristrips, and sizes
// buffers from unchecked header counts; see tools/baker/ply_reader.cpp.) Where both read a
// file, they must agree on the surface: triangle count, bounding box and area.
#include <gtest/gtest.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <cmath>

#include "mesh_loader.h"
#include "testdata.h"

namespace pcso {
namespace {

using OmMesh = OpenMesh::PolyMesh_ArrayKernelT<>;

struct Surface {
  uint64_t triangles = 0;
  Vec3 lo{1e30, 1e30, 1e30}, hi{-1e30, -1e30, -1e30};
  double area = 0;

  void add(Vec3 a, Vec3 b, Vec3 c) {
    ++triangles;
    area += 0.5 * length(cross(b - a, c - a));
    for (Vec3 p : {a, b, c}) {
      lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
      hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
  }
};

Surface ours(const std::string& path) {
  const LoadedMesh m = load_mesh(path);
  Surface s;
  for (const auto& t : m.mesh.triangles) {
    s.add(m.mesh.positions[t[0]], m.mesh.positions[t[1]], m.mesh.positions[t[2]]);
  }
  s.triangles += m.stats.degenerate_dropped;  // OpenMesh keeps zero-area faces; we drop them
  return s;
}

Surface openmesh(const std::string& path) {
  OmMesh mesh;
  EXPECT_TRUE(OpenMesh::IO::read_mesh(mesh, path)) << path;
  Surface s;
  for (const auto& f : mesh.faces()) {
    std::vector<Vec3> ring;
    for (const auto& v : f.vertices()) {
      const auto p = mesh.point(v);
      ring.push_back({p[0], p[1], p[2]});
    }
    for (size_t k = 1; k + 1 < ring.size(); ++k) s.add(ring[0], ring[k], ring[k + 1]);
  }
  return s;
}

class AgainstOpenMesh : public ::testing::TestWithParam<const char*> {};

TEST_P(AgainstOpenMesh, SameSurface) {
  PCSO_REQUIRE_TESTDATA();
  const std::string path = test::testdata(std::string("meshes/") + GetParam()).string();
  const Surface a = ours(path), b = openmesh(path);
  EXPECT_EQ(a.triangles, b.triangles);
  const double diag = length(b.hi - b.lo);
  EXPECT_NEAR(length(a.lo - b.lo), 0.0, 1e-6 * diag);
  EXPECT_NEAR(length(a.hi - b.hi), 0.0, 1e-6 * diag);
  EXPECT_NEAR(a.area / b.area, 1.0, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, AgainstOpenMesh,
                         ::testing::Values("stanford-bunny.obj", "spot.obj", "fuze.obj",
                                           "bunny_ascii.ply", "suzanne.ply"),
                         [](const auto& param_info) {
                           std::string name = param_info.param;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

}  // namespace
}  // namespace pcso
