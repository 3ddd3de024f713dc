#include "scenes.h"

#include <cmath>
#include <stdexcept>

#include "mesh_loader.h"
#include "random.h"

namespace pcso::lightcuts {
namespace {

uint64_t name_hash(const std::string& name) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  return h;
}

LoadedMesh named(const std::string& name, Mesh mesh) {
  LoadedMesh m;
  m.mesh = std::move(mesh);
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = name;
  m.source_hash = name_hash(name);
  return m;
}

void append_box(Mesh& m, Vec3 lo, Vec3 hi) {
  const uint32_t b = static_cast<uint32_t>(m.positions.size());
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  }
  // Two counter-clockwise (seen from outside) triangles per face.
  const uint32_t faces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& f : faces) {
    m.triangles.push_back({b + f[0], b + f[1], b + f[2]});
    m.triangles.push_back({b + f[0], b + f[2], b + f[3]});
  }
}

Placement yaw(double angle, Vec3 offset, double scale = 1) {
  Placement p;
  const double c = std::cos(angle), s = std::sin(angle);
  p.rotation = {c, 0, s, 0, 1, 0, -s, 0, c};
  p.offset = offset;
  p.scale = scale;
  return p;
}

Placement on_ground_at(const Mesh& mesh, double height, Vec3 at, double angle = 0) {
  Placement p = samples::fit_on_ground(mesh, height);
  const Placement turn = yaw(angle, {});
  std::array<double, 9> r{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) r[3 * i + j] += turn.rotation[3 * i + k] * p.rotation[3 * k + j];
    }
  }
  p.rotation = r;
  p.offset = turn.apply(p.offset) + at;
  return p;
}

}  // namespace

LoadedMesh box_mesh(const std::string& name, Vec3 lo, Vec3 hi) {
  Mesh m;
  append_box(m, lo, hi);
  return named(name, std::move(m));
}

LoadedMesh column_mesh(const std::string& name, double r, double height, int sides) {
  Mesh m;
  const uint32_t n = static_cast<uint32_t>(sides);
  for (uint32_t i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979323846 * i / n;
    m.positions.push_back({r * std::cos(a), 0, -r * std::sin(a)});
    m.positions.push_back({r * std::cos(a), height, -r * std::sin(a)});
  }
  m.positions.push_back({0, 0, 0});       // 2n: bottom centre
  m.positions.push_back({0, height, 0});  // 2n + 1: top centre
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t j = (i + 1) % n;
    m.triangles.push_back({2 * i, 2 * j, 2 * j + 1});
    m.triangles.push_back({2 * i, 2 * j + 1, 2 * i + 1});
    m.triangles.push_back({2 * n + 1, 2 * i + 1, 2 * j + 1});
    m.triangles.push_back({2 * n, 2 * j, 2 * i});
  }
  return named(name, std::move(m));
}

LoadedMesh aeroplane_mesh() {
  Mesh m;
  append_box(m, {-1.0, -0.12, -0.12}, {1.0, 0.12, 0.12});    // fuselage
  append_box(m, {-0.25, -0.03, -1.1}, {0.2, 0.03, 1.1});     // wings
  append_box(m, {-1.0, -0.02, -0.42}, {-0.72, 0.02, 0.42});  // tailplane
  append_box(m, {-1.0, 0.0, -0.02}, {-0.7, 0.45, 0.02});     // fin
  return named("aeroplane", std::move(m));
}

const std::vector<std::string>& scene_names() {
  static const std::vector<std::string> names{"airwar", "colonnade", "forest", "colonnade-slabs"};
  return names;
}

SceneDescription make_scene(const std::string& name, const std::string& assets_dir) {
  if (name == "airwar") return make_airwar_scene();
  if (name == "colonnade") return make_colonnade_scene(assets_dir);
  if (name == "colonnade-slabs") return make_colonnade_scene(assets_dir, ColonnadeBuilding::slabs);
  if (name == "forest") return make_forest_scene(assets_dir);
  if (name == "shelter") return make_shelter_scene();
  throw std::invalid_argument("unknown scene '" + name +
                              "' (expected airwar, colonnade, colonnade-slabs, forest or shelter)");
}

SceneDescription make_airwar_scene(int aeroplanes) {
  SceneDescription d;
  d.name = "airwar";
  d.materials = {{{0.50, 0.48, 0.42}, 0, 1}, {{0.55, 0.58, 0.62}, 0.3, 40}};
  d.objects.push_back({aeroplane_mesh(), false});
  eval::Rng rng(0xa1a1);
  for (int i = 0; i < aeroplanes; ++i) {
    const Vec3 at{rng.uniform(-12, 12), rng.uniform(1.5, 6.0), rng.uniform(-12, 8)};
    d.instances.push_back({0, yaw(rng.uniform(-0.5, 0.5) + 0.6, at, rng.uniform(0.8, 1.2)), 1});
  }
  d.ground_half_size = 40;
  d.camera = {{0, 13, 19}, {0, 0.5, -2}, {0, 1, 0}, 50};
  d.sky.sun_direction = normalize(Vec3{-0.4, 0.8, 0.45});
  d.light_region_center = {0, 1.5, -1};
  d.light_region_radius = 14;
  d.vpl_clamp_distance = 0.3;
  return d;
}

SceneDescription make_colonnade_scene(const std::string& assets_dir, ColonnadeBuilding building) {
  SceneDescription d;
  d.name = building == ColonnadeBuilding::slabs ? "colonnade-slabs" : "colonnade";
  d.materials = {{{0.50, 0.50, 0.48}, 0, 1},       // floor (the ground)
                 {{0.72, 0.70, 0.64}, 0, 1},       // walls and roof
                 {{0.78, 0.74, 0.66}, 0.1, 20},    // columns
                 {{0.70, 0.32, 0.25}, 0.35, 30}};  // the object
  const double half = 4, height = 3.5, t = 0.2;
  // The building's objects first (the wall and roof slabs, or the one building), then the
  // column and the object; the building's instances first.
  if (building == ColonnadeBuilding::slabs) {
    d.objects.push_back(
        {box_mesh("wall", {-half - t, 0, -t / 2}, {half + t, height, t / 2}), true});
    d.objects.push_back(
        {box_mesh("roof", {-half - t, 0, -half - t}, {half + t, t, half + t}), true});
  } else {
    // The back, left and right walls and the roof as one mesh, baked as one tree of
    // impostors with each face (two triangles) a leaf: 64 x 48, 2 % error, smooth mode's
    // relative RMSE against brute force 0.035 (bias +2.8 %) with faces, 0.059 (+6.0 %) with
    // two faces a leaf, 0.066 (+7.0 %) with each box a leaf, 0.068 (+7.3 %) with the four
    // slabs of colonnade-slabs and rays on their points.
    Mesh m;
    append_box(m, {-half - t, 0, -half - t}, {half + t, height, -half});
    append_box(m, {-half - t, 0, -half - t}, {-half, height, half + t});
    append_box(m, {half, 0, -half - t}, {half + t, height, half + t});
    append_box(m, {-half - t, height, -half - t}, {half + t, height + t, half + t});
    Object b{named("building", std::move(m)), false};
    b.leaf_triangles = 2;
    d.objects.push_back(std::move(b));
  }
  const uint32_t column = static_cast<uint32_t>(d.objects.size()), object = column + 1;
  d.objects.push_back({column_mesh("column", 0.22, height, 12), true});
  d.objects.push_back({load_mesh(assets_dir + "/blob.gltf"), false});
  const double q = 0.5 * 3.14159265358979323846;
  if (building == ColonnadeBuilding::slabs) {
    d.instances.push_back({0, yaw(0, {0, 0, -half - t / 2}), 1});  // back
    d.instances.push_back({0, yaw(q, {-half - t / 2, 0, 0}), 1});  // left
    d.instances.push_back({0, yaw(q, {half + t / 2, 0, 0}), 1});   // right
    d.instances.push_back({1, yaw(0, {0, height, 0}), 1});         // roof
  } else {
    d.instances.push_back({0, Placement{}, 1});
  }
  for (int i = 0; i < 7; ++i) {
    d.instances.push_back({column, yaw(0, {-3.6 + 1.2 * i, 0, half - 0.1}), 2});
  }
  d.instances.push_back(
      {object, on_ground_at(d.objects[object].mesh.mesh, 1.8, {0, 0, -1.0}, 0.4), 3});
  d.ground_half_size = 30;
  d.camera = {{1.6, 1.8, 3.5}, {-1.0, 0.7, -2.5}, {0, 1, 0}, 62};
  d.sky.sun_direction = normalize(Vec3{0.3, 0.55, 0.78});
  d.light_region_center = {0, 1.5, 1};
  d.light_region_radius = 8;
  d.vpl_clamp_distance = 0.3;
  return d;
}

SceneDescription make_forest_scene(const std::string& assets_dir) {
  SceneDescription d;
  d.name = "forest";
  d.materials = {{{0.42, 0.46, 0.32}, 0, 1},      // ground
                 {{0.32, 0.42, 0.22}, 0, 1},      // trees
                 {{0.78, 0.75, 0.72}, 0.4, 60}};  // the object
  d.objects.push_back({load_mesh(assets_dir + "/tree.obj"), false});
  d.objects.push_back({load_mesh(assets_dir + "/blob.gltf"), false});
  eval::Rng rng(0xf0e57);
  for (int i = 0; i < 6; ++i) {
    const double a = 2 * 3.14159265358979323846 * i / 6;  // a gap towards the camera
    const double s = rng.uniform(0.85, 1.1);
    d.instances.push_back(
        {0,
         on_ground_at(d.objects[0].mesh.mesh, 4.0 * s, {3.4 * std::cos(a), 0, 3.4 * std::sin(a)},
                      rng.uniform(0, 6.28)),
         1});
  }
  d.instances.push_back({1, on_ground_at(d.objects[1].mesh.mesh, 1.4, {0, 0, 0}, 0.3), 2});
  d.ground_half_size = 30;
  d.camera = {{0.4, 5.5, 9.5}, {0, 0.7, 0}, {0, 1, 0}, 50};
  d.sky.sun_direction = normalize(Vec3{-0.45, 0.7, -0.4});
  d.light_region_center = {0, 1.5, 0};
  d.light_region_radius = 7;
  d.vpl_clamp_distance = 0.25;
  return d;
}

SceneDescription make_shelter_scene(double roof_size, double roof_height) {
  SceneDescription d;
  d.name = "shelter";
  d.materials = {{{0.5, 0.5, 0.5}, 0, 1}, {{0.6, 0.55, 0.5}, 0.2, 20}};
  const double h = 0.5 * roof_size;
  d.objects.push_back({box_mesh("roof", {-h, 0, -h}, {h, 0.1, h}), true});
  d.instances.push_back({0, yaw(0, {0, roof_height, 0}), 1});
  d.ground_half_size = 20;
  d.camera = {{0, 3.0, 5.0}, {0, 0.1, 0}, {0, 1, 0}, 50};
  d.light_region_center = {0, 0.5, 0};
  d.light_region_radius = 4;
  d.vpl_clamp_distance = 0.2;
  return d;
}

}  // namespace pcso::lightcuts
