// `pcso eval MESH [options]`: accuracy of an impostor against Embree ground truth, charted
// against speed (docs/results.md, "How we measure"). Also `pcso eval --collect RUN_DIR...`, which
// turns several runs' summary.json into the Markdown tables of docs/results.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "bake.h"
#include "chart.h"
#include "commands.h"
#include "config_search.h"
#include "evaluation.h"
#include "ground_truth.h"
#include "impostor/impostor.hpp"
#include "mesh_loader.h"
#include "report.h"
#include "texel_encoding.h"

namespace pcso::cli {
namespace fs = std::filesystem;
using namespace pcso::eval;

namespace {

struct EvalCliOptions {
  std::vector<std::string> inputs;
  std::string impostor;
  std::string out;
  uint32_t queries = 200;
  uint32_t reference_rays = 4096;
  std::vector<Regime> regimes = QuerySetOptions{}.regimes;  // --regimes
  bool sweep = false;
  std::string chart_dir, chart_name;
  BakeSettings bake;
  std::string encoding;  // "": the default (bc4)
  imp_query_config query = imp_query_config_default();
  std::string threshold = "auto", level_rule, fallback, wide_rule, weighting;
  uint64_t seed = 1;
  int threads = 2;
  bool collect = false;
  std::string collect_table = "far";
  std::string sweep_set = "full";
  std::optional<TargetError> target;
  double max_cone_angle = 0;
  std::string write_impostor;
  bool quiet = false;
  bool compare_depth = false;
  eval::DepthMode depth = eval::DepthMode::automatic;  // of the bake under test
};

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

void progress(const EvalCliOptions& o, const std::string& line) {
  if (o.quiet) return;
  std::fprintf(stderr, "pcso eval: %s\n", line.c_str());
  std::fflush(stderr);
}

bool parse_query_enums(EvalCliOptions& o) {
  if (o.threshold == "auto") {
    o.query.similarity_threshold = IMP_SIMILARITY_AUTO;
  } else {
    char* end = nullptr;
    const float t = std::strtof(o.threshold.c_str(), &end);
    if (o.threshold.empty() || *end != '\0' || !(t >= 0.0f && t <= 1.0f)) {
      std::fprintf(stderr, "pcso eval: error: --threshold must be auto or a number in [0, 1]\n");
      return false;
    }
    o.query.similarity_threshold = t;
  }
  if (!o.weighting.empty()) {
    if (o.weighting == "above-threshold") {
      o.query.weighting = IMP_WEIGHT_ABOVE_THRESHOLD;
    } else if (o.weighting == "similarity") {
      o.query.weighting = IMP_WEIGHT_SIMILARITY;
    } else {
      std::fprintf(stderr, "pcso eval: error: --weighting must be above-threshold or similarity\n");
      return false;
    }
  }
  if (!o.level_rule.empty()) {
    if (o.level_rule == "footprint") {
      o.query.level_selection = IMP_LEVEL_BY_FOOTPRINT;
    } else if (o.level_rule == "envelope") {
      o.query.level_selection = IMP_LEVEL_BY_ENVELOPE;
    } else {
      std::fprintf(stderr, "pcso eval: error: --level-rule must be footprint or envelope\n");
      return false;
    }
  }
  if (!o.fallback.empty()) {
    if (o.fallback == "nearest") {
      o.query.fallback = IMP_FALLBACK_NEAREST_PLANES;
    } else if (o.fallback == "unoccluded") {
      o.query.fallback = IMP_FALLBACK_UNOCCLUDED;
    } else {
      std::fprintf(stderr, "pcso eval: error: --fallback must be nearest or unoccluded\n");
      return false;
    }
  }
  if (!o.wide_rule.empty()) {
    if (o.wide_rule == "area") {
      o.query.wide_rule = IMP_WIDE_AREA_LIMIT;
    } else if (o.wide_rule == "clamp") {
      o.query.wide_rule = IMP_WIDE_CLAMP_TOP;
    } else {
      std::fprintf(stderr, "pcso eval: error: --wide-rule must be area or clamp\n");
      return false;
    }
  }
  return resolve_encoding("pcso eval", o.encoding, o.bake, o.depth);
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

int run_collect(const EvalCliOptions& o) {
  std::vector<nlohmann::json> summaries;
  for (const std::string& dir : o.inputs) {
    std::ifstream f(fs::path(dir) / "summary.json");
    if (!f) {
      std::fprintf(stderr, "pcso eval --collect: error: no summary.json in %s\n", dir.c_str());
      return 1;
    }
    summaries.push_back(nlohmann::json::parse(f));
  }
  if (o.collect_table == "far") {
    std::printf("%s", markdown_far_field_table(summaries).c_str());
  } else if (o.collect_table.rfind("candidates-", 0) == 0) {
    std::printf("%s", markdown_candidates_table(summaries, o.collect_table.substr(11)).c_str());
  } else if (o.collect_table == "regimes" || o.collect_table == "sweep") {
    for (const nlohmann::json& s : summaries) {
      std::printf(
          "%s", (o.collect_table == "regimes" ? markdown_regime_table(s) : markdown_sweep_table(s))
                    .c_str());
    }
  } else {
    std::fprintf(stderr, "pcso eval --collect: error: unknown table '%s'\n",
                 o.collect_table.c_str());
    return 2;
  }
  return 0;
}

void print_search(const SearchResult& s, const SearchOptions& so, const TargetError& target) {
  std::printf("\nSmallest impostor with far-field p2c+c2c RMSE <= %.4f", s.target_rmse);
  if (target.mc_rays > 0) std::printf(" (%u-ray Monte Carlo's)", target.mc_rays);
  if (so.max_cone_angle_deg > 0)
    std::printf(" for half-angles up to %.3g deg", so.max_cone_angle_deg);
  std::printf(" (widest footprint %.4g):\n", s.max_footprint);
  std::printf("  %-28s %10s %9s %9s %9s\n", "configuration", "bytes", "RMSE", "bias", "ns/query");
  auto line = [](const ConfigResult& r, const char* mark) {
    std::printf("%s %-28s %10llu %9.4f %+9.4f %9.1f\n", mark, r.config.label().c_str(),
                (unsigned long long)r.bytes, r.far.error.rmse, r.far.error.bias, r.far.ns);
  };
  line(s.baseline, " D");
  for (size_t i = 0; i < s.tried.size(); ++i) line(s.tried[i], int(i) == s.chosen ? " *" : "  ");
  if (s.chosen < 0) {
    std::printf("  no candidate reaches the target; the best was shown above\n");
    return;
  }
  const ConfigResult& c = s.tried[s.chosen];
  std::printf(
      "  chosen: %s, %llu bytes, %.1f%% of the default's %llu bytes (RMSE %.4f vs %.4f);\n"
      "  its queries use similarity threshold %.4f\n",
      c.config.label().c_str(), (unsigned long long)c.bytes,
      100.0 * double(c.bytes) / double(s.baseline.bytes), (unsigned long long)s.baseline.bytes,
      c.far.error.rmse, s.baseline.far.error.rmse, static_cast<double>(c.threshold));
}

// The impostor under test: a file, or a bake of the mesh with the given settings.
struct ImpostorUnderTest {
  std::vector<uint8_t> bytes;
  std::string source = "baked";
  double bake_seconds = 0;
  std::optional<DepthChoice> depth;  // baked: the depth as chosen (DepthMode)
};

ImpostorUnderTest impostor_under_test(const EvalCliOptions& o, const LoadedMesh& mesh) {
  ImpostorUnderTest u;
  const auto t = clock_type::now();
  if (!o.impostor.empty()) {
    u.bytes = read_file(o.impostor);
    u.source = o.impostor;
  } else {
    BakeSettings s = o.bake;
    s.threads = o.threads;
    ChosenBake b = bake_choosing_depth(mesh, s, o.depth);
    u.bytes = std::move(b.bytes);
    u.depth = b.choice;
    u.bake_seconds = seconds_since(t);
    progress(o, "baked, " + b.choice.text());
  }
  return u;
}

// The configuration the asset was baked with, and the query settings under test.
Config tested_config(const EvalCliOptions& o, const imp_asset_info& info) {
  Config tested;
  tested.bake = o.bake;
  tested.bake.planes = info.setting_planes;
  tested.bake.resolution = info.setting_resolution;
  tested.bake.encoding = info.setting_encoding;
  tested.bake.sigma_scale = info.sigma_scale;
  tested.query = o.query;
  return tested;
}

// What summary.json records of the evaluated impostor and the run, besides the timings and
// the sweep and search results.
nlohmann::json evaluation_summary(const EvalCliOptions& o, const LoadedMesh& mesh,
                                  const ImpostorUnderTest& u, const Config& tested,
                                  const imp_asset_info& info, const EvalOptions& eo,
                                  const Row& headline, const std::vector<Row>& rows) {
  nlohmann::json summary;
  summary["mesh"] = {
      {"path", o.inputs[0]}, {"name", mesh.source_name}, {"triangles", mesh.mesh.triangles.size()}};
  summary["impostor"] = {{"source", u.source},
                         {"label", tested.label()},
                         {"planes", info.plane_count},
                         {"levels", info.level_count},
                         {"resolution", info.setting_resolution},
                         {"encoding", encoding_name(info.setting_encoding)},
                         {"sigma_scale", info.sigma_scale},
                         {"covering_similarity", info.covering_similarity},
                         {"bytes", info.file_size},
                         {"bbox_min", {info.bbox_min[0], info.bbox_min[1], info.bbox_min[2]}},
                         {"bbox_max", {info.bbox_max[0], info.bbox_max[1], info.bbox_max[2]}},
                         {"bake_seconds", u.bake_seconds}};
  if (u.depth) summary["impostor"]["depth"] = depth_choice_json<nlohmann::json>(*u.depth);
  summary["query_config"] = query_config_json(o.query);
  summary["options"] = {{"queries_per_group", o.queries},
                        {"reference_rays", o.reference_rays},
                        {"mc_rays", eo.mc_rays},
                        {"seed", o.seed},
                        {"threads", o.threads}};
  summary["machine"] = machine_description();
  summary["headline"] = row_json(headline);
  for (const Row& r : rows) summary["rows"].push_back(row_json(r));
  return summary;
}

// --sweep: every configuration of the sweep set on the same queries, printed, added to the
// summary and charted against Monte Carlo with the evaluated impostor highlighted.
void run_sweep(const EvalCliOptions& o, const LoadedMesh& mesh, const GroundTruthSet& set,
               const EvalOptions& eo, const Row& headline, const Config& tested,
               const fs::path& out, nlohmann::json& summary) {
  const std::vector<Config> configs =
      sweep_configs(BakeSettings{}, imp_query_config_default(), o.sweep_set);
  Chart chart;
  chart.title =
      mesh.source_name + ": far field, p2c + c2c (" + std::to_string(headline.count) + " queries)";
  for (const McPoint& p : headline.mc) {
    chart.monte_carlo.push_back({p.ns_per_query, p.rmse, "N=" + std::to_string(p.rays)});
  }
  std::map<std::string, size_t> group_index;
  BakeCache cache;
  std::printf("\nSweep (far field p2c+c2c; all = every query of every regime):\n");
  std::printf("%-30s %-28s %10s %8s %9s %8s %-22s %8s %7s\n", "varies", "configuration", "bytes",
              "RMSE", "bias", "ns/query", "speed-up", "all RMSE", "bake s");
  for (size_t i = 0; i < configs.size(); ++i) {
    progress(o, "sweep " + std::to_string(i + 1) + "/" + std::to_string(configs.size()) + ": " +
                    configs[i].label());
    const ConfigResult r = evaluate_config(mesh, configs[i], set, eo, &cache);
    std::printf("%-30s %-28s %10llu %8.4f %+9.4f %8.1f %-22s %8.4f %7.2f\n", r.config.group.c_str(),
                r.config.label().c_str(), (unsigned long long)r.bytes, r.far.error.rmse,
                r.far.error.bias, r.far.ns, r.far.speedup.text().c_str(), r.all.error.rmse,
                r.bake_seconds);
    std::fflush(stdout);
    summary["sweep"].push_back(config_json(r));
    auto [it, inserted] = group_index.try_emplace(r.config.group, chart.impostor.size());
    if (inserted) {
      const bool labelled =
          r.config.group == "planes x resolution" || r.config.group == "candidate defaults";
      chart.impostor.push_back({r.config.group, {}, labelled});
    }
    // Resolution barely moves a point (the error is angular): label one per plane count.
    const bool quiet = r.config.group == "planes x resolution" && r.config.bake.resolution != 64;
    chart.impostor[it->second].points.push_back(
        {r.far.ns, r.far.error.rmse, quiet ? std::string() : r.config.label()});
  }
  chart.highlight.push_back({headline.ns, headline.error.rmse, tested.label()});
  chart.highlight_title = "evaluated impostor (" + tested.label() + ")";
  const std::string dir = o.chart_dir.empty() ? out.string() : o.chart_dir;
  const std::string name = o.chart_name.empty() ? "chart-far-field" : o.chart_name;
  std::string chart_error;
  if (!write_chart(chart, dir, name, &chart_error)) {
    std::fprintf(stderr, "pcso eval: warning: %s\n", chart_error.c_str());
  } else {
    progress(o, "chart: " + (fs::path(dir) / name).string() + ".{png,svg,gp}");
  }
}

// The reliability chart of the calibration rows, beside the far-field chart.
void write_reliability(const EvalCliOptions& o, const LoadedMesh& mesh,
                       const std::vector<Row>& calibration, const fs::path& out) {
  const std::string dir = o.chart_dir.empty() ? out.string() : o.chart_dir;
  const std::string name =
      o.chart_name.empty() ? "chart-reliability" : o.chart_name + "-reliability";
  std::string chart_error;
  if (!write_reliability_chart(calibration, mesh.source_name + ": predicted sigma against error",
                               dir, name, &chart_error)) {
    std::fprintf(stderr, "pcso eval: warning: %s\n", chart_error.c_str());
  } else {
    progress(o, "chart: " + (fs::path(dir) / name).string() + ".{png,svg,gp}");
  }
}

// --compare-depth: the tested bake's settings baked twice, without and with the depth channel
// (format 2.1 and 2.2), both answered by libimpostor on the same queries; one table of RMSE and
// bias per regime and kind beside the impostor under test, and what the depth costs in bytes.
void run_depth_comparison(const EvalCliOptions& o, const LoadedMesh& mesh,
                          const GroundTruthSet& set, const EvalOptions& eo,
                          const std::vector<Row>& tested_rows, nlohmann::json& summary) {
  std::vector<std::string> names = {"impostor"};
  std::vector<std::vector<Row>> rows = {tested_rows};
  nlohmann::json js;
  uint64_t bytes[2] = {0, 0};
  for (const bool depth : {false, true}) {
    BakeSettings s = o.bake;
    s.threads = o.threads;
    s.depth = depth;
    const auto t = clock_type::now();
    const std::vector<uint8_t> file = bake_impostor(mesh, s);
    const std::string name = depth ? "depth" : "no depth";
    progress(o, "compare depth: baked " + name + " in " + std::to_string(seconds_since(t)) + " s");
    const impostor::Asset asset = impostor::Asset::open_memory(file.data(), file.size());
    const ImpostorResult r = evaluate_impostor(asset.get(), o.query, set, eo);
    bytes[depth] = file.size();
    names.push_back(name);
    rows.push_back(summarize(set, r));
    for (const Row& row : rows.back()) js[name].push_back(row_json(row));
  }
  std::printf("\nfile size without depth %llu B, with depth %llu B (+%.1f %%)\n",
              (unsigned long long)bytes[0], (unsigned long long)bytes[1],
              100.0 * (double(bytes[1]) - double(bytes[0])) / double(bytes[0]));
  js["bytes"] = {{"no_depth", bytes[0]}, {"depth", bytes[1]}};
  std::printf("\nWithout and with the depth channel (RMSE and bias):\n\n");
  print_variant_table(stdout, names, rows);
  summary["compare_depth"] = js;
}

// --target-error: the smallest configuration reaching the target, printed, added to the
// summary and (with --write-impostor) written.
void run_target_search(const EvalCliOptions& o, const LoadedMesh& mesh, const GroundTruth& gt,
                       const EvalOptions& eo, nlohmann::json& summary) {
  SearchOptions so;
  so.target_rmse = o.target->rmse;
  so.target_mc_rays = o.target->mc_rays;
  so.max_cone_angle_deg = o.max_cone_angle;
  so.try_depth = o.depth == DepthMode::automatic;
  BakeSettings base = o.bake;  // its encoding and format; planes and resolution are searched
  base.depth = o.depth == DepthMode::on;
  so.encodings = {base.encoding};
  const SearchResult s = search_for_target(mesh, gt, eo, so, base, o.query);
  print_search(s, so, *o.target);
  nlohmann::json js;
  js["target"] = o.target->text();
  js["target_rmse"] = s.target_rmse;
  js["max_cone_angle_deg"] = so.max_cone_angle_deg;
  js["max_footprint"] = s.max_footprint;
  js["baseline"] = config_json(s.baseline);
  for (const ConfigResult& r : s.tried) js["tried"].push_back(config_json(r));
  js["chosen"] = s.chosen >= 0 ? config_json(s.tried[s.chosen]) : nlohmann::json();
  summary["target_error"] = js;
  if (s.chosen >= 0 && !o.write_impostor.empty()) {
    write_file_atomic(o.write_impostor, s.chosen_bytes);
    std::printf("  wrote %s\n", o.write_impostor.c_str());
  }
}

int run_eval(EvalCliOptions& o) {
  if (o.collect) return run_collect(o);
  if (o.inputs.size() != 1) {
    std::fprintf(stderr, "pcso eval: error: expected one mesh (or --collect RUN_DIR...)\n");
    return 2;
  }
  if (!parse_query_enums(o)) return 2;
  if (std::find(o.regimes.begin(), o.regimes.end(), Regime::far) == o.regimes.end()) {
    std::fprintf(stderr, "pcso eval: error: --regimes must include far (the headline)\n");
    return 2;
  }
  const auto t_total = clock_type::now();
  const std::string mesh_path = o.inputs[0];
  const fs::path out =
      o.out.empty() ? fs::path("eval-" + fs::path(mesh_path).stem().string()) : fs::path(o.out);
  fs::create_directories(out);

  nlohmann::json timing;
  auto t = clock_type::now();
  const LoadedMesh mesh = load_mesh(mesh_path);
  timing["load"] = seconds_since(t);
  progress(
      o, "loaded " + mesh_path + ": " + std::to_string(mesh.mesh.triangles.size()) + " triangles");

  t = clock_type::now();
  const GroundTruth gt(mesh.mesh, o.threads);
  timing["embree_build"] = seconds_since(t);

  EvalOptions eo;
  eo.queries.per_group = o.queries;
  eo.queries.regimes = o.regimes;
  eo.queries.seed = o.seed;
  eo.reference_rays = o.reference_rays;
  eo.threads = o.threads;
  eo.progress = [&o](const std::string& line) { progress(o, line); };

  const ImpostorUnderTest under_test = impostor_under_test(o, mesh);
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_memory(under_test.bytes.data(), under_test.bytes.size());
  } catch (const impostor::Error& e) {
    std::fprintf(stderr, "pcso eval: error: %s\n", e.what());
    return 1;
  }
  const imp_asset_info info = asset.info();
  const Config tested = tested_config(o, info);

  const GroundTruthSet set = build_ground_truth(mesh.mesh, gt, eo);
  timing["queries"] = set.seconds_queries;
  timing["reference"] = set.seconds_reference;
  timing["monte_carlo"] = set.seconds_mc;

  t = clock_type::now();
  const ImpostorResult result = evaluate_impostor(asset.get(), o.query, set, eo);
  timing["impostor"] = seconds_since(t);
  const std::vector<Row> rows = summarize(set, result);
  const Row headline = make_row(set, result, far_field_cluster_queries(set), "far", "p2c+c2c");

  std::printf(
      "%s: %zu triangles; impostor %s (%s), %u planes x %u levels, %llu bytes, covering "
      "similarity %.3f\n",
      mesh.source_name.c_str(), mesh.mesh.triangles.size(), tested.label().c_str(),
      under_test.source.c_str(), info.plane_count, info.level_count,
      (unsigned long long)info.file_size, static_cast<double>(info.covering_similarity));
  std::printf(
      "%zu queries (%u per regime and kind), reference %u rays per query; errors are "
      "impostor - reference\n\n",
      set.queries.size(), o.queries, o.reference_rays);
  print_tables(stdout, rows);
  const std::vector<Row> calibration = calibration_rows(set, result);
  std::printf("\nPredicted error (sigma of imp_asset_query_batch_sigma) against the errors:\n");
  print_calibration(stdout, calibration);
  std::fflush(stdout);

  write_queries_csv((out / "queries.csv").string(), set, result);
  nlohmann::json summary =
      evaluation_summary(o, mesh, under_test, tested, info, eo, headline, rows);
  for (const Row& r : calibration) summary["calibration"].push_back(row_json(r));
  write_reliability(o, mesh, calibration, out);
  if (o.sweep) {
    t = clock_type::now();
    run_sweep(o, mesh, set, eo, headline, tested, out, summary);
    timing["sweep"] = seconds_since(t);
  }
  if (o.compare_depth) {
    t = clock_type::now();
    run_depth_comparison(o, mesh, set, eo, rows, summary);
    timing["compare_depth"] = seconds_since(t);
  }
  if (o.target) {
    t = clock_type::now();
    run_target_search(o, mesh, gt, eo, summary);
    timing["target_error"] = seconds_since(t);
  }

  timing["total"] = seconds_since(t_total);
  summary["timing_seconds"] = timing;
  write_text(out / "summary.json", summary.dump(2) + "\n");
  write_text(out / "summary.md", "## " + mesh.source_name + "\n\n" +
                                     markdown_regime_table(summary) + "\n" +
                                     markdown_calibration_table(summary) +
                                     (o.sweep ? "\n" + markdown_sweep_table(summary) : ""));
  std::printf("\nwrote %s/{queries.csv,summary.json,summary.md} in %.1f s\n", out.string().c_str(),
              timing["total"].get<double>());
  return 0;
}

}  // namespace

void register_eval(CLI::App& app, int* status) {
  auto o = std::make_shared<EvalCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Measure an impostor against Embree ground truth and Monte Carlo (docs/results.md)");
  cmd->add_option("inputs", o->inputs, "The mesh to evaluate (with --collect: run directories)")
      ->required();
  cmd->add_option("--impostor", o->impostor, "Evaluate this .pcso instead of baking the mesh")
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--out", o->out, "Output directory (default: eval-<mesh stem>)");
  cmd->add_option("--queries", o->queries, "Queries per regime and kind")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option_function<std::vector<std::string>>(
         "--regimes",
         [o](const std::vector<std::string>& names) {
           o->regimes.clear();
           for (const std::string& n : names) o->regimes.push_back(*regime_from_name(n));
         },
         "Only these regimes, comma-separated (far must be one: it is the headline; default: "
         "every regime)")
      ->delimiter(',')
      ->check(
          [](const std::string& name) -> std::string {
            if (regime_from_name(name)) return {};
            std::string names;
            for (Regime r : QuerySetOptions{}.regimes) {
              names += std::string(names.empty() ? "" : ", ") + regime_name(r);
            }
            return "'" + name + "' is not a regime (" + names + ")";
          },
          "REGIME");
  cmd->add_option("--reference-rays", o->reference_rays,
                  "Rays per query of the stratified reference")
      ->capture_default_str()
      ->check(CLI::Range(4, 1 << 24));
  cmd->add_flag("--compare-depth", o->compare_depth,
                "Also bake without and with the depth channel and score both (same queries)");
  CLI::Option* depth_on = cmd->add_flag_callback(
      "--depth", [o] { o->depth = DepthMode::on; },
      "Bake: always write the depth channel, format 2.2 (default: where the bake's measurement "
      "says the asset needs it, as pcso bake)");
  cmd->add_flag_callback(
         "--no-depth", [o] { o->depth = DepthMode::off; },
         "Bake: never write the depth channel (format 2.1)")
      ->excludes(depth_on);
  cmd->add_flag("--sweep", o->sweep,
                "Also score a sweep of configurations and draw the RMSE/time chart");
  cmd->add_option("--sweep-set", o->sweep_set,
                  "Which sweep: full (the chart) or defaults (the candidate default bakes)")
      ->capture_default_str();
  cmd->add_option("--chart-dir", o->chart_dir,
                  "Where the chart goes (default: the output directory)");
  cmd->add_option("--chart-name", o->chart_name,
                  "File stem of the chart (default: chart-far-field)");
  cmd->add_option("--planes", o->bake.planes, "Bake: plane count")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--resolution", o->bake.resolution, "Bake: level-0 texels along the longer side")
      ->capture_default_str()
      ->check(CLI::Range(4, 8192));
  cmd->add_option("--levels", o->bake.levels, "Bake: levels per plane (0: automatic)")
      ->capture_default_str()
      ->check(CLI::Range(0, 24));
  cmd->add_option("--encoding", o->encoding,
                  "Bake: unorm8, unorm16, half, float, bc4 (default: bc4)");
  cmd->add_option("--supersample", o->bake.supersample, "Bake: rasterizer sub-rows per texel")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--sigma-scale", o->bake.sigma_scale,
                  "Bake: sigma as a fraction of the blur radius")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 4.0));
  add_hierarchy_options(cmd, o->bake);
  cmd->add_option("--threshold", o->threshold,
                  "Query: similarity threshold in [0, 1], or auto (the impostor's covering "
                  "similarity less 0.002, and at least 0.85)")
      ->capture_default_str();
  cmd->add_option("--weighting", o->weighting,
                  "Query: above-threshold or similarity (the paper's) candidate weights "
                  "(default: the library's)");
  cmd->add_option("--level-rule", o->level_rule,
                  "Query: footprint or envelope (default: the library's)");
  cmd->add_option("--fallback", o->fallback,
                  "Query: nearest or unoccluded (default: the library's)");
  cmd->add_option("--fallback-planes", o->query.fallback_plane_count,
                  "Query: planes of the fallback")
      ->capture_default_str()
      ->check(CLI::Range(1, 8));
  cmd->add_option("--wide-rule", o->wide_rule, "Query: area or clamp (default: the library's)");
  cmd->add_option("--seed", o->seed, "Seed of the query sets and samples")->capture_default_str();
  cmd->add_option("--threads", o->threads,
                  "Threads for baking and the reference (timings always use one)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  add_target_error_option(cmd, o->target, "Also find the smallest bake whose far-field RMSE");
  cmd->add_option("--max-cone-angle", o->max_cone_angle,
                  "With --target-error: the widest shaft half-angle (degrees) the scene needs")
      ->check(CLI::Range(0.01, 60.0));
  cmd->add_option("--write-impostor", o->write_impostor,
                  "With --target-error: write the chosen impostor here");
  cmd->add_flag("--collect", o->collect,
                "Print the far-field Markdown table of docs/results.md from run directories");
  cmd->add_option("--table", o->collect_table,
                  "With --collect: far, candidates-rmse, candidates-size, candidates-ns, regimes, "
                  "sweep")
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", o->quiet, "No progress lines on standard error");
  cmd->callback([o, status] {
    try {
      *status = run_eval(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pcso eval: error: %s\n", e.what());
      *status = 1;
    }
  });
}

}  // namespace pcso::cli
