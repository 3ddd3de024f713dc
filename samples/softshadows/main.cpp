// pcso-softshadows: a mesh on a ground plane under a spherical area light, with each shadow
// method of render.h, against a high-sample distributed ray tracing reference. Writes per
// method an EXR (linear radiance R, G, B; visibility V; its error dV against the reference;
// `fallback` where rays replaced the impostor), a PNG, a difference PNG, and one line of
// time and error; results.csv collects the lines.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "bake.h"
#include "image_output.h"
#include "mesh_loader.h"
#include "render.h"
#include "sample_assets.h"

namespace fs = std::filesystem;
using namespace pcso::softshadows;
using pcso::samples::read_exr_channel;
using pcso::samples::write_exr;
using pcso::samples::write_png;

namespace {

std::vector<double> as_list(pcso::Vec3 v) {
  return {v.x, v.y, v.z};
}

struct Options {
  std::string mesh, pcso, save_pcso, out = "softshadows-out";
  double fit_height = 4;
  std::string up = "y";
  int width = 320, height = 240;
  std::vector<double> light_pos = as_list(SphereLight{}.center);
  double light_radius = SphereLight{}.radius;
  std::vector<double> eye = as_list(Camera{}.eye), target = as_list(Camera{}.target);
  double fov = Camera{}.fov_y_degrees, ground = 30;
  float threshold = imp_query_config_default().similarity_threshold;
  std::string methods = "rays:16,rays:64,rays:256,rays:2048,shaft@none,shaft,shafts:4";
  uint32_t reference = 4096;
  std::string reference_exr;
  bool reference_noise = false;
  std::string fallback = "rays";
  uint32_t fallback_rays = 64;
  // Chosen from measurement (docs/results.md, "Rays where sigma is large"): the largest value
  // whose penumbra RMSE stays at 64 rays' on the sample tree.
  double max_sigma = 0.08;
  int threads = 0, repeat = 1;
  double repeat_limit = 30;
  uint64_t seed = 1;
  pcso::BakeSettings bake;
  float diff_scale = 4;
  bool images = true;
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct MethodRun {
  ShadowMethod method;
  ShadowImage shadows;
  ErrorStats error;
  int repeats = 0;
  // Medians over the repeats: wall time and CPU time (summed over the render threads) of the
  // shadow pass, and of the whole render (camera pass + shadow pass).
  double shadow_wall = 0, shadow_cpu = 0, total_wall = 0, total_cpu = 0;
  double shadow_cpu_min = 0;
};

// Renders `method` up to `repeat` times (camera pass + shadow pass, each timed), stopping
// early once the runs so far took `repeat_limit` seconds; keeps the first result (every repeat
// computes the same image) and the timings' medians.
MethodRun run_method(const ShadowScene& scene, const Camera& camera, const Options& o,
                     const ShadowMethod& method, const ShadowOptions& so,
                     ShadingPoints* points_out) {
  MethodRun run;
  run.method = method;
  std::vector<double> shadow_wall, shadow_cpu, total_wall, total_cpu;
  double spent = 0;
  for (int r = 0; r < std::max(1, o.repeat) && (r == 0 || spent < o.repeat_limit); ++r) {
    const auto start = std::chrono::steady_clock::now();
    ShadingPoints points = trace_camera(scene, camera, o.width, o.height, o.threads);
    ShadowImage img = compute_shadows(scene, points, method, so);
    total_wall.push_back(seconds_since(start));
    spent += total_wall.back();
    shadow_wall.push_back(img.seconds);
    shadow_cpu.push_back(img.cpu_seconds);
    total_cpu.push_back(points.cpu_seconds + img.cpu_seconds);
    if (r == 0) {
      run.shadows = std::move(img);
      if (points_out) *points_out = std::move(points);
    }
  }
  run.repeats = static_cast<int>(shadow_wall.size());
  run.shadow_wall = median(shadow_wall);
  run.shadow_cpu = median(shadow_cpu);
  run.shadow_cpu_min = *std::min_element(shadow_cpu.begin(), shadow_cpu.end());
  run.total_wall = median(total_wall);
  run.total_cpu = median(total_cpu);
  return run;
}

void write_outputs(const Options& o, const std::string& name, const ShadingPoints& points,
                   const ShadowImage& shadows, const std::vector<float>* reference) {
  const fs::path dir(o.out);
  const std::vector<float> rgb = shade(points, shadows.visibility);
  std::vector<std::string> channels{"R", "G", "B", "V"};
  if (reference) channels.push_back("dV");
  const bool shafts = std::any_of(shadows.fell_back.begin(), shadows.fell_back.end(),
                                  [](uint8_t f) { return f != 0; });
  if (shafts) channels.push_back("fallback");
  std::vector<float> exr;
  exr.reserve(points.size() * channels.size());
  for (size_t i = 0; i < points.size(); ++i) {
    exr.insert(exr.end(), {rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], shadows.visibility[i]});
    if (reference) exr.push_back(shadows.visibility[i] - (*reference)[i]);
    if (shafts) exr.push_back(static_cast<float>(shadows.fell_back[i]));
  }
  write_exr((dir / (name + ".exr")).string(), points.width, points.height, channels, exr);
  write_png((dir / (name + ".png")).string(), points.width, points.height, 3, rgb, true);
  if (reference) {
    write_png((dir / (name + "-diff.png")).string(), points.width, points.height, 3,
              difference_colors(points, shadows.visibility, *reference, o.diff_scale), false);
  }
}

// log-log interpolation of the ray count whose penumbra RMSE equals `target` among the ray
// runs (sorted by count); nullopt when the target is outside their range.
struct EqualError {
  double rays = 0, shadow_seconds = 0;
};
std::optional<EqualError> equal_error(const std::vector<const MethodRun*>& rays, double target,
                                      bool penumbra) {
  auto err = [&](const MethodRun* r) {
    return penumbra ? r->error.rmse_penumbra : r->error.rmse_image;
  };
  for (size_t i = 0; i + 1 < rays.size(); ++i) {
    const double e0 = err(rays[i]), e1 = err(rays[i + 1]);
    if (!(e0 >= target && target >= e1) || !(e0 > 0 && e1 > 0 && target > 0)) continue;
    const double n0 = std::log(rays[i]->method.count), n1 = std::log(rays[i + 1]->method.count);
    const double f =
        e0 == e1 ? 0.0 : (std::log(target) - std::log(e0)) / (std::log(e1) - std::log(e0));
    const double t0 = std::log(rays[i]->shadow_cpu), t1 = std::log(rays[i + 1]->shadow_cpu);
    return EqualError{std::exp(n0 + f * (n1 - n0)), std::exp(t0 + f * (t1 - t0))};
  }
  return std::nullopt;
}

std::string fallback_note(const MethodRun& r) {
  if (r.method.kind == ShadowMethod::Kind::rays) return "-";
  const auto& s = r.shadows;
  const size_t g = static_cast<size_t>(Surface::ground), m = static_cast<size_t>(Surface::mesh);
  char b[200];
  std::snprintf(b, sizeof b,
                "unreliable ground %llu/%llu, mesh %llu/%llu (libimpostor flagged %llu); "
                "fell back %llu",
                (unsigned long long)s.unreliable[g], (unsigned long long)s.lit[g],
                (unsigned long long)s.unreliable[m], (unsigned long long)s.lit[m],
                (unsigned long long)s.flagged[m],
                (unsigned long long)(s.fallen_back[g] + s.fallen_back[m]));
  return b;
}

std::vector<ShadowMethod> parse_methods(const Options& o) {
  const Fallback fallback = o.fallback == "none" ? Fallback::none : Fallback::rays;
  std::vector<ShadowMethod> methods;
  std::stringstream list(o.methods);
  std::string token;
  while (std::getline(list, token, ',')) {
    if (!token.empty()) methods.push_back(ShadowMethod::parse(token, fallback));
  }
  return methods;
}

// The impostor: --pcso, or a bake of the mesh here (whose bytes the asset then reads).
struct LoadedImpostor {
  std::vector<uint8_t> baked;
  impostor::Asset asset;
  double bake_seconds = 0;
};

void load_impostor(const Options& o, const pcso::LoadedMesh& mesh, LoadedImpostor& out) {
  if (!o.pcso.empty()) {
    out.asset = impostor::Asset::open_file(o.pcso);
    if (out.asset.info().source_hash != mesh.source_hash) {
      std::fprintf(stderr, "warning: %s was not baked from %s (source hashes differ)\n",
                   o.pcso.c_str(), o.mesh.c_str());
    }
  } else {
    const auto start = std::chrono::steady_clock::now();
    out.baked = pcso::bake_impostor(mesh, o.bake);
    out.bake_seconds = seconds_since(start);
    out.asset = impostor::Asset::open_memory(out.baked.data(), out.baked.size());
    if (!o.save_pcso.empty()) pcso::write_file_atomic(o.save_pcso, out.baked);
  }
}

// The reference: distributed ray tracing with its own sample streams, or --reference-exr.
// Fills `points` with the camera pass.
MethodRun run_reference(const ShadowScene& scene, const Camera& camera, const Options& o,
                        const ShadowOptions& so, ShadingPoints& points) {
  ShadowOptions ref_options = so;
  ref_options.seed = o.seed ^ 0x5eed5eed5eedull;
  ShadowMethod ref_method;
  ref_method.kind = ShadowMethod::Kind::rays;
  ref_method.count = o.reference;
  Options once = o;
  once.repeat = 1;
  MethodRun ref;
  if (!o.reference_exr.empty()) {
    points = trace_camera(scene, camera, o.width, o.height, o.threads);
    ref.shadows.visibility = read_exr_channel(o.reference_exr, "V", o.width, o.height);
    std::printf("reference: V of %s\n", o.reference_exr.c_str());
  } else {
    ref = run_method(scene, camera, once, ref_method, ref_options, &points);
    if (o.images) write_outputs(o, "reference", points, ref.shadows, nullptr);
    std::printf("reference rays-%u: shadow %.3f s CPU (%.3f s wall), total %.3f s CPU\n",
                o.reference, ref.shadow_cpu, ref.shadow_wall, ref.total_cpu);
  }
  const std::vector<float>& reference = ref.shadows.visibility;
  if (o.reference_noise && o.reference_exr.empty()) {
    ShadowOptions second = ref_options;
    second.seed = ref_options.seed + 1;
    const ShadowImage again = compute_shadows(scene, points, ref_method, second);
    const ErrorStats e = compare_visibility(points, again.visibility, reference);
    std::printf(
        "reference noise (two independent references, RMSE / sqrt 2): image %.5f, "
        "penumbra %.5f\n",
        e.rmse_image / std::sqrt(2.0), e.rmse_penumbra / std::sqrt(2.0));
  }
  return ref;
}

// The table on standard output and results.csv, one line per method.
void report_runs(const Options& o, const std::string& mesh_name,
                 const std::vector<MethodRun>& runs) {
  std::printf(
      "times: medians over the repeats, CPU seconds summed over %d render thread(s) "
      "(wall seconds in brackets); total = camera pass + shadow pass\n",
      o.threads);
  std::printf("%-20s %3s %18s %18s %9s %9s %9s %9s  %s\n", "method", "rep", "shadow_s", "total_s",
              "rmse_img", "rmse_pen", "pen_gnd", "bias_pen", "reliability");
  std::ostringstream csv;
  csv << "mesh,method,threads,width,height,repeats,shadow_cpu_s,shadow_cpu_s_min,shadow_wall_s,"
         "total_cpu_s,total_wall_s,rays,shafts,rmse_image,rmse_penumbra,rmse_penumbra_ground,"
         "bias_penumbra,image_px,penumbra_px,penumbra_ground_px,lit_ground,lit_mesh,"
         "flagged_ground,flagged_mesh,unreliable_ground,unreliable_mesh,fallback_ground,"
         "fallback_mesh\n";
  const size_t g = static_cast<size_t>(Surface::ground), me = static_cast<size_t>(Surface::mesh);
  for (const MethodRun& r : runs) {
    char shadow[40], total[40];
    std::snprintf(shadow, sizeof shadow, "%8.3f (%7.3f)", r.shadow_cpu, r.shadow_wall);
    std::snprintf(total, sizeof total, "%8.3f (%7.3f)", r.total_cpu, r.total_wall);
    std::printf("%-20s %3d %18s %18s %9.5f %9.5f %9.5f %+9.5f  %s\n", r.method.name().c_str(),
                r.repeats, shadow, total, r.error.rmse_image, r.error.rmse_penumbra,
                r.error.rmse_penumbra_ground, r.error.bias_penumbra, fallback_note(r).c_str());
    const auto& s = r.shadows;
    csv << mesh_name << ',' << r.method.name() << ',' << o.threads << ',' << o.width << ','
        << o.height << ',' << r.repeats << ',' << r.shadow_cpu << ',' << r.shadow_cpu_min << ','
        << r.shadow_wall << ',' << r.total_cpu << ',' << r.total_wall << ',' << s.rays << ','
        << s.shafts << ',' << r.error.rmse_image << ',' << r.error.rmse_penumbra << ','
        << r.error.rmse_penumbra_ground << ',' << r.error.bias_penumbra << ','
        << r.error.image_pixels << ',' << r.error.penumbra_pixels << ','
        << r.error.penumbra_ground_pixels << ',' << s.lit[g] << ',' << s.lit[me] << ','
        << s.flagged[g] << ',' << s.flagged[me] << ',' << s.unreliable[g] << ',' << s.unreliable[me]
        << ',' << s.fallen_back[g] << ',' << s.fallen_back[me] << '\n';
  }
  const std::string table = csv.str();
  pcso::write_file_atomic((fs::path(o.out) / "results.csv").string(), table.data(), table.size());
}

// Equal-error comparison: the ray count (log-log interpolated) whose RMSE matches each shaft
// method's, and the time ratios against it and against rays-2048.
void report_equal_error(const std::vector<MethodRun>& runs) {
  std::vector<const MethodRun*> rays;
  const MethodRun* rays2048 = nullptr;
  for (const MethodRun& r : runs) {
    if (r.method.kind != ShadowMethod::Kind::rays) continue;
    rays.push_back(&r);
    if (r.method.count == 2048) rays2048 = &r;
  }
  std::sort(rays.begin(), rays.end(), [](const MethodRun* a, const MethodRun* b) {
    return a->method.count < b->method.count;
  });
  for (const MethodRun& r : runs) {
    if (r.method.kind == ShadowMethod::Kind::rays) continue;
    if (rays2048) {
      std::printf("%s vs rays-2048: shadow time ratio %.1fx, total %.1fx (CPU)\n",
                  r.method.name().c_str(), rays2048->shadow_cpu / r.shadow_cpu,
                  rays2048->total_cpu / r.total_cpu);
    }
    for (bool penumbra : {true, false}) {
      const double target = penumbra ? r.error.rmse_penumbra : r.error.rmse_image;
      const char* over = penumbra ? "penumbra" : "image";
      if (const auto eq = equal_error(rays, target, penumbra)) {
        std::printf(
            "%s: equal-error (%s RMSE %.4f) distributed ray tracing needs ~%.1f rays, "
            "shadow ~%.3f s CPU: %.1fx the shaft's\n",
            r.method.name().c_str(), over, target, eq->rays, eq->shadow_seconds,
            eq->shadow_seconds / r.shadow_cpu);
      } else {
        std::printf("%s: %s RMSE %.4f is outside the ray runs' range\n", r.method.name().c_str(),
                    over, target);
      }
    }
  }
}

int run(Options& o) {
  if (o.light_pos.size() != 3 || o.eye.size() != 3 || o.target.size() != 3) {
    throw std::invalid_argument("--light-pos, --eye and --target take three numbers");
  }
  fs::create_directories(o.out);
  const std::vector<ShadowMethod> methods = parse_methods(o);

  if (o.mesh.empty()) {
    o.mesh =
        (pcso::samples::ensure_sample_assets(fs::path(o.out) / "assets") / "tree.obj").string();
  }
  pcso::LoadedMesh mesh = pcso::load_mesh(o.mesh);
  const Placement placement =
      o.fit_height > 0 || o.up != "y" ? fit_on_ground(mesh.mesh, o.fit_height, o.up) : Placement{};
  LoadedImpostor loaded;
  load_impostor(o, mesh, loaded);
  const impostor::Asset& asset = loaded.asset;
  const imp_asset_info info = asset.info();

  SphereLight light;
  light.center = {o.light_pos[0], o.light_pos[1], o.light_pos[2]};
  light.radius = o.light_radius;
  ShadowScene scene(mesh.mesh, placement, asset, light, o.ground, o.threads);
  Camera camera;
  camera.eye = {o.eye[0], o.eye[1], o.eye[2]};
  camera.target = {o.target[0], o.target[1], o.target[2]};
  camera.fov_y_degrees = o.fov;

  std::printf(
      "mesh %s: %zu triangles, up %s, scale %.4g; impostor %u planes, level 0 %u texels, %u "
      "levels, covering similarity %.3f; %s\n",
      mesh.source_name.c_str(), mesh.mesh.triangles.size(), o.up.c_str(), placement.scale,
      info.plane_count, info.setting_resolution, info.level_count,
      static_cast<double>(info.covering_similarity),
      o.pcso.empty() ? ("baked in " + std::to_string(loaded.bake_seconds) + " s").c_str()
                     : ("from " + o.pcso).c_str());
  ShadowOptions so;
  so.fallback_rays = o.fallback_rays;
  so.max_sigma = o.max_sigma;
  so.threads = o.threads;
  so.query.similarity_threshold = o.threshold;
  std::printf(
      "image %dx%d, light (%.3g, %.3g, %.3g) radius %.3g, threshold %.4f%s, threads %d, "
      "repeat %d\n",
      o.width, o.height, light.center.x, light.center.y, light.center.z, light.radius,
      static_cast<double>(asset.similarity_threshold(&so.query)),
      o.threshold == IMP_SIMILARITY_AUTO ? " (automatic)" : "", o.threads, o.repeat);

  ShadingPoints points;
  const MethodRun ref = run_reference(scene, camera, o, so, points);
  const std::vector<float>& reference = ref.shadows.visibility;

  so.seed = o.seed;
  std::vector<MethodRun> runs;
  for (const ShadowMethod& m : methods) {
    ShadingPoints pts;
    MethodRun r = run_method(scene, camera, o, m, so, &pts);
    r.error = compare_visibility(pts, r.shadows.visibility, reference);
    if (o.images) write_outputs(o, m.name(), pts, r.shadows, &reference);
    runs.push_back(std::move(r));
  }
  report_runs(o, mesh.source_name, runs);
  report_equal_error(runs);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines show up when piped to tee
  Options o;
  // Stated: the assets are baked without the depth channel (format 2.1); the tools' default
  // measures per asset instead (pcso bake, tools/eval/depth_choice.h).
  o.bake.depth = false;
  CLI::App app{
      "pcso-softshadows: soft shadows of a mesh on a plane under a spherical light, by "
      "distributed ray tracing and by impostor shafts (libimpostor)"};
  app.add_option("--mesh", o.mesh,
                 "Mesh to render (default: the sample tree, generated into OUT/assets)");
  app.add_option("--pcso", o.pcso, "Impostor of the mesh (default: bake it at start-up)");
  app.add_option("--save-pcso", o.save_pcso, "Write the impostor baked at start-up here");
  app.add_option("--fit-height", o.fit_height,
                 "Scale the mesh to this height, standing on y = 0 and centred (0: as is)")
      ->capture_default_str();
  app.add_option("--up", o.up, "The mesh's up axis (x, y, z, -x, -y, -z), turned to +y")
      ->capture_default_str()
      ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}));
  app.add_option("-o,--out", o.out, "Output directory")->capture_default_str();
  app.add_option("--width", o.width, "Image width")
      ->capture_default_str()
      ->check(CLI::Range(1, 16384));
  app.add_option("--height", o.height, "Image height")
      ->capture_default_str()
      ->check(CLI::Range(1, 16384));
  app.add_option("--light-pos", o.light_pos, "Light centre x y z")
      ->expected(3)
      ->capture_default_str();
  app.add_option("--light-radius", o.light_radius, "Light radius")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--eye", o.eye, "Camera position x y z")->expected(3)->capture_default_str();
  app.add_option("--target", o.target, "Camera look-at point x y z")
      ->expected(3)
      ->capture_default_str();
  app.add_option("--fov", o.fov, "Vertical field of view, degrees")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 170.0));
  app.add_option("--ground", o.ground, "Half size of the ground quad")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--methods", o.methods,
                 "Comma-separated shadow methods: rays:N, shaft, shafts:K (shafts optionally "
                 "@rays or @none to override --fallback)")
      ->capture_default_str();
  app.add_option("--reference", o.reference, "Shadow rays per pixel of the reference")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 20));
  app.add_option("--reference-exr", o.reference_exr,
                 "Reuse the reference of an earlier run of the same view (its reference.exr)");
  app.add_flag("--reference-noise", o.reference_noise,
               "Also estimate the reference's own noise (renders it a second time)");
  app.add_option("--fallback", o.fallback,
                 "Where libimpostor flags a shaft unreliable: trace rays instead, or not")
      ->capture_default_str()
      ->check(CLI::IsMember({"rays", "none"}));
  app.add_option("--fallback-rays", o.fallback_rays, "Rays per pixel of the fallback")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 20));
  app.add_option("--max-sigma", o.max_sigma,
                 "With the rays fallback: also trace rays where the shafts' predicted error "
                 "(sigma) exceeds this (0: only where flagged)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--threads", o.threads, "Render threads (0: all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--repeat", o.repeat, "Time every method this many times (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  app.add_option("--repeat-limit", o.repeat_limit,
                 "Stop repeating a method once its runs took this many seconds")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", o.seed, "Seed of the shadow-ray samples")->capture_default_str();
  app.add_option("--planes", o.bake.planes, "Bake: plane count")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  app.add_option("--resolution", o.bake.resolution, "Bake: level-0 texels along the longer side")
      ->capture_default_str()
      ->check(CLI::Range(4, 8192));
  app.add_option("--threshold", o.threshold,
                 "Query: similarity threshold of candidate planes (default: automatic, the "
                 "impostor's covering similarity less 0.002, and at least 0.85)")
      ->check(CLI::Range(0.0f, 1.0f));
  app.add_option("--diff-scale", o.diff_scale, "Difference images saturate at |dV| = 1 / this")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("!--no-images", o.images, "Write no images (results.csv only)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcso-softshadows: error: %s\n", e.what());
    return 1;
  }
}
