// "Model no more than a scene needs" (docs/guide.md, `pcso bake --target-error`): the smallest
// impostor whose measured far-field RMSE (p2c and c2c) stays under a target for the shaft sizes a
// scene declares.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "evaluation.h"

namespace pcso::eval {

struct SearchOptions {
  double target_rmse = 0.05;
  // Far-field p2c shafts and as many c2c (0: the evaluation's own count). The error is
  // heavy-tailed: on 200 of each the default bake's RMSE moved by up to 50 % between two seeds
  // (docs/results.md, "Modelling no more than a scene needs"), and the search chose on noise.
  uint32_t shafts_per_kind = 1000;
  // > 0: the target is instead the far-field RMSE N-ray Monte Carlo has on the same shafts
  // (expected_monte_carlo_rmse: from their truth, the same on every run, so the same mesh gets
  // the same bake): "as good as N rays", whatever the shape.
  uint32_t target_mc_rays = 0;
  // Also measure each candidate that misses the target with the depth channel (format 2.2),
  // as the next larger candidate: depth chosen against the target (a bake's automatic depth).
  bool try_depth = false;
  double max_cone_angle_deg = 0;  // 0: the far regime's default range (0.5-10 degrees)
  std::vector<uint32_t> planes = {16, 36, 64, 100, 144, 196, 256};
  std::vector<uint32_t> resolutions = {32, 64, 128};
  std::vector<uint32_t> encodings = {PCSO_ENCODING_UNORM8};
  bool try_fewer_levels = true;  // also the fewest levels the declared shafts need
};

struct SearchResult {
  std::vector<ConfigResult> tried;  // every candidate, in the order measured
  int chosen = -1;                  // index in `tried`, -1 when none reaches the target
  ConfigResult baseline;            // the default bake on the same queries
  std::vector<uint8_t> chosen_bytes;
  double max_footprint = 0;  // widest footprint radius of the declared shafts at the box
  double target_rmse = 0;    // the target searched for (SearchOptions: given or Monte Carlo's)
};

// `--target-error` of pcso bake and pcso eval: a far-field RMSE ("0.05", in (0, 1)) or N-ray
// Monte Carlo's on the same shafts ("mc16", "mc64": N one of `mc_rays`, the counts pcso eval
// reports beside it). nullopt for anything else.
struct TargetError {
  double rmse = 0;
  uint32_t mc_rays = 0;      // > 0: Monte Carlo's, rmse unused
  std::string text() const;  // "0.05", "mc64"
};
std::optional<TargetError> parse_target_error(const std::string& text,
                                              const std::vector<uint32_t>& mc_rays);

// The far-field query set for the declared shafts: `options.queries` restricted to the far
// regime, shafts_per_kind of each kind (when > 0) and, when max_cone_angle_deg > 0,
// half-angles in [min(0.5, A / 10), A].
EvalOptions search_eval_options(const EvalOptions& base, const SearchOptions& search);

// Bakes and scores every candidate on `set` (built with search_eval_options) and keeps the
// smallest file under the target; `baseline` is the default bake (BakeSettings{}, with depth
// where `base` has it) under `query`. Candidates are tried in order of increasing texel count,
// each with `query` (whose default similarity threshold, IMP_SIMILARITY_AUTO, follows each
// candidate's plane count).
SearchResult search_smallest_config(const LoadedMesh& mesh, const GroundTruthSet& set,
                                    const EvalOptions& options, const SearchOptions& search,
                                    const BakeSettings& base, const imp_query_config& query);

// The whole of `--target-error` (pcso bake and pcso eval): the far-field queries for the
// declared shafts (search_eval_options of `options`), their reference through `gt`, and
// search_smallest_config over them with `base` and `query`.
SearchResult search_for_target(const LoadedMesh& mesh, const GroundTruth& gt,
                               const EvalOptions& options, const SearchOptions& search,
                               const BakeSettings& base, const imp_query_config& query);

}  // namespace pcso::eval
