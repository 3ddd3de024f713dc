// Whether a bake keeps the depth channel (format 2.2), decided by measurement: the default
// bake of `pcso bake`, `pcso batch` and the Python module's bake() models no more than the asset
// needs. The baker bakes with depth; the file without it is scored on a fixed seeded set of
// far-field p2c and c2c shafts against ray-traced truth, and the depth is kept only where that
// RMSE exceeds the accuracy budget, the expected RMSE of 16-ray Monte Carlo on the same shafts,
// sqrt(mean(V (1 - V)) / 16) from the truth V (16 Bernoulli rays to uniform points of the far
// ball or balls). Solid meshes keep the fast 2.1 file, thin, flat and scattered ones get 2.2
// (docs/results.md, "Depth where the asset needs it").
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bake.h"
#include "impostor/impostor.h"

namespace pcso::eval {

enum class DepthMode : uint8_t {
  off,        // never: format 2.1
  on,         // always: format 2.2 (`--depth`)
  automatic,  // measured per asset (the default); off in format 1.0, which has no depth
};
const char* depth_mode_name(DepthMode mode);  // "off", "on", "auto"
// "off", "on", "auto"; nullopt for anything else.
std::optional<DepthMode> depth_mode_from_name(const std::string& name);

struct DepthCheckOptions {
  // Far-field p2c and as many c2c shafts. The error is heavy-tailed (a few shafts near edge-on
  // carry much of it): with 150 of each the choice flipped with the seed on stanford-bunny and
  // spot, with 1000 it did not on five seeds (docs/results.md, "Depth where the asset needs it").
  uint32_t shafts_per_kind = 1000;
  uint32_t truth_rays = 256;  // the stratified reference's rays per shaft (256-1024: the same)
  uint32_t budget_rays = 16;  // the Monte Carlo whose expected error is the budget
  uint64_t seed = 0xde97;     // of the shafts and the reference
  int threads = 0;            // for the reference (0: the current arena's); no effect on it
};

// What a bake chose and why.
struct DepthChoice {
  DepthMode mode = DepthMode::automatic;
  bool depth = false;       // the file has the depth channel (format 2.2)
  bool measured = false;    // automatic in format 2: the figures below are set
  double rmse_without = 0;  // far-field p2c+c2c RMSE of the file without depth
  double budget = 0;        // sqrt(mean(V (1 - V)) / budget_rays) on the same shafts
  size_t shafts = 0;
  uint32_t truth_rays = 0;
  double seconds = 0;  // the measurement alone: the shafts, their truth and the queries
  // "depth auto: kept, format 2.2 (far-field RMSE without depth 0.1834 > budget 0.0686, ...)",
  // "depth on: written (format 2.2)", "depth off: none"
  std::string text() const;
};

// The choice as JSON (nlohmann::json or ordered_json): the mode, whether the file has depth and,
// where it was measured, the two figures, the shafts and the measurement's seconds.
template <class Json>
Json depth_choice_json(const DepthChoice& c) {
  Json j;
  j["mode"] = depth_mode_name(c.mode);
  j["written"] = c.depth;
  if (c.measured) {
    j["rmse_without_depth"] = c.rmse_without;
    j["budget"] = c.budget;
    j["shafts"] = c.shafts;
    j["truth_rays"] = c.truth_rays;
    j["seconds"] = c.seconds;
  }
  return j;
}

// The file without depth scored on the check's shafts: its RMSE and the budget.
DepthChoice measure_depth_need(const LoadedMesh& mesh, const std::vector<uint8_t>& without_depth,
                               const imp_query_config& query, const DepthCheckOptions& options);

struct ChosenBake {
  std::vector<uint8_t> bytes;
  DepthChoice choice;
};

// Bakes `mesh` (validated) with `settings` (its `depth` ignored: `mode` decides). off and on give
// bake_impostor's bytes with depth false and true; automatic in format 2 bakes without depth,
// measures that file and either writes it (byte for byte the `off` bake) or adds the depth
// channel to the same bake (add_depth, the coverage payloads reused) and writes that (byte for
// byte the `on` bake). Deterministic whatever settings.threads and options.threads are.
ChosenBake bake_choosing_depth(const LoadedMesh& mesh, const BakeSettings& settings, DepthMode mode,
                               const DepthCheckOptions& options = {});

// bake_file and bake_mesh_file (bake.h) with the depth chosen by `mode`; *choice (may be null)
// receives what was chosen. The same errors, and no output file on any of them.
BakeReport bake_file_choosing_depth(const std::string& mesh_path, const std::string& out_path,
                                    const BakeSettings& settings, DepthMode mode,
                                    DepthChoice* choice);
BakeReport bake_mesh_file_choosing_depth(const LoadedMesh& mesh, const std::string& input_name,
                                         const std::string& out_path, const BakeSettings& settings,
                                         DepthMode mode, DepthChoice* choice);

}  // namespace pcso::eval
