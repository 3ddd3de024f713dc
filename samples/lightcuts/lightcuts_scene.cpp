#include "lightcuts_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "random.h"
#include "sampling.h"

namespace pcso::lightcuts {

LightcutsScene::LightcutsScene(SceneDescription description, const BakeSettings& bake,
                               int embree_threads)
    : description_(std::move(description)) {
  const SceneDescription& d = description_;
  const auto start = std::chrono::steady_clock::now();
  for (const Object& object : d.objects) {
    BakeSettings settings = bake;
    settings.leaf_triangles = object.leaf_triangles == 0 ? 0
                              : bake.leaf_triangles > 0  ? bake.leaf_triangles
                                                         : object.leaf_triangles;
    baked_.push_back(bake_impostor(object.mesh, settings));
    // Decoded at open: a renderer keeps its few assets resident and asks them many shafts,
    // which then read UNORM8 texels instead of BC4 blocks (the same answers).
    imp_open_options open = imp_open_options_default();
    open.flags |= IMP_OPEN_DECODE_BLOCKS;
    assets_.push_back(
        impostor::Asset::open_memory(baked_.back().data(), baked_.back().size(), open));
  }
  bake_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  Mesh world;
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (uint32_t i = 0; i < d.instances.size(); ++i) {
    const Instance& inst = d.instances[i];
    if (inst.object >= d.objects.size() || inst.material >= d.materials.size()) {
      throw std::invalid_argument("scene '" + d.name + "': instance " + std::to_string(i) +
                                  " names a missing object or material");
    }
    const Mesh& m = d.objects[inst.object].mesh.mesh;
    const uint32_t base = static_cast<uint32_t>(world.positions.size());
    for (const Vec3& p : m.positions) {
      const Vec3 w = inst.placement.apply(p);
      world.positions.push_back(w);
      lo = {std::min(lo.x, w.x), std::min(lo.y, w.y), std::min(lo.z, w.z)};
      hi = {std::max(hi.x, w.x), std::max(hi.y, w.y), std::max(hi.z, w.z)};
    }
    for (const auto& t : m.triangles) {
      world.triangles.push_back({base + t[0], base + t[1], base + t[2]});
      triangle_instance_.push_back(i);
    }
    impostors_.add(assets_[inst.object], inst.placement.matrix());
  }
  if (d.ground_material >= d.materials.size()) {
    throw std::invalid_argument("scene '" + d.name + "': no ground material");
  }
  // The Embree scene wants a mesh; a scene of the ground alone gets a speck far below it.
  if (world.triangles.empty()) {
    world.positions = {{0, -1e6, 0}, {1e-3, -1e6, 0}, {0, -1e6, 1e-3}};
    world.triangles = {{0, 1, 2}};
    triangle_instance_.push_back(0);
    lo = hi = d.light_region_center;
  }
  rays_ = std::make_unique<RayScene>(world, d.ground_half_size, embree_threads);
  impostors_.commit();

  const double r = d.light_region_radius;
  const Vec3 c = d.light_region_center;
  lo = {std::min(lo.x, c.x - r), std::min(lo.y, c.y - r), std::min(lo.z, c.z - r)};
  hi = {std::max(hi.x, c.x + r), std::max(hi.y, c.y + r), std::max(hi.z, c.z + r)};
  bounds_center_ = (lo + hi) * 0.5;
  bounds_radius_ = 0.5 * length(hi - lo);
  epsilon_ = std::max(1e-6, 1e-5 * bounds_radius_);
}

bool LightcutsScene::shafts_from(uint32_t instance) const {
  const SceneDescription& d = description_;
  return instance < d.instances.size() && d.objects[d.instances[instance].object].convex;
}

bool LightcutsScene::hierarchical(uint32_t instance) const {
  const SceneDescription& d = description_;
  return instance < d.instances.size() &&
         d.objects[d.instances[instance].object].leaf_triangles > 0;
}

const Material& LightcutsScene::material_of_hit(const RayScene::Hit& hit) const {
  const SceneDescription& d = description_;
  if (hit.geometry == RayScene::kGround) return d.materials[d.ground_material];
  return d.materials[d.instances[triangle_instance_[hit.primitive]].material];
}

std::vector<PointLight> trace_vpls(const LightcutsScene& scene,
                                   const std::vector<DirectionalLight>& lights, uint32_t count,
                                   uint64_t seed) {
  std::vector<PointLight> vpls;
  if (lights.empty() || count == 0) return vpls;
  std::vector<double> cdf(lights.size());
  double sum = 0;
  for (size_t i = 0; i < lights.size(); ++i) {
    sum += std::max(0.0, lights[i].irradiance.luminance());
    cdf[i] = sum;
  }
  if (!(sum > 0)) return vpls;
  const SceneDescription& d = scene.description();
  const Vec3 center = d.light_region_center;
  const double radius = d.light_region_radius;
  const double disk_area = samples::kPi * radius * radius;
  eval::Rng rng(eval::stream_seed(seed, 0x76706c));
  for (uint32_t k = 0; k < count; ++k) {
    const double u = rng.uniform() * sum;
    const size_t li =
        std::min(lights.size() - 1,
                 static_cast<size_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()));
    const DirectionalLight& light = lights[li];
    const double p = std::max(0.0, light.irradiance.luminance()) / sum;
    if (!(p > 0)) continue;
    const Vec3 w = light.direction;
    const Vec3 helper = std::fabs(w.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 a = normalize(cross(helper, w)), b = cross(w, a);
    double x, y;
    samples::concentric_disk(rng.uniform(), rng.uniform(), &x, &y);
    const Vec3 origin = center + (a * x + b * y) * radius + w * (4 * scene.bounds_radius());
    const Vec3 dir = w * -1.0;
    const RayScene::Hit hit =
        scene.rays().intersect(origin, dir, std::numeric_limits<double>::infinity());
    if (hit.geometry == RayScene::kNone) continue;
    const Material& m = scene.material_of_hit(hit);
    const Rgb flux = light.irradiance * (disk_area / (count * p));
    const Vec3 n = dot(hit.normal, dir) > 0 ? hit.normal * -1.0 : hit.normal;
    const Vec3 position = origin + dir * hit.t + n * scene.ray_epsilon();
    const Rgb intensity = flux * m.diffuse * (1 / samples::kPi);
    if (!(intensity.max() > 0)) continue;
    vpls.push_back({position, n, intensity});
  }
  return vpls;
}

}  // namespace pcso::lightcuts
