#include "render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "camera.h"
#include "parallel.h"
#include "random.h"

namespace pcso::softshadows {
namespace {

using samples::parallel_chunks;
using samples::worker_count;

// Set in a pixel's flags when libimpostor refused a shaft (it never should for the points a
// camera finds); counted as unreliable so that the fallback covers it.
constexpr uint32_t kQueryFailed = 0x80000000u;

size_t chunk_size(const ShadingPoints& points) {
  return points.height > 1 ? static_cast<size_t>(points.width) : 256;
}

// sin^2(alpha) cos(theta): proportional to the unshadowed irradiance (light_sampling.h).
double irradiance_term(Vec3 p, Vec3 n, const SphereLight& light) {
  const LightCone c = light_cone(p, light);
  if (!c.valid) return 0;
  return c.sin2 * std::max(0.0, dot(n, c.axis));
}

double reference_irradiance(const SphereLight& light) {
  const double e = irradiance_term({0, 0, 0}, {0, 1, 0}, light);
  return e > 0 ? e : 1.0;
}

}  // namespace

ShadowScene::ShadowScene(const Mesh& object_mesh, const Placement& placement,
                         const impostor::Asset& asset, const SphereLight& light,
                         double ground_half_size, int embree_threads)
    : light_(light) {
  Mesh world = object_mesh;
  for (Vec3& p : world.positions) p = placement.apply(p);
  rays_ = std::make_unique<RayScene>(world, ground_half_size, embree_threads);
  impostors_.add(asset, placement.matrix());
  impostors_.commit();
  epsilon_ = std::max(1e-6, 1e-4 * length(rays_->mesh_max() - rays_->mesh_min()));
}

void ShadingPoints::add(Surface s, Vec3 p, Vec3 n, const SphereLight& light) {
  surface.push_back(s);
  position.push_back(p);
  normal.push_back(n);
  const double e = s == Surface::background ? 0.0 : irradiance_term(p, n, light);
  direct.push_back(static_cast<float>(e / reference_irradiance(light)));
}

ShadingPoints trace_camera(const ShadowScene& scene, const Camera& camera, int width, int height,
                           int threads) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("the image size must be positive");
  ShadingPoints points;
  points.width = width;
  points.height = height;
  const size_t count = static_cast<size_t>(width) * static_cast<size_t>(height);
  points.surface.assign(count, Surface::background);
  points.position.assign(count, Vec3{});
  points.normal.assign(count, Vec3{});
  points.direct.assign(count, 0.0f);

  const samples::PinholeCamera rays(camera.eye, camera.target, camera.up, camera.fov_y_degrees,
                                    width, height);
  const SphereLight& light = scene.light();
  const double e0 = reference_irradiance(light);

  const auto start = std::chrono::steady_clock::now();
  points.cpu_seconds = parallel_chunks(
      count, static_cast<size_t>(width), threads, [&](size_t begin, size_t end, unsigned) {
        for (size_t i = begin; i < end; ++i) {
          const double px = static_cast<double>(i % static_cast<size_t>(width)) + 0.5;
          const double py = static_cast<double>(i / static_cast<size_t>(width)) + 0.5;
          const Vec3 dir = rays.direction(px, py);
          const RayScene::Hit hit =
              scene.rays().intersect(camera.eye, dir, std::numeric_limits<double>::infinity());
          if (hit.geometry == RayScene::kNone) continue;
          const Vec3 n = dot(hit.normal, dir) > 0 ? hit.normal * -1.0 : hit.normal;
          const Vec3 p = camera.eye + dir * hit.t;
          points.surface[i] = hit.geometry == RayScene::kMesh ? Surface::mesh : Surface::ground;
          points.position[i] = p;
          points.normal[i] = n;
          points.direct[i] = static_cast<float>(irradiance_term(p, n, light) / e0);
        }
      });
  points.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return points;
}

ShadowMethod ShadowMethod::parse(const std::string& text, Fallback default_fallback) {
  ShadowMethod m;
  m.fallback = default_fallback;
  std::string base = text;
  if (const size_t at = text.find('@'); at != std::string::npos) {
    const std::string f = text.substr(at + 1);
    if (f == "rays") {
      m.fallback = Fallback::rays;
    } else if (f == "none") {
      m.fallback = Fallback::none;
    } else {
      throw std::invalid_argument("method '" + text + "': the fallback after '@' is 'rays' or " +
                                  "'none', not '" + f + "'");
    }
    base = text.substr(0, at);
  }
  auto count_after = [&](size_t prefix) -> uint32_t {
    const std::string digits = base.substr(prefix);
    if (digits.empty() || digits.size() > 7 ||
        digits.find_first_not_of("0123456789") != std::string::npos) {
      throw std::invalid_argument("method '" + text + "': '" + digits +
                                  "' is not a count from 1 to 9999999");
    }
    const unsigned long n = std::stoul(digits);
    if (n == 0) throw std::invalid_argument("method '" + text + "': the count must be >= 1");
    return static_cast<uint32_t>(n);
  };
  if (base.rfind("rays:", 0) == 0) {
    if (base.size() != text.size()) {
      throw std::invalid_argument("method '" + text + "': rays take no fallback");
    }
    m.kind = Kind::rays;
    m.count = count_after(5);
  } else if (base == "shaft") {
    m.kind = Kind::shafts;
    m.count = 1;
  } else if (base.rfind("shafts:", 0) == 0) {
    m.kind = Kind::shafts;
    m.count = count_after(7);
  } else {
    throw std::invalid_argument("unknown shadow method '" + text +
                                "' (expected rays:N, shaft or shafts:K, the shafts optionally "
                                "with @rays or @none)");
  }
  if (m.kind == Kind::rays) m.fallback = Fallback::none;
  return m;
}

std::string ShadowMethod::name() const {
  if (kind == Kind::rays) return "rays-" + std::to_string(count);
  std::string n = count == 1 ? "shaft" : "shafts-" + std::to_string(count);
  if (fallback == Fallback::rays) n += "-fallback";
  return n;
}

float ray_visibility(const ShadowScene& scene, Vec3 p, Vec3 n, uint32_t rays, uint64_t stream) {
  const SphereLight& light = scene.light();
  const Vec3 origin = p + n * scene.ray_epsilon();
  const LightCone cone = light_cone(origin, light);
  if (!cone.valid || rays == 0) return 1.0f;
  uint32_t nx, ny;
  strata_grid(rays, &nx, &ny);
  eval::Rng rng(stream);
  uint32_t unblocked = 0;
  for (uint32_t i = 0; i < nx; ++i) {
    for (uint32_t j = 0; j < ny; ++j) {
      const double a = (i + rng.uniform()) / nx, b = (j + rng.uniform()) / ny;
      const Vec3 d = cone_direction(cone, a, b);
      const double t = distance_to_light(origin, d, light);
      if (!scene.rays().occluded(origin, d, 0.0, t)) ++unblocked;
    }
  }
  return static_cast<float>(unblocked) / static_cast<float>(rays);
}

float shaft_visibility(const ShadowScene& scene, Vec3 p, uint32_t shafts,
                       const imp_query_config& config, uint32_t* flags, float* sigma) {
  *flags = 0;
  if (sigma != nullptr) *sigma = 0.0f;
  const SphereLight& light = scene.light();
  const LightCone cone = light_cone(p, light);
  if (!cone.valid || shafts == 0) return 1.0f;
  // Each stratum is replaced by the circular cone of the same solid angle around its centre
  // direction: half-angle beta with 1 - cos(beta) = (1 - cos(alpha)) / K. With K = 1 that is
  // the light's own (tangent) cone.
  const double omc = cone.one_minus_cos / shafts;
  const double tan_beta = std::sqrt(std::fmax(0.0, omc * (2 - omc))) / (1 - omc);
  uint32_t kx, ky;
  strata_grid(shafts, &kx, &ky);
  const float a[3] = {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)};
  double sum = 0, sigma_sum = 0;
  for (uint32_t i = 0; i < kx; ++i) {
    for (uint32_t j = 0; j < ky; ++j) {
      const Vec3 d = shafts == 1 ? cone.axis : cone_direction(cone, (i + 0.5) / kx, (j + 0.5) / ky);
      const double reach = dot(light.center - p, d);  // to the light's centre plane along d
      const Vec3 end = p + d * reach;
      const float b[3] = {static_cast<float>(end.x), static_cast<float>(end.y),
                          static_cast<float>(end.z)};
      imp_shaft shaft;
      float v = 1.0f, s = 0.0f;
      uint32_t f = 0;
      if (imp_shaft_point_to_sphere(a, b, static_cast<float>(reach * tan_beta), &shaft) != IMP_OK ||
          imp_scene_query_sigma(scene.impostors(), &config, &shaft, &v, &f,
                                sigma != nullptr ? &s : nullptr) != IMP_OK) {
        v = 1.0f;
        f = kQueryFailed;
      }
      sum += v;
      sigma_sum += s;
      *flags |= f;
    }
  }
  if (sigma != nullptr) *sigma = static_cast<float>(sigma_sum / shafts);
  return static_cast<float>(sum / shafts);
}

ShadowImage compute_shadows(const ShadowScene& scene, const ShadingPoints& points,
                            const ShadowMethod& method, const ShadowOptions& options) {
  const size_t count = points.size();
  ShadowImage out;
  out.visibility.assign(count, 1.0f);
  out.flags.assign(count, 0u);
  out.fell_back.assign(count, 0u);
  const unsigned workers = worker_count(options.threads);
  std::vector<ShadowImage> partial(workers);  // per-worker counters (vectors unused)

  const auto start = std::chrono::steady_clock::now();
  out.cpu_seconds = parallel_chunks(
      count, chunk_size(points), options.threads, [&](size_t begin, size_t end, unsigned worker) {
        ShadowImage& acc = partial[worker];
        for (size_t i = begin; i < end; ++i) {
          const Surface s = points.surface[i];
          if (s == Surface::background) continue;
          if (!(points.direct[i] > 0.0f)) {
            out.visibility[i] = 0.0f;  // the light is behind the surface: no shadow to compute
            continue;
          }
          const size_t si = static_cast<size_t>(s);
          ++acc.lit[si];
          const Vec3 p = points.position[i], n = points.normal[i];
          if (method.kind == ShadowMethod::Kind::rays) {
            out.visibility[i] =
                ray_visibility(scene, p, n, method.count, eval::stream_seed(options.seed, i, 0));
            acc.rays += method.count;
            continue;
          }
          uint32_t f = 0;
          float sigma = 0.0f;
          const bool ask_sigma = options.max_sigma > 0 && method.fallback == Fallback::rays;
          float v = shaft_visibility(scene, p, method.count, options.query, &f,
                                     ask_sigma ? &sigma : nullptr);
          acc.shafts += method.count;
          for (size_t bit = 0; bit < acc.flag_counts.size(); ++bit) {
            if (f & (1u << bit)) ++acc.flag_counts[bit];
          }
          const bool flagged = (f & (IMP_FLAG_UNRELIABLE_MASK | kQueryFailed)) != 0;
          if (flagged) ++acc.flagged[si];
          // A point on the mesh is on the occluder itself: self-shadowing, which cross-sections
          // through the box's centre do not model, whatever the flags say (libimpostor's
          // ENDPOINT_INSIDE test can miss points on the surface of a thin box, where the
          // envelope at the clamped t* has zero width).
          // And, when asked, where the answer's predicted error is too large.
          const bool unsure = ask_sigma && static_cast<double>(sigma) > options.max_sigma;
          if (flagged || s == Surface::mesh || unsure) {
            ++acc.unreliable[si];
            if (method.fallback == Fallback::rays) {
              v = ray_visibility(scene, p, n, options.fallback_rays,
                                 eval::stream_seed(options.seed, i, 1));
              acc.rays += options.fallback_rays;
              ++acc.fallen_back[si];
              out.fell_back[i] = 1;
            }
          }
          out.visibility[i] = v;
          out.flags[i] = f;
        }
      });
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const ShadowImage& acc : partial) {
    out.rays += acc.rays;
    out.shafts += acc.shafts;
    for (size_t k = 0; k < 3; ++k) {
      out.lit[k] += acc.lit[k];
      out.flagged[k] += acc.flagged[k];
      out.unreliable[k] += acc.unreliable[k];
      out.fallen_back[k] += acc.fallen_back[k];
    }
    for (size_t k = 0; k < out.flag_counts.size(); ++k) out.flag_counts[k] += acc.flag_counts[k];
  }
  return out;
}

ErrorStats compare_visibility(const ShadingPoints& points, const std::vector<float>& visibility,
                              const std::vector<float>& reference) {
  if (visibility.size() != points.size() || reference.size() != points.size()) {
    throw std::invalid_argument("compare_visibility: images of different sizes");
  }
  ErrorStats e;
  double sum_image = 0, sum_pen = 0, sum_pen_ground = 0, sum_bias = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points.surface[i] == Surface::background || !(points.direct[i] > 0.0f)) continue;
    const double d = static_cast<double>(visibility[i]) - reference[i];
    sum_image += d * d;
    ++e.image_pixels;
    if (reference[i] > kPenumbraLow && reference[i] < kPenumbraHigh) {
      sum_pen += d * d;
      sum_bias += d;
      ++e.penumbra_pixels;
      if (points.surface[i] == Surface::ground) {
        sum_pen_ground += d * d;
        ++e.penumbra_ground_pixels;
      }
    }
  }
  auto rms = [](double sum, uint64_t n) {
    return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  };
  e.rmse_image = rms(sum_image, e.image_pixels);
  e.rmse_penumbra = rms(sum_pen, e.penumbra_pixels);
  e.rmse_penumbra_ground = rms(sum_pen_ground, e.penumbra_ground_pixels);
  e.bias_penumbra = e.penumbra_pixels > 0 ? sum_bias / static_cast<double>(e.penumbra_pixels) : 0.0;
  return e;
}

std::vector<float> shade(const ShadingPoints& points, const std::vector<float>& visibility,
                         const Materials& materials) {
  std::vector<float> rgb(3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Surface s = points.surface[i];
    const std::array<float, 3>& albedo = s == Surface::ground ? materials.ground : materials.mesh;
    for (size_t c = 0; c < 3; ++c) {
      rgb[3 * i + c] = s == Surface::background
                           ? materials.sky[c]
                           : albedo[c] * (materials.ambient + (1.0f - materials.ambient) *
                                                                  points.direct[i] * visibility[i]);
    }
  }
  return rgb;
}

std::vector<float> difference_colors(const ShadingPoints& points,
                                     const std::vector<float>& visibility,
                                     const std::vector<float>& reference, float scale) {
  std::vector<float> rgb(3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    float r = 0.5f, g = 0.5f, b = 0.5f;
    if (points.surface[i] != Surface::background) {
      if (!(points.direct[i] > 0.0f)) {
        r = g = b = 0.85f;
      } else {
        const float e = std::clamp((visibility[i] - reference[i]) * scale, -1.0f, 1.0f);
        r = e > 0 ? 1.0f - e : 1.0f;  // too bright: towards blue
        g = 1.0f - std::fabs(e);
        b = e < 0 ? 1.0f + e : 1.0f;  // too dark: towards red
      }
    }
    rgb[3 * i + 0] = r;
    rgb[3 * i + 1] = g;
    rgb[3 * i + 2] = b;
  }
  return rgb;
}

}  // namespace pcso::softshadows
