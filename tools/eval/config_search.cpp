#include "config_search.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "impostor/impostor.hpp"

namespace pcso::eval {
namespace {

// The widest footprint radius of the set's shafts at the point of the centre line nearest
// the box centre: what the top pyramid level has to cover.
double max_footprint(const GroundTruthSet& set, Vec3 center) {
  double widest = 0;
  for (const ShaftQuery& q : set.shafts) {
    imp_shaft s;
    if (make_shaft(q, &s) != IMP_OK) continue;
    const double t =
        std::clamp((center.x - s.origin[0]) * s.dir[0] + (center.y - s.origin[1]) * s.dir[1] +
                       (center.z - s.origin[2]) * s.dir[2],
                   static_cast<double>(s.t0), static_cast<double>(s.t1));
    const double w2 = s.c0 + t * (s.c1 + t * s.c2);
    widest = std::max(widest, std::sqrt(std::max(0.0, w2)));
  }
  return widest;
}

// The fewest levels whose top blur radius 2^(L-2) level-0 texels reaches `width` on every
// plane of the baked asset (level i >= 1 has radius 2^(i-1) texels).
uint32_t levels_for_width(const std::vector<uint8_t>& bytes, double width) {
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
  } catch (const impostor::Error&) {
    return 0;
  }
  const imp_asset_info info = asset.info();
  double smallest_texel = INFINITY;
  for (uint32_t p = 0; p < info.plane_count; ++p) {
    smallest_texel = std::min(smallest_texel, static_cast<double>(asset.level(p, 0).texel_size));
  }
  uint32_t levels = 1;
  while (levels < info.level_count &&
         std::ldexp(smallest_texel, static_cast<int>(levels) - 2) < width) {
    ++levels;
  }
  return levels;
}

}  // namespace

std::string TargetError::text() const {
  if (mc_rays > 0) return "mc" + std::to_string(mc_rays);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", rmse);
  return buf;
}

std::optional<TargetError> parse_target_error(const std::string& text,
                                              const std::vector<uint32_t>& mc_rays) {
  TargetError t;
  if (text.size() > 2 && text.compare(0, 2, "mc") == 0) {
    const std::string digits = text.substr(2);
    if (digits.size() > 5 || digits.find_first_not_of("0123456789") != std::string::npos) {
      return std::nullopt;
    }
    t.mc_rays = static_cast<uint32_t>(std::stoul(digits));
    if (std::find(mc_rays.begin(), mc_rays.end(), t.mc_rays) == mc_rays.end()) return std::nullopt;
    return t;
  }
  char* end = nullptr;
  t.rmse = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !(t.rmse > 0 && t.rmse < 1)) {
    return std::nullopt;
  }
  return t;
}

EvalOptions search_eval_options(const EvalOptions& base, const SearchOptions& search) {
  EvalOptions o = base;
  o.queries.regimes = {Regime::far};
  if (search.shafts_per_kind > 0) o.queries.per_group = search.shafts_per_kind;
  if (search.max_cone_angle_deg > 0) {
    o.queries.max_half_angle_deg = search.max_cone_angle_deg;
    o.queries.min_half_angle_deg = std::min(0.5, search.max_cone_angle_deg / 10);
  }
  return o;
}

SearchResult search_for_target(const LoadedMesh& mesh, const GroundTruth& gt,
                               const EvalOptions& options, const SearchOptions& search,
                               const BakeSettings& base, const imp_query_config& query) {
  const EvalOptions o = search_eval_options(options, search);
  if (o.progress) o.progress("target error: far-field queries for the declared shafts ...");
  const GroundTruthSet set = build_ground_truth(mesh.mesh, gt, o);
  return search_smallest_config(mesh, set, o, search, base, query);
}

SearchResult search_smallest_config(const LoadedMesh& mesh, const GroundTruthSet& set,
                                    const EvalOptions& options, const SearchOptions& search,
                                    const BakeSettings& base, const imp_query_config& query) {
  SearchResult r;
  // Every bake's bytes (tens of MB at most): the default settings are a candidate too, and a
  // candidate that passes is read again for its levels and, when chosen, written; none is
  // baked twice.
  BakeCache cache;
  Config baseline;
  baseline.group = "default";
  baseline.bake = BakeSettings{};
  baseline.bake.depth = base.depth;
  baseline.bake.threads = base.threads;
  baseline.query = query;
  r.baseline = evaluate_config(mesh, baseline, set, options, &cache);

  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& p : mesh.mesh.positions) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  r.max_footprint = max_footprint(set, (lo + hi) * 0.5);

  struct Candidate {
    Config config;
    double predicted;  // planes x texels x bytes: proportional to the file size
  };
  std::vector<Candidate> candidates;
  for (uint32_t planes : search.planes) {
    for (uint32_t res : search.resolutions) {
      for (uint32_t enc : search.encodings) {
        Candidate c;
        c.config.group = "search";
        c.config.bake = base;
        c.config.bake.planes = planes;
        c.config.bake.resolution = res;
        c.config.bake.levels = 0;
        c.config.bake.encoding = enc;
        c.config.query = query;
        // BC4: half a byte per texel before elision (8 B per 4 x 4 block), an upper bound.
        const double texel_bytes =
            enc == PCSO_ENCODING_BC4 ? 0.5 : double(pcso_encoding_texel_bytes(enc));
        c.predicted = double(planes) * res * res * texel_bytes;
        candidates.push_back(c);
      }
    }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.predicted < b.predicted; });

  r.target_rmse =
      search.target_mc_rays > 0
          ? expected_monte_carlo_rmse(set, far_field_cluster_queries(set), search.target_mc_rays)
          : search.target_rmse;
  double best_predicted = INFINITY;
  auto consider = [&](const Config& c) {
    ConfigResult res = evaluate_config(mesh, c, set, options, &cache);
    r.tried.push_back(res);
    const int index = static_cast<int>(r.tried.size()) - 1;
    if (res.far.error.rmse <= r.target_rmse &&
        (r.chosen < 0 || res.bytes < r.tried[r.chosen].bytes)) {
      r.chosen = index;
    }
    return res.far.error.rmse <= r.target_rmse;
  };
  for (const Candidate& c : candidates) {
    // Past the first success only candidates that could still be smaller are worth a bake.
    if (c.predicted > 1.5 * best_predicted) break;
    Config passed = c.config;
    double predicted = c.predicted;
    if (!consider(c.config)) {
      if (!search.try_depth || c.config.bake.depth || c.config.bake.format_major < 2) continue;
      // The depth channel adds at most half the coverage's bytes.
      passed.group = "search, depth";
      passed.bake.depth = true;
      predicted *= 1.5;
      if (!consider(passed)) continue;
    }
    best_predicted = std::min(best_predicted, predicted);
    if (search.try_fewer_levels) {
      const BakeSettings& s = passed.bake;
      const uint32_t levels =
          levels_for_width(cache.get(mesh, s, options.threads, nullptr), r.max_footprint);
      if (levels > 0 && levels < default_level_count(s.resolution)) {
        Config fewer = passed;
        fewer.group += ", fewer levels";
        fewer.bake.levels = levels;
        consider(fewer);
      }
    }
  }
  if (r.chosen >= 0) {
    r.chosen_bytes = cache.get(mesh, r.tried[r.chosen].config.bake, options.threads, nullptr);
  }
  return r;
}

}  // namespace pcso::eval
