// Mesh loading and validation: OBJ, PLY, OFF, STL and glTF readers on files the tests write
// themselves, then the real and malformed files of ../shared/testdata when it is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "impostor/impostor.h"
#include "mesh_loader.h"
#include "mesh_validation.h"
#include "testdata.h"

namespace pcso {
namespace {

namespace fs = std::filesystem;

// --- helpers -------------------------------------------------------------------------------

class MeshLoading : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = test::scratch_dir(std::string("mesh-loading-") + info->name());
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& bytes) const {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return path.string();
  }

  fs::path dir_;
};

// The InputError message of loading `path`, or "" (and a test failure) if it loads.
std::string load_error(const std::string& path) {
  try {
    load_mesh(path);
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << path << " loaded, expected an InputError";
  return "";
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

struct Box {
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
};

Box bounds(const Mesh& m) {
  Box b;
  for (const Vec3& p : m.positions) {
    b.lo = {std::min(b.lo.x, p.x), std::min(b.lo.y, p.y), std::min(b.lo.z, p.z)};
    b.hi = {std::max(b.hi.x, p.x), std::max(b.hi.y, p.y), std::max(b.hi.z, p.z)};
  }
  return b;
}

double area(const Mesh& m) {
  double sum = 0;
  for (const auto& t : m.triangles) {
    const Vec3 a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
    sum += 0.5 * length(cross(b - a, c - a));
  }
  return sum;
}

Vec3 normal(const Mesh& m, size_t i) {
  const auto& t = m.triangles[i];
  const Vec3 a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
  return cross(b - a, c - a);
}

// Triangles as corner coordinates, rotated so the smallest corner comes first (winding kept)
// and sorted: equal for two meshes with the same triangles, whatever the vertex order.
using Corners = std::array<double, 9>;
std::vector<Corners> triangle_set(const Mesh& m) {
  std::vector<Corners> out;
  for (const auto& t : m.triangles) {
    std::array<std::array<double, 3>, 3> c;
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = m.positions[t[size_t(k)]];
      c[size_t(k)] = {p.x, p.y, p.z};
    }
    const size_t first = size_t(std::min_element(c.begin(), c.end()) - c.begin());
    std::rotate(c.begin(), c.begin() + long(first), c.end());
    Corners flat;
    for (int k = 0; k < 9; ++k) flat[size_t(k)] = c[size_t(k / 3)][size_t(k % 3)];
    out.push_back(flat);
  }
  std::sort(out.begin(), out.end());
  return out;
}

void expect_box(const Mesh& m, Vec3 lo, Vec3 hi, double tolerance = 0) {
  const Box b = bounds(m);
  EXPECT_NEAR(b.lo.x, lo.x, tolerance);
  EXPECT_NEAR(b.lo.y, lo.y, tolerance);
  EXPECT_NEAR(b.lo.z, lo.z, tolerance);
  EXPECT_NEAR(b.hi.x, hi.x, tolerance);
  EXPECT_NEAR(b.hi.y, hi.y, tolerance);
  EXPECT_NEAR(b.hi.z, hi.z, tolerance);
}

template <typename T>
void append(std::string& bytes, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  bytes.append(raw, sizeof(T));
}

template <typename T>
void append_big_endian(std::string& bytes, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  std::reverse(raw, raw + sizeof(T));
  bytes.append(raw, sizeof(T));
}

std::string base64(const std::string& in) {
  static const char* kChars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 |
                       uint32_t(uint8_t(in[i + 2]));
    for (int k = 3; k >= 0; --k) out.push_back(kChars[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    out += {kChars[(v >> 18) & 63], kChars[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8;
    out += {kChars[(v >> 18) & 63], kChars[(v >> 12) & 63], kChars[(v >> 6) & 63], '='};
  }
  return out;
}

std::string data_uri(const std::string& bytes) {
  return "data:application/octet-stream;base64," + base64(bytes);
}

std::string floats(std::initializer_list<float> values) {
  std::string out;
  for (float v : values) append(out, v);
  return out;
}

// A tetrahedron (0,0,0) (1,0,0) (0,1,0) (0,0,1): 48 bytes of positions, then 12 uint16
// indices (24 bytes).
std::string tetrahedron_buffer() {
  std::string b = floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1});
  for (int i : {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}) append(b, uint16_t(i));
  return b;
}

std::string tetrahedron_gltf(const std::string& nodes_and_scenes, const std::string& uri) {
  return R"({"asset": {"version": "2.0"},
    "buffers": [{"byteLength": 72, "uri": ")" +
         uri + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                    {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                  {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    )" + nodes_and_scenes +
         "}";
}

// --- OBJ ---------------------------------------------------------------------------------

TEST_F(MeshLoading, ObjQuadWithNegativeIndicesGivesTwoTriangles) {
  const LoadedMesh m =
      load_mesh(write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n"));
  ASSERT_EQ(m.mesh.triangles.size(), 2u);
  EXPECT_EQ(m.stats.triangles_read, 2u);
  EXPECT_EQ(m.mesh.triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(m.mesh.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
  EXPECT_DOUBLE_EQ(area(m.mesh), 1.0);
  EXPECT_EQ(m.source_name, "quad.obj");
}

TEST_F(MeshLoading, ObjPentagonGivesThreeTriangles) {
  const LoadedMesh m = load_mesh(
      write("pentagon.obj", "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 2 0\nv -1 1 0\nf 1 2 3 4 5\n"));
  EXPECT_EQ(m.mesh.triangles.size(), 3u);
  EXPECT_EQ(m.stats.triangles_read, 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_GT(normal(m.mesh, i).z, 0);
}

TEST_F(MeshLoading, ObjAllFaceVertexFormsAndIgnoredRecords) {
  const std::string obj =
      "# comment\r\n"
      "mtllib a.mtl\r\no thing\r\ng group\r\ns 1\r\nusemtl red\r\n"
      "v 0 0 0 1.0\r\nv 1 0 0 0.5 0.5 0.5\r\nv 0 1 0\r\nv +1 1e0 0\r\n"
      "vt 0 0\r\nvt 1 0\r\nvn 0 0 1\r\n"
      "f 1/1 2/2 3/1\r\n"
      "f 2//1 4//1 3//1 # trailing comment\r\n"
      "f 1/1/1 2/2/1 4/-1/-1\r\n"
      "l 1 2\r\np 3\r\n";
  const LoadedMesh m = load_mesh(write("forms.obj", obj));
  EXPECT_EQ(m.mesh.triangles.size(), 3u);
  EXPECT_EQ(m.mesh.positions.size(), 4u);
  ASSERT_FALSE(m.stats.warnings.empty());  // the l and p elements are reported
  EXPECT_CONTAINS(m.stats.warnings[0], "point/line");
}

TEST_F(MeshLoading, ObjOutOfRangeIndexNamesFileLineAndValues) {
  const std::string e =
      load_error(write("bad_index.obj", "v 0 0 0\nv 1 0 0\n\nv 0 1 0\nf 1 2 3\nf 1 2 7\n"));
  EXPECT_CONTAINS(e, "bad_index.obj:6:");
  EXPECT_CONTAINS(e, "index 7 out of range (3 defined so far)");
}

TEST_F(MeshLoading, ObjRejectsBadReferencesAndNumbers) {
  EXPECT_CONTAINS(load_error(write("rel.obj", "v 0 0 0\nv 1 0 0\nf -3 -2 -1\n")),
                  "rel.obj:3: face vertex relative index -3 points before the first one");
  EXPECT_CONTAINS(load_error(write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")),
                  "zero.obj:4: face vertex index 0 is invalid");
  EXPECT_CONTAINS(load_error(write("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n")),
                  "two.obj:3: face has 2 vertices, needs at least 3");
  EXPECT_CONTAINS(load_error(write("num.obj", "v 0 0 0\nv 1.#IND 0 0\n")),
                  "num.obj:2: unparsable vertex coordinate '1.#IND'");
  EXPECT_CONTAINS(load_error(write("short.obj", "v 0 0\n")),
                  "short.obj:1: vertex has 2 coordinates");
  EXPECT_CONTAINS(load_error(write("face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n")),
                  "face.obj:4: unparsable face vertex 'x'");
}

TEST_F(MeshLoading, ObjNanCoordinateRejected) {
  const std::string e = load_error(write("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n"));
  EXPECT_CONTAINS(e, "nan.obj:3:");
  EXPECT_CONTAINS(e, "non-finite coordinate 'nan'");
  EXPECT_CONTAINS(load_error(write("inf.obj", "v 0 -inf 0\n")), "inf.obj:1:");
}

TEST_F(MeshLoading, ObjWithoutFacesHasNoTriangles) {
  EXPECT_CONTAINS(load_error(write("empty.obj", "")), "empty.obj: no triangles");
  EXPECT_CONTAINS(load_error(write("verts.obj", "# just points\nv 0 0 0\n")),
                  "verts.obj: no triangles");
}

TEST_F(MeshLoading, ObjUtf16WithByteOrderMarkIsDecoded) {
  const std::string text = "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n";
  std::string le = "\xFF\xFE", be = "\xFE\xFF";
  for (char c : text) {
    le += {c, '\0'};
    be += {'\0', c};
  }
  EXPECT_EQ(load_mesh(write("le.obj", le)).mesh.triangles.size(), 1u);
  EXPECT_EQ(load_mesh(write("be.obj", be)).mesh.triangles.size(), 1u);
  // Without a byte-order mark the NUL bytes are reported, not parsed as garbage.
  EXPECT_CONTAINS(load_error(write("nobom.obj", le.substr(2))), "nobom.obj:1: NUL byte");
}

// --- validation ----------------------------------------------------------------------------

TEST_F(MeshLoading, DegenerateTrianglesAreDroppedAndCounted) {
  const LoadedMesh m = load_mesh(write("degenerate.obj",
                                       "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\n"
                                       "f 1 2 3\n"     // fine
                                       "f 1 2 4\n"     // collinear: zero area
                                       "f 1 1 3\n"));  // repeated index
  EXPECT_EQ(m.stats.triangles_read, 3u);
  EXPECT_EQ(m.stats.degenerate_dropped, 2u);
  ASSERT_EQ(m.mesh.triangles.size(), 1u);
  EXPECT_EQ(m.mesh.positions.size(), 3u);  // vertex 4 is now unused and removed
  EXPECT_CONTAINS(load_error(write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")),
                  "flat.obj: no triangles left");
}

TEST(MeshLoadingValidation, ChecksIndicesAndFiniteness) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 3}};
  LoadStats stats;
  try {
    validate_mesh(m, stats, "m.x");
    ADD_FAILURE() << "index 3 accepted";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "m.x: triangle 0: vertex index 3 out of range (3 vertices)");
  }
  m.triangles = {{0, 1, 2}};
  m.positions[1].y = NAN;
  try {
    validate_mesh(m, stats, "m.x");
    ADD_FAILURE() << "NaN accepted";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "m.x: vertex 1 has a non-finite position (1, nan, 0)");
  }
}

TEST_F(MeshLoading, SourceHashIsXxh64OfTheFile) {
  const std::string bytes = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  const LoadedMesh m = load_mesh(write("hash.obj", bytes));
  EXPECT_EQ(m.source_hash, imp_checksum64(bytes.data(), bytes.size(), 0));
}

TEST_F(MeshLoading, UnknownExtensionAndMissingFileAreInputErrors) {
  EXPECT_CONTAINS(load_error(write("mesh.xyz", "v 0 0 0\n")), "mesh.xyz: unknown mesh file");
  EXPECT_CONTAINS(load_error((dir_ / "absent.obj").string()), "absent.obj: cannot open");
  fs::create_directories(dir_ / "dir.obj");
  EXPECT_CONTAINS(load_error((dir_ / "dir.obj").string()), "not a regular file");
  // Extensions are matched case-insensitively.
  EXPECT_EQ(
      load_mesh(write("UPPER.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")).mesh.triangles.size(),
      1u);
}

// --- PLY -----------------------------------------------------------------------------------

// A unit quad (as one polygon) and a triangle, with properties the loader must skip: a vertex
// float and uchar, a face texcoord list before and a colour after the index list.
const float kPlyVertices[6][3] = {{0, 0, 0}, {1, 0, 0},       {1, 1, 0},
                                  {0, 1, 0}, {0.5f, 0.5f, 1}, {2, 0.25f, -1.5f}};

std::string ply_header(const std::string& format) {
  return "ply\nformat " + format +
         " 1.0\ncomment test\nelement vertex 6\nproperty float x\nproperty float y\n"
         "property float confidence\nproperty float z\nproperty uchar red\n"
         "element face 2\nproperty list uchar float texcoord\n"
         "property list uchar int vertex_indices\nproperty uchar red\n"
         "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
}

std::string ascii_ply() {
  std::string s = ply_header("ascii");
  for (const auto& v : kPlyVertices) {
    s += std::to_string(v[0]) + " " + std::to_string(v[1]) + " 0.5 " + std::to_string(v[2]) +
         " 255\n";
  }
  s += "2 0.5 0.5 4 0 1 2 3 7\n0 3 1 5 4 9\n0 1\n";
  return s;
}

template <bool kBigEndian>
std::string binary_ply() {
  std::string s = ply_header(kBigEndian ? "binary_big_endian" : "binary_little_endian");
  auto put = [&](auto value) {
    if (kBigEndian) {
      append_big_endian(s, value);
    } else {
      append(s, value);
    }
  };
  for (const auto& v : kPlyVertices) {
    put(v[0]);
    put(v[1]);
    put(0.5f);
    put(v[2]);
    put(uint8_t(255));
  }
  put(uint8_t(2));
  put(0.5f);
  put(0.5f);
  put(uint8_t(4));
  for (int32_t i : {0, 1, 2, 3}) put(i);
  put(uint8_t(7));
  put(uint8_t(0));
  put(uint8_t(3));
  for (int32_t i : {1, 5, 4}) put(i);
  put(uint8_t(9));
  put(int32_t(0));
  put(int32_t(1));
  return s;
}

TEST_F(MeshLoading, PlyAsciiAndBinaryLoadTheSameTriangles) {
  const LoadedMesh ascii = load_mesh(write("a.ply", ascii_ply()));
  const LoadedMesh le = load_mesh(write("le.ply", binary_ply<false>()));
  const LoadedMesh be = load_mesh(write("be.ply", binary_ply<true>()));
  ASSERT_EQ(ascii.mesh.triangles.size(), 3u);
  EXPECT_EQ(ascii.stats.triangles_read, 3u);
  EXPECT_EQ(triangle_set(ascii.mesh), triangle_set(le.mesh));
  EXPECT_EQ(triangle_set(ascii.mesh), triangle_set(be.mesh));
  expect_box(le.mesh, {0, 0, -1.5}, {2, 1, 1});
  // The edge element is not geometry we use: reported.
  ASSERT_FALSE(le.stats.warnings.empty());
  EXPECT_CONTAINS(le.stats.warnings[0], "element 'edge' (1 items) ignored");
}

TEST_F(MeshLoading, PlyTristripsWithRestart) {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\n"
      "property float y\nproperty float z\nelement tristrips 1\n"
      "property list int int vertex_indices\nend_header\n";
  for (float v : {0.f, 0.f, 0.f, 0.f, 1.f, 0.f, 1.f, 0.f, 0.f, 1.f, 1.f, 0.f, 2.f, 0.f, 0.f}) {
    append(s, v);
  }
  append(s, int32_t(8));
  for (int32_t i : {0, 1, 2, 3, -1, 2, 3, 4}) append(s, i);
  const LoadedMesh m = load_mesh(write("strips.ply", s));
  ASSERT_EQ(m.mesh.triangles.size(), 3u);  // 2 from the first strip, 1 from the second
  for (size_t i = 0; i < 3; ++i) EXPECT_LT(normal(m.mesh, i).z, 0) << i;  // one winding
}

TEST_F(MeshLoading, PlyRejectsLyingHeadersAndBadIndices) {
  const std::string e = load_error(
      write("huge.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n0123456789"));
  EXPECT_CONTAINS(e, "huge.ply:3: element 'vertex' claims 1000000000 items");

  std::string ply = ascii_ply();
  ply.replace(ply.find("0 3 1 5 4 9"), 11, "0 3 1 6 4 9");
  const std::string index_error = load_error(write("index.ply", ply));
  EXPECT_CONTAINS(index_error, "index.ply:");
  EXPECT_CONTAINS(index_error, "face 1: vertex index 6 out of range (6 vertices)");

  std::string truncated = binary_ply<false>();
  truncated.resize(truncated.size() - 12);
  EXPECT_CONTAINS(load_error(write("cut.ply", truncated)), "unexpected end of file");
  EXPECT_CONTAINS(load_error(write("magic.ply", "plx\n")), "magic.ply: not a PLY file");
  EXPECT_CONTAINS(load_error(write("noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\n")),
                  "noend.ply: PLY header has no end_header");
  std::string nan_ply = ascii_ply();
  nan_ply.replace(nan_ply.find("0.500000 0.500000 0.5 1.000000"), 8, "nan     ");
  EXPECT_CONTAINS(load_error(write("nan.ply", nan_ply)), "vertex 4: non-finite coordinate");
}

// --- OFF and STL ---------------------------------------------------------------------------

TEST_F(MeshLoading, OffLoadsAndRefusesLyingCounts) {
  const LoadedMesh m = load_mesh(
      write("quad.off", "OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n"));
  EXPECT_EQ(m.mesh.triangles.size(), 2u);
  const LoadedMesh c = load_mesh(write("c.off",
                                       "COFF 3 1 0\n0 0 0 1 1 1\n1 0 0 1 1 1\n"
                                       "0 1 0 1 1 1\n3 0 1 2\n"));
  EXPECT_EQ(c.mesh.triangles.size(), 1u);
  EXPECT_CONTAINS(load_error(write("big.off", "OFF\n353535235358 6 0\n0 0 0\n")),
                  "big.off:2: header claims 353535235358 vertices");
  EXPECT_CONTAINS(load_error(write("idx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")),
                  "idx.off:6: face 0: vertex index '3' out of range (3 vertices)");
}

TEST_F(MeshLoading, StlBinaryAndAscii) {
  std::string bin = "solid but really binary";  // a classic trap: binary starting with "solid"
  bin.resize(80, ' ');
  append(bin, uint32_t(2));
  for (int t = 0; t < 2; ++t) {
    for (float v : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, float(t)}) {
      append(bin, v);
    }
    append(bin, uint16_t(0));
  }
  const LoadedMesh b = load_mesh(write("b.stl", bin));
  EXPECT_EQ(b.mesh.triangles.size(), 2u);
  const LoadedMesh a = load_mesh(write("a.stl",
                                       "solid x\n facet normal 0 0 1\n  outer loop\n"
                                       "   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n"
                                       "  endloop\n endfacet\nendsolid x\n"));
  EXPECT_EQ(a.mesh.triangles.size(), 1u);
  bin.resize(bin.size() - 1);
  EXPECT_CONTAINS(load_error(write("cut.stl", bin)), "cut.stl: binary STL header claims 2");
}

// --- glTF ----------------------------------------------------------------------------------

TEST_F(MeshLoading, GltfNodeHierarchyWithTrsAndMatrix) {
  // Root: translation (1,2,3), rotation 180 degrees about z, scale (2,3,4); its child has a
  // matrix translating by (10,20,30) and holds the tetrahedron. All exact in binary.
  const std::string nodes = R"(
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"translation": [1, 2, 3], "rotation": [0, 0, 1, 0], "scale": [2, 3, 4],
               "children": [1]},
              {"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 10,20,30,1], "mesh": 0}])";
  const LoadedMesh m =
      load_mesh(write("trs.gltf", tetrahedron_gltf(nodes, data_uri(tetrahedron_buffer()))));
  ASSERT_EQ(m.mesh.triangles.size(), 4u);
  // x: (0..1 + 10) * 2 -> 20..22, negated -> -22..-20, + 1 -> -21..-19
  // y: (0..1 + 20) * 3 -> 60..63, negated -> -63..-60, + 2 -> -61..-58
  // z: (0..1 + 30) * 4 -> 120..124, + 3 -> 123..127
  expect_box(m.mesh, {-21, -61, 123}, {-19, -58, 127}, 1e-12);
  // Vertex (0,0,0) -> (-19, -58, 123): composition order matters, not only the box.
  EXPECT_NEAR(m.mesh.positions[0].x, -19, 1e-12);
  EXPECT_NEAR(m.mesh.positions[0].y, -58, 1e-12);
  EXPECT_NEAR(m.mesh.positions[0].z, 123, 1e-12);
}

TEST_F(MeshLoading, GltfMirroredInstanceKeepsWindingAndSharedMeshIsCopied) {
  const std::string nodes = R"(
    "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"mesh": 0}, {"scale": [-1, 1, 1], "mesh": 0}])";
  const LoadedMesh m =
      load_mesh(write("twice.gltf", tetrahedron_gltf(nodes, data_uri(tetrahedron_buffer()))));
  ASSERT_EQ(m.mesh.triangles.size(), 8u);
  EXPECT_EQ(m.stats.triangles_read, 8u);
  expect_box(m.mesh, {-1, 0, 0}, {1, 1, 1});
  // The tetrahedron's faces point outwards; so must the mirrored copy's.
  for (size_t i = 0; i < 8; ++i) {
    const auto& t = m.mesh.triangles[i];
    const Vec3 centroid =
        (m.mesh.positions[t[0]] + m.mesh.positions[t[1]] + m.mesh.positions[t[2]]) * (1.0 / 3);
    const Vec3 center = i < 4 ? Vec3{0.25, 0.25, 0.25} : Vec3{-0.25, 0.25, 0.25};
    EXPECT_GT(dot(normal(m.mesh, i), centroid - center), 0) << "triangle " << i;
  }
}

TEST_F(MeshLoading, GltfExternalBufferIsHashedAfterTheMainFile) {
  const std::string buffer = tetrahedron_buffer();
  write("tetra.bin", buffer);
  const std::string gltf =
      tetrahedron_gltf(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])", "tetra.bin");
  const LoadedMesh m = load_mesh(write("external.gltf", gltf));
  EXPECT_EQ(m.mesh.triangles.size(), 4u);
  const uint64_t main = imp_checksum64(gltf.data(), gltf.size(), 0);
  EXPECT_EQ(m.source_hash, imp_checksum64(buffer.data(), buffer.size(), main));

  fs::remove(dir_ / "tetra.bin");
  const std::string e = load_error((dir_ / "external.gltf").string());
  EXPECT_CONTAINS(e, "external.gltf: ");
  EXPECT_CONTAINS(e, "tetra.bin");
}

TEST_F(MeshLoading, GltfTexturesNeverFailTheLoad) {
  // A missing image file, an image file that is not an image, and an undecodable data URI.
  write("garbage.png", "not a png");
  const std::string with_images = tetrahedron_gltf(
      R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
      "images": [{"uri": "missing.png"}, {"uri": "garbage.png"},
                 {"uri": "data:image/png;base64,AAAA"}],
      "textures": [{"source": 0}, {"source": 1}, {"source": 2}])",
      data_uri(tetrahedron_buffer()));
  const LoadedMesh m = load_mesh(write("textured.gltf", with_images));
  EXPECT_EQ(m.mesh.triangles.size(), 4u);
  // Image files are not read, so they are not part of the source hash either.
  EXPECT_EQ(m.source_hash, imp_checksum64(with_images.data(), with_images.size(), 0));
}

TEST_F(MeshLoading, ConcurrentLoadsAgree) {
  const std::string obj = write("c.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\n");
  const std::string ply = write("c.ply", binary_ply<false>());
  const std::string gltf =
      write("c.gltf", tetrahedron_gltf(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])",
                                       data_uri(tetrahedron_buffer())));
  std::vector<std::vector<Corners>> expected;
  for (const std::string* path : {&obj, &ply, &gltf}) {
    expected.push_back(triangle_set(load_mesh(*path).mesh));
  }
  std::vector<std::thread> threads;
  std::vector<int> mismatches(4, 0);
  for (size_t t = 0; t < mismatches.size(); ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 50; ++round) {
        const size_t which = (t + size_t(round)) % 3;
        const std::string& path = which == 0 ? obj : which == 1 ? ply : gltf;
        if (triangle_set(load_mesh(path).mesh) != expected[which]) ++mismatches[t];
      }
    });
  }
  for (auto& thread : threads) thread.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
}

TEST_F(MeshLoading, GltfStripsAndFansWithAndWithoutIndices) {
  // Zigzag for the strip: (0,0) (0,1) (1,0) (1,1) (2,0); fan around (0,0).
  std::string b = floats({0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 2,  0, 0,    // strip, 60 bytes
                          0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 1, 0});  // fan, 60 bytes
  for (int i : {0, 1, 2, 3, 4}) append(b, uint8_t(i));  // 5 bytes of indices at 120
  const std::string gltf = R"({"asset": {"version": "2.0"},
    "buffers": [{"byteLength": 125, "uri": ")" +
                           data_uri(b) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 60},
                    {"buffer": 0, "byteOffset": 60, "byteLength": 60},
                    {"buffer": 0, "byteOffset": 120, "byteLength": 5}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 5, "type": "VEC3"},
                  {"bufferView": 1, "componentType": 5126, "count": 5, "type": "VEC3"},
                  {"bufferView": 2, "componentType": 5121, "count": 5, "type": "SCALAR"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 5},
                               {"attributes": {"POSITION": 0}, "mode": 5, "indices": 2},
                               {"attributes": {"POSITION": 1}, "mode": 6},
                               {"attributes": {"POSITION": 1}, "mode": 6, "indices": 2}]}],
    "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})";
  const LoadedMesh m = load_mesh(write("modes.gltf", gltf));
  ASSERT_EQ(m.mesh.triangles.size(), 12u);
  for (size_t i = 0; i < 6; ++i) EXPECT_LT(normal(m.mesh, i).z, 0) << "strip triangle " << i;
  for (size_t i = 6; i < 12; ++i) EXPECT_GT(normal(m.mesh, i).z, 0) << "fan triangle " << i;
  EXPECT_DOUBLE_EQ(area(m.mesh), 2 * 1.5 + 2 * 1.5);
}

TEST_F(MeshLoading, GltfLinesArePrimitivesSkipped) {
  std::string b = floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const std::string gltf = R"({"asset": {"version": "2.0"},
    "buffers": [{"byteLength": 36, "uri": ")" +
                           data_uri(b) + R"("}],
    "bufferViews": [{"buffer": 0, "byteLength": 36}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}},
                               {"attributes": {"POSITION": 0}, "mode": 1},
                               {"attributes": {"POSITION": 0}, "mode": 0}]}],
    "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})";
  const LoadedMesh m = load_mesh(write("lines.gltf", gltf));
  EXPECT_EQ(m.mesh.triangles.size(), 1u);
  EXPECT_EQ(m.stats.primitives_skipped, 2u);
}

TEST_F(MeshLoading, GltfNormalizedUnsignedShortPositions) {
  // KHR_mesh_quantization: VEC3 of normalized UNSIGNED_SHORT, padded to a stride of 8.
  const uint16_t q[3][3] = {{0, 0, 0}, {65535, 1, 0}, {12345, 65535, 40000}};
  std::string b;
  for (const auto& v : q) {
    for (uint16_t c : v) append(b, c);
    append(b, uint16_t(0xBEEF));  // padding, must not be read
  }
  const std::string gltf = R"({"asset": {"version": "2.0"},
    "extensionsUsed": ["KHR_mesh_quantization"], "extensionsRequired": ["KHR_mesh_quantization"],
    "buffers": [{"byteLength": 24, "uri": ")" +
                           data_uri(b) + R"("}],
    "bufferViews": [{"buffer": 0, "byteLength": 24, "byteStride": 8}],
    "accessors": [{"bufferView": 0, "componentType": 5123, "normalized": true, "count": 3,
                   "type": "VEC3"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})";
  const LoadedMesh m = load_mesh(write("quantized.gltf", gltf));
  ASSERT_EQ(m.mesh.positions.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(m.mesh.positions[i].x, q[i][0] / 65535.0);
    EXPECT_EQ(m.mesh.positions[i].y, q[i][1] / 65535.0);
    EXPECT_EQ(m.mesh.positions[i].z, q[i][2] / 65535.0);
  }
}

TEST_F(MeshLoading, GltfSparseAccessorWithoutBufferView) {
  // Positions are all zero except those the sparse part sets: vertices 1 and 2.
  std::string b;
  for (int i : {1, 2}) append(b, uint16_t(i));
  b += floats({1, 0, 0, 0, 1, 0});
  const std::string gltf = R"({"asset": {"version": "2.0"},
    "buffers": [{"byteLength": 28, "uri": ")" +
                           data_uri(b) + R"("}],
    "bufferViews": [{"buffer": 0, "byteLength": 4}, {"buffer": 0, "byteOffset": 4,
                     "byteLength": 24}],
    "accessors": [{"componentType": 5126, "count": 3, "type": "VEC3",
                   "sparse": {"count": 2, "indices": {"bufferView": 0, "componentType": 5123},
                              "values": {"bufferView": 1}}}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})";
  const LoadedMesh m = load_mesh(write("sparse.gltf", gltf));
  ASSERT_EQ(m.mesh.triangles.size(), 1u);
  expect_box(m.mesh, {0, 0, 0}, {1, 1, 0});
}

TEST_F(MeshLoading, GltfRejectsBadIndicesRangesAndCycles) {
  const std::string buffer = data_uri(tetrahedron_buffer());
  const std::string scene = R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])";
  std::string gltf = tetrahedron_gltf(scene, buffer);

  std::string bad_index = tetrahedron_buffer();
  bad_index[48 + 2 * 5] = 99;  // the 6th index
  EXPECT_CONTAINS(load_error(write("index.gltf", tetrahedron_gltf(scene, data_uri(bad_index)))),
                  "index.gltf: mesh 0 primitive 0: index 99 >= 4 vertices");

  std::string overflow = gltf;
  overflow.replace(overflow.find(R"("count": 4)"), 10, R"("count": 4611686018427387904)");
  EXPECT_CONTAINS(load_error(write("overflow.gltf", overflow)),
                  "do not fit in the 48 bytes of buffer view 0");

  std::string view = gltf;
  view.replace(view.find(R"("byteOffset": 48, "byteLength": 24)"), 34,
               R"("byteOffset": 60, "byteLength": 24)");
  EXPECT_CONTAINS(load_error(write("view.gltf", view)),
                  "buffer view 1 [offset 60, 24 bytes] ends past the end of buffer 0 (72 bytes)");

  EXPECT_CONTAINS(load_error(write("cycle.gltf", tetrahedron_gltf(R"("scenes": [{"nodes": [0]}],
                                     "nodes": [{"children": [1]}, {"children": [2]},
                                               {"children": [0], "mesh": 0}])",
                                                                  buffer))),
                  "cycle.gltf: the node graph has a cycle: node 0 is its own ancestor");
  EXPECT_CONTAINS(load_error(write("child.gltf", tetrahedron_gltf(R"("scenes": [{"nodes": [0]}],
                                     "nodes": [{"children": [5]}])",
                                                                  buffer))),
                  "node 0 refers to node 5, which does not exist (1 nodes)");
  EXPECT_CONTAINS(load_error(write("scene.gltf", tetrahedron_gltf(R"("scene": 3,
                                     "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])",
                                                                  buffer))),
                  "default scene 3 does not exist (1 scenes)");
}

TEST_F(MeshLoading, GltfExponentialNodeHierarchyIsRefused) {
  // Node i has node i+1 twice as its child: 2^27 paths through 28 nodes.
  std::string nodes = R"("scenes": [{"nodes": [0, 28]}], "nodes": [)";
  for (int i = 0; i < 27; ++i) {
    nodes += "{\"children\": [" + std::to_string(i + 1) + ", " + std::to_string(i + 1) + "]}, ";
  }
  nodes += R"({}, {"mesh": 0}])";
  EXPECT_CONTAINS(
      load_error(write("dag.gltf", tetrahedron_gltf(nodes, data_uri(tetrahedron_buffer())))),
      "dag.gltf: the node hierarchy expands to more than");
}

TEST_F(MeshLoading, GlbWithBinChunk) {
  const std::string buffer = tetrahedron_buffer();  // 72 bytes, a multiple of 4
  std::string json = R"({"asset": {"version": "2.0"},
    "buffers": [{"byteLength": 72}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                    {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                  {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "nodes": [{"mesh": 0, "translation": [0, 0, 5]}], "scenes": [{"nodes": [0]}]})";
  json.resize((json.size() + 3) / 4 * 4, ' ');
  std::string glb = "glTF";
  append(glb, uint32_t(2));
  append(glb, uint32_t(12 + 8 + json.size() + 8 + buffer.size()));
  append(glb, uint32_t(json.size()));
  append(glb, uint32_t(0x4E4F534A));
  glb += json;
  append(glb, uint32_t(buffer.size()));
  append(glb, uint32_t(0x004E4942));
  glb += buffer;
  const LoadedMesh m = load_mesh(write("tetra.glb", glb));
  EXPECT_EQ(m.mesh.triangles.size(), 4u);
  expect_box(m.mesh, {0, 0, 5}, {1, 1, 6});

  std::string truncated = glb.substr(0, glb.size() - 4);
  EXPECT_CONTAINS(load_error(write("cut.glb", truncated)), "cut.glb: GLB header says");
  std::string lying_chunk = glb;
  const uint32_t too_long = uint32_t(buffer.size() + 4);
  std::memcpy(&lying_chunk[20 + json.size()], &too_long, 4);
  EXPECT_CONTAINS(load_error(write("chunk.glb", lying_chunk)), "ends past the GLB length");
}

// --- testdata ------------------------------------------------------------------------------

TEST(MeshLoadingTestdata, FuzeEncodingsAgree) {
  PCSO_REQUIRE_TESTDATA();
  const LoadedMesh obj = load_mesh(test::testdata("meshes/fuze.obj").string());
  const LoadedMesh ascii = load_mesh(test::testdata("meshes/fuze_ascii.ply").string());
  const LoadedMesh binary = load_mesh(test::testdata("meshes/fuze_binary.ply").string());
  for (const LoadedMesh* m : {&ascii, &binary}) {
    SCOPED_TRACE(m->source_name);
    ASSERT_EQ(m->mesh.triangles.size(), obj.mesh.triangles.size());
    const Box a = bounds(obj.mesh), b = bounds(m->mesh);
    const double diagonal = length(a.hi - a.lo);
    EXPECT_LT(length(a.lo - b.lo), 1e-5 * diagonal);
    EXPECT_LT(length(a.hi - b.hi), 1e-5 * diagonal);
    EXPECT_NEAR(area(m->mesh), area(obj.mesh), 1e-5 * area(obj.mesh));
    // Same triangles, corner by corner, up to the rounding of the text encodings.
    const auto ts = triangle_set(m->mesh), to = triangle_set(obj.mesh);
    double worst = 0;
    for (size_t i = 0; i < ts.size(); ++i) {
      for (size_t k = 0; k < 9; ++k) worst = std::max(worst, std::fabs(ts[i][k] - to[i][k]));
    }
    EXPECT_LT(worst, 1e-5 * diagonal);
  }
}

TEST(MeshLoadingTestdata, EveryMeshAndGltfFileLoads) {
  PCSO_REQUIRE_TESTDATA();
  // Triangle counts after validation, where we know them (from the files' sources and, for
  // the glTF primitive-mode assets, from their index and vertex counts).
  const std::map<std::string, uint64_t> expected_triangles = {
      {"stanford-bunny.obj", 69451},
      {"bunny_ascii.ply", 16301},
      {"fuze.obj", 1000},
      {"fuze_ascii.ply", 1000},
      {"fuze_binary.ply", 1000},
      {"igea_binary.ply", 268686},
      {"spot.obj", 5856},
      {"suzanne.ply", 968},
      {"Duck.glb", 4212},
      {"BoxInterleaved.glb", 12},
      {"cube.glb", 12},
      {"BoxTextured_embedded.gltf", 12},
      {"rgb_cube_with_primitives.gltf", 12},
  };
  // The primitive-mode assets are one quad each (2 triangles), drawn as points or lines in
  // modes 00-03 and 07-10 (indexed): those have no occluding geometry and must say why.
  const std::set<std::string> points_or_lines = {
      "Mesh_PrimitiveMode_00.gltf", "Mesh_PrimitiveMode_01.gltf", "Mesh_PrimitiveMode_02.gltf",
      "Mesh_PrimitiveMode_03.gltf", "Mesh_PrimitiveMode_07.gltf", "Mesh_PrimitiveMode_08.gltf",
      "Mesh_PrimitiveMode_09.gltf", "Mesh_PrimitiveMode_10.gltf"};
  size_t checked = 0;
  for (const char* dir : {"meshes", "gltf"}) {
    for (const auto& entry : fs::directory_iterator(test::testdata(dir))) {
      if (entry.path().extension() == ".bin") continue;  // external glTF buffers
      const std::string name = entry.path().filename().string();
      SCOPED_TRACE(name);
      LoadedMesh m;
      try {
        m = load_mesh(entry.path().string());
      } catch (const InputError& e) {
        EXPECT_EQ(points_or_lines.count(name), 1u) << e.what();
        EXPECT_CONTAINS(e.what(), "primitives skipped");
        continue;
      }
      EXPECT_EQ(points_or_lines.count(name), 0u);
      if (name.rfind("Mesh_PrimitiveMode_", 0) == 0) {
        EXPECT_EQ(m.mesh.triangles.size(), 2u);
      }
      EXPECT_FALSE(m.mesh.triangles.empty());
      EXPECT_NE(m.source_hash, 0u);
      const auto it = expected_triangles.find(name);
      if (it != expected_triangles.end()) {
        EXPECT_EQ(m.mesh.triangles.size() + m.stats.degenerate_dropped, it->second);
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 20u);
}

// Every file of malformed/ must either be refused with an InputError naming it, or load a
// valid mesh. Decided file by file after reading each one; a new file fails the test until
// it is added here.
TEST(MeshLoadingTestdata, MalformedFilesAreRejectedOrLoadCleanly) {
  PCSO_REQUIRE_TESTDATA();
  constexpr int kReject = -1;
  // file -> kReject, or the number of triangles it must load to
  const std::map<std::string, int> expectations = {
      {"AllIndicesOutOfRange.bin", kReject},            // a buffer, not a mesh: unknown extension
      {"AllIndicesOutOfRange.gltf", kReject},           // every index >= 24 vertices
      {"BoxWithInfinites.glb", kReject},                // +-inf positions
      {"IndexOutOfRange.bin", kReject},                 // a buffer, not a mesh
      {"IndexOutOfRange.gltf", kReject},                // one index >= 24 vertices
      {"MissingBin.gltf", kReject},                     // its buffer file does not exist
      {"NoScene.gltf", kReject},                        // "scene": 0 but nothing at all
      {"OutOfMemory.off", kReject},                     // 3.5e11 vertices claimed in 309 bytes
      {"RecursiveNodes.gltf", kReject},                 // node 0 -> 1 -> 0
      {"box_UTF16BE.obj", 12},                          // UTF-16 with BOM: decoded, 6 quads
      {"crash-30d6d0f7.ply", kReject},                  // header cut off inside a property line
      {"empty.obj", kReject},                           // a comment only
      {"integer-out-of-bounds.gltf", kReject},          // byteLength 1e300, buffer file missing
      {"invalid-buffer-index.gltf", kReject},           // buffer view -> buffer 1 of 1
      {"invalid-buffer-view-index.gltf", kReject},      // accessor -> buffer view 1 of 1
      {"invalid-face-definition.obj", kReject},         // "f 1", "f 8 7"
      {"invalid-primitive-indices.gltf", kReject},      // indices -> accessor 1 of 1
      {"invalid-relative-texture-index.obj", kReject},  // faces but no vertex at all
      {"invalid-relative-vertex-index.obj", kReject},   // "f -4 -3 -2" with no vertices
      {"issue-140-zero-face-idx.obj", kReject},         // index 0
      {"issue-161-inconsistent-f.obj", 12},             // mixes "v/vt" and "v" faces: valid
      {"issue-295-trianguation-failure.obj", 28},       // 14 planar quads far from the origin
      {"issue-416.gltf", kReject},                      // no geometry, bogus image URI
      {"issue-492.glb", kReject},                       // nodes and a skin, no mesh
      {"malformed_indices.obj", kReject},               // index 12 of 8 vertices
      {"nancolor.obj", 12},                             // NaN in vertex *colours* only: a cube
      {"notenoughindices.obj", kReject},                // "f 1// 2//"
      {"ply_empty_bin.ply", kReject},                   // 0 vertices, 0 faces
      {"ply_empty_header.ply", kReject},                // no format line, no elements
      {"test-nan.obj", kReject},                        // v nan -nan nan
      {"zero-sized-bin-chunk.glb", 1},                  // a valid single triangle
      {"zero_bytes.obj", kReject},                      // empty file
  };
  size_t seen = 0;
  for (const auto& entry : fs::directory_iterator(test::testdata("malformed"))) {
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    const auto it = expectations.find(name);
    if (it == expectations.end()) {
      ADD_FAILURE() << "malformed/" << name << " has no expectation in this test";
      continue;
    }
    ++seen;
    try {
      const LoadedMesh m = load_mesh(entry.path().string());
      EXPECT_NE(it->second, kReject) << "loaded " << m.mesh.triangles.size() << " triangles";
      EXPECT_EQ(int(m.mesh.triangles.size()), it->second);
      Mesh copy = m.mesh;
      LoadStats stats;
      EXPECT_NO_THROW(validate_mesh(copy, stats, name));  // already clean: validation is a no-op
      EXPECT_EQ(copy.triangles.size(), m.mesh.triangles.size());
    } catch (const InputError& e) {
      EXPECT_EQ(it->second, kReject) << e.what();
      EXPECT_CONTAINS(e.what(), name);
    }
  }
  EXPECT_EQ(seen, expectations.size());
}

// --- limits and loading from memory (docs/robustness.md) ---------------------------------

// load_error under `limits`.
std::string limited_load_error(const std::string& path, const LoadLimits& limits) {
  try {
    load_mesh(path, limits);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << path << " loaded, expected an InputError";
  return "";
}

TEST_F(MeshLoading, LoadFromMemoryMatchesLoadFromFile) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  const LoadedMesh from_file = load_mesh(write("quad.obj", obj));
  const LoadedMesh from_memory = load_mesh_from_memory("some/dir/quad.obj", obj);
  EXPECT_EQ(from_memory.source_name, "quad.obj");
  EXPECT_EQ(from_memory.source_hash, from_file.source_hash);
  EXPECT_EQ(triangle_set(from_memory.mesh), triangle_set(from_file.mesh));

  // A glTF from memory reads no file: data URIs load, external buffers are refused.
  const std::string embedded = tetrahedron_gltf(
      R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])", data_uri(tetrahedron_buffer()));
  EXPECT_EQ(load_mesh_from_memory("t.gltf", embedded).mesh.triangles.size(), 4u);
  write("t.bin", tetrahedron_buffer());
  const std::string external =
      tetrahedron_gltf(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])", "t.bin");
  EXPECT_EQ(load_mesh(write("t.gltf", external)).mesh.triangles.size(), 4u);
  try {
    load_mesh_from_memory((dir_ / "t.gltf").string(), external);
    ADD_FAILURE() << "a glTF loaded from memory read an external buffer";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "t.gltf: ");
  }
}

TEST_F(MeshLoading, LimitsRefuseLargeFilesBeforeReadingAndTooManyTriangles) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  const std::string path = write("quad.obj", obj);
  LoadLimits limits;
  limits.max_file_bytes = obj.size() - 1;
  try {
    load_mesh(path, limits);
    ADD_FAILURE() << "loaded a file over max_file_bytes";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "quad.obj: " + path + " is " + std::to_string(obj.size()) +
                                  " bytes, over the limit of " + std::to_string(obj.size() - 1));
  }
  try {
    load_mesh_from_memory("quad.obj", obj, limits);
    ADD_FAILURE() << "loaded bytes over max_file_bytes";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "quad.obj: " + std::to_string(obj.size()) + " bytes, over the limit");
  }
  limits.max_file_bytes = obj.size();
  EXPECT_EQ(load_mesh(path, limits).mesh.triangles.size(), 2u);

  limits.max_triangles = 1;
  try {
    load_mesh(path, limits);
    ADD_FAILURE() << "loaded more triangles than max_triangles";
  } catch (const InputError& e) {
    EXPECT_CONTAINS(e.what(), "quad.obj: 2 triangles, over the limit of 1");
  }

  // glTF external buffers count against max_file_bytes together with the main file.
  write("t.bin", tetrahedron_buffer());
  const std::string gltf =
      tetrahedron_gltf(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])", "t.bin");
  LoadLimits gltf_limits;
  gltf_limits.max_file_bytes = gltf.size() + tetrahedron_buffer().size() - 1;
  EXPECT_CONTAINS(limited_load_error(write("t.gltf", gltf), gltf_limits),
                  "t.bin is 72 bytes, over the limit");
  gltf_limits.max_file_bytes += 1;
  EXPECT_EQ(load_mesh(write("t.gltf", gltf), gltf_limits).mesh.triangles.size(), 4u);
}

TEST_F(MeshLoading, GltfInstancingStopsAtTheTriangleLimitBeforeCopying) {
  // 64 instances of the 4-triangle tetrahedron: 256 triangles from a file of a few hundred
  // bytes. Instancing multiplies triangles without bytes, so it is checked as it expands.
  std::string nodes = R"("scenes": [{"nodes": [0]}], "nodes": [{"children": [)";
  for (int i = 1; i <= 64; ++i) nodes += std::to_string(i) + (i < 64 ? ", " : "]}");
  for (int i = 1; i <= 64; ++i)
    nodes += R"(, {"mesh": 0, "translation": [)" + std::to_string(i) + ", 0, 0]}";
  nodes += "]";
  const std::string path =
      write("many.gltf", tetrahedron_gltf(nodes, data_uri(tetrahedron_buffer())));
  EXPECT_EQ(load_mesh(path).mesh.triangles.size(), 256u);
  LoadLimits limits;
  limits.max_triangles = 100;
  EXPECT_CONTAINS(limited_load_error(path, limits),
                  "many.gltf: the scene expands to more than 100 triangles");
}

TEST_F(MeshLoading, HeadersClaimingABillionTrianglesAreRefusedBeforeAllocating) {
  std::string stl(80, ' ');
  append(stl, uint32_t(1000000000));
  stl += std::string(50, '\0');
  EXPECT_CONTAINS(load_error(write("huge.stl", stl)),
                  "huge.stl: binary STL header claims 1000000000 triangles");
  EXPECT_CONTAINS(
      load_error(write("faces.ply",
                       "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                       "property float y\nproperty float z\nelement face 1000000000\n"
                       "property list uchar int vertex_indices\nend_header\n" +
                           std::string(36 + 13, '\0'))),
      "faces.ply:7: element 'face' claims 1000000000 items");
  EXPECT_CONTAINS(
      load_error(write("faces.off", "OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
      "faces.off:2: header claims");
  std::string gltf = tetrahedron_gltf(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}])",
                                      data_uri(tetrahedron_buffer()));
  gltf.replace(gltf.find(R"("count": 12)"), 11, R"("count": 3000000000)");
  EXPECT_CONTAINS(load_error(write("indices.gltf", gltf)),
                  "do not fit in the 24 bytes of buffer view 1");
}

}  // namespace
}  // namespace pcso
