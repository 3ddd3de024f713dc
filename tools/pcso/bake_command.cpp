// `pcso bake MESH... [-o FILE_OR_DIR] [options]`
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "bake.h"
#include "commands.h"
#include "config_search.h"
#include "exr_layers.h"
#include "ground_truth.h"
#include "mesh_loader.h"
#include "texel_encoding.h"

namespace pcso::cli {
namespace fs = std::filesystem;

namespace {

struct BakeOptions {
  std::vector<std::string> meshes;
  std::string output;
  std::string encoding;  // "": the format's default
  BakeSettings settings;
  eval::DepthMode depth = eval::DepthMode::automatic;
  bool json = false;
  bool exr = false;  // also write <stem>.exr beside each .pcso
  // --target-error: planes, resolution and levels measured per mesh (tools/eval).
  std::optional<eval::TargetError> target;
  double max_cone_angle = 0;
};

// What `--target-error` chose, for the report.
struct TargetChoice {
  std::string label;  // "100x32", "144x64 L5", ...
  uint32_t resolution = 0;
  double rmse = 0;    // far-field p2c + c2c
  double target = 0;  // the RMSE searched for (--target-error mcN: Monte Carlo's, measured)
  size_t queries = 0;
  std::string default_label;  // the default settings (depth only with --depth), measured
  double default_rmse = 0;    // on the same queries
  uint64_t default_bytes = 0;
};

// `--target-error`: the smallest bake whose far-field p2c/c2c RMSE against Embree ground
// truth stays under the target for the declared shafts. Throws InputError when no candidate
// reaches it (nothing is written).
BakeReport bake_to_target(const BakeOptions& o, const std::string& mesh_path,
                          const std::string& out_path, TargetChoice* chosen,
                          eval::DepthChoice* depth) {
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh mesh = load_mesh(mesh_path, o.settings.load_limits);
  const int threads = o.settings.threads > 0 ? o.settings.threads : 2;
  const eval::GroundTruth gt(mesh.mesh, threads);
  eval::EvalOptions eo;
  eo.threads = threads;
  eval::SearchOptions so;
  so.target_rmse = o.target->rmse;
  so.target_mc_rays = o.target->mc_rays;
  so.max_cone_angle_deg = o.max_cone_angle;
  so.encodings = {o.settings.encoding};
  // Automatic depth: the search measures each candidate that misses the target with depth too.
  so.try_depth = o.depth == eval::DepthMode::automatic;
  BakeSettings base = o.settings;
  base.depth = o.depth == eval::DepthMode::on;
  const eval::SearchResult s =
      eval::search_for_target(mesh, gt, eo, so, base, imp_query_config_default());
  if (s.chosen < 0) {
    const eval::ConfigResult* best = nullptr;
    for (const eval::ConfigResult& r : s.tried) {
      if (!best || r.far.error.rmse < best->far.error.rmse) best = &r;
    }
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "no bake of up to %u planes x %u texels reaches far-field RMSE %.4g (%s; "
                  "the best, %s, measured %.4f); raise --target-error",
                  so.planes.back(), so.resolutions.back(), s.target_rmse, o.target->text().c_str(),
                  best ? best->config.label().c_str() : "none", best ? best->far.error.rmse : 0.0);
    throw InputError(mesh_path + ": " + buf);
  }
  const eval::ConfigResult& c = s.tried[size_t(s.chosen)];
  const std::vector<uint8_t>& bytes = s.chosen_bytes;
  depth->mode = o.depth;
  depth->depth = c.config.bake.depth && c.config.bake.format_major >= 2;
  write_file_atomic(out_path, bytes);
  chosen->label = c.config.label();
  chosen->resolution = c.config.bake.resolution;
  chosen->rmse = c.far.error.rmse;
  chosen->target = s.target_rmse;
  chosen->queries = c.far.count;
  chosen->default_label = s.baseline.config.label();
  chosen->default_rmse = s.baseline.far.error.rmse;
  chosen->default_bytes = s.baseline.bytes;
  return bake_report(
      mesh_path, out_path, mesh, c.config.bake, bytes,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

// Where each mesh's impostor goes: -o FILE for a single mesh, else a directory (the current
// one by default) holding <stem>.pcso per mesh.
std::vector<std::string> output_paths(const BakeOptions& o) {
  const bool single_file = o.meshes.size() == 1 && !o.output.empty() &&
                           !fs::is_directory(o.output) && o.output.back() != '/';
  if (single_file) return {o.output};
  const fs::path dir = o.output.empty() ? fs::path(".") : fs::path(o.output);
  std::vector<std::string> out;
  std::map<std::string, std::string> seen;
  for (const std::string& m : o.meshes) {
    const std::string path = (dir / fs::path(m).stem()).string() + ".pcso";
    if (auto it = seen.find(path); it != seen.end()) {
      throw std::runtime_error(m + " and " + it->second + " would both be written to " + path +
                               "; bake them into different directories");
    }
    seen[path] = m;
    out.push_back(path);
  }
  return out;
}

int run_bake(BakeOptions& o) {
  if (!resolve_encoding("pcso bake", o.encoding, o.settings, o.depth)) return 2;
  const std::vector<std::string> outputs = output_paths(o);
  if (!o.output.empty() && outputs.size() > 1) fs::create_directories(o.output);
  const bool progress = stderr_is_terminal() && !o.json;
  int failed = 0;
  uint64_t total_triangles = 0, total_bytes = 0;
  double total_seconds = 0;
  for (size_t i = 0; i < o.meshes.size(); ++i) {
    if (progress) {
      std::fprintf(stderr, "\r\033[K[%zu/%zu] baking %s ...", i + 1, o.meshes.size(),
                   o.meshes[i].c_str());
      std::fflush(stderr);
    }
    try {
      TargetChoice chosen;
      eval::DepthChoice depth;
      const BakeReport r = o.target ? bake_to_target(o, o.meshes[i], outputs[i], &chosen, &depth)
                                    : eval::bake_file_choosing_depth(o.meshes[i], outputs[i],
                                                                     o.settings, o.depth, &depth);
      std::string exr;
      if (o.exr) {
        exr = fs::path(outputs[i]).replace_extension(".exr").string();
        if (exr == outputs[i]) exr += ".exr";  // never over the impostor itself
        export_exr_file(outputs[i], exr);
      }
      total_triangles += r.triangles;
      total_bytes += r.bytes;
      total_seconds += r.seconds;
      if (progress) std::fprintf(stderr, "\r\033[K");
      if (o.json) {
        nlohmann::json j = {{"input", r.input},
                            {"output", r.output},
                            {"triangles", r.triangles},
                            {"degenerate", r.degenerate},
                            {"skipped_primitives", r.skipped_primitives},
                            {"planes", r.planes},
                            {"levels", r.levels},
                            {"resolution", o.settings.resolution},
                            {"encoding", encoding_name(o.settings.encoding)},
                            {"covering_similarity", r.covering_similarity},
                            {"bytes", r.bytes},
                            {"seconds", r.seconds},
                            {"depth", eval::depth_choice_json<nlohmann::json>(depth)}};
        if (o.exr) j["exr"] = exr;
        if (o.target) {
          j["resolution"] = chosen.resolution;
          j["target_error"] = {{"target", o.target->text()},
                               {"target_rmse", chosen.target},
                               {"chosen", chosen.label},
                               {"rmse", chosen.rmse},
                               {"queries", chosen.queries},
                               {"default", chosen.default_label},
                               {"default_rmse", chosen.default_rmse},
                               {"default_bytes", chosen.default_bytes}};
        }
        std::printf("%s\n", j.dump().c_str());
      } else {
        std::printf(
            "%s -> %s: %llu triangles (%llu degenerate dropped, %u primitives skipped), "
            "%u planes x %u levels, %llu bytes, %.3f s\n",
            r.input.c_str(), r.output.c_str(), (unsigned long long)r.triangles,
            (unsigned long long)r.degenerate, r.skipped_primitives, r.planes, r.levels,
            (unsigned long long)r.bytes, r.seconds);
        std::printf("  %s\n", depth.text().c_str());
        if (o.target) {
          std::printf(
              "  chosen for --target-error %s (RMSE %.4f): %s, far-field RMSE %.4f on %zu "
              "queries (the default settings, %s: %.4f, %llu bytes)\n",
              o.target->text().c_str(), chosen.target, chosen.label.c_str(), chosen.rmse,
              chosen.queries, chosen.default_label.c_str(), chosen.default_rmse,
              (unsigned long long)chosen.default_bytes);
        }
        if (o.exr) std::printf("%s -> %s\n", r.output.c_str(), exr.c_str());
      }
      std::fflush(stdout);
    } catch (const std::exception& e) {
      if (progress) std::fprintf(stderr, "\r\033[K");
      std::fprintf(stderr, "pcso bake: error: %s\n", e.what());
      ++failed;
    }
  }
  if (o.meshes.size() > 1 && !o.json) {
    std::printf("baked %zu of %zu meshes: %llu triangles, %llu bytes, %.3f s\n",
                o.meshes.size() - size_t(failed), o.meshes.size(),
                (unsigned long long)total_triangles, (unsigned long long)total_bytes,
                total_seconds);
  }
  if (failed > 0 && o.meshes.size() > 1) {
    std::fprintf(stderr, "pcso bake: %d of %zu meshes failed\n", failed, o.meshes.size());
  }
  return failed > 0 ? 1 : 0;
}

}  // namespace

void add_encoding_and_format_options(CLI::App* cmd, std::string& encoding, BakeSettings& s,
                                     eval::DepthMode& depth) {
  cmd->add_option("--encoding", encoding,
                  "Texel encoding: unorm8, unorm16, half, float, bc4 (default: bc4 in format 2, "
                  "unorm8 with --format 1)");
  cmd->add_option("--format", s.format_major,
                  "File format: 2 (the node tree) or 1 (one impostor, for readers of format 1.0; "
                  "refuses what 1.0 cannot hold)")
      ->capture_default_str()
      ->check(CLI::IsMember({1u, 2u}));
  CLI::Option* on = cmd->add_flag_callback(
      "--depth", [&depth] { depth = eval::DepthMode::on; },
      "Always write the depth channel and format 2.2 (default: where the asset needs it, "
      "measured: its far-field error without depth exceeds 16-ray Monte Carlo's)");
  cmd->add_flag_callback(
         "--no-depth", [&depth] { depth = eval::DepthMode::off; },
         "Never write the depth channel: format 2.1, the fastest queries")
      ->excludes(on);
}

bool resolve_encoding(const char* command, const std::string& encoding, BakeSettings& s,
                      eval::DepthMode depth) {
  if (depth == eval::DepthMode::on && s.format_major == 1) {
    std::fprintf(stderr, "%s: error: --depth needs format 2 (format 1.0 has no depth channel)\n",
                 command);
    return false;
  }
  s.encoding = encoding.empty() ? default_encoding(s.format_major) : encoding_from_name(encoding);
  if (s.encoding == 0) {
    std::fprintf(stderr, "%s: error: unknown encoding '%s' (unorm8, unorm16, half, float, bc4)\n",
                 command, encoding.c_str());
    return false;
  }
  return true;
}

void add_hierarchy_options(CLI::App* cmd, BakeSettings& s) {
  cmd->add_option("--leaf-triangles", s.leaf_triangles,
                  "Hierarchical bake: split the triangles until a node holds at most this many "
                  "(0: one impostor for the whole mesh)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-depth", s.max_depth, "Hierarchical bake: the deepest node (root: 0)")
      ->capture_default_str()
      ->check(CLI::Range(0, 48));
  cmd->add_option("--cutover-fraction", s.cutover_fraction,
                  "Hierarchical bake: a node answers shafts whose footprint radius is at least "
                  "this fraction of its diagonal (narrower ones ask its children)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 4.0));
}

CLI::Option* add_target_error_option(CLI::App* cmd, std::optional<eval::TargetError>& target,
                                     const std::string& what) {
  static const eval::EvalOptions defaults;  // the search's Monte Carlo ray counts
  const std::vector<uint32_t>& rays = defaults.mc_rays;
  std::string counts;
  for (uint32_t n : rays) counts += (counts.empty() ? "" : ", ") + std::to_string(n);
  return cmd
      ->add_option_function<std::string>(
          "--target-error",
          [&target, rays](const std::string& text) {
            target = eval::parse_target_error(text, rays);
          },
          what +
              " stays at most this: an RMSE, or mcN for N-ray Monte Carlo's on the same "
              "shafts (mc16, mc64; measured, tens of seconds per mesh)")
      ->check(
          [rays, counts](const std::string& text) -> std::string {
            if (eval::parse_target_error(text, rays)) return {};
            return "'" + text + "' is neither an RMSE in (0, 1) nor mcN with N one of " + counts;
          },
          "E|mcN");
}

void register_bake(CLI::App& app, int* status) {
  auto opts = std::make_shared<BakeOptions>();
  CLI::App* cmd =
      app.add_subcommand("bake", "Bake meshes (OBJ, PLY, glTF/GLB) into .pcso impostors");
  cmd->add_option("meshes", opts->meshes, "Mesh files to bake")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opts->output,
                  "Output file (one mesh) or directory (default: current directory, <stem>.pcso)");
  CLI::Option* planes =
      cmd->add_option("--planes", opts->settings.planes, "Number of cross-section planes")
          ->capture_default_str()
          ->check(CLI::Range(1, 1024));
  CLI::Option* resolution =
      cmd->add_option("--resolution", opts->settings.resolution,
                      "Level-0 texels along the longer side of each plane's extent")
          ->capture_default_str()
          ->check(CLI::Range(4, 8192));
  CLI::Option* levels =
      cmd->add_option("--levels", opts->settings.levels,
                      "Pyramid levels per plane (0: enough for shafts as wide as the object)")
          ->capture_default_str()
          ->check(CLI::Range(0, 24));
  CLI::Option* target =
      add_target_error_option(cmd, opts->target,
                              "Choose planes, resolution, levels and depth per mesh: the "
                              "smallest bake whose far-field p2c/c2c RMSE against ray-traced "
                              "ground truth")
          ->excludes(planes)
          ->excludes(resolution)
          ->excludes(levels);
  cmd->add_option("--max-cone-angle", opts->max_cone_angle,
                  "With --target-error: the widest shaft half-angle (degrees) the scene asks "
                  "(default: the far regime's 0.5-10)")
      ->check(CLI::Range(0.01, 60.0))
      ->needs(target);
  cmd->add_option("--supersample", opts->settings.supersample,
                  "Rasterizer sub-rows per texel (coverage is exact along rows)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--sigma-scale", opts->settings.sigma_scale,
                  "Gaussian sigma as a fraction of the level's blur radius")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 4.0));
  add_hierarchy_options(cmd, opts->settings);
  add_encoding_and_format_options(cmd, opts->encoding, opts->settings, opts->depth);
  cmd->add_option("--threads", opts->settings.threads, "Worker threads (0: all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-triangles", opts->settings.load_limits.max_triangles,
                  "Refuse meshes with more triangles (after triangulation and glTF instancing)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-mesh-bytes", opts->settings.load_limits.max_file_bytes,
                  "Refuse mesh files (with their glTF buffers) larger than this, before reading")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--exr", opts->exr,
                "Also write each impostor as a multi-part EXR beside it (<stem>.exr, "
                "docs/exr.md; with --depth, its depth channel too)");
  cmd->add_flag("--json", opts->json, "Print one JSON object per mesh instead of a summary line");
  cmd->callback([opts, status] { *status = run_bake(*opts); });
}

}  // namespace pcso::cli
