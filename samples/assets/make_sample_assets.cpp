// pcso-make-samples: writes the project's own sample asset library. Everything is generated
// procedurally, so the repository ships no downloaded data and any file can be regenerated.
//
//   pcso-make-samples OUTDIR [--seed N]
//
// The library is small but chosen to cover all three mesh loaders (OBJ, PLY, glTF/GLB) and the
// cases where the method is interesting or weak; README.md beside this file lists what each
// asset exercises. The same seed gives byte-identical files: the generator has its own PRNG
// (the <random> distributions are implementation-defined) and formats numbers with
// std::to_chars (locale-independent), and nlohmann::json writes object keys in sorted order.

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

constexpr double kPi = 3.14159265358979323846;

// ----- Geometry ---------------------------------------------------------------------------------

// Generators compute in double; writers round to float (binary formats) or to 5 decimals (text).
struct Vec3 {
  double x = 0, y = 0, z = 0;
};

Vec3 operator+(Vec3 a, Vec3 b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
Vec3 operator-(Vec3 a, Vec3 b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
Vec3 operator*(Vec3 a, double s) {
  return {a.x * s, a.y * s, a.z * s};
}
double dot(Vec3 a, Vec3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double length(Vec3 a) {
  return std::sqrt(dot(a, a));
}
Vec3 normalize(Vec3 a) {
  return a * (1.0 / length(a));
}

// A unit vector perpendicular to the unit vector `n`.
Vec3 any_perpendicular(Vec3 n) {
  const Vec3 helper = std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  return normalize(cross(n, helper));
}

constexpr Vec3 kUp{0, 1, 0};

// A polygon mesh. Generators emit polygons (quads, n-gon caps) and each writer decides whether
// to keep them (OBJ, so the loader's triangulation is exercised) or to fan-triangulate them
// (PLY, glTF). Every polygon is convex and counter-clockwise seen from outside, so a fan is a
// valid triangulation and all triangles face outwards.
struct PolyMesh {
  std::vector<Vec3> positions;
  std::vector<uint32_t> face_sizes;
  std::vector<uint32_t> face_indices;

  uint32_t add_vertex(Vec3 p) {
    positions.push_back(p);
    return static_cast<uint32_t>(positions.size() - 1);
  }
  void add_face(const std::vector<uint32_t>& corners) {
    face_sizes.push_back(static_cast<uint32_t>(corners.size()));
    face_indices.insert(face_indices.end(), corners.begin(), corners.end());
  }
  size_t triangle_count() const {
    size_t count = 0;
    for (uint32_t size : face_sizes) count += size - 2;
    return count;
  }
  std::vector<uint32_t> fan_triangles() const {
    std::vector<uint32_t> triangles;
    triangles.reserve(3 * triangle_count());
    size_t start = 0;
    for (uint32_t size : face_sizes) {
      for (uint32_t k = 1; k + 1 < size; ++k) {
        triangles.insert(triangles.end(), {face_indices[start], face_indices[start + k],
                                           face_indices[start + k + 1]});
      }
      start += size;
    }
    return triangles;
  }
  void scale(double s) {
    for (Vec3& p : positions) p = p * s;
  }
};

// ----- Deterministic randomness
// -------------------------------------------------------------------

// SplitMix64: tiny, fast, and identical on every platform, unlike std::uniform_*_distribution.
class Rng {
 public:
  // Each asset draws from its own stream, so changing one generator leaves the others' bytes.
  Rng(uint64_t seed, uint64_t stream) : state_(seed ^ (stream * 0xD1B54A32D192ED03ull)) {}

  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  Vec3 unit_vector() {
    const double z = uniform(-1.0, 1.0);
    const double phi = uniform(0.0, 2.0 * kPi);
    const double r = std::sqrt(1.0 - z * z);
    return {r * std::cos(phi), r * std::sin(phi), z};
  }

 private:
  uint64_t state_;
};

// ----- Shared shape builders
// ----------------------------------------------------------------------

Vec3 polyline_tangent(const std::vector<Vec3>& path, size_t i) {
  const size_t last = path.size() - 1;
  const size_t a = i == 0 ? 0 : i - 1;
  const size_t b = i == last ? last : i + 1;
  return normalize(path[b] - path[a]);
}

// Point and tangent at fraction `s` of an evenly spaced polyline.
Vec3 polyline_point(const std::vector<Vec3>& path, double s) {
  const double f = s * static_cast<double>(path.size() - 1);
  const size_t i = std::min(static_cast<size_t>(f), path.size() - 2);
  const double w = f - static_cast<double>(i);
  return path[i] * (1.0 - w) + path[i + 1] * w;
}
Vec3 polyline_direction(const std::vector<Vec3>& path, double s) {
  const double f = s * static_cast<double>(path.size() - 1);
  const size_t i = std::min(static_cast<size_t>(f), path.size() - 2);
  return normalize(path[i + 1] - path[i]);
}

// Appends a capped tube around the evenly spaced polyline `path`, `sides` vertices per ring, the
// radius tapering linearly from `r0` to `r1`. The sides are quads and each cap is one n-gon.
// Rings use parallel-transport frames, so a bending branch does not twist its quads.
void add_tube(PolyMesh& mesh, const std::vector<Vec3>& path, double r0, double r1, int sides) {
  const size_t rings = path.size();
  const uint32_t first = static_cast<uint32_t>(mesh.positions.size());
  Vec3 u = any_perpendicular(polyline_tangent(path, 0));
  for (size_t i = 0; i < rings; ++i) {
    const Vec3 t = polyline_tangent(path, i);
    u = normalize(u - t * dot(u, t));
    const Vec3 v = cross(t, u);  // (u, v, t) is right-handed: rings run counter-clockwise
    const double r = r0 + (r1 - r0) * static_cast<double>(i) / static_cast<double>(rings - 1);
    for (int j = 0; j < sides; ++j) {
      const double a = 2.0 * kPi * j / sides;
      mesh.add_vertex(path[i] + (u * std::cos(a) + v * std::sin(a)) * r);
    }
  }
  const uint32_t n = static_cast<uint32_t>(sides);
  auto at = [&](size_t ring, uint32_t j) {
    return first + static_cast<uint32_t>(ring) * n + j % n;
  };
  for (size_t i = 0; i + 1 < rings; ++i) {
    for (uint32_t j = 0; j < n; ++j)
      mesh.add_face({at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
  }
  std::vector<uint32_t> base, tip;
  for (uint32_t j = 0; j < n; ++j) {
    base.push_back(at(0, n - 1 - j));  // seen from -t: reversed
    tip.push_back(at(rings - 1, j));
  }
  mesh.add_face(base);
  mesh.add_face(tip);
}

// Icosahedron subdivided `levels` times, vertices on the unit sphere, shared between faces.
PolyMesh make_icosphere(int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  PolyMesh mesh;
  for (Vec3 p : {Vec3{-1, t, 0}, Vec3{1, t, 0}, Vec3{-1, -t, 0}, Vec3{1, -t, 0}, Vec3{0, -1, t},
                 Vec3{0, 1, t}, Vec3{0, -1, -t}, Vec3{0, 1, -t}, Vec3{t, 0, -1}, Vec3{t, 0, 1},
                 Vec3{-t, 0, -1}, Vec3{-t, 0, 1}}) {
    mesh.add_vertex(normalize(p));
  }
  std::vector<uint32_t> triangles = {0, 11, 5, 0, 5,  1,  0,  1,  7,  0,  7, 10, 0, 10, 11,
                                     1, 5,  9, 5, 11, 4,  11, 10, 2,  10, 7, 6,  7, 1,  8,
                                     3, 9,  4, 3, 4,  2,  3,  2,  6,  3,  6, 8,  3, 8,  9,
                                     4, 9,  5, 2, 4,  11, 6,  2,  10, 8,  6, 7,  9, 8,  1};
  for (int level = 0; level < levels; ++level) {
    // Each edge is split once, whichever of its two triangles reaches it first.
    std::unordered_map<uint64_t, uint32_t> midpoints;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const uint64_t key = (uint64_t{std::min(a, b)} << 32) | std::max(a, b);
      auto found = midpoints.find(key);
      if (found != midpoints.end()) return found->second;
      const uint32_t m = mesh.add_vertex(normalize(mesh.positions[a] + mesh.positions[b]));
      midpoints.emplace(key, m);
      return m;
    };
    std::vector<uint32_t> finer;
    finer.reserve(4 * triangles.size());
    for (size_t i = 0; i < triangles.size(); i += 3) {
      const uint32_t a = triangles[i], b = triangles[i + 1], c = triangles[i + 2];
      const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      finer.insert(finer.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    triangles = std::move(finer);
  }
  for (size_t i = 0; i < triangles.size(); i += 3) {
    mesh.add_face({triangles[i], triangles[i + 1], triangles[i + 2]});
  }
  return mesh;
}

// ----- tree.obj ---------------------------------------------------------------------------------

// Branching is recursive: level 0 is the trunk, the last level are twigs carrying the leaves.
struct TreeLevel {
  int sides;            // ring resolution: the trunk gets more, twigs fewer
  int segments;         // polyline segments (bends) per branch
  int children;         // branches sprouting from this one; the last one continues the tip
  double first_child;   // lateral children sprout between this fraction of the length and 0.95
  double child_length;  // child length / this length (laterals near the base are longer)
  double wobble;        // random direction change per segment
  double lift;          // upward pull per segment (phototropism): keeps the crown up and round
};
constexpr std::array<TreeLevel, 5> kTreeLevels = {{
    {12, 6, 6, 0.40, 1.00, 0.05, 0.02},
    {10, 5, 4, 0.30, 0.75, 0.12, 0.06},
    {8, 4, 4, 0.25, 0.70, 0.15, 0.05},
    {8, 3, 3, 0.25, 0.65, 0.18, 0.04},
    {8, 2, 0, 0.00, 0.00, 0.20, 0.03},
}};
constexpr int kLeavesPerTwig = 14;
constexpr double kTreeHeight = 4.0;
constexpr double kGoldenAngle = 2.399963229728653;  // spreads siblings around their parent

struct Tree {
  PolyMesh wood;    // closed tubes
  PolyMesh leaves;  // single-sided diamonds
};

class TreeGrower {
 public:
  TreeGrower(Rng& rng, Tree& tree) : rng_(rng), tree_(tree) {}

  void grow(Vec3 base, Vec3 dir, double length, double radius, size_t level) {
    const TreeLevel& shape = kTreeLevels[level];
    std::vector<Vec3> path{base};
    const double step = length / shape.segments;
    for (int k = 0; k < shape.segments; ++k) {
      path.push_back(path.back() + dir * step);
      // Bend after the step, so the trunk's first ring stays flat on the ground.
      dir = normalize(dir + rng_.unit_vector() * shape.wobble + kUp * shape.lift);
    }
    const double tip_radius = radius * 0.6;
    add_tube(tree_.wood, path, radius, tip_radius, shape.sides);
    if (shape.children == 0) {
      add_leaves(path);
      return;
    }

    double azimuth = rng_.uniform(0.0, 2.0 * kPi);
    for (int c = 0; c < shape.children; ++c) {
      const bool leader = c == shape.children - 1;
      const double s = leader ? 1.0
                              : shape.first_child + (0.95 - shape.first_child) *
                                                        (c + rng_.uniform(0.2, 0.8)) /
                                                        (shape.children - 1);
      const Vec3 t = polyline_direction(path, s);
      const Vec3 u = any_perpendicular(t);
      const Vec3 v = cross(t, u);
      azimuth += kGoldenAngle + rng_.uniform(-0.3, 0.3);
      const double spread = leader ? rng_.uniform(0.15, 0.35) : rng_.uniform(0.7, 1.05);
      const Vec3 child_dir =
          normalize(t * std::cos(spread) +
                    (u * std::cos(azimuth) + v * std::sin(azimuth)) * std::sin(spread));
      // Lower laterals are longer: that is what rounds the crown instead of making a cone.
      const double position = (s - shape.first_child) / (1.0 - shape.first_child);
      const double length_scale = leader ? 0.65 : 0.85 - 0.35 * position;
      const double radius_at = radius + (tip_radius - radius) * s;
      // Children start on the parent's centre line, so their base caps are hidden inside it.
      grow(polyline_point(path, s), child_dir, length * shape.child_length * length_scale,
           radius_at * (leader ? 0.8 : 0.65), level + 1);
    }
  }

 private:
  // A cluster of diamond leaves (two triangles each) along the outer part of a twig.
  void add_leaves(const std::vector<Vec3>& twig) {
    for (int k = 0; k < kLeavesPerTwig; ++k) {
      const double s = rng_.uniform(0.3, 1.0);
      const Vec3 base = polyline_point(twig, s) + rng_.unit_vector() * 0.015;
      const Vec3 axis =
          normalize(polyline_direction(twig, s) * 0.5 + rng_.unit_vector() * 0.9 + kUp * 0.25);
      const Vec3 side = any_perpendicular(axis);
      const Vec3 other = cross(axis, side);
      const double roll = rng_.uniform(0.0, 2.0 * kPi);  // random leaf plane about its axis
      const Vec3 across = side * std::cos(roll) + other * std::sin(roll);
      const double leaf_length = rng_.uniform(0.07, 0.10);
      const Vec3 widest = base + axis * (0.4 * leaf_length);
      const Vec3 half_width = across * (0.25 * leaf_length);
      PolyMesh& leaves = tree_.leaves;
      const uint32_t b = leaves.add_vertex(base);
      const uint32_t r = leaves.add_vertex(widest + half_width);
      const uint32_t t = leaves.add_vertex(base + axis * leaf_length);
      const uint32_t l = leaves.add_vertex(widest - half_width);
      leaves.add_face({b, r, t});
      leaves.add_face({b, t, l});
    }
  }

  Rng& rng_;
  Tree& tree_;
};

// The whole tree, scaled about its trunk base (the origin) to exactly kTreeHeight.
Tree make_tree(Rng& rng) {
  Tree tree;
  TreeGrower(rng, tree).grow({0, 0, 0}, kUp, 1.6, 0.10, 0);
  double top = 0;
  for (const PolyMesh* part : {&tree.wood, &tree.leaves}) {
    for (Vec3 p : part->positions) top = std::max(top, p.y);
  }
  tree.wood.scale(kTreeHeight / top);
  tree.leaves.scale(kTreeHeight / top);
  return tree;
}

// ----- Text and binary encoding -----------------------------------------------------------------

// Fixed-point text with `decimals` digits; -0 prints as 0 so mirrored runs compare equal.
void append_fixed(std::string& out, double value, int decimals) {
  if (std::abs(value) < 0.5 * std::pow(10.0, -decimals)) value = 0.0;
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed, decimals);
  out.append(buffer, result.ptr);
}

void append_integer(std::string& out, int64_t value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, result.ptr);
}

void append_obj_vertex(std::string& out, Vec3 p) {
  out += 'v';
  for (double c : {p.x, p.y, p.z}) {
    out += ' ';
    append_fixed(out, c, 5);
  }
  out += '\n';
}

// All vertices first, then faces with absolute (1-based) indices: the common form.
void append_obj_absolute(std::string& out, const PolyMesh& mesh, int64_t& vertices_written) {
  const int64_t base = vertices_written;
  for (Vec3 p : mesh.positions) append_obj_vertex(out, p);
  vertices_written += static_cast<int64_t>(mesh.positions.size());
  size_t start = 0;
  for (uint32_t size : mesh.face_sizes) {
    out += 'f';
    for (uint32_t k = 0; k < size; ++k) {
      out += ' ';
      append_integer(out, base + mesh.face_indices[start + k] + 1);
    }
    out += '\n';
    start += size;
  }
}

// Relative indices (-1 is the vertex written last), as streaming exporters write them: each
// vertex is written just before the first face that uses it.
void append_obj_relative(std::string& out, const PolyMesh& mesh, int64_t& vertices_written) {
  int64_t local_written = 0;
  size_t start = 0;
  for (uint32_t size : mesh.face_sizes) {
    const uint32_t* corners = &mesh.face_indices[start];
    const int64_t needed = *std::max_element(corners, corners + size) + int64_t{1};
    for (; local_written < needed; ++local_written) {
      append_obj_vertex(out, mesh.positions[static_cast<size_t>(local_written)]);
    }
    out += 'f';
    for (uint32_t k = 0; k < size; ++k) {
      out += ' ';
      append_integer(out, int64_t{corners[k]} - local_written);
    }
    out += '\n';
    start += size;
  }
  for (; local_written < static_cast<int64_t>(mesh.positions.size()); ++local_written) {
    append_obj_vertex(out, mesh.positions[static_cast<size_t>(local_written)]);
  }
  vertices_written += local_written;
}

// Little-endian byte sink for PLY and glTF payloads, whatever the host's byte order.
class ByteWriter {
 public:
  void u8(uint8_t v) { bytes_.push_back(static_cast<char>(v)); }
  void u16(uint16_t v) {
    for (int shift = 0; shift < 16; shift += 8) u8(static_cast<uint8_t>(v >> shift));
  }
  void u32(uint32_t v) {
    for (int shift = 0; shift < 32; shift += 8) u8(static_cast<uint8_t>(v >> shift));
  }
  void i32(int32_t v) { u32(static_cast<uint32_t>(v)); }
  void f32(float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    u32(bits);
  }
  void pad_to(size_t alignment, char fill) {
    while (bytes_.size() % alignment != 0) bytes_.push_back(fill);
  }
  size_t size() const { return bytes_.size(); }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

std::string ply_header(std::string_view format, std::string_view comment, size_t vertices,
                       size_t faces) {
  std::string header = "ply\nformat ";
  header += format;
  header += " 1.0\ncomment ";
  header += comment;
  header += "\nelement vertex " + std::to_string(vertices) +
            "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
            std::to_string(faces) + "\nproperty list uchar int vertex_indices\nend_header\n";
  return header;
}

std::string encode_ply_binary(const PolyMesh& mesh, std::string_view comment) {
  const std::vector<uint32_t> triangles = mesh.fan_triangles();
  ByteWriter body;
  for (Vec3 p : mesh.positions) {
    for (double c : {p.x, p.y, p.z}) body.f32(static_cast<float>(c));
  }
  for (size_t i = 0; i < triangles.size(); i += 3) {
    body.u8(3);
    for (size_t k = 0; k < 3; ++k) body.i32(static_cast<int32_t>(triangles[i + k]));
  }
  return ply_header("binary_little_endian", comment, mesh.positions.size(), triangles.size() / 3) +
         body.bytes();
}

std::string encode_ply_ascii(const PolyMesh& mesh, std::string_view comment) {
  const std::vector<uint32_t> triangles = mesh.fan_triangles();
  std::string out = ply_header("ascii", comment, mesh.positions.size(), triangles.size() / 3);
  for (Vec3 p : mesh.positions) {
    append_fixed(out, p.x, 6);
    out += ' ';
    append_fixed(out, p.y, 6);
    out += ' ';
    append_fixed(out, p.z, 6);
    out += '\n';
  }
  for (size_t i = 0; i < triangles.size(); i += 3) {
    out += '3';
    for (size_t k = 0; k < 3; ++k) {
      out += ' ';
      append_integer(out, triangles[i + k]);
    }
    out += '\n';
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t group = 0;
    for (size_t k = 0; k < 3; ++k) {
      const uint32_t byte = k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u;
      group |= byte << (16 - 8 * k);
    }
    for (size_t k = 0; k < 4; ++k) {
      out += k <= n ? kAlphabet[(group >> (18 - 6 * k)) & 63u] : '=';
    }
  }
  return out;
}

// ----- glTF -------------------------------------------------------------------------------------

constexpr int kGltfFloat = 5126;
constexpr int kGltfUnsignedShort = 5123;
constexpr int kGltfUnsignedInt = 5125;
constexpr int kGltfArrayBuffer = 34962;
constexpr int kGltfElementArrayBuffer = 34963;

// POSITION accessors must carry min/max, and they must match the stored floats exactly.
void add_position_bounds(nlohmann::json& accessor, const std::vector<Vec3>& positions) {
  std::array<float, 3> lo, hi;
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (Vec3 p : positions) {
    const std::array<float, 3> f = {static_cast<float>(p.x), static_cast<float>(p.y),
                                    static_cast<float>(p.z)};
    for (size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], f[k]);
      hi[k] = std::max(hi[k], f[k]);
    }
  }
  accessor["min"] = {lo[0], lo[1], lo[2]};
  accessor["max"] = {hi[0], hi[1], hi[2]};
}

nlohmann::json quaternion_about(Vec3 axis, double angle) {
  const Vec3 a = normalize(axis) * std::sin(angle / 2.0);
  return {a.x, a.y, a.z, std::cos(angle / 2.0)};
}

// A smooth closed blob: an icosphere pushed in and out by a few low-frequency sinusoids, whose
// phases come from the seed. The radius stays within [0.6, 1.4], so the surface stays star-
// shaped about the origin and cannot fold onto itself.
PolyMesh make_blob(Rng& rng) {
  PolyMesh mesh = make_icosphere(4);
  std::array<double, 4> phase;
  for (double& p : phase) p = rng.uniform(0.0, 2.0 * kPi);
  for (Vec3& p : mesh.positions) {
    const double r = 1.0 + 0.18 * std::sin(2.3 * p.x + phase[0]) +
                     0.14 * std::sin(3.1 * p.y + phase[1]) * std::cos(1.7 * p.z + phase[2]) +
                     0.08 * std::sin(4.2 * p.z + 2.1 * p.x + phase[3]);
    p = p * r;
  }
  return mesh;
}

// blob.gltf: separate (non-interleaved) position and 32-bit index views in one buffer embedded
// as a data URI, and a two-node hierarchy: a TRS parent above a child with a matrix.
std::string encode_blob_gltf(const PolyMesh& mesh) {
  const std::vector<uint32_t> indices = mesh.fan_triangles();
  ByteWriter buffer;
  for (Vec3 p : mesh.positions) {
    for (double c : {p.x, p.y, p.z}) buffer.f32(static_cast<float>(c));
  }
  const size_t positions_bytes = buffer.size();
  for (uint32_t i : indices) buffer.u32(i);
  const size_t indices_bytes = buffer.size() - positions_bytes;

  nlohmann::json position_accessor = {{"bufferView", 0},
                                      {"byteOffset", 0},
                                      {"componentType", kGltfFloat},
                                      {"count", mesh.positions.size()},
                                      {"type", "VEC3"}};
  add_position_bounds(position_accessor, mesh.positions);
  nlohmann::json gltf = {
      {"asset", {{"version", "2.0"}, {"generator", "pcso-make-samples"}}},
      {"scene", 0},
      {"scenes", {{{"name", "blob"}, {"nodes", {0}}}}},
      {"nodes",
       {{{"name", "blob_pivot"},
         {"translation", {0.0, 1.1, 0.0}},
         {"rotation", quaternion_about({1, 0, 1}, 35.0 * kPi / 180.0)},
         {"scale", {1.0, 0.8, 1.2}},
         {"children", {1}}},
        // Column-major T(0, 0.15, 0) * Rz(90 degrees) * S(0.7): decomposable, as glTF requires.
        {{"name", "blob"},
         {"matrix",
          {0.0, 0.7, 0.0, 0.0, -0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 0.0, 0.0, 0.15, 0.0, 1.0}},
         {"mesh", 0}}}},
      {"meshes",
       {{{"name", "blob"},
         {"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"mode", 4}}}}}}},
      {"accessors",
       {position_accessor,
        {{"bufferView", 1},
         {"byteOffset", 0},
         {"componentType", kGltfUnsignedInt},
         {"count", indices.size()},
         {"type", "SCALAR"}}}},
      {"bufferViews",
       {{{"buffer", 0},
         {"byteOffset", 0},
         {"byteLength", positions_bytes},
         {"target", kGltfArrayBuffer}},
        {{"buffer", 0},
         {"byteOffset", positions_bytes},
         {"byteLength", indices_bytes},
         {"target", kGltfElementArrayBuffer}}}},
      {"buffers",
       {{{"byteLength", buffer.size()},
         {"uri", "data:application/octet-stream;base64," + base64(buffer.bytes())}}}}};
  return gltf.dump(1) + "\n";
}

// A jagged low-poly rock: a once-subdivided icosahedron with random radial jitter, squashed,
// and lifted so its lowest point sits slightly below y = 0 (rocks look embedded in the ground).
PolyMesh make_rock(Rng& rng) {
  PolyMesh mesh = make_icosphere(1);
  double lowest = 0.0;
  for (Vec3& p : mesh.positions) {
    const double r = rng.uniform(0.78, 1.12);
    p = Vec3{0.55 * p.x, 0.38 * p.y, 0.45 * p.z} * r;
    lowest = std::min(lowest, p.y);
  }
  for (Vec3& p : mesh.positions) p.y -= lowest + 0.03;
  return mesh;
}

// Smooth vertex normals: the area-weighted sum of the adjacent faces' normals.
std::vector<Vec3> vertex_normals(const PolyMesh& mesh) {
  std::vector<Vec3> normals(mesh.positions.size());
  const std::vector<uint32_t> triangles = mesh.fan_triangles();
  for (size_t i = 0; i < triangles.size(); i += 3) {
    const Vec3 a = mesh.positions[triangles[i]];
    const Vec3 n =
        cross(mesh.positions[triangles[i + 1]] - a, mesh.positions[triangles[i + 2]] - a);
    for (size_t k = 0; k < 3; ++k) normals[triangles[i + k]] = normals[triangles[i + k]] + n;
  }
  for (Vec3& n : normals) n = normalize(n);
  return normals;
}

constexpr int kRockCount = 4;

// rocks.glb: ONE mesh with interleaved position + normal (byteStride 24) and 16-bit indices,
// instanced by kRockCount child nodes of a "rock_field" root, one per jittered quadrant of the
// 3 x 3 ground square.
std::string encode_rocks_glb(const PolyMesh& rock, Rng& rng) {
  const std::vector<uint32_t> indices = rock.fan_triangles();
  const std::vector<Vec3> normals = vertex_normals(rock);
  ByteWriter bin;
  for (size_t i = 0; i < rock.positions.size(); ++i) {
    const Vec3 p = rock.positions[i];
    const Vec3 n = normals[i];
    for (double c : {p.x, p.y, p.z, n.x, n.y, n.z}) bin.f32(static_cast<float>(c));
  }
  const size_t vertex_bytes = bin.size();
  for (uint32_t i : indices) bin.u16(static_cast<uint16_t>(i));
  const size_t index_bytes = bin.size() - vertex_bytes;
  const size_t buffer_bytes = bin.size();
  bin.pad_to(4, '\0');

  nlohmann::json nodes = nlohmann::json::array();
  nlohmann::json children = nlohmann::json::array();
  nodes.push_back({{"name", "rock_field"}});
  for (int k = 0; k < kRockCount; ++k) {
    const double cx = (k % 2 == 0 ? -0.75 : 0.75) + rng.uniform(-0.2, 0.2);
    const double cz = (k / 2 == 0 ? -0.75 : 0.75) + rng.uniform(-0.2, 0.2);
    const double size = rng.uniform(0.6, 1.0);
    // Yaw only, so each rock keeps its flat-ish underside on the ground.
    nodes.push_back(
        {{"name", "rock_" + std::to_string(k)},
         {"mesh", 0},
         {"translation", {cx, 0.0, cz}},
         {"rotation", quaternion_about(kUp, rng.uniform(0.0, 2.0 * kPi))},
         {"scale", {size * rng.uniform(0.9, 1.1), size, size * rng.uniform(0.9, 1.1)}}});
    children.push_back(k + 1);
  }
  nodes[0]["children"] = children;

  nlohmann::json position_accessor = {{"bufferView", 0},
                                      {"byteOffset", 0},
                                      {"componentType", kGltfFloat},
                                      {"count", rock.positions.size()},
                                      {"type", "VEC3"}};
  add_position_bounds(position_accessor, rock.positions);
  const nlohmann::json gltf = {
      {"asset", {{"version", "2.0"}, {"generator", "pcso-make-samples"}}},
      {"scene", 0},
      {"scenes", {{{"name", "rocks"}, {"nodes", {0}}}}},
      {"nodes", nodes},
      {"meshes",
       {{{"name", "rock"},
         {"primitives",
          {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}, {"mode", 4}}}}}}},
      {"accessors",
       {position_accessor,
        {{"bufferView", 0},
         {"byteOffset", 12},
         {"componentType", kGltfFloat},
         {"count", rock.positions.size()},
         {"type", "VEC3"}},
        {{"bufferView", 1},
         {"byteOffset", 0},
         {"componentType", kGltfUnsignedShort},
         {"count", indices.size()},
         {"type", "SCALAR"}}}},
      {"bufferViews",
       {{{"buffer", 0},
         {"byteOffset", 0},
         {"byteLength", vertex_bytes},
         {"byteStride", 24},
         {"target", kGltfArrayBuffer}},
        {{"buffer", 0},
         {"byteOffset", vertex_bytes},
         {"byteLength", index_bytes},
         {"target", kGltfElementArrayBuffer}}}},
      {"buffers", {{{"byteLength", buffer_bytes}}}}};

  std::string json_text = gltf.dump();
  json_text.resize((json_text.size() + 3) / 4 * 4, ' ');  // the JSON chunk pads with spaces
  ByteWriter glb;
  glb.u32(0x46546C67);  // "glTF"
  glb.u32(2);
  glb.u32(static_cast<uint32_t>(12 + 8 + json_text.size() + 8 + bin.size()));
  glb.u32(static_cast<uint32_t>(json_text.size()));
  glb.u32(0x4E4F534A);  // "JSON"
  std::string out = glb.bytes() + json_text;
  ByteWriter bin_chunk;
  bin_chunk.u32(static_cast<uint32_t>(bin.size()));
  bin_chunk.u32(0x004E4942);  // "BIN\0"
  return out + bin_chunk.bytes() + bin.bytes();
}

// ----- fence.ply
// ----------------------------------------------------------------------------------

struct Point2 {
  double x, y;
};

// Clips a convex polygon to the half-plane n.x * x + n.y * y <= c (one Sutherland-Hodgman pass).
std::vector<Point2> clip_to_half_plane(const std::vector<Point2>& polygon, Point2 n, double c) {
  std::vector<Point2> out;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2 a = polygon[i];
    const Point2 b = polygon[(i + 1) % polygon.size()];
    const double da = n.x * a.x + n.y * a.y - c;
    const double db = n.x * b.x + n.y * b.y - c;
    if (da <= 0) out.push_back(a);
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) {
      const double w = da / (da - db);
      out.push_back({a.x + (b.x - a.x) * w, a.y + (b.y - a.y) * w});
    }
  }
  // A corner exactly on the line comes out twice; a zero-length edge would give the prism a
  // zero-area side.
  std::vector<Point2> unique;
  for (const Point2& p : out) {
    const Point2& q = unique.empty() ? out.back() : unique.back();
    if (std::hypot(p.x - q.x, p.y - q.y) > 1e-9) unique.push_back(p);
  }
  return unique;
}

double polygon_area(const std::vector<Point2>& polygon) {
  double twice = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2 a = polygon[i], b = polygon[(i + 1) % polygon.size()];
    twice += a.x * b.y - b.x * a.y;
  }
  return 0.5 * twice;
}

// Extrudes a convex counter-clockwise polygon of the xy plane from z0 to z1 (a closed prism).
void add_prism(PolyMesh& mesh, const std::vector<Point2>& polygon, double z0, double z1) {
  const uint32_t n = static_cast<uint32_t>(polygon.size());
  const uint32_t first = static_cast<uint32_t>(mesh.positions.size());
  for (const Point2& p : polygon) mesh.add_vertex({p.x, p.y, z0});
  for (const Point2& p : polygon) mesh.add_vertex({p.x, p.y, z1});
  std::vector<uint32_t> back, front;
  for (uint32_t i = 0; i < n; ++i) {
    back.push_back(first + n - 1 - i);
    front.push_back(first + n + i);
    const uint32_t j = (i + 1) % n;
    mesh.add_face({first + i, first + j, first + n + j, first + n + i});
  }
  mesh.add_face(back);
  mesh.add_face(front);
}

void add_box(PolyMesh& mesh, Vec3 lo, Vec3 hi) {
  add_prism(mesh, {{lo.x, lo.y}, {hi.x, lo.y}, {hi.x, hi.y}, {lo.x, hi.y}}, lo.z, hi.z);
}

// A garden lattice fence along x, facing z: five posts, two rails, and in each of the four
// panels two layers of 45-degree slats, one layer per diagonal, clipped to the panel. The holes
// are about twice the slat width, so the fence covers roughly half of what lies behind it.
PolyMesh make_fence() {
  constexpr int kPosts = 5;
  constexpr double kPostHalf = 0.05, kPostHeight = 1.3;
  constexpr double kRailHalfDepth = 0.03;
  constexpr double kLowRail[2] = {0.14, 0.22}, kHighRail[2] = {1.02, 1.10};
  constexpr double kSlatWidth = 0.025, kSlatSpacing = 0.085;
  PolyMesh mesh;
  const double x_first = -0.5 * (kPosts - 1);
  for (int i = 0; i < kPosts; ++i) {
    const double x = x_first + i;
    add_box(mesh, {x - kPostHalf, 0.0, -kPostHalf}, {x + kPostHalf, kPostHeight, kPostHalf});
  }
  for (const double* rail : {kLowRail, kHighRail}) {
    add_box(mesh, {x_first, rail[0], -kRailHalfDepth}, {-x_first, rail[1], kRailHalfDepth});
  }
  const double s = std::sqrt(0.5);
  struct Layer {
    Point2 normal;  // across the slats
    double z0, z1;
  };
  const Layer layers[2] = {{{s, -s}, -0.014, -0.002}, {{s, s}, 0.002, 0.014}};
  for (int i = 0; i + 1 < kPosts; ++i) {
    const double x0 = x_first + i + kPostHalf, x1 = x_first + i + 1 - kPostHalf;
    const double y0 = kLowRail[1], y1 = kHighRail[0];
    const std::vector<Point2> panel = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    for (const Layer& layer : layers) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const Point2& p : panel) {
        lo = std::min(lo, layer.normal.x * p.x + layer.normal.y * p.y);
        hi = std::max(hi, layer.normal.x * p.x + layer.normal.y * p.y);
      }
      // Slat centre lines on one global grid, so slats line up from panel to panel.
      const auto first = static_cast<int64_t>(std::ceil((lo - 0.5 * kSlatWidth) / kSlatSpacing));
      const auto last = static_cast<int64_t>(std::floor((hi + 0.5 * kSlatWidth) / kSlatSpacing));
      for (int64_t k = first; k <= last; ++k) {
        const double c = static_cast<double>(k) * kSlatSpacing;
        std::vector<Point2> slat = clip_to_half_plane(panel, layer.normal, c + 0.5 * kSlatWidth);
        slat =
            clip_to_half_plane(slat, {-layer.normal.x, -layer.normal.y}, -(c - 0.5 * kSlatWidth));
        // Corner slivers would be needle triangles; a real lattice has none either.
        if (slat.size() >= 3 && polygon_area(slat) > 2e-4)
          add_prism(mesh, slat, layer.z0, layer.z1);
      }
    }
  }
  return mesh;
}

// ----- Output
// -------------------------------------------------------------------------------------

// Temporary file and rename: an interrupted run never leaves a half-written asset behind.
void write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) throw std::runtime_error("cannot write " + temporary.string());
  }
  std::filesystem::rename(temporary, path);
}

struct AssetReport {
  std::string file;
  size_t vertices;
  size_t triangles;
};

std::vector<AssetReport> make_library(const std::filesystem::path& dir, uint64_t seed) {
  std::vector<AssetReport> reports;
  const std::string seed_text = std::to_string(seed);

  {
    Rng rng(seed, 1);
    const Tree tree = make_tree(rng);
    const size_t vertices = tree.wood.positions.size() + tree.leaves.positions.size();
    const size_t triangles = tree.wood.triangle_count() + tree.leaves.triangle_count();
    std::string obj = "# pcso sample asset: procedural tree, seed " + seed_text +
                      " (pcso-make-samples)\n"
                      "# Y up, trunk base at the origin on y = 0, 4 units tall. " +
                      std::to_string(vertices) + " vertices, " + std::to_string(triangles) +
                      " triangles once triangulated.\n"
                      "# Wood: quad sides and n-gon caps, absolute indices. Leaves: two-triangle "
                      "diamonds, relative (negative) indices.\n";
    int64_t written = 0;
    append_obj_absolute(obj, tree.wood, written);
    append_obj_relative(obj, tree.leaves, written);
    write_file(dir / "tree.obj", obj);
    reports.push_back({"tree.obj", vertices, triangles});
  }
  {
    const PolyMesh fence = make_fence();
    write_file(dir / "fence.ply",
               encode_ply_binary(fence, "pcso sample asset: lattice fence (pcso-make-samples)"));
    reports.push_back({"fence.ply", fence.positions.size(), fence.triangle_count()});
  }
  {
    Rng rng(seed, 2);
    const PolyMesh blob = make_blob(rng);
    write_file(dir / "blob.gltf", encode_blob_gltf(blob));
    reports.push_back({"blob.gltf", blob.positions.size(), blob.triangle_count()});
  }
  {
    Rng rng(seed, 3);
    const PolyMesh rock = make_rock(rng);
    write_file(dir / "rocks.glb", encode_rocks_glb(rock, rng));
    reports.push_back(
        {"rocks.glb", kRockCount * rock.positions.size(), kRockCount * rock.triangle_count()});
  }
  {
    // Zero thickness: the bounding box is flat and every plane but one sees it edge-on.
    std::string obj =
        "# pcso sample asset: leaf card, a single unit quad in the plane z = 0 "
        "(pcso-make-samples)\n";
    PolyMesh card;
    for (Vec3 p : {Vec3{-0.5, 0, 0}, Vec3{0.5, 0, 0}, Vec3{0.5, 1, 0}, Vec3{-0.5, 1, 0}}) {
      card.add_vertex(p);
    }
    card.add_face({0, 1, 2, 3});
    int64_t written = 0;
    append_obj_absolute(obj, card, written);
    write_file(dir / "leafcard.obj", obj);
    reports.push_back({"leafcard.obj", card.positions.size(), card.triangle_count()});
  }
  {
    // Long and thin (aspect 30:1): one large plane extent and one tiny one.
    PolyMesh pillar;
    add_tube(pillar, {{0, 0, 0}, {0, 3, 0}}, 0.05, 0.05, 16);
    write_file(dir / "pillar.ply",
               encode_ply_ascii(pillar,
                                "pcso sample asset: pillar, radius 0.05, y from 0 to 3 "
                                "(pcso-make-samples)"));
    reports.push_back({"pillar.ply", pillar.positions.size(), pillar.triangle_count()});
  }
  return reports;
}

constexpr char kUsage[] =
    "usage: pcso-make-samples OUTDIR [--seed N]\n"
    "Writes the procedural sample assets (tree.obj, fence.ply, blob.gltf, rocks.glb,\n"
    "leafcard.obj, pillar.ply) into OUTDIR. The same seed gives byte-identical files;\n"
    "the seed changes tree.obj, blob.gltf and rocks.glb (default seed: 1).\n";

bool parse_seed(std::string_view text, uint64_t& seed) {
  const auto result = std::from_chars(text.data(), text.data() + text.size(), seed);
  return result.ec == std::errc() && result.ptr == text.data() + text.size();
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (arg == "--seed" || arg.rfind("--seed=", 0) == 0) {
      std::string_view value;
      if (arg == "--seed") {
        if (i + 1 == argc) {
          std::fprintf(stderr, "pcso-make-samples: --seed needs a value\n%s", kUsage);
          return 2;
        }
        value = argv[++i];
      } else {
        value = arg.substr(7);
      }
      if (!parse_seed(value, seed)) {
        std::fprintf(stderr, "pcso-make-samples: --seed wants an unsigned integer, not '%.*s'\n",
                     static_cast<int>(value.size()), value.data());
        return 2;
      }
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr, "pcso-make-samples: unknown option '%s'\n%s", argv[i], kUsage);
      return 2;
    } else if (out_dir.empty()) {
      out_dir = arg;
    } else {
      std::fprintf(stderr, "pcso-make-samples: more than one OUTDIR ('%s', '%s')\n%s",
                   out_dir.c_str(), argv[i], kUsage);
      return 2;
    }
  }
  if (out_dir.empty()) {
    std::fputs(kUsage, stderr);
    return 2;
  }

  try {
    std::filesystem::create_directories(out_dir);
    for (const AssetReport& r : make_library(out_dir, seed)) {
      std::printf("%-13s %7zu vertices %7zu triangles\n", r.file.c_str(), r.vertices, r.triangles);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcso-make-samples: %s\n", e.what());
    return 1;
  }
  return 0;
}
