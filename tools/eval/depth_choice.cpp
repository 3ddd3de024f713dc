#include "depth_choice.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "evaluation.h"
#include "ground_truth.h"
#include "impostor/impostor.hpp"
#include "metrics.h"
#include "pcso_writer.h"

namespace pcso::eval {
namespace {

using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

// Gives every level of `imp` the coverage payload `file` (a serialisation of `imp` without
// depth) already holds, so that serialising `imp` again encodes the depth channel only.
void reuse_coverage_payloads(const std::vector<uint8_t>& file, BakedImpostor& imp) {
  const impostor::Asset asset = impostor::Asset::open_memory(file.data(), file.size());
  for (uint32_t n = 0; n < imp.nodes.size(); ++n) {
    BakedNode& node = imp.nodes[n];
    for (uint32_t p = 0; p < node.planes.size(); ++p) {
      BakedPlane& plane = node.planes[p];
      plane.payloads.resize(plane.levels.size());
      for (uint32_t k = 0; k < plane.levels.size(); ++k) {
        imp_level_info info;
        if (imp_node_get_level(asset.get(), n, p, node.level_begin + k, &info) != IMP_OK) {
          throw std::logic_error("depth choice: a level of the bake is missing from its file");
        }
        const uint8_t* at = static_cast<const uint8_t*>(info.payload);
        plane.payloads[k].assign(at, at + info.payload_size);
      }
    }
  }
}

}  // namespace

const char* depth_mode_name(DepthMode mode) {
  switch (mode) {
    case DepthMode::off: return "off";
    case DepthMode::on: return "on";
    case DepthMode::automatic: return "auto";
  }
  return "?";
}

std::optional<DepthMode> depth_mode_from_name(const std::string& name) {
  for (DepthMode m : {DepthMode::off, DepthMode::on, DepthMode::automatic}) {
    if (name == depth_mode_name(m)) return m;
  }
  return std::nullopt;
}

std::string DepthChoice::text() const {
  std::string out = std::string("depth ") + depth_mode_name(mode) + ": ";
  if (!measured) return out + (depth ? "written (format 2.2)" : "none");
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "%s (far-field RMSE without depth %.4f %s budget %.4f, the expected error of "
                "16-ray Monte Carlo, on %zu shafts; %.2f s)",
                depth ? "kept, format 2.2" : "dropped, format 2.1", rmse_without,
                depth ? ">" : "<=", budget, shafts, seconds);
  return out + buf;
}

DepthChoice measure_depth_need(const LoadedMesh& mesh, const std::vector<uint8_t>& without_depth,
                               const imp_query_config& query, const DepthCheckOptions& options) {
  DepthChoice c;
  c.measured = true;
  c.truth_rays = options.truth_rays;
  const GroundTruth gt(mesh.mesh, options.threads);
  EvalOptions eo;
  eo.queries.regimes = {Regime::far};
  eo.queries.per_group = options.shafts_per_kind;
  eo.queries.seed = options.seed;
  eo.reference_rays = options.truth_rays;
  eo.mc_rays = {};  // the budget comes from the truth itself, untimed
  eo.threads = options.threads;
  const GroundTruthSet set = build_ground_truth(mesh.mesh, gt, eo);
  const std::vector<size_t> far = far_field_cluster_queries(set);
  std::vector<ShaftQuery> shafts;
  shafts.reserve(far.size());
  for (size_t i : far) shafts.push_back(set.shafts[i]);
  const impostor::Asset asset =
      impostor::Asset::open_memory(without_depth.data(), without_depth.size());
  const std::vector<double> v = impostor_visibility(asset.get(), query, shafts);
  double squared = 0;
  for (size_t k = 0; k < far.size(); ++k) {
    const double truth = set.reference_value[far[k]];
    squared += (v[k] - truth) * (v[k] - truth);
  }
  c.shafts = far.size();
  c.rmse_without = far.empty() ? 0 : std::sqrt(squared / static_cast<double>(far.size()));
  c.budget = expected_monte_carlo_rmse(set, far, options.budget_rays);
  c.depth = c.rmse_without > c.budget;
  return c;
}

ChosenBake bake_choosing_depth(const LoadedMesh& mesh, const BakeSettings& settings, DepthMode mode,
                               const DepthCheckOptions& options) {
  ChosenBake out;
  BakeSettings s = settings;
  const bool measure = mode == DepthMode::automatic && s.format_major >= 2;
  s.depth = mode == DepthMode::on || measure;
  if (!measure) {
    out.bytes = bake_impostor(mesh, s);
    out.choice.mode = mode;
    out.choice.depth = s.depth && s.format_major >= 2;
    return out;
  }
  // Without depth first: the check needs that file, and it is the answer for most solids; the
  // depth channel is added to the same bake only where it is kept.
  s.depth = false;
  BakedImpostor baked = bake_nodes(mesh, s);
  std::vector<uint8_t> bytes = serialize_pcso(baked, s.format_major);
  DepthCheckOptions o = options;
  if (o.threads == 0) o.threads = settings.threads;
  const auto start = clock_type::now();
  out.choice = measure_depth_need(mesh, bytes, imp_query_config_default(), o);
  out.choice.seconds = seconds_since(start);
  out.choice.mode = mode;
  if (out.choice.depth) {
    // BC4's coverage payloads (its encoder searches, about as long as the rest of the bake)
    // are taken from the file without depth; the other encodings are quicker to encode again
    // than to hold twice. That file is released before the depth channel is added.
    if (s.encoding == PCSO_ENCODING_BC4) reuse_coverage_payloads(bytes, baked);
    std::vector<uint8_t>().swap(bytes);
    s.depth = true;
    add_depth(mesh, s, baked);
    out.bytes = serialize_pcso(baked, s.format_major);
  } else {
    out.bytes = std::move(bytes);
  }
  return out;
}

namespace {

// The baker of bake_file and bake_mesh_file that chooses the depth channel by `mode`, its
// choice to `choice` (may be null).
ImpostorBaker choosing_baker(DepthMode mode, DepthChoice* choice) {
  return [mode, choice](const LoadedMesh& mesh, const BakeSettings& s) {
    ChosenBake b = bake_choosing_depth(mesh, s, mode);
    if (choice) *choice = b.choice;
    return std::move(b.bytes);
  };
}

}  // namespace

BakeReport bake_file_choosing_depth(const std::string& mesh_path, const std::string& out_path,
                                    const BakeSettings& settings, DepthMode mode,
                                    DepthChoice* choice) {
  return bake_file(mesh_path, out_path, settings, choosing_baker(mode, choice));
}

BakeReport bake_mesh_file_choosing_depth(const LoadedMesh& mesh, const std::string& input_name,
                                         const std::string& out_path, const BakeSettings& settings,
                                         DepthMode mode, DepthChoice* choice) {
  return bake_mesh_file(mesh, input_name, out_path, settings, choosing_baker(mode, choice));
}

}  // namespace pcso::eval
