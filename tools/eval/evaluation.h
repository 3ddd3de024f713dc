// The evaluation protocol of docs/results.md ("How we measure") for one mesh: query sets, their
// Embree reference and the Monte Carlo curve (computed once), then any number of impostors scored
// on the same queries, summarised per regime and kind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "bake.h"
#include "ground_truth.h"
#include "impostor/impostor.h"
#include "metrics.h"
#include "query_sets.h"

namespace pcso::eval {

struct EvalOptions {
  QuerySetOptions queries;
  uint32_t reference_rays = 4096;
  std::vector<uint32_t> mc_rays = {1, 4, 16, 64, 256, 1024};
  int threads = 2;  // for the (untimed) reference and for baking; timings use one thread
  TimingOptions impostor_timing{0.02, 5, 100000, 0.5e-3};
  TimingOptions mc_timing{0.04, 3, 100000, 0.5e-3};
  std::function<void(const std::string&)> progress;  // optional, one line per step
};

// The queries with everything that does not depend on the impostor.
struct GroundTruthSet {
  struct Group {
    Regime regime;
    Kind kind;
    size_t begin = 0, end = 0;  // range in `queries`
    std::vector<McRun> mc;      // one per EvalOptions::mc_rays
  };
  std::vector<Query> queries;
  std::vector<ShaftQuery> shafts;  // queries[i].shaft, packed
  std::vector<Estimate> reference;
  std::vector<double> reference_value;
  std::vector<Group> groups;
  std::vector<uint32_t> mc_rays;
  double seconds_queries = 0, seconds_reference = 0, seconds_mc = 0;
};

// Generates the queries, computes the reference on options.threads threads and times Monte
// Carlo on the calling thread. Deterministic values (times aside) for a seed.
GroundTruthSet build_ground_truth(const Mesh& mesh, const GroundTruth& gt,
                                  const EvalOptions& options);

// One impostor's answers on a ground-truth set, timed per group.
struct ImpostorResult {
  std::vector<double> visibility;
  std::vector<uint32_t> flags;
  std::vector<double> sigma;                 // predicted error of each answer (untimed)
  std::vector<imp_sigma_terms> sigma_terms;  // what each sigma was computed from
  std::vector<double> group_ns;              // per GroundTruthSet::groups entry
  std::vector<double> group_query_only_ns;   // the same without building the shafts
};
ImpostorResult evaluate_impostor(const imp_asset* asset, const imp_query_config& config,
                                 const GroundTruthSet& set, const EvalOptions& options);

// One line of the report: a set of queries (a regime and kind, or a pooled selection).
struct Row {
  std::string regime, kind;
  size_t count = 0;
  ErrorStats error;
  double ns = 0;             // impostor, per query, shaft construction included (pooled
                             // rows: count-weighted over their groups)
  double query_only_ns = 0;  // imp_asset_query_batch alone
  std::vector<McPoint> mc;   // Monte Carlo on the same queries
  Speedup speedup;
  double culled = 0;              // share with IMP_FLAG_CULLED (visibility exactly 1)
  double culled_but_blocked = 0;  // share culled whose reference is below 1 (a cull bug)
  double unreliable = 0;          // share with a flag of IMP_FLAG_UNRELIABLE_MASK
  double no_candidate = 0;        // share with IMP_FLAG_NO_CANDIDATE
  double reference_se_rms = 0;    // RMS of the reference's own standard errors
  double mean_reference = 0;      // mean reference visibility
  double partial = 0;             // share with reference strictly inside (0.02, 0.98)
  Calibration calibration;        // of the predicted errors (sigma) against the errors
};

// Rows: every regime x kind, then the pooled rows "far p2c+c2c" (the headline), and per kind
// "all", "reliable" (no flag of IMP_FLAG_UNRELIABLE_MASK) and "unreliable".
std::vector<Row> summarize(const GroundTruthSet& set, const ImpostorResult& result);

// A row over an arbitrary selection of query indices.
Row make_row(const GroundTruthSet& set, const ImpostorResult& result,
             const std::vector<size_t>& members, const std::string& regime,
             const std::string& kind);

// The rows of the calibration report: per regime its p2c and c2c queries together, then every
// p2p query, then every query.
std::vector<Row> calibration_rows(const GroundTruthSet& set, const ImpostorResult& result);

// The headline selection: far-field p2c and c2c queries.
std::vector<size_t> far_field_cluster_queries(const GroundTruthSet& set);

// The expected RMSE of `rays`-ray Monte Carlo (independent rays, each unblocked with
// probability V) on the `members` of `set`: sqrt(mean(V (1 - V)) / rays) with V the reference.
// What the measured Monte Carlo gives within a few per cent, the same on every run. 0 for none.
double expected_monte_carlo_rmse(const GroundTruthSet& set, const std::vector<size_t>& members,
                                 uint32_t rays);

// One configuration of the sweep: bake settings and query settings.
struct Config {
  std::string group;  // what the configuration varies ("planes x resolution", ...)
  BakeSettings bake;
  imp_query_config query = imp_query_config_default();
  std::string label() const;  // "16x256 unorm8", plus any non-default setting
};

struct ConfigResult {
  Config config;
  uint64_t bytes = 0;
  double bake_seconds = 0;
  float threshold = 0;  // the similarity threshold the queries used (IMP_SIMILARITY_AUTO resolved)
  Row far;              // far p2c+c2c
  Row all;              // every query of every kind
  std::vector<Row> rows;
};

// Baked images by settings, so that configurations differing only in query settings share a
// bake.
class BakeCache {
 public:
  // The bake of `settings` (threads overridden), and the seconds the bake took.
  const std::vector<uint8_t>& get(const LoadedMesh& mesh, const BakeSettings& settings, int threads,
                                  double* seconds);

 private:
  struct Entry {
    std::vector<uint8_t> bytes;
    double seconds = 0;
  };
  std::map<std::string, Entry> entries_;
};

// Bakes `config` (in memory, options.threads threads; through `cache` when given), opens it
// and scores it.
ConfigResult evaluate_config(const LoadedMesh& mesh, const Config& config,
                             const GroundTruthSet& set, const EvalOptions& options,
                             BakeCache* cache = nullptr);

// The configurations of `pcso eval --sweep`. "full": planes 8/16/32 x resolution 64..512
// (unorm8), each encoding at 16 x 256, and the settings to be settled by measurement (plane count
// beyond 32, similarity threshold, level rule, sigma scale, fallback). "defaults": the candidates
// for the default bake only (a fraction of the time). Both contain the "candidate defaults" group,
// labelled alike, so runs on different meshes can be compared. Throws std::invalid_argument for an
// unknown set.
std::vector<Config> sweep_configs(const BakeSettings& base, const imp_query_config& base_query,
                                  const std::string& set = "full");

}  // namespace pcso::eval
