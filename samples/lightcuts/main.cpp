// pcso-lightcuts: renders one of the sample's scenes (scenes.h) with lightcuts in each mode
// of lightcuts.h, against a brute-force reference (every light, a ray each). Writes per mode
// an EXR (linear radiance R, G, B and the cut size), a PNG, a false-colour cut-size PNG and
// one report line (time, mean cut size, rays, shaft queries, error against the reference);
// results.csv collects the lines.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "image_output.h"
#include "lightcuts.h"
#include "parallel.h"
#include "sample_assets.h"
#include "scenes.h"

namespace fs = std::filesystem;
using namespace pcso::lightcuts;

namespace {

struct Options {
  std::string scene = "colonnade", out = "lightcuts-out", assets;
  std::string modes = "accurate,smooth,bound";
  int width = 256, height = 192;
  double error = RenderOptions{}.error_threshold, bound_offset = RenderOptions{}.bound_offset,
         bound_sigmas = RenderOptions{}.bound_sigmas;
  uint32_t max_cut = 1000;
  LightCounts lights;
  std::string reference = "brute";  // brute | none
  std::string reference_exr;
  std::string fallback = "unreliable";
  std::string light_kinds = "all";
  float threshold = imp_query_config_default().similarity_threshold;
  int threads = 0;
  uint64_t seed = 1;
  pcso::BakeSettings bake;
  double exposure = 1.5;
  uint32_t cut_scale = 0;  // 0: the largest cut of the accurate run
  bool images = true;
  bool eager_bounds = false;
  std::string bound_estimate = "ray";
  uint32_t min_shaft_lights = RenderOptions{}.min_shaft_lights;
  bool opacity_cut = RenderOptions{}.opacity_cut;
  bool predict_flags = RenderOptions{}.predict_flags;
  double min_shaft_ratio = RenderOptions{}.min_shaft_ratio;
  bool shaft_gate = RenderOptions{}.shaft_gate;
  uint32_t gate_reprobe = RenderOptions{}.gate_reprobe;
  bool shafts_on_hierarchical = false;
};

// A blue - cyan - green - yellow - red ramp over t in [0, 1].
void ramp(double t, float* rgb) {
  t = std::clamp(t, 0.0, 1.0);
  const double stops[5][3] = {
      {0.05, 0.05, 0.6}, {0.0, 0.7, 0.9}, {0.1, 0.8, 0.2}, {0.95, 0.9, 0.1}, {0.9, 0.1, 0.05}};
  const double x = t * 4;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  for (int c = 0; c < 3; ++c) {
    rgb[c] = static_cast<float>(stops[i][c] * (1 - f) + stops[i + 1][c] * f);
  }
}

void write_outputs(const Options& o, const std::string& name, const Image& img, uint32_t scale) {
  const fs::path dir(o.out);
  const size_t n = img.radiance.size();
  std::vector<float> exr, png(3 * n), cuts(3 * n);
  exr.reserve(5 * n);
  for (size_t i = 0; i < n; ++i) {
    const Rgb& c = img.radiance[i];
    exr.insert(exr.end(),
               {static_cast<float>(c.r), static_cast<float>(c.g), static_cast<float>(c.b),
                static_cast<float>(img.cut_size[i]), static_cast<float>(img.surface[i])});
    png[3 * i + 0] = static_cast<float>(c.r * o.exposure);
    png[3 * i + 1] = static_cast<float>(c.g * o.exposure);
    png[3 * i + 2] = static_cast<float>(c.b * o.exposure);
    if (img.surface[i]) {
      ramp(static_cast<double>(img.cut_size[i]) / std::max(1u, scale), &cuts[3 * i]);
    }
  }
  pcso::samples::write_exr((dir / (name + ".exr")).string(), img.width, img.height,
                           {"R", "G", "B", "cut", "surface"}, exr);
  pcso::samples::write_png((dir / (name + ".png")).string(), img.width, img.height, 3, png, true);
  if (name != "reference") {
    pcso::samples::write_png((dir / (name + "-cuts.png")).string(), img.width, img.height, 3, cuts,
                             false);
  }
}

Image read_reference(const Options& o) {
  Image img;
  img.width = o.width;
  img.height = o.height;
  const size_t n = static_cast<size_t>(o.width) * static_cast<size_t>(o.height);
  std::vector<std::vector<float>> ch;
  for (const char* c : {"R", "G", "B", "surface"}) {
    ch.push_back(pcso::samples::read_exr_channel(o.reference_exr, c, o.width, o.height));
  }
  img.radiance.resize(n);
  img.surface.resize(n);
  img.cut_size.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    img.radiance[i] = {ch[0][i], ch[1][i], ch[2][i]};
    img.surface[i] = ch[3][i] > 0.5f ? 1 : 0;
    img.shaded += img.surface[i];
  }
  return img;
}

uint32_t fallback_flags(const std::string& name) {
  if (name == "unreliable") return IMP_FLAG_UNRELIABLE_MASK;
  if (name == "inside") return IMP_FLAG_ENDPOINT_INSIDE;
  if (name == "none") return 0;
  throw std::invalid_argument("--fallback: '" + name + "' is none of unreliable, inside, none");
}

std::vector<Mode> parse_modes(const std::string& names) {
  std::vector<Mode> modes;
  std::stringstream list(names);
  std::string token;
  while (std::getline(list, token, ',')) {
    if (!token.empty()) modes.push_back(parse_mode(token));
  }
  if (modes.empty()) throw std::invalid_argument("--modes names no mode");
  return modes;
}

// --light-kinds: drop the lights (and their tree) that the run does not render.
void keep_light_kinds(const std::string& kinds, LightHierarchy& lights) {
  if (kinds == "direct") {
    lights.lights.vpls.clear();
    lights.points = LightTree{};
  } else if (kinds == "indirect") {  // the VPLs stay as traced from the sky
    lights.lights.directional.clear();
    lights.directional = LightTree{};
  }
}

// The cut size at which the cut-size images saturate: --cut-scale, or the largest cut of the
// accurate run (of every run when there is none).
uint32_t cut_image_scale(const Options& o, const std::vector<std::pair<Mode, Image>>& runs,
                         const Image* accurate) {
  uint32_t scale = o.cut_scale;
  if (scale == 0) {
    for (const auto& r : runs) {
      if (accurate && &r.second != accurate) continue;
      for (uint32_t c : r.second.cut_size) scale = std::max(scale, c);
    }
  }
  return scale;
}

// What the report needs besides the runs: the scene, its lights, object 0's asset, the
// reference and the accurate run.
struct RunContext {
  const SceneDescription& scene;
  const LightHierarchy& lights;
  const imp_asset_info& info;  // object 0
  const Image* reference;      // null without one
  const Image* accurate;       // null when the accurate mode did not run
};

// The table on standard output (and the flag counts) and results.csv, one line per mode.
void report_runs(const Options& o, const RunContext& c,
                 const std::vector<std::pair<Mode, Image>>& runs) {
  const uint32_t scale = cut_image_scale(o, runs, c.accurate);
  const SceneDescription& d = c.scene;
  const LightHierarchy& lights = c.lights;
  const imp_asset_info& info = c.info;
  const Image* accurate = c.accurate;
  std::printf(
      "times: CPU seconds summed over the render threads (wall in brackets); cut-size images "
      "saturate at %u\n",
      scale);
  std::printf("%-9s %18s %9s %12s %12s %10s %8s %9s %9s %9s %8s\n", "mode", "time_s", "mean_cut",
              "rays", "shafts", "fallbacks", "speedup", "rel_rmse", "mean_rel", "bias", ">2eps");
  std::ostringstream csv;
  csv << "scene,mode,width,height,threads,error_threshold,directional,vpls,planes,resolution,"
         "cpu_s,wall_s,mean_cut,rays,shafts,fallbacks,shaded_px,rays_only_px,speedup_cpu,"
         "relative_rmse,mean_relative,mean_signed,max_relative,over_2eps\n";
  for (const auto& [mode, img] : runs) {
    ErrorStats e;
    if (c.reference) e = compare(img, *c.reference, o.error);
    const double speedup =
        accurate && img.cpu_seconds > 0 ? accurate->cpu_seconds / img.cpu_seconds : 0;
    char time[48];
    std::snprintf(time, sizeof time, "%8.2f (%7.2f)", img.cpu_seconds, img.seconds);
    std::printf("%-9s %18s %9.1f %12llu %12llu %10llu %7.2fx %9.4f %9.4f %+9.4f %8.4f\n",
                mode_name(mode), time, img.mean_cut(), static_cast<unsigned long long>(img.rays),
                static_cast<unsigned long long>(img.shafts),
                static_cast<unsigned long long>(img.fallbacks), speedup, e.relative_rmse,
                e.mean_relative, e.mean_signed, e.over_threshold);
    csv << d.name << ',' << mode_name(mode) << ',' << o.width << ',' << o.height << ',' << o.threads
        << ',' << o.error << ',' << lights.lights.directional.size() << ','
        << lights.lights.vpls.size() << ',' << info.plane_count << ',' << info.setting_resolution
        << ',' << img.cpu_seconds << ',' << img.seconds << ',' << img.mean_cut() << ',' << img.rays
        << ',' << img.shafts << ',' << img.fallbacks << ',' << img.shaded << ',' << img.rays_only
        << ',' << speedup << ',' << e.relative_rmse << ',' << e.mean_relative << ','
        << e.mean_signed << ',' << e.max_relative << ',' << e.over_threshold << '\n';
    if (o.images) write_outputs(o, mode_name(mode), img, scale);
  }
  for (const auto& [mode, img] : runs) {
    if (img.shafts == 0 && img.skipped_estimate == 0 && img.predicted_flagged == 0) continue;
    std::printf(
        "%s: shafts flagged culled %llu, no candidate %llu, wider than pyramid %llu, endpoint "
        "inside %llu, short %llu; refinements that asked no shaft (the estimate passed the "
        "limit) %llu, (the bound below the ratio) %llu, (the node's last shaft in the row "
        "failed) %llu, (predicted flagged) %llu; shafts that stopped their refinement %llu\n",
        mode_name(mode), static_cast<unsigned long long>(img.flagged[0]),
        static_cast<unsigned long long>(img.flagged[1]),
        static_cast<unsigned long long>(img.flagged[2]),
        static_cast<unsigned long long>(img.flagged[3]),
        static_cast<unsigned long long>(img.flagged[4]),
        static_cast<unsigned long long>(img.skipped_estimate),
        static_cast<unsigned long long>(img.skipped_ratio),
        static_cast<unsigned long long>(img.skipped_gate),
        static_cast<unsigned long long>(img.predicted_flagged),
        static_cast<unsigned long long>(img.decisive));
  }
  if (!runs.empty()) {
    const Image& any = runs.front().second;
    std::printf("shaded pixels %llu, of which on non-convex objects (rays only) %llu\n",
                static_cast<unsigned long long>(any.shaded),
                static_cast<unsigned long long>(any.rays_only));
  }
  const std::string text = csv.str();
  pcso::write_file_atomic((fs::path(o.out) / "results.csv").string(), text.data(), text.size());
}

int run(Options& o) {
  const std::vector<Mode> modes = parse_modes(o.modes);
  fs::create_directories(o.out);
  if (o.assets.empty()) {
    o.assets = pcso::samples::ensure_sample_assets(fs::path(o.out) / "assets").string();
  }

  // A reference from an earlier run is read first: a wrong one fails before the bakes.
  Image reference;
  bool have_reference = false;
  if (!o.reference_exr.empty()) reference = read_reference(o);

  const double cpu_start = pcso::samples::thread_cpu_seconds();
  LightcutsScene scene(make_scene(o.scene, o.assets), o.bake, o.threads);
  LightHierarchy lights = make_lights(scene, o.lights, o.seed);
  keep_light_kinds(o.light_kinds, lights);
  const double setup_cpu = pcso::samples::thread_cpu_seconds() - cpu_start;
  const SceneDescription& d = scene.description();
  const imp_asset_info info = scene.asset(0).info();
  std::printf(
      "scene %s: %zu objects, %zu instances, %llu triangles; bake %u planes x %u texels, %u "
      "levels (object 0), %.2f s for all objects; set-up %.2f s CPU\n",
      d.name.c_str(), d.objects.size(), d.instances.size(),
      static_cast<unsigned long long>(scene.triangle_count()), info.plane_count,
      info.setting_resolution, info.level_count, scene.bake_seconds(), setup_cpu);
  imp_query_config query = imp_query_config_default();
  query.similarity_threshold = o.threshold;
  std::printf(
      "lights: %zu directional (%u sky + %u sun), %zu VPLs from %u paths; image %dx%d, error "
      "threshold %.3g, max cut %u, bound V + %.3g sigma + %.3g, threads %d, query threshold %.4f%s "
      "(object 0), fallback %s\n",
      lights.lights.directional.size(), o.lights.sky, o.lights.sun, lights.lights.vpls.size(),
      o.lights.vpls, o.width, o.height, o.error, o.max_cut, o.bound_sigmas, o.bound_offset,
      o.threads, static_cast<double>(scene.asset(0).similarity_threshold(&query)),
      o.threshold == IMP_SIMILARITY_AUTO ? " automatic" : "", o.fallback.c_str());

  RenderOptions ro;
  ro.error_threshold = o.error;
  ro.max_cut = o.max_cut;
  ro.bound_offset = o.bound_offset;
  ro.bound_sigmas = o.bound_sigmas;
  ro.lazy_bounds = !o.eager_bounds;
  ro.bound_estimate = o.bound_estimate == "shaft" ? BoundEstimate::shaft : BoundEstimate::ray;
  ro.min_shaft_lights = o.min_shaft_lights;
  ro.opacity_cut = o.opacity_cut;
  ro.predict_flags = o.predict_flags;
  ro.min_shaft_ratio = o.min_shaft_ratio;
  ro.shaft_gate = o.shaft_gate;
  ro.gate_reprobe = o.gate_reprobe;
  ro.shafts_on_hierarchical = o.shafts_on_hierarchical;
  ro.threads = o.threads;
  ro.query.similarity_threshold = o.threshold;
  ro.fallback_flags = fallback_flags(o.fallback);

  if (!o.reference_exr.empty()) {
    have_reference = true;
    std::printf("reference: %s\n", o.reference_exr.c_str());
  } else if (o.reference == "brute") {
    RenderOptions b = ro;
    b.mode = Mode::brute_force;
    reference = render(scene, lights, o.width, o.height, b);
    have_reference = true;
    if (o.images) write_outputs(o, "reference", reference, 1);
    std::printf(
        "reference brute force (%zu lights per pixel): %.2f s CPU (%.2f s wall), %llu rays\n",
        lights.lights.size(), reference.cpu_seconds, reference.seconds,
        static_cast<unsigned long long>(reference.rays));
  }

  std::vector<std::pair<Mode, Image>> runs;
  for (Mode m : modes) {
    RenderOptions mo = ro;
    mo.mode = m;
    runs.emplace_back(m, render(scene, lights, o.width, o.height, mo));
  }
  const Image* accurate = nullptr;
  for (const auto& r : runs) {
    if (r.first == Mode::accurate) accurate = &r.second;
  }
  report_runs(o, {d, lights, info, have_reference ? &reference : nullptr, accurate}, runs);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  // Stated: the scene's objects are baked without the depth channel (format 2.1); the tools'
  // default measures per asset instead (pcso bake, tools/eval/depth_choice.h).
  o.bake.depth = false;
  CLI::App app{
      "pcso-lightcuts: lightcuts with impostor shafts for smooth clusters and tighter "
      "visibility bounds"};
  app.add_option("--scene", o.scene,
                 "airwar, colonnade, forest, colonnade-slabs (the building as four separately "
                 "baked slabs) or the tests' shelter")
      ->capture_default_str()
      ->check(CLI::IsMember({"airwar", "colonnade", "forest", "colonnade-slabs", "shelter"}));
  app.add_option("-o,--out", o.out, "Output directory")->capture_default_str();
  app.add_option("--assets", o.assets,
                 "Directory of the sample assets (default: generated into OUT/assets)");
  app.add_option("--modes", o.modes, "Comma-separated: accurate, smooth, bound, brute")
      ->capture_default_str();
  app.add_option("--width", o.width, "Image width")
      ->capture_default_str()
      ->check(CLI::Range(1, 8192));
  app.add_option("--height", o.height, "Image height")
      ->capture_default_str()
      ->check(CLI::Range(1, 8192));
  app.add_option("--error", o.error, "Relative error threshold of the cut")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 1.0));
  app.add_option("--max-cut", o.max_cut, "Largest cut")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  app.add_option("--bound-sigmas", o.bound_sigmas,
                 "Bound mode: V_ub = min(1, V_shaft + this x sigma + offset), sigma the shaft's "
                 "predicted error")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--bound-offset", o.bound_offset,
                 "Bound mode: the fixed offset (the paper's: --bound-sigmas 0 --bound-offset "
                 "0.125)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--eager-bounds", o.eager_bounds,
               "Bound mode: ask every cluster's shaft when it enters the cut (with "
               "--bound-estimate shaft the same cut and image as the default lazy bounds, more "
               "shafts)");
  app.add_option("--bound-estimate", o.bound_estimate,
                 "Bound mode: the estimate of an inner cluster: ray (the representative's, as "
                 "accurate mode; shafts tighten the bound alone) or shaft (the smooth mode's)")
      ->capture_default_str()
      ->check(CLI::IsMember({"ray", "shaft"}));
  app.add_option("--min-shaft-lights", o.min_shaft_lights,
                 "Bound mode with ray estimates: clusters of at most this many lights ask no "
                 "shaft")
      ->capture_default_str();
  app.add_flag("!--no-opacity-cut", o.opacity_cut,
               "Bound mode with ray estimates: shafts traverse every instance they meet "
               "(default: they stop once the visibility is below what the decision needs)");
  app.add_option("--min-shaft-ratio", o.min_shaft_ratio,
                 "Bound mode with ray estimates: a cluster asks its shaft only where its bound "
                 "is at least this many times the limit")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e6));
  app.add_flag("!--no-predict-flags", o.predict_flags,
               "Bound mode with ray estimates: ask shafts that libimpostor will flag too "
               "(default: predicted from the instances' boxes and skipped)");
  app.add_flag("!--no-shaft-gate", o.shaft_gate,
               "Bound mode with ray estimates: ask every shaft the other rules allow (default: "
               "a node whose last shaft in the image row did not stop its refinement asks "
               "none, but for every --gate-reprobe-th)");
  app.add_option("--gate-reprobe", o.gate_reprobe,
                 "Bound mode's shaft gate: a node whose last shaft in the row failed asks again "
                 "at every this-th refinement (1: always)")
      ->capture_default_str()
      ->check(CLI::Range(1, 253));
  app.add_flag("--shafts-on-hierarchical", o.shafts_on_hierarchical,
               "Points on a hierarchical object (the colonnade's building) ask shafts through "
               "every instance, their own included, falling back where its leaves flag them "
               "(default: rays, as on any non-convex object)");
  app.add_option("--sky", o.lights.sky, "Directional lights of the sky dome")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1u << 20));
  app.add_option("--sun", o.lights.sun, "Directional lights of the sun disk")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1u << 20));
  app.add_option("--vpls", o.lights.vpls, "Light paths traced for indirect VPLs")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1u << 22));
  app.add_option("--light-kinds", o.light_kinds,
                 "Render the light of all lights, the direct (sky and sun) or the indirect (VPLs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"all", "direct", "indirect"}));
  app.add_option("--reference", o.reference, "brute (every light, a ray each) or none")
      ->capture_default_str()
      ->check(CLI::IsMember({"brute", "none"}));
  app.add_option("--reference-exr", o.reference_exr,
                 "Reuse the reference.exr of an earlier run of the same scene, size and lights");
  app.add_option("--fallback", o.fallback,
                 "Shafts whose libimpostor flags fall back to rays: unreliable (any "
                 "IMP_FLAG_UNRELIABLE_MASK bit), inside (ENDPOINT_INSIDE only), none")
      ->capture_default_str()
      ->check(CLI::IsMember({"unreliable", "inside", "none"}));
  app.add_option("--threshold", o.threshold,
                 "Query: similarity threshold of candidate planes (default: automatic per "
                 "asset)")
      ->check(CLI::Range(0.0f, 1.0f));
  app.add_option("--threads", o.threads, "Render threads (0: all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", o.seed, "Seed of the lights")->capture_default_str();
  app.add_option("--planes", o.bake.planes, "Bake: plane count")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  app.add_option("--resolution", o.bake.resolution, "Bake: level-0 texels along the longer side")
      ->capture_default_str()
      ->check(CLI::Range(4, 8192));
  app.add_option("--leaf-triangles", o.bake.leaf_triangles,
                 "Bake: leaf budget of the hierarchical objects (0: the scene's; 2, one face a "
                 "leaf, for the colonnade's building)")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1u << 24));
  app.add_option("--cutover-fraction", o.bake.cutover_fraction,
                 "Bake: cut-over of the hierarchical objects (the colonnade's building), as a "
                 "fraction of a node's diagonal")
      ->capture_default_str()
      ->check(CLI::Range(0.01f, 4.0f));
  app.add_option("--exposure", o.exposure, "PNG: radiance scale before the sRGB curve")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--cut-scale", o.cut_scale,
                 "Cut-size images saturate at this (0: the accurate run's largest cut)")
      ->capture_default_str();
  app.add_flag("!--no-images", o.images, "Write no images (results.csv only)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "pcso-lightcuts: error: %s\n", e.what());
    return 1;
  }
}
