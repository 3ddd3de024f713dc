// tools/eval on hand-made data: the error statistics and the equal-error speed-up against
// values worked out by hand, the report and chart writers on a fixed summary, and the
// target-error search on a small generated mesh.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bake.h"
#include "chart.h"
#include "config_search.h"
#include "evaluation.h"
#include "generated_meshes.h"
#include "impostor/impostor.hpp"
#include "metrics.h"
#include "report.h"

namespace {

namespace fs = std::filesystem;
using namespace pcso::eval;
using pcso::BakeSettings;

std::string read_text(const fs::path& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Everything print_tables writes, through a temporary FILE.
std::string printed_tables(const std::vector<Row>& rows) {
  std::FILE* f = std::tmpfile();
  EXPECT_NE(f, nullptr);
  if (f == nullptr) return "";
  print_tables(f, rows);
  std::string text(static_cast<size_t>(std::ftell(f)), '\0');
  std::rewind(f);
  const size_t n = std::fread(text.data(), 1, text.size(), f);
  std::fclose(f);
  text.resize(n);
  return text;
}

// The line of `text` that starts with `prefix` ("" when none does).
std::string line_starting(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(prefix, 0) == 0) return line;
  }
  return "";
}

// ---- metrics ----------------------------------------------------------------------------

TEST(EvalMetrics, ErrorStatsOfAnEvenRamp) {
  // e_k = k / 100 for k = 0..100: mean 0.5, mean square sum(k^2) / (101 * 10^4) = 0.335,
  // 99th percentile at order statistic 0.99 * 100 = 99, and 90 values above 0.1.
  std::vector<double> errors;
  for (int k = 0; k <= 100; ++k) errors.push_back(k / 100.0);
  const ErrorStats s = error_stats(errors);
  EXPECT_EQ(s.count, 101u);
  EXPECT_NEAR(s.rmse, std::sqrt(0.335), 1e-12);
  EXPECT_NEAR(s.bias, 0.5, 1e-12);
  EXPECT_NEAR(s.p99, 0.99, 1e-9);
  EXPECT_NEAR(s.over_0_1, 90.0 / 101.0, 1e-12);
}

TEST(EvalMetrics, ErrorStatsSignedAndInterpolatedPercentile) {
  // |e| sorted: 0, 0, 0, 1; the 99th percentile lies at 0.99 * 3 = 2.97, between the last
  // two order statistics: 0 + 0.97 * (1 - 0).
  const ErrorStats s = error_stats({0.0, -1.0, 0.0, 0.0});
  EXPECT_NEAR(s.rmse, 0.5, 1e-12);
  EXPECT_NEAR(s.bias, -0.25, 1e-12);
  EXPECT_NEAR(s.p99, 0.97, 1e-12);
  EXPECT_NEAR(s.over_0_1, 0.25, 1e-12);
}

TEST(EvalMetrics, ErrorStatsOfNothingAreZero) {
  const ErrorStats s = error_stats({});
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.rmse, 0.0);
  EXPECT_EQ(s.p99, 0.0);
  EXPECT_EQ(rms_of_squares({}), 0.0);
  EXPECT_NEAR(rms_of_squares({1, 9, 16, 38}), 4.0, 1e-12);  // sqrt(64 / 4)
}

// Monte Carlo's textbook law on a log-log chart: error halves when time quadruples.
std::vector<McPoint> textbook_curve() {
  return {{16, 0.1, 1600}, {1, 0.4, 100}, {4, 0.2, 400}};  // unsorted on purpose
}

TEST(EvalMetrics, EqualErrorAtAMeasuredPointIsThatPointsTime) {
  const Speedup s = equal_error_speedup(textbook_curve(), 0.2, 40);
  ASSERT_EQ(s.kind, Speedup::Kind::interpolated);
  EXPECT_NEAR(s.mc_ns, 400, 1e-9);
  EXPECT_NEAR(s.value, 10, 1e-12);
  EXPECT_EQ(s.text(), "10");
}

TEST(EvalMetrics, EqualErrorInterpolatesLogLogBetweenTheBracketingPoints) {
  // sqrt(0.02) is halfway between 0.2 and 0.1 in log: halfway between 400 and 1600 ns in log.
  const Speedup s = equal_error_speedup(textbook_curve(), std::sqrt(0.02), 100);
  ASSERT_EQ(s.kind, Speedup::Kind::interpolated);
  EXPECT_NEAR(s.mc_ns, 800, 1e-9);
  EXPECT_NEAR(s.value, 8, 1e-12);
}

TEST(EvalMetrics, EqualErrorBeyondTheLargestNIsALowerBoundWithAnExtrapolation) {
  // Better than N = 16: at least 1600 / 100; the last segment continued gives 6400 ns at 0.05.
  const Speedup s = equal_error_speedup(textbook_curve(), 0.05, 100);
  ASSERT_EQ(s.kind, Speedup::Kind::above_range);
  EXPECT_NEAR(s.value, 16, 1e-12);
  EXPECT_NEAR(s.mc_ns, 6400, 1e-6);
  EXPECT_NEAR(s.extrapolated, 64, 1e-9);
  EXPECT_EQ(s.text(), "> 16 (extrap. 64)");
}

TEST(EvalMetrics, EqualErrorWorseThanOneRayHasNoPoint) {
  const Speedup s = equal_error_speedup(textbook_curve(), 0.5, 100);
  EXPECT_EQ(s.kind, Speedup::Kind::below_range);
  EXPECT_EQ(s.text(), "n/a");
  EXPECT_EQ(equal_error_speedup({}, 0.1, 100).kind, Speedup::Kind::below_range);
  EXPECT_EQ(equal_error_speedup(textbook_curve(), 0.1, 0).kind, Speedup::Kind::below_range);
}

// ---- report and chart --------------------------------------------------------------------

Row hand_made_row(const std::string& regime, const std::string& kind, double rmse) {
  Row r;
  r.regime = regime;
  r.kind = kind;
  r.count = 40;
  r.error.count = 40;
  r.error.rmse = rmse;
  r.error.bias = 0.01;
  r.error.p99 = 0.3;
  r.error.over_0_1 = 0.25;
  r.ns = 100;
  r.query_only_ns = 80;
  r.mc = {{1, 0.4, 100}, {16, 0.1, 1600}, {64, 0.05, 6400}, {1024, 0.0125, 102400}};
  r.speedup = equal_error_speedup(r.mc, rmse, r.ns);
  r.culled = 0.5;
  r.unreliable = 0.125;
  r.reference_se_rms = 0.002;
  return r;
}

// A summary.json as `pcso eval` writes it, on the hand-made rows.
nlohmann::json hand_made_summary() {
  nlohmann::json s;
  s["mesh"] = {{"path", "tree.obj"}, {"name", "tree"}, {"triangles", 1234}};
  s["impostor"] = {{"label", "144x64 unorm8"}, {"bytes", 2048}};
  const Row p2c = hand_made_row("far", "p2c", 0.1), c2c = hand_made_row("far", "c2c", 0.05);
  s["rows"].push_back(row_json(p2c));
  s["rows"].push_back(row_json(c2c));
  s["headline"] = row_json(hand_made_row("far", "p2c+c2c", 0.08));
  return s;
}

// ---- calibration of the predicted errors ---------------------------------------------------

TEST(EvalCalibration, SharesWithinOneAndTwoSigmaCountTheBoundaryAsInside) {
  // |e| = 0.05, 0.1, 0.15, 0.3 against sigma 0.1: two within 1 sigma (0.1 on the boundary),
  // three within 2 sigma.
  const Calibration c = calibration_stats({0.05, -0.1, 0.15, -0.3}, {0.1, 0.1, 0.1, 0.1}, 10);
  EXPECT_EQ(c.count, 4u);
  EXPECT_DOUBLE_EQ(c.within_1, 0.5);
  EXPECT_DOUBLE_EQ(c.within_2, 0.75);
  EXPECT_DOUBLE_EQ(c.mean_sigma, 0.1);
  EXPECT_NEAR(c.rms_sigma, 0.1, 1e-15);
  EXPECT_NEAR(c.rmse, std::sqrt((0.0025 + 0.01 + 0.0225 + 0.09) / 4), 1e-15);
}

TEST(EvalCalibration, BinsSortByPredictedSigmaWithEqualCounts) {
  // Six queries in three bins of two, by increasing sigma whatever the input order.
  const std::vector<double> errors = {0.4, 0.01, -0.2, 0.02, 0.2, -0.01};
  const std::vector<double> sigmas = {0.5, 0.01, 0.1, 0.03, 0.3, 0.02};
  const Calibration c = calibration_stats(errors, sigmas, 3);
  ASSERT_EQ(c.bins.size(), 3u);
  EXPECT_EQ(c.bins[0].count, 2u);
  EXPECT_NEAR(c.bins[0].mean_sigma, 0.015, 1e-15);  // sigma 0.01 and 0.02
  EXPECT_NEAR(c.bins[0].rmse, 0.01, 1e-15);         // errors 0.01 and -0.01
  EXPECT_NEAR(c.bins[1].mean_sigma, 0.065, 1e-15);  // 0.03 and 0.1
  EXPECT_NEAR(c.bins[1].rmse, std::sqrt((0.0004 + 0.04) / 2), 1e-15);
  EXPECT_NEAR(c.bins[2].mean_sigma, 0.4, 1e-15);  // 0.3 and 0.5
  EXPECT_NEAR(c.bins[2].rmse, std::sqrt((0.04 + 0.16) / 2), 1e-15);
  // More bins than queries: one per query.
  EXPECT_EQ(calibration_stats(errors, sigmas, 100).bins.size(), 6u);
}

TEST(EvalCalibration, NothingOrMismatchedInputsGiveEmptyFigures) {
  const Calibration none = calibration_stats({}, {});
  EXPECT_EQ(none.count, 0u);
  EXPECT_TRUE(none.bins.empty());
  const Calibration mismatched = calibration_stats({0.1, 0.2}, {0.1});
  EXPECT_DOUBLE_EQ(mismatched.within_1, 0.0);
  EXPECT_TRUE(mismatched.bins.empty());
}

TEST(EvalCalibration, ReportTableJsonAndMarkdownCarryTheFigures) {
  Row r;
  r.regime = "far";
  r.kind = "p2c+c2c";
  r.calibration = calibration_stats({0.05, -0.1, 0.15, -0.3}, {0.1, 0.1, 0.1, 0.1}, 2);
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  print_calibration(f, {r});
  std::string text(static_cast<size_t>(std::ftell(f)), '\0');
  std::rewind(f);
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  const std::string far = line_starting(text, "far ");
  for (const char* figure : {"p2c+c2c", "50.0%", "75.0%", "0.1000"})
    EXPECT_NE(far.find(figure), std::string::npos) << figure << " in: " << far;
  nlohmann::json summary;
  summary["calibration"].push_back(row_json(r));
  const nlohmann::json& c = summary["calibration"][0].at("calibration");
  EXPECT_DOUBLE_EQ(c.at("within_2_sigma").get<double>(), 0.75);
  EXPECT_EQ(c.at("bins").size(), 2u);
  const std::string md = markdown_calibration_table(summary);
  EXPECT_NE(md.find("| far | p2c+c2c | 4 | 50.0% | 75.0% |"), std::string::npos) << md;
  EXPECT_EQ(markdown_calibration_table(nlohmann::json::object()), "");
}

TEST(EvalCalibration, ReliabilityChartWritesOneBlockPerSeries) {
  const fs::path dir = fs::temp_directory_path() / "pcso-test-eval-reliability";
  fs::remove_all(dir);
  std::vector<ReliabilitySeries> series = {{"far p2c+c2c", {{0.05, 0.04}, {0.1, 0.12}}},
                                           {"all p2p", {{0.3, 0.35}, {0.2, 0.0}}}};
  std::string error;
  const bool drawn = write_reliability_chart(series, "hand-made", dir.string(), "r", &error);
  const std::string dat = read_text(dir / "r.dat");
  EXPECT_NE(dat.find("# far p2c+c2c\n0.05 0.04\n0.1 0.12\n"), std::string::npos) << dat;
  EXPECT_NE(dat.find("# all p2p\n0.3 0.35\n\n"), std::string::npos) << dat;  // 0: off a log axis
  const std::string gp = read_text(dir / "r.gp");
  EXPECT_NE(gp.find("dat index 1 using 1:2"), std::string::npos) << gp;
  EXPECT_NE(gp.find("plot x with lines"), std::string::npos) << gp;
  if (drawn) {
    EXPECT_TRUE(fs::exists(dir / "r.png"));
  }
  fs::remove_all(dir);
}

TEST(EvalReport, TablesShowEachRowsFigures) {
  const std::string text =
      printed_tables({hand_made_row("far", "p2c", 0.1), hand_made_row("near", "c2c", 0.2)});
  const std::string far = line_starting(text, "far ");
  ASSERT_FALSE(far.empty()) << text;
  for (const char* figure : {"p2c", "40", "0.1000", "+0.0100", "0.3000", "25.0%", "100.0", "50.0%",
                             "12.5%", "16", "0.0020"}) {
    EXPECT_NE(far.find(figure), std::string::npos) << figure << " in: " << far;
  }
  EXPECT_NE(line_starting(text, "near ").find("0.2000"), std::string::npos) << text;
  // The Monte Carlo table: one column per ray count, RMSE then time, for every row.
  ASSERT_NE(text.find("Monte Carlo on the same queries"), std::string::npos) << text;
  const std::string mc = text.substr(text.find("Monte Carlo on the same queries"));
  EXPECT_NE(mc.find("N=1024"), std::string::npos) << mc;
  const std::string far_mc = line_starting(mc, "far ");
  EXPECT_NE(
      far_mc.find(" 0.4000  0.1000  0.0500  0.0125  |       100      1600      6400    102400"),
      std::string::npos)
      << far_mc;
  EXPECT_EQ(printed_tables({}).find("Monte Carlo"), std::string::npos);
}

TEST(EvalReport, RowJsonKeepsTheFiguresAndTheSpeedup) {
  const nlohmann::json j = row_json(hand_made_row("far", "p2c", 0.1));
  EXPECT_EQ(j.at("regime"), "far");
  EXPECT_EQ(j.at("count"), 40);
  EXPECT_DOUBLE_EQ(j.at("rmse").get<double>(), 0.1);
  EXPECT_EQ(j.at("mc").size(), 4u);
  EXPECT_EQ(j.at("mc")[2].at("rays"), 64);
  EXPECT_EQ(j.at("speedup").at("kind"), "interpolated");
  EXPECT_NEAR(j.at("speedup").at("value").get<double>(), 16.0, 1e-9);  // 1600 ns / 100 ns
}

TEST(EvalReport, FlagNamesListEverySetBit) {
  EXPECT_EQ(flag_names(0), "");
  EXPECT_EQ(flag_names(IMP_FLAG_CULLED | IMP_FLAG_SHORT_SHAFT), "culled|short_shaft");
  EXPECT_EQ(
      flag_names(IMP_FLAG_NO_CANDIDATE | IMP_FLAG_WIDER_THAN_PYRAMID | IMP_FLAG_ENDPOINT_INSIDE),
      "no_candidate|wider_than_pyramid|endpoint_inside");
}

TEST(EvalReport, QueryConfigJsonNamesEverySetting) {
  imp_query_config q = imp_query_config_default();
  nlohmann::json j = query_config_json(q);
  for (const char* key : {"similarity_threshold", "level_selection", "fallback",
                          "fallback_plane_count", "wide_rule", "weighting"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j.at("weighting"), "above-threshold");
  EXPECT_EQ(j.at("level_selection"), "footprint");
  q.weighting = IMP_WEIGHT_SIMILARITY;
  q.level_selection = IMP_LEVEL_BY_ENVELOPE;
  q.fallback = IMP_FALLBACK_UNOCCLUDED;
  q.wide_rule = IMP_WIDE_CLAMP_TOP;
  j = query_config_json(q);
  EXPECT_EQ(j.at("weighting"), "similarity");
  EXPECT_EQ(j.at("level_selection"), "envelope");
  EXPECT_EQ(j.at("fallback"), "unoccluded");
  EXPECT_EQ(j.at("wide_rule"), "clamp");
}

TEST(EvalReport, MarkdownRegimeTableHasOneRowPerRegimeAndKind) {
  const std::string md = markdown_regime_table(hand_made_summary());
  const std::string p2c = line_starting(md, "| far | p2c |");
  ASSERT_FALSE(p2c.empty()) << md;
  EXPECT_EQ(p2c.rfind("| far | p2c | 40 | 0.1000 | +0.0100 | 0.300 | 25.0% | 100 | 0.4000 | "
                      "0.1000 | 0.0500 | 0.0125 | 16 | 50.0% | 12.5% | 0.0020 |",
                      0),
            0u)
      << p2c;
  EXPECT_FALSE(line_starting(md, "| far | c2c |").empty()) << md;
}

TEST(EvalReport, MarkdownFarFieldTableComparesWithMonteCarlo) {
  const std::string md = markdown_far_field_table({hand_made_summary()});
  const std::string row = line_starting(md, "| tree |");
  ASSERT_FALSE(row.empty()) << md;
  // KiB 2; p2c, c2c, pooled RMSE; bias; MC-16, MC-64; ratios 0.08 / 0.1 and 0.08 / 0.05.
  EXPECT_NE(row.find("| tree | 1234 | 144x64 unorm8 | 2 | 0.1000 | 0.0500 | 0.0800 | +0.0100 | "
                     "0.1000 | 0.0500 | 0.80 | 1.60 | 100 | 1600 |"),
            std::string::npos)
      << row;
  EXPECT_EQ(markdown_sweep_table(hand_made_summary()), "");  // no sweep in this summary
}

TEST(EvalChart, WritesTheDataAndScriptOfEveryGroup) {
  const fs::path dir = fs::temp_directory_path() / "pcso-test-eval-chart";
  fs::remove_all(dir);
  Chart chart;
  chart.title = "hand-made";
  chart.monte_carlo = {{100, 0.4, "N=1"}, {400, 0.2, "N=4"}, {0, 0.1, "unusable"}};
  chart.impostor.push_back({"first group", {{50, 0.15, "16x256"}}, true});
  chart.impostor.push_back({"second group", {{80, 0.08, "144x64"}, {90, 0, "no error"}}, false});
  chart.highlight = {{80, 0.08, "default"}};
  chart.highlight_title = "the default";
  std::string error;
  const bool drawn = write_chart(chart, dir.string(), "c", &error);

  const std::string mc = read_text(dir / "c-mc.dat");
  EXPECT_NE(mc.find("100 0.4 \"N=1\"\n"), std::string::npos) << mc;
  EXPECT_NE(mc.find("400 0.2 \"N=4\"\n"), std::string::npos) << mc;
  EXPECT_EQ(mc.find("unusable"), std::string::npos) << mc;  // no time: not on a log axis
  const std::string imp = read_text(dir / "c-impostor.dat");
  EXPECT_NE(imp.find("# first group\n50 0.15 \"16x256\"\n"), std::string::npos) << imp;
  EXPECT_NE(imp.find("# second group\n80 0.08 \"144x64\"\n"), std::string::npos) << imp;
  EXPECT_EQ(imp.find("no error"), std::string::npos) << imp;
  EXPECT_NE(imp.find("# the default\n80 0.08 \"default\"\n"), std::string::npos) << imp;
  const std::string gp = read_text(dir / "c.gp");
  EXPECT_NE(gp.find("set title \"hand-made\""), std::string::npos);
  EXPECT_NE(gp.find("imp index 2 using 1:2 with points"), std::string::npos) << gp;
  EXPECT_NE(gp.find("title \"the default\""), std::string::npos) << gp;
  // Labels are drawn for the first group only (the second turned them off).
  EXPECT_NE(gp.find("imp index 0 using 1:2:3 with labels"), std::string::npos) << gp;
  EXPECT_EQ(gp.find("imp index 1 using 1:2:3 with labels"), std::string::npos) << gp;
  if (drawn) {
    EXPECT_TRUE(fs::exists(dir / "c.png"));
    EXPECT_TRUE(fs::exists(dir / "c.svg"));
  } else {
    EXPECT_NE(error.find("gnuplot"), std::string::npos) << error;
  }
  fs::remove_all(dir);
}

// ---- the target-error search -------------------------------------------------------------

// A closed UV sphere of radius 1 with 2 * segments * (rings - 1) triangles.
pcso::LoadedMesh small_sphere(uint32_t rings, uint32_t segments) {
  pcso::LoadedMesh m;
  m.source_name = "sphere";
  m.mesh = pcso::test::uv_sphere(1.0, {0, 0, 0}, rings, segments);
  m.stats.triangles_read = m.mesh.triangles.size();
  return m;
}

// A small budget: few queries, few reference rays, short timings.
EvalOptions small_budget() {
  EvalOptions o;
  o.queries.per_group = 8;
  o.reference_rays = 256;
  o.mc_rays = {1, 4, 16};
  o.threads = 2;
  o.impostor_timing = {1e-4, 1, 2, 1e-4};
  o.mc_timing = {1e-4, 1, 2, 1e-4};
  return o;
}

class EvalSearch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mesh_ = new pcso::LoadedMesh(small_sphere(10, 16));  // 288 triangles
    gt_ = new GroundTruth(mesh_->mesh, 2);
    search_.planes = {16, 36};
    search_.resolutions = {32};
    search_.shafts_per_kind = 0;  // small_budget's
    options_ = new EvalOptions(search_eval_options(small_budget(), search_));
    set_ = new GroundTruthSet(build_ground_truth(mesh_->mesh, *gt_, *options_));
  }
  static void TearDownTestSuite() {
    delete set_;
    delete options_;
    delete gt_;
    delete mesh_;
  }
  static SearchResult search(double target, bool fewer_levels, uint32_t mc_rays = 0,
                             bool try_depth = false) {
    SearchOptions s = search_;
    s.target_rmse = target;
    s.target_mc_rays = mc_rays;
    s.try_depth = try_depth;
    s.try_fewer_levels = fewer_levels;
    BakeSettings base;
    base.threads = 2;
    return search_smallest_config(*mesh_, *set_, *options_, s, base, imp_query_config_default());
  }
  static pcso::LoadedMesh* mesh_;
  static GroundTruth* gt_;
  static SearchOptions search_;
  static EvalOptions* options_;
  static GroundTruthSet* set_;
};
pcso::LoadedMesh* EvalSearch::mesh_ = nullptr;
GroundTruth* EvalSearch::gt_ = nullptr;
SearchOptions EvalSearch::search_;
EvalOptions* EvalSearch::options_ = nullptr;
GroundTruthSet* EvalSearch::set_ = nullptr;

TEST_F(EvalSearch, QueriesAreTheFarRegimeOnly) {
  ASSERT_FALSE(set_->queries.empty());
  for (const Query& q : set_->queries) EXPECT_EQ(q.regime, Regime::far);
}

TEST_F(EvalSearch, AnEasyTargetChoosesTheSmallestCandidateThatReachesIt) {
  const SearchResult r = search(1.0, true);  // every impostor is within RMSE 1
  ASSERT_GE(r.chosen, 0);
  ASSERT_FALSE(r.tried.empty());
  EXPECT_EQ(r.tried.front().config.bake.planes, 16u);  // tried smallest first
  const ConfigResult& chosen = r.tried[static_cast<size_t>(r.chosen)];
  for (const ConfigResult& t : r.tried) {
    EXPECT_LE(t.far.error.rmse, 1.0);
    EXPECT_LE(chosen.bytes, t.bytes) << t.config.label();
  }
  // The bytes handed back are the chosen configuration's bake, and they open.
  ASSERT_FALSE(r.chosen_bytes.empty());
  EXPECT_EQ(r.chosen_bytes.size(), chosen.bytes);
  const impostor::Asset asset =
      impostor::Asset::open_memory(r.chosen_bytes.data(), r.chosen_bytes.size());
  EXPECT_EQ(asset.info().plane_count, chosen.config.bake.planes);
  EXPECT_EQ(asset.info().setting_resolution, chosen.config.bake.resolution);
  // The baseline is the default bake, measured on the same queries.
  EXPECT_EQ(r.baseline.config.bake.planes, BakeSettings{}.planes);
  EXPECT_EQ(r.baseline.far.count, r.tried.front().far.count);
  EXPECT_GT(r.max_footprint, 0.0);
}

TEST_F(EvalSearch, AnImpossibleTargetChoosesNothingAfterTryingEveryCandidate) {
  const SearchResult r = search(1e-9, false);
  EXPECT_EQ(r.chosen, -1);
  EXPECT_TRUE(r.chosen_bytes.empty());
  ASSERT_EQ(r.tried.size(), 2u);  // 16 and 36 planes at 32 texels
  EXPECT_EQ(r.tried[0].config.bake.planes, 16u);
  EXPECT_EQ(r.tried[1].config.bake.planes, 36u);
  for (const ConfigResult& t : r.tried) EXPECT_GT(t.far.error.rmse, 1e-9);
}

TEST_F(EvalSearch, AMonteCarloTargetIsItsErrorOnTheSameShaftsTheSameOnEveryRun) {
  const SearchResult r = search(1e-9, false, 16);  // target_rmse is ignored
  double mc16 = -1;
  for (const McPoint& p : r.baseline.far.mc) {
    if (p.rays == 16) mc16 = p.rmse;
  }
  ASSERT_GT(mc16, 0.0);
  // The expected error of 16 rays from the shafts' truth, which the measured one estimates.
  EXPECT_EQ(r.target_rmse, expected_monte_carlo_rmse(*set_, far_field_cluster_queries(*set_), 16));
  EXPECT_NEAR(r.target_rmse, mc16, 0.25 * mc16);
  if (r.chosen >= 0) {
    EXPECT_LE(r.tried[static_cast<size_t>(r.chosen)].far.error.rmse, r.target_rmse);
  } else {
    for (const ConfigResult& t : r.tried) EXPECT_GT(t.far.error.rmse, r.target_rmse);
  }
  // The same target, hence the same choice, on a second run (measured Monte Carlo would differ).
  const SearchResult again = search(1e-9, false, 16);
  EXPECT_EQ(again.target_rmse, r.target_rmse);
  EXPECT_EQ(again.chosen, r.chosen);
}

TEST_F(EvalSearch, ACandidateThatMissesIsMeasuredWithDepthToo) {
  const SearchResult r = search(1e-9, false, 0, true);
  EXPECT_EQ(r.chosen, -1);
  ASSERT_EQ(r.tried.size(), 4u);  // each plane count without depth, then with it
  for (size_t i = 0; i < 4; i += 2) {
    const ConfigResult &without = r.tried[i], &with = r.tried[i + 1];
    EXPECT_FALSE(without.config.bake.depth);
    EXPECT_TRUE(with.config.bake.depth);
    EXPECT_EQ(with.config.bake.planes, without.config.bake.planes);
    EXPECT_GT(with.bytes, without.bytes) << "the depth channel adds bytes";
    EXPECT_NE(with.config.label().find("depth"), std::string::npos) << with.config.label();
  }
}

TEST(EvalBakeCache, SettingsThatChangeTheBytesAreBakedApart) {
  const pcso::LoadedMesh mesh = small_sphere(6, 8);
  BakeCache cache;
  BakeSettings s;
  s.planes = 16;
  s.resolution = 16;
  const std::vector<uint8_t> plain = cache.get(mesh, s, 2, nullptr);
  BakeSettings depth = s;
  depth.depth = true;
  BakeSettings v1 = s;
  v1.format_major = 1;
  v1.encoding = PCSO_ENCODING_UNORM8;
  BakeSettings unorm8 = s;
  unorm8.encoding = PCSO_ENCODING_UNORM8;
  EXPECT_GT(cache.get(mesh, depth, 2, nullptr).size(), plain.size()) << "the depth channel";
  EXPECT_NE(cache.get(mesh, v1, 2, nullptr), cache.get(mesh, unorm8, 2, nullptr))
      << "format 1.0 against 2.1, both unorm8";
  EXPECT_EQ(cache.get(mesh, s, 1, nullptr), plain) << "threads do not change the bytes";
}

TEST(EvalSearchOptions, SearchEveryKindWithManyShaftsUnlessTold) {
  EvalOptions base;
  base.queries.per_group = 7;
  SearchOptions search;
  EXPECT_EQ(search_eval_options(base, search).queries.per_group, search.shafts_per_kind);
  EXPECT_GE(search.shafts_per_kind, 1000u);
  search.shafts_per_kind = 0;
  const EvalOptions own = search_eval_options(base, search);
  EXPECT_EQ(own.queries.per_group, 7u);
  ASSERT_EQ(own.queries.regimes.size(), 1u);
  EXPECT_EQ(own.queries.regimes[0], Regime::far);
}

TEST(Regimes, NamesRoundTrip) {
  for (Regime r : QuerySetOptions{}.regimes) {
    const std::optional<Regime> back = regime_from_name(regime_name(r));
    ASSERT_TRUE(back) << regime_name(r);
    EXPECT_EQ(*back, r);
  }
  EXPECT_FALSE(regime_from_name("Far"));
  EXPECT_FALSE(regime_from_name(""));
}

TEST(TargetError, IsAnRmseOrAMeasuredMonteCarloCount) {
  const std::vector<uint32_t> rays = {1, 4, 16, 64};
  const std::optional<TargetError> e = parse_target_error("0.05", rays);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->rmse, 0.05);
  EXPECT_EQ(e->mc_rays, 0u);
  const std::optional<TargetError> mc = parse_target_error("mc64", rays);
  ASSERT_TRUE(mc);
  EXPECT_EQ(mc->mc_rays, 64u);
  EXPECT_EQ(mc->text(), "mc64");
  for (const char* bad : {"", "0", "1", "1.5", "-0.1", "0.05x", "mc", "mc32", "mc64x", "mc-4",
                          "MC64", "nan", "mc123456"}) {
    EXPECT_FALSE(parse_target_error(bad, rays)) << bad;
  }
}

TEST_F(EvalSearch, PredictedErrorsComeWithTheTermsTheyWereComputedFrom) {
  // What queries.csv carries beside each answer for scripts/fit_sigma.py: the library's sigma
  // and its terms, one per query, of the query's kind.
  BakeSettings settings;
  settings.planes = 16;
  settings.resolution = 32;
  settings.threads = 2;
  const std::vector<uint8_t> bytes = pcso::bake_impostor(*mesh_, settings);
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  const imp_query_config config = imp_query_config_default();
  std::vector<imp_sigma_terms> terms;
  const std::vector<double> sigma = predicted_errors(asset.get(), config, set_->shafts, &terms);
  ASSERT_EQ(sigma.size(), set_->shafts.size());
  ASSERT_EQ(terms.size(), set_->shafts.size());
  for (size_t i = 0; i < terms.size(); ++i) {
    EXPECT_EQ(terms[i].kind, static_cast<uint32_t>(set_->shafts[i].kind)) << "query " << i;
    EXPECT_GE(terms[i].spread, 0.0f) << "query " << i;
    EXPECT_GE(terms[i].end_distance, 0.0f) << "query " << i;
    imp_shaft s;
    ASSERT_EQ(make_shaft(set_->shafts[i], &s), IMP_OK);
    float v = 0, one = 0;
    ASSERT_EQ(imp_asset_query_sigma(asset.get(), &config, &s, &v, nullptr, &one), IMP_OK);
    EXPECT_EQ(static_cast<float>(sigma[i]), one) << "query " << i;
  }
}

}  // namespace
