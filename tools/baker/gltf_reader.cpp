// glTF 2.0 (.gltf with external or data-URI buffers, and .glb) through tinygltf.
//
// tinygltf parses the JSON and loads the buffers; everything after that is ours, because
// tinygltf does not check what a loader needs: every accessor and buffer view range is checked
// against its buffer in 64-bit arithmetic (count * stride must not wrap), every index against
// the vertex count, and the node graph for cycles and bad indices.
//
// What is loaded: the default scene ("scene"), or scene 0 when the file names none; a file
// without scenes contributes all its root nodes (nodes that are no node's child). Node
// transforms (matrix, or translation * rotation * scale) are composed down the hierarchy and
// every mesh instance is copied in world space (a mesh used by two nodes gives two copies;
// a mirroring transform has its triangles' winding flipped back). Primitive modes TRIANGLES,
// TRIANGLE_STRIP and TRIANGLE_FAN, indexed or not, are read; POINTS and LINES* primitives and
// primitives without POSITION are counted in primitives_skipped, per instance. POSITION may be
// float or a (normalized or not) 8/16-bit integer type (KHR_mesh_quantization), interleaved,
// sparse, or without a buffer view (zeros plus sparse values). Skins, morph targets and
// EXT_mesh_gpu_instancing are not applied (a warning says so); files that require Draco or
// meshopt compression or GPU instancing are refused. Node cycles, node indices out of range
// and hierarchies that expand beyond fixed limits (kMax* below) are refused too.
//
// Images are never decoded and external image files never read: textures cannot fail a load.
#include <sys/stat.h>

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "mesh_readers.h"
#include "text_scan.h"

namespace pcso::detail {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "glTF buffers are little-endian; this reader copies them as they are");

// Column-major like glTF: element (row r, column c) is m[c * 4 + r].
using Mat4 = std::array<double, 16>;

constexpr Mat4 kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 m{};
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[size_t(k * 4 + r)] * b[size_t(c * 4 + k)];
      m[size_t(c * 4 + r)] = s;
    }
  }
  return m;
}

Vec3 transform_point(const Mat4& m, Vec3 p) {
  return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12],
          m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
          m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
}

double determinant3(const Mat4& m) {
  return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
         m[8] * (m[1] * m[6] - m[5] * m[2]);
}

// --- tinygltf callbacks ------------------------------------------------------------------

constexpr const char* kImageSkipped = "pcso: image files are not read";

struct FsContext {
  SourceHash* hash = nullptr;
  std::string main_name;
  bool external_files = true;   // false for a load from memory: no file is ever read
  uint64_t external_bytes = 0;  // what external buffers may still add (LoadLimits)
};

bool is_image_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
  for (const char* image : {".png", ".jpg", ".jpeg", ".ktx", ".ktx2", ".webp", ".dds", ".basis",
                            ".bmp", ".gif", ".tga", ".hdr", ".exr", ".avif"}) {
    if (ext == image) return true;
  }
  return false;
}

bool fs_file_exists(const std::string& path, void* user_data) {
  if (!static_cast<const FsContext*>(user_data)->external_files) return false;
  // tinygltf also looks for a missing file in the current directory ("./name"); a relative
  // URI is relative to the glTF file only, so that second guess is refused (the first candidate
  // is always absolute: see base_dir below).
  if (path.rfind("./", 0) == 0) return false;
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// Paths are not shell words: no ~ or $VAR expansion (tinygltf's default uses wordexp).
std::string fs_expand_file_path(const std::string& path, void*) {
  return path;
}

bool fs_read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                        void* user_data) {
  auto* context = static_cast<FsContext*>(user_data);
  if (is_image_path(path)) {
    if (err) *err += kImageSkipped;
    return false;  // tinygltf then keeps the image's URI and only warns
  }
  if (!context->external_files) {
    if (err) *err += "pcso: external files are not read when loading from memory";
    return false;
  }
  try {
    const std::string bytes = read_file_bytes(path, std::filesystem::path(path).filename().string(),
                                              context->external_bytes);
    context->external_bytes -= bytes.size();
    context->hash->add(bytes.data(), bytes.size());
    out->assign(bytes.begin(), bytes.end());
    return true;
  } catch (const std::exception& e) {
    if (err) *err += e.what();
    return false;
  }
}

bool fs_write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&,
                         void*) {
  if (err) *err += "pcso never writes glTF files";
  return false;
}

// Images are only decoded for rendering; the baker needs none, so decoding is a no-op that
// always succeeds (a broken texture must not fail the load of good geometry).
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

// --- GLB container -----------------------------------------------------------------------

uint32_t load_u32(std::string_view bytes, size_t offset) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + offset, 4);
  return v;
}

// Checks the GLB chunk layout before tinygltf sees it (tinygltf 2.7 checks the BIN chunk's
// length without its 8-byte chunk header and can read past the end). Returns the length to
// parse: the header's, which may be shorter than the file (trailing bytes get a warning).
uint32_t check_glb(const std::string& name, std::string_view bytes, LoadStats& stats) {
  if (bytes.size() < 20) {
    throw InputError(name + ": too short for a GLB file (" + std::to_string(bytes.size()) +
                     " bytes)");
  }
  if (bytes.substr(0, 4) != "glTF") throw InputError(name + ": not a GLB file (no glTF magic)");
  const uint32_t version = load_u32(bytes, 4), length = load_u32(bytes, 8);
  if (version != 2) {
    throw InputError(name + ": GLB version " + std::to_string(version) + " (need 2)");
  }
  if (length > bytes.size()) {
    throw InputError(name + ": GLB header says " + std::to_string(length) +
                     " bytes but the file has " + std::to_string(bytes.size()) +
                     " (truncated file?)");
  }
  if (length < bytes.size()) {
    stats.warnings.push_back(name + ": " + std::to_string(bytes.size() - length) +
                             " bytes after the end of the GLB data ignored");
  }
  uint64_t offset = 12;
  for (int chunk = 0; offset < length; ++chunk) {
    if (length - offset < 8) {
      throw InputError(name + ": GLB chunk " + std::to_string(chunk) + " header at offset " +
                       std::to_string(offset) + " is cut off by the end of the data");
    }
    const uint32_t chunk_length = load_u32(bytes, size_t(offset));
    const uint32_t chunk_type = load_u32(bytes, size_t(offset) + 4);
    if (chunk_length > length - offset - 8) {
      throw InputError(name + ": GLB chunk " + std::to_string(chunk) + " [offset " +
                       std::to_string(offset) + ", " + std::to_string(chunk_length) +
                       " bytes] ends past the GLB length " + std::to_string(length));
    }
    if (chunk == 0 && (chunk_type != 0x4E4F534Au || chunk_length == 0)) {
      throw InputError(name + ": the first GLB chunk must be a non-empty JSON chunk");
    }
    offset += 8 + uint64_t(chunk_length);
  }
  return length;
}

// --- Accessors ---------------------------------------------------------------------------

int component_size(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;  // INT and DOUBLE are not glTF 2.0 component types
  }
}

// One component as a double; normalized integers per the glTF 2.0 specification (3.11).
double read_component(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto v = int8_t(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: return 0;
  }
}

std::string type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "type " + std::to_string(type);
  }
}

std::string component_name(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return "BYTE";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return "UNSIGNED_BYTE";
    case TINYGLTF_COMPONENT_TYPE_SHORT: return "SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return "UNSIGNED_INT";
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return "FLOAT";
    default: return "component type " + std::to_string(component_type);
  }
}

// Limits on what a small file can make us allocate. Accessors without a buffer view are all
// zeros (plus sparse values), so nothing in the file bounds their count. A node hierarchy that
// reuses subtrees expands exponentially, and instancing multiplies vertices: the scene is
// capped at 2^26 vertices (1.5 GiB as the baker's doubles), far above what one impostor needs.
constexpr uint64_t kMaxUnbackedCount = uint64_t(1) << 20;
constexpr uint64_t kMaxNodeInstances = uint64_t(1) << 22;
constexpr uint64_t kMaxSceneVertices = uint64_t(1) << 26;

// A decoded primitive in mesh space, shared by all instances of its mesh.
struct Primitive {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  bool skipped = false;  // points/lines or no POSITION
};

// Occurrences of one kind of oddity, reported as a single warning.
struct Occurrences {
  uint64_t count = 0;
  std::string first;

  void add(const std::string& where) {
    if (count++ == 0) first = where;
  }
  void report(const std::string& name, const std::string& what, LoadStats& stats) const {
    if (count == 0) return;
    stats.warnings.push_back(name + ": " + std::to_string(count) + " " + what +
                             " (first: " + first + ")");
  }
};

class GltfScene {
 public:
  GltfScene(const std::string& name, const tinygltf::Model& model, uint64_t max_triangles,
            LoadStats& stats)
      : name_(name),
        model_(model),
        max_triangles_(max_triangles),
        stats_(stats),
        meshes_(model.meshes.size()) {}

  Mesh build() {
    check_extensions();
    traverse();
    // One warning per kind, however many primitives: a file must not flood the log.
    no_position_.report(name_, "primitives without POSITION skipped", stats_);
    partial_triangles_.report(name_, "TRIANGLES primitives with a vertex count not a multiple of 3",
                              stats_);
    morph_targets_.report(name_, "primitives with morph targets loaded in their base shape",
                          stats_);
    skinned_.report(name_, "skinned mesh instances loaded in their bind pose, without joints",
                    stats_);
    if (out_.triangles.empty() && stats_.primitives_skipped == 0) {
      size_t referenced = 0;
      for (const auto& m : meshes_) referenced += m.decoded;
      if (referenced == 0) {
        throw InputError(name_ + ": no triangles: no scene node uses a mesh (the file has " +
                         std::to_string(model_.meshes.size()) + " meshes, " +
                         std::to_string(model_.nodes.size()) + " nodes, " +
                         std::to_string(model_.scenes.size()) + " scenes)");
      }
    }
    return std::move(out_);
  }

 private:
  struct MeshCache {
    bool decoded = false;
    std::vector<Primitive> primitives;
  };

  [[noreturn]] void fail(const std::string& what) const { throw InputError(name_ + ": " + what); }

  void check_extensions() {
    for (const std::string& ext : model_.extensionsRequired) {
      if (ext == "KHR_draco_mesh_compression" || ext == "EXT_meshopt_compression" ||
          ext == "EXT_mesh_gpu_instancing") {
        fail("the file requires extension " + ext + ", which pcso does not support");
      }
    }
    for (const std::string& ext : model_.extensionsUsed) {
      if (ext == "EXT_mesh_gpu_instancing") {
        stats_.warnings.push_back(name_ + ": EXT_mesh_gpu_instancing instances are not " +
                                  "expanded (each instanced node is loaded once)");
      }
    }
  }

  // --- node graph ---

  std::vector<int> root_nodes() {
    if (!model_.scenes.empty()) {
      int scene = model_.defaultScene;
      if (scene < 0) {
        scene = 0;
      } else if (size_t(scene) >= model_.scenes.size()) {
        fail("default scene " + std::to_string(scene) + " does not exist (" +
             std::to_string(model_.scenes.size()) + " scenes)");
      }
      return model_.scenes[size_t(scene)].nodes;
    }
    std::vector<char> is_child(model_.nodes.size(), 0);
    for (const auto& node : model_.nodes) {
      for (int child : node.children) {
        if (child >= 0 && size_t(child) < is_child.size()) is_child[size_t(child)] = 1;
      }
    }
    std::vector<int> roots;
    for (size_t i = 0; i < model_.nodes.size(); ++i) {
      if (!is_child[i]) roots.push_back(int(i));
    }
    if (!model_.nodes.empty()) {
      stats_.warnings.push_back(name_ + ": no scenes; loading all " + std::to_string(roots.size()) +
                                " root nodes");
    }
    if (!model_.nodes.empty() && roots.empty()) {
      fail("no scenes, and every node is some node's child (the node graph has a cycle)");
    }
    return roots;
  }

  Mat4 local_transform(int index) const {
    const tinygltf::Node& node = model_.nodes[size_t(index)];
    const std::string what = "node " + std::to_string(index) + ": ";
    Mat4 m = kIdentity;
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) {
        fail(what + "matrix has " + std::to_string(node.matrix.size()) + " values, needs 16");
      }
      for (size_t i = 0; i < 16; ++i) m[i] = node.matrix[i];
      const double eps = 1e-6;
      // Written as !(... <= eps) so that a NaN fails too.
      if (!(std::fabs(m[3]) <= eps && std::fabs(m[7]) <= eps && std::fabs(m[11]) <= eps &&
            std::fabs(m[15] - 1) <= eps)) {
        fail(what + "matrix is not affine (bottom row " + format_number(m[3]) + " " +
             format_number(m[7]) + " " + format_number(m[11]) + " " + format_number(m[15]) + ")");
      }
      m[3] = m[7] = m[11] = 0;
      m[15] = 1;
    } else {
      const auto& t = node.translation;
      const auto& r = node.rotation;
      const auto& s = node.scale;
      if ((!t.empty() && t.size() != 3) || (!r.empty() && r.size() != 4) ||
          (!s.empty() && s.size() != 3)) {
        fail(what + "translation/rotation/scale must have 3/4/3 values");
      }
      double q[4] = {0, 0, 0, 1};  // x y z w
      if (!r.empty()) {
        const double len = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
        if (!(len > 0) || !std::isfinite(len)) fail(what + "rotation is not a valid quaternion");
        // The specification requires unit quaternions; normalize so that a rounding-off
        // rotation does not also scale.
        for (int i = 0; i < 4; ++i) q[i] = r[size_t(i)] / len;
      }
      const double x = q[0], y = q[1], z = q[2], w = q[3];
      const double rot[3][3] = {
          {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
      const double scale[3] = {s.empty() ? 1 : s[0], s.empty() ? 1 : s[1], s.empty() ? 1 : s[2]};
      for (int c = 0; c < 3; ++c) {
        for (int row = 0; row < 3; ++row) m[size_t(c * 4 + row)] = rot[row][c] * scale[c];
      }
      if (!t.empty()) {
        m[12] = t[0];
        m[13] = t[1];
        m[14] = t[2];
      }
    }
    for (double v : m) {
      if (!std::isfinite(v)) fail(what + "non-finite transform");
    }
    return m;
  }

  void traverse() {
    const size_t node_count = model_.nodes.size();
    struct Frame {
      int node;
      Mat4 world;
      size_t next_child;
    };
    std::vector<Frame> stack;
    std::vector<char> on_path(node_count, 0);
    // Local transforms, computed on first use: a node may be visited many times.
    std::vector<Mat4> locals(node_count);
    std::vector<char> have_local(node_count, 0);
    uint64_t instances = 0;

    // `parent_node` -1: a root of the scene. Messages are built only on failure.
    auto referrer = [](int parent_node) {
      return parent_node < 0 ? std::string("the scene") : "node " + std::to_string(parent_node);
    };
    auto enter = [&](int node, const Mat4& parent, int parent_node) {
      if (node < 0 || size_t(node) >= node_count) {
        fail(referrer(parent_node) + " refers to node " + std::to_string(node) +
             ", which does not exist (" + std::to_string(node_count) + " nodes)");
      }
      if (on_path[size_t(node)]) {
        fail("the node graph has a cycle: node " + std::to_string(node) + " is its own ancestor (" +
             referrer(parent_node) + " refers to it)");
      }
      if (++instances > kMaxNodeInstances) {
        fail("the node hierarchy expands to more than " + std::to_string(kMaxNodeInstances) +
             " node instances (subtrees shared by several parents?)");
      }
      if (!have_local[size_t(node)]) {
        locals[size_t(node)] = local_transform(node);
        have_local[size_t(node)] = 1;
      }
      const Mat4 world = multiply(parent, locals[size_t(node)]);
      const int mesh = model_.nodes[size_t(node)].mesh;
      if (mesh >= 0) instantiate(node, mesh, world);
      if (mesh >= 0 && model_.nodes[size_t(node)].skin >= 0) {
        skinned_.add("node " + std::to_string(node));
      }
      on_path[size_t(node)] = 1;
      stack.push_back({node, world, 0});
    };

    for (int root : root_nodes()) {
      enter(root, kIdentity, -1);
      while (!stack.empty()) {
        Frame& top = stack.back();
        const auto& children = model_.nodes[size_t(top.node)].children;
        if (top.next_child < children.size()) {
          const int child = children[top.next_child++];
          const Mat4 parent = top.world;  // `top` dies when enter() grows the stack
          enter(child, parent, top.node);
        } else {
          on_path[size_t(top.node)] = 0;
          stack.pop_back();
        }
      }
    }
  }

  void instantiate(int node, int mesh_index, const Mat4& world) {
    if (size_t(mesh_index) >= model_.meshes.size()) {
      fail("node " + std::to_string(node) + " refers to mesh " + std::to_string(mesh_index) +
           ", which does not exist (" + std::to_string(model_.meshes.size()) + " meshes)");
    }
    const bool mirrored = determinant3(world) < 0;
    for (const Primitive& p : decode_mesh(mesh_index)) {
      if (p.skipped) {
        ++stats_.primitives_skipped;
        continue;
      }
      const uint64_t base = out_.positions.size();
      if (base + p.positions.size() > kMaxSceneVertices) {
        fail("the scene expands to more than " + std::to_string(kMaxSceneVertices) +
             " vertices (at node " + std::to_string(node) + ", mesh " + std::to_string(mesh_index) +
             ")");
      }
      // Instancing multiplies triangles without adding bytes: checked before they are copied.
      if (out_.triangles.size() + p.triangles.size() > max_triangles_) {
        fail("the scene expands to more than " + std::to_string(max_triangles_) +
             " triangles (LoadLimits::max_triangles; at node " + std::to_string(node) + ", mesh " +
             std::to_string(mesh_index) + ")");
      }
      for (const Vec3& v : p.positions) out_.positions.push_back(transform_point(world, v));
      const auto b = uint32_t(base);
      for (const auto& t : p.triangles) {
        // A mirroring transform turns the winding; swap two corners to keep it.
        out_.triangles.push_back(mirrored ? std::array<uint32_t, 3>{t[0] + b, t[2] + b, t[1] + b}
                                          : std::array<uint32_t, 3>{t[0] + b, t[1] + b, t[2] + b});
      }
      stats_.triangles_read += p.triangles.size();
    }
  }

  // --- meshes and accessors ---

  const std::vector<Primitive>& decode_mesh(int mesh_index) {
    MeshCache& cache = meshes_[size_t(mesh_index)];
    if (cache.decoded) return cache.primitives;
    const tinygltf::Mesh& mesh = model_.meshes[size_t(mesh_index)];
    for (size_t i = 0; i < mesh.primitives.size(); ++i) {
      const std::string what =
          "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(i);
      cache.primitives.push_back(decode_primitive(mesh.primitives[i], what));
      if (!mesh.primitives[i].targets.empty()) morph_targets_.add(what);
    }
    cache.decoded = true;
    return cache.primitives;
  }

  Primitive decode_primitive(const tinygltf::Primitive& primitive, const std::string& what) {
    Primitive out;
    const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE ||
        mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
      out.skipped = true;
      return out;
    }
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      fail(what + ": unknown primitive mode " + std::to_string(mode));
    }
    const auto position = primitive.attributes.find("POSITION");
    if (position == primitive.attributes.end()) {
      no_position_.add(what);
      out.skipped = true;
      return out;
    }

    const std::vector<double>& xyz = positions(position->second, what);
    const uint64_t count = xyz.size() / 3;
    if (count > std::numeric_limits<uint32_t>::max()) fail(what + ": too many vertices");

    std::vector<uint32_t> indices;
    if (primitive.indices >= 0) {
      uint64_t index_count = 0;
      const std::vector<double> raw = read_accessor(
          primitive.indices, TINYGLTF_TYPE_SCALAR,
          {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
           TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
          what + " indices", index_count);
      indices.resize(size_t(index_count));
      for (size_t i = 0; i < index_count; ++i) {
        if (raw[i] >= double(count)) {
          fail(what + ": index " + format_number(raw[i]) + " >= " + std::to_string(count) +
               " vertices");
        }
        indices[i] = uint32_t(raw[i]);
      }
    } else {
      indices.resize(size_t(count));
      for (size_t i = 0; i < count; ++i) indices[i] = uint32_t(i);
    }

    const size_t n = indices.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      for (size_t i = 0; i + 2 < n; i += 3) {
        out.triangles.push_back({indices[i], indices[i + 1], indices[i + 2]});
      }
      if (n % 3 != 0) {
        partial_triangles_.add(what + " (" + std::to_string(n) + " vertices, the last " +
                               std::to_string(n % 3) + " ignored)");
      }
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      // Triangle i is (i, i+1, i+2), every odd one flipped (specification 3.7.2.1).
      for (size_t i = 0; i + 2 < n; ++i) {
        out.triangles.push_back(
            i % 2 == 0 ? std::array<uint32_t, 3>{indices[i], indices[i + 1], indices[i + 2]}
                       : std::array<uint32_t, 3>{indices[i + 1], indices[i], indices[i + 2]});
      }
    } else {
      for (size_t i = 1; i + 1 < n; ++i) {
        out.triangles.push_back({indices[0], indices[i], indices[i + 1]});
      }
    }

    // Keep only the vertices this primitive uses: primitives often index subsets of one
    // shared POSITION accessor, which would otherwise be copied whole for each of them.
    constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
    std::vector<uint32_t> remap(size_t(count), kUnused);
    for (const auto& t : out.triangles) {
      for (uint32_t v : t) remap[v] = 0;
    }
    for (size_t v = 0; v < count; ++v) {
      if (remap[v] == kUnused) continue;
      remap[v] = uint32_t(out.positions.size());
      out.positions.push_back({xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]});
    }
    for (auto& t : out.triangles) {
      for (uint32_t& v : t) v = remap[v];
    }
    return out;
  }

  // Decoded POSITION accessors, by accessor index: shared by the primitives that use them.
  const std::vector<double>& positions(int accessor, const std::string& what) {
    auto it = position_cache_.find(accessor);
    if (it != position_cache_.end()) return it->second;
    uint64_t count = 0;
    std::vector<double> xyz =
        read_accessor(accessor, TINYGLTF_TYPE_VEC3,
                      {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
                       TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
                       TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                      what + " POSITION", count);
    // Checked here, before transforms turn an infinity into NaNs, to report the file's values.
    for (size_t i = 0; i < xyz.size(); i += 3) {
      if (!std::isfinite(xyz[i]) || !std::isfinite(xyz[i + 1]) || !std::isfinite(xyz[i + 2])) {
        fail(what + " POSITION (accessor " + std::to_string(accessor) + "): vertex " +
             std::to_string(i / 3) + " is not finite (" + format_number(xyz[i]) + ", " +
             format_number(xyz[i + 1]) + ", " + format_number(xyz[i + 2]) + ")");
      }
    }
    return position_cache_.emplace(accessor, std::move(xyz)).first->second;
  }

  // Start of `count` elements of `element_size` bytes, `stride` apart, at `byte_offset` in
  // buffer view `view`, after checking that all of them lie inside the view and the view
  // inside its buffer. `allow_stride`: the view's byteStride applies (vertex attributes).
  const unsigned char* locate(int view, uint64_t byte_offset, uint64_t count, uint64_t element_size,
                              bool allow_stride, uint64_t& stride, const std::string& what) const {
    if (view < 0 || size_t(view) >= model_.bufferViews.size()) {
      fail(what + ": buffer view " + std::to_string(view) + " does not exist (" +
           std::to_string(model_.bufferViews.size()) + " buffer views)");
    }
    const tinygltf::BufferView& bv = model_.bufferViews[size_t(view)];
    const std::string bv_name = "buffer view " + std::to_string(view);
    if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size()) {
      fail(what + ": " + bv_name + " refers to buffer " + std::to_string(bv.buffer) +
           ", which does not exist (" + std::to_string(model_.buffers.size()) + " buffers)");
    }
    const uint64_t buffer_size = model_.buffers[size_t(bv.buffer)].data.size();
    const uint64_t bv_offset = bv.byteOffset, bv_length = bv.byteLength;
    if (bv_offset > buffer_size || bv_length > buffer_size - bv_offset) {
      fail(what + ": " + bv_name + " [offset " + std::to_string(bv_offset) + ", " +
           std::to_string(bv_length) + " bytes] ends past the end of buffer " +
           std::to_string(bv.buffer) + " (" + std::to_string(buffer_size) + " bytes)");
    }
    stride = allow_stride && bv.byteStride != 0 ? uint64_t(bv.byteStride) : element_size;
    if (stride < element_size) {
      fail(what + ": " + bv_name + " byteStride " + std::to_string(stride) +
           " is smaller than the element size " + std::to_string(element_size));
    }
    if (count > 0) {
      // Last element ends at byte_offset + (count - 1) * stride + element_size; compared
      // without forming that sum, which can wrap for hostile counts.
      const bool fits = byte_offset <= bv_length && element_size <= bv_length - byte_offset &&
                        count - 1 <= (bv_length - byte_offset - element_size) / stride;
      if (!fits) {
        fail(what + ": " + std::to_string(count) + " elements of " + std::to_string(element_size) +
             " bytes, stride " + std::to_string(stride) + ", from offset " +
             std::to_string(byte_offset) + " do not fit in the " + std::to_string(bv_length) +
             " bytes of " + bv_name);
      }
    }
    return model_.buffers[size_t(bv.buffer)].data.data() + bv_offset + byte_offset;
  }

  // All components of accessor `index` as doubles (count * components values), sparse
  // substitution applied. `type`: the required element type; `allowed`: component types.
  std::vector<double> read_accessor(int index, int type, std::initializer_list<int> allowed,
                                    const std::string& what, uint64_t& count) const {
    if (index < 0 || size_t(index) >= model_.accessors.size()) {
      fail(what + ": accessor " + std::to_string(index) + " does not exist (" +
           std::to_string(model_.accessors.size()) + " accessors)");
    }
    const tinygltf::Accessor& a = model_.accessors[size_t(index)];
    const std::string where = what + " (accessor " + std::to_string(index) + ")";
    if (a.type != type) {
      fail(where + ": element type " + type_name(a.type) + ", needs " + type_name(type));
    }
    bool ok = false;
    for (int c : allowed) ok = ok || c == a.componentType;
    if (!ok) fail(where + ": component type " + component_name(a.componentType) + " not allowed");
    const uint64_t components = type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
    const uint64_t comp_size = uint64_t(component_size(a.componentType));
    const uint64_t element_size = components * comp_size;
    count = a.count;
    if (a.bufferView < 0 && count > kMaxUnbackedCount) {
      fail(where + ": " + std::to_string(count) + " elements without a buffer view");
    }

    const unsigned char* data = nullptr;
    uint64_t stride = 0;
    if (a.bufferView >= 0) {
      data = locate(a.bufferView, a.byteOffset, count, element_size, /*allow_stride=*/true, stride,
                    where);
    }
    // `count` is now bounded by the bytes of the file (or by kMaxUnbackedCount).
    std::vector<double> values(size_t(count * components), 0.0);
    if (data) {
      for (uint64_t i = 0; i < count; ++i) {
        const unsigned char* element = data + i * stride;
        for (uint64_t c = 0; c < components; ++c) {
          values[size_t(i * components + c)] =
              read_component(element + c * comp_size, a.componentType, a.normalized);
        }
      }
    }
    if (a.sparse.isSparse) apply_sparse(a, where, components, comp_size, values);
    return values;
  }

  void apply_sparse(const tinygltf::Accessor& a, const std::string& where, uint64_t components,
                    uint64_t comp_size, std::vector<double>& values) const {
    const auto& s = a.sparse;
    if (s.count < 1 || uint64_t(s.count) > a.count) {
      fail(where + ": sparse count " + std::to_string(s.count) + " not in [1, " +
           std::to_string(a.count) + "]");
    }
    const int index_type = s.indices.componentType;
    if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      fail(where + ": sparse indices of " + component_name(index_type) + " not allowed");
    }
    if (s.indices.byteOffset < 0 || s.values.byteOffset < 0) {
      fail(where + ": negative sparse byteOffset");
    }
    const auto n = uint64_t(s.count);
    uint64_t index_stride = 0, value_stride = 0;
    const unsigned char* idx = locate(s.indices.bufferView, uint64_t(s.indices.byteOffset), n,
                                      uint64_t(component_size(index_type)), false, index_stride,
                                      where + " sparse indices");
    const unsigned char* val =
        locate(s.values.bufferView, uint64_t(s.values.byteOffset), n, components * comp_size, false,
               value_stride, where + " sparse values");
    for (uint64_t i = 0; i < n; ++i) {
      const double target = read_component(idx + i * index_stride, index_type, false);
      if (target >= double(a.count)) {
        fail(where + ": sparse index " + format_number(target) + " >= count " +
             std::to_string(a.count));
      }
      for (uint64_t c = 0; c < components; ++c) {
        values[size_t(uint64_t(target) * components + c)] =
            read_component(val + i * value_stride + c * comp_size, a.componentType, a.normalized);
      }
    }
  }

  const std::string& name_;
  const tinygltf::Model& model_;
  uint64_t max_triangles_;  // LoadLimits::max_triangles
  LoadStats& stats_;
  std::vector<MeshCache> meshes_;
  std::map<int, std::vector<double>> position_cache_;
  Occurrences no_position_, partial_triangles_, morph_targets_, skinned_;
  Mesh out_;
};

// tinygltf's messages are newline-separated lines; keep the meaningful ones.
void add_tinygltf_warnings(const std::string& name, const std::string& warn, LoadStats& stats) {
  size_t start = 0;
  while (start < warn.size()) {
    size_t end = warn.find('\n', start);
    if (end == std::string::npos) end = warn.size();
    const std::string line = warn.substr(start, end - start);
    start = end + 1;
    // Image files are skipped on purpose (see fs_read_whole_file): not worth a warning.
    if (line.empty() || line.find(kImageSkipped) != std::string::npos ||
        line.find("for image[") != std::string::npos) {
      continue;
    }
    stats.warnings.push_back(name + ": " + line);
  }
}

std::string first_lines(const std::string& text) {
  std::string out = text.substr(0, 1000);
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  for (char& c : out) c = c == '\n' ? ';' : c;
  return out.empty() ? "unknown error" : out;
}

}  // namespace

Mesh read_gltf(const std::string& path, const std::string& file_name, std::string_view bytes,
               bool binary, const LoadLimits& limits, LoadStats& stats, SourceHash& hash) {
  if (bytes.size() > std::numeric_limits<uint32_t>::max()) {
    throw InputError(file_name + ": glTF files of 4 GiB or more are not supported");
  }
  FsContext context;
  context.hash = &hash;
  context.main_name = file_name;
  context.external_files = !path.empty();
  // load_mesh checked the main file against the limit.
  context.external_bytes = limits.max_file_bytes - bytes.size();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  loader.SetFsCallbacks(
      {&fs_file_exists, &fs_expand_file_path, &fs_read_whole_file, &fs_write_whole_file, &context});
  // Absolute, so that the fs_file_exists rule above can tell our candidate from tinygltf's
  // current-directory guess.
  const std::string base_dir =
      path.empty() ? std::string()
                   : std::filesystem::absolute(std::filesystem::path(path)).parent_path().string();

  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  if (binary) {
    const uint32_t length = check_glb(file_name, bytes, stats);
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn,
                                     reinterpret_cast<const unsigned char*>(bytes.data()), length,
                                     base_dir);
  } else {
    ok = loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                    static_cast<unsigned int>(bytes.size()), base_dir);
  }
  if (!ok) throw InputError(file_name + ": " + first_lines(err.empty() ? warn : err));
  add_tinygltf_warnings(file_name, warn, stats);
  return GltfScene(file_name, model, limits.max_triangles, stats).build();
}

}  // namespace pcso::detail
