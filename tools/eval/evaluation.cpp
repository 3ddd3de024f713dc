#include "evaluation.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "impostor/impostor.hpp"
#include "in_arena.h"
#include "texel_encoding.h"

namespace pcso::eval {
namespace {

using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

void say(const EvalOptions& o, const std::string& line) {
  if (o.progress) o.progress(line);
}

}  // namespace

GroundTruthSet build_ground_truth(const Mesh& mesh, const GroundTruth& gt,
                                  const EvalOptions& options) {
  GroundTruthSet set;
  set.mc_rays = options.mc_rays;
  auto t = clock_type::now();
  set.queries = generate_queries(mesh, gt, options.queries);
  set.seconds_queries = seconds_since(t);
  const size_t n = set.queries.size();
  set.shafts.reserve(n);
  for (const Query& q : set.queries) set.shafts.push_back(q.shaft);
  for (size_t i = 0; i < n;) {
    GroundTruthSet::Group g;
    g.regime = set.queries[i].regime;
    g.kind = set.queries[i].shaft.kind;
    g.begin = i;
    while (i < n && set.queries[i].regime == g.regime && set.queries[i].shaft.kind == g.kind) ++i;
    g.end = i;
    set.groups.push_back(std::move(g));
  }
  say(options, std::to_string(n) + " queries in " + std::to_string(set.groups.size()) +
                   " groups; reference with " + std::to_string(options.reference_rays) +
                   " rays per query ...");

  t = clock_type::now();
  set.reference.resize(n);
  in_arena(options.threads, [&] {
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
      set.reference[i] = gt.reference(set.shafts[i], options.reference_rays,
                                      stream_seed(options.queries.seed, i, 0x5eed));
    });
  });
  set.seconds_reference = seconds_since(t);
  set.reference_value.resize(n);
  for (size_t i = 0; i < n; ++i) set.reference_value[i] = set.reference[i].value;

  say(options, "Monte Carlo curves (one thread) ...");
  t = clock_type::now();
  for (size_t gi = 0; gi < set.groups.size(); ++gi) {
    GroundTruthSet::Group& g = set.groups[gi];
    const std::vector<ShaftQuery> qs(set.shafts.begin() + g.begin, set.shafts.begin() + g.end);
    const std::vector<double> ref(set.reference_value.begin() + g.begin,
                                  set.reference_value.begin() + g.end);
    for (uint32_t rays : options.mc_rays) {
      g.mc.push_back(run_monte_carlo(
          gt, qs, ref, rays, stream_seed(options.queries.seed, gi + 1, rays), options.mc_timing));
    }
  }
  set.seconds_mc = seconds_since(t);
  return set;
}

ImpostorResult evaluate_impostor(const imp_asset* asset, const imp_query_config& config,
                                 const GroundTruthSet& set, const EvalOptions& options) {
  ImpostorResult r;
  r.visibility.resize(set.queries.size());
  r.flags.resize(set.queries.size());
  for (const GroundTruthSet::Group& g : set.groups) {
    const std::vector<ShaftQuery> qs(set.shafts.begin() + g.begin, set.shafts.begin() + g.end);
    ImpostorRun run = run_impostor(asset, config, qs, options.impostor_timing);
    for (size_t i = 0; i < qs.size(); ++i) {
      r.visibility[g.begin + i] = run.visibility[i];
      r.flags[g.begin + i] = run.flags[i];
    }
    r.group_ns.push_back(run.ns_per_query);
    r.group_query_only_ns.push_back(run.query_only_ns);
  }
  r.sigma = predicted_errors(asset, config, set.shafts, &r.sigma_terms);
  return r;
}

Row make_row(const GroundTruthSet& set, const ImpostorResult& result,
             const std::vector<size_t>& members, const std::string& regime,
             const std::string& kind) {
  Row row;
  row.regime = regime;
  row.kind = kind;
  row.count = members.size();
  if (members.empty()) return row;
  // Which group each member belongs to, for the pooled timings.
  std::vector<size_t> group_of(set.queries.size(), 0);
  for (size_t gi = 0; gi < set.groups.size(); ++gi) {
    for (size_t i = set.groups[gi].begin; i < set.groups[gi].end; ++i) group_of[i] = gi;
  }
  std::vector<double> errors, sigmas;
  errors.reserve(members.size());
  double se2 = 0, ref_sum = 0;
  size_t culled = 0, culled_blocked = 0, unreliable = 0, no_candidate = 0, partial = 0;
  const size_t nmc = set.mc_rays.size();
  std::vector<double> mc_sq(nmc, 0.0), mc_ns(nmc, 0.0);
  for (size_t i : members) {
    const double ref = set.reference_value[i];
    errors.push_back(result.visibility[i] - ref);
    if (!result.sigma.empty()) sigmas.push_back(result.sigma[i]);
    se2 += set.reference[i].std_error * set.reference[i].std_error;
    ref_sum += ref;
    const uint32_t f = result.flags[i];
    if (f & IMP_FLAG_CULLED) {
      ++culled;
      if (ref < 1.0) ++culled_blocked;
    }
    if (f & IMP_FLAG_UNRELIABLE_MASK) ++unreliable;
    if (f & IMP_FLAG_NO_CANDIDATE) ++no_candidate;
    if (ref > 0.02 && ref < 0.98) ++partial;
    const GroundTruthSet::Group& g = set.groups[group_of[i]];
    row.ns += result.group_ns[group_of[i]];
    row.query_only_ns += result.group_query_only_ns[group_of[i]];
    for (size_t m = 0; m < nmc; ++m) {
      mc_sq[m] += g.mc[m].squared_error[i - g.begin];
      mc_ns[m] += g.mc[m].ns_per_query;
    }
  }
  const double n = static_cast<double>(members.size());
  row.error = error_stats(errors);
  row.ns /= n;
  row.query_only_ns /= n;
  for (size_t m = 0; m < nmc; ++m) {
    row.mc.push_back({set.mc_rays[m], std::sqrt(mc_sq[m] / n), mc_ns[m] / n});
  }
  row.speedup = equal_error_speedup(row.mc, row.error.rmse, row.ns);
  row.culled = static_cast<double>(culled) / n;
  row.culled_but_blocked = static_cast<double>(culled_blocked) / n;
  row.unreliable = static_cast<double>(unreliable) / n;
  row.no_candidate = static_cast<double>(no_candidate) / n;
  row.reference_se_rms = std::sqrt(se2 / n);
  row.mean_reference = ref_sum / n;
  row.partial = static_cast<double>(partial) / n;
  if (!result.sigma.empty()) row.calibration = calibration_stats(errors, sigmas);
  return row;
}

std::vector<Row> calibration_rows(const GroundTruthSet& set, const ImpostorResult& result) {
  std::vector<Row> rows;
  std::vector<size_t> p2p, all(set.queries.size());
  for (size_t i = 0; i < set.queries.size(); ++i) {
    all[i] = i;
    if (set.queries[i].shaft.kind == Kind::p2p) p2p.push_back(i);
  }
  for (int r = 0; r < kRegimeCount; ++r) {
    std::vector<size_t> cones;
    for (size_t i = 0; i < set.queries.size(); ++i) {
      const Query& q = set.queries[i];
      if (static_cast<int>(q.regime) == r && q.shaft.kind != Kind::p2p) cones.push_back(i);
    }
    if (!cones.empty())
      rows.push_back(make_row(set, result, cones, regime_name(static_cast<Regime>(r)), "p2c+c2c"));
  }
  if (!p2p.empty()) rows.push_back(make_row(set, result, p2p, "all", "p2p"));
  rows.push_back(make_row(set, result, all, "all", "all"));
  return rows;
}

std::vector<size_t> far_field_cluster_queries(const GroundTruthSet& set) {
  std::vector<size_t> out;
  for (size_t i = 0; i < set.queries.size(); ++i) {
    if (set.queries[i].regime == Regime::far && set.queries[i].shaft.kind != Kind::p2p) {
      out.push_back(i);
    }
  }
  return out;
}

double expected_monte_carlo_rmse(const GroundTruthSet& set, const std::vector<size_t>& members,
                                 uint32_t rays) {
  if (members.empty() || rays == 0) return 0;
  double variance = 0;
  for (size_t i : members) {
    const double v = set.reference_value[i];
    variance += v * (1 - v);
  }
  return std::sqrt(variance / static_cast<double>(members.size()) / rays);
}

std::vector<Row> summarize(const GroundTruthSet& set, const ImpostorResult& result) {
  std::vector<Row> rows;
  for (const GroundTruthSet::Group& g : set.groups) {
    std::vector<size_t> members;
    for (size_t i = g.begin; i < g.end; ++i) members.push_back(i);
    rows.push_back(make_row(set, result, members, regime_name(g.regime), kind_name(g.kind)));
  }
  rows.push_back(make_row(set, result, far_field_cluster_queries(set), "far", "p2c+c2c"));
  for (int k = 0; k < kKindCount; ++k) {
    std::vector<size_t> all, reliable, unreliable;
    for (size_t i = 0; i < set.queries.size(); ++i) {
      if (static_cast<int>(set.queries[i].shaft.kind) != k) continue;
      all.push_back(i);
      ((result.flags[i] & IMP_FLAG_UNRELIABLE_MASK) ? unreliable : reliable).push_back(i);
    }
    const char* kind = kind_name(static_cast<Kind>(k));
    if (all.empty()) continue;
    rows.push_back(make_row(set, result, all, "all", kind));
    rows.push_back(make_row(set, result, reliable, "reliable", kind));
    rows.push_back(make_row(set, result, unreliable, "unreliable", kind));
  }
  return rows;
}

std::string Config::label() const {
  std::string s = std::to_string(bake.planes) + "x" + std::to_string(bake.resolution);
  if (bake.encoding != PCSO_ENCODING_UNORM8) s += std::string(" ") + encoding_name(bake.encoding);
  const imp_query_config d = imp_query_config_default();
  char buf[64];
  if (query.similarity_threshold != d.similarity_threshold) {
    std::snprintf(buf, sizeof buf, " t%.3g", static_cast<double>(query.similarity_threshold));
    s += buf;
  }
  if (query.weighting != d.weighting) s += " s-weights";
  if (query.level_selection != d.level_selection) {
    s += query.level_selection == IMP_LEVEL_BY_ENVELOPE ? " envelope" : " footprint";
  }
  if (query.fallback != d.fallback) s += " fallback-unoccluded";
  if (query.fallback_plane_count != d.fallback_plane_count) {
    s += " fb" + std::to_string(query.fallback_plane_count);
  }
  if (query.wide_rule != d.wide_rule) s += " clamp-top";
  if (bake.sigma_scale != BakeSettings{}.sigma_scale) {
    std::snprintf(buf, sizeof buf, " s%.2f", static_cast<double>(bake.sigma_scale));
    s += buf;
  }
  if (bake.depth && bake.format_major >= 2) s += " depth";
  if (bake.levels != 0) s += " L" + std::to_string(bake.levels);
  return s;
}

const std::vector<uint8_t>& BakeCache::get(const LoadedMesh& mesh, const BakeSettings& s,
                                           int threads, double* seconds) {
  // Every setting that changes the bytes (threads do not; the load limits act on the mesh).
  char key[192];
  std::snprintf(key, sizeof key, "%u/%u/%u/%u/%u/%.9g/%u/%u/%.9g/%d/%u", s.planes, s.resolution,
                s.levels, s.encoding, s.supersample, static_cast<double>(s.sigma_scale),
                s.leaf_triangles, s.max_depth, static_cast<double>(s.cutover_fraction),
                s.depth ? 1 : 0, s.format_major);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    BakeSettings b = s;
    b.threads = threads;
    const auto t = clock_type::now();
    Entry e;
    e.bytes = bake_impostor(mesh, b);
    e.seconds = seconds_since(t);
    it = entries_.emplace(key, std::move(e)).first;
  }
  if (seconds) *seconds = it->second.seconds;
  return it->second.bytes;
}

ConfigResult evaluate_config(const LoadedMesh& mesh, const Config& config,
                             const GroundTruthSet& set, const EvalOptions& options,
                             BakeCache* cache) {
  ConfigResult r;
  r.config = config;
  BakeCache local;
  const std::vector<uint8_t>& bytes =
      (cache ? *cache : local).get(mesh, config.bake, options.threads, &r.bake_seconds);
  r.bytes = bytes.size();
  impostor::Asset owned;
  try {
    owned = impostor::Asset::open_memory(bytes.data(), bytes.size());
  } catch (const impostor::Error& e) {
    throw std::runtime_error("opening the baked impostor " + config.label() + ": " + e.what());
  }
  const imp_asset* asset = owned.get();
  const imp_query_config& query = config.query;
  if (imp_asset_similarity_threshold(asset, &query, &r.threshold) != IMP_OK) {
    throw std::invalid_argument("invalid query settings for " + config.label());
  }
  const ImpostorResult res = evaluate_impostor(asset, query, set, options);
  r.rows = summarize(set, res);
  r.far = make_row(set, res, far_field_cluster_queries(set), "far", "p2c+c2c");
  std::vector<size_t> all(set.queries.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  r.all = make_row(set, res, all, "all", "all");
  return r;
}

namespace {

// Collects a sweep's configurations: the base bake with one group's planes, resolution,
// encoding, query settings and blur width.
struct SweepBuilder {
  const BakeSettings& base;
  const imp_query_config& base_query;
  float s0;  // the base's blur width
  std::vector<Config> out;

  void add(const std::string& group, uint32_t planes, uint32_t res, uint32_t encoding,
           imp_query_config q, float sigma) {
    Config c;
    c.group = group;
    c.bake = base;
    c.bake.planes = planes;
    c.bake.resolution = res;
    c.bake.levels = 0;
    c.bake.encoding = encoding;
    c.bake.sigma_scale = sigma;
    c.query = q;
    out.push_back(c);
  }
  imp_query_config with_threshold(float t) const {
    imp_query_config q = base_query;
    q.similarity_threshold = t;
    return q;
  }
};

constexpr uint32_t u8 = PCSO_ENCODING_UNORM8;

void add_candidate_defaults(SweepBuilder& b) {
  // The candidates for the default bake. The defaults before the measurements of
  // docs/results.md: 16 x 256 at threshold 0.85 with the paper's similarity weights (and the
  // paper's envelope rule besides); then denser layouts with the library's query defaults
  // (the threshold follows each layout's covering similarity), 144 x 64 among them.
  const std::string g = "candidate defaults";
  imp_query_config before = b.with_threshold(0.85f);
  before.weighting = IMP_WEIGHT_SIMILARITY;
  b.add(g, 16, 256, u8, before, b.s0);
  imp_query_config paper = before;
  paper.level_selection = IMP_LEVEL_BY_ENVELOPE;
  b.add(g, 16, 256, u8, paper, b.s0);
  b.add(g, 16, 256, u8, b.base_query, b.s0);
  for (uint32_t planes : {64u, 100u, 144u, 196u, 256u}) {
    for (uint32_t res : {32u, 64u}) {
      if (res == 32 && planes != 144 && planes != 256) continue;
      b.add(g, planes, res, u8, b.base_query, b.s0);
    }
  }
}

void add_layouts_and_thresholds(SweepBuilder& b) {
  // What the issue asks to chart: planes 8/16/32 x resolution, and each encoding.
  for (uint32_t planes : {8u, 16u, 32u}) {
    for (uint32_t res : {64u, 128u, 256u, 512u}) {
      if (planes == 16 && res == 256) continue;  // in "candidate defaults"
      b.add("planes x resolution", planes, res, u8, b.base_query, b.s0);
    }
  }
  for (uint32_t enc : {PCSO_ENCODING_UNORM16, PCSO_ENCODING_HALF, PCSO_ENCODING_FLOAT}) {
    b.add("encodings at 144x64", 144, 64, enc, b.base_query, b.s0);
  }
  // Angular density is worth more than texels (docs/results.md). The similarity threshold
  // has to follow the plane count (a low threshold averages far-off planes): fixed thresholds
  // against the automatic one, and more plane counts and resolutions with the automatic one.
  for (uint32_t planes : {16u, 64u, 144u, 256u}) {
    for (float t : {0.85f, 0.90f, 0.95f, 0.97f, 0.98f, 0.99f}) {
      if (planes == 16 && t > 0.95f) continue;
      b.add("threshold at P x 64", planes, 64, u8, b.with_threshold(t), b.s0);
    }
  }
  for (uint32_t planes : {16u, 36u, 64u, 100u, 144u, 196u, 256u}) {
    for (uint32_t res : {32u, 64u, 128u}) {
      if (res == 128 && planes != 144) continue;
      const bool candidate =
          res == 64 ? planes >= 64 : (res == 32 && (planes == 144 || planes == 256));
      if (!candidate)
        b.add("planes x resolution, auto threshold", planes, res, u8, b.base_query, b.s0);
    }
  }
}

void add_query_rules(SweepBuilder& b) {
  // Level rule, blur width and candidate weights, at the old and the new default layout.
  for (uint32_t planes : {16u, 144u}) {
    const uint32_t res = planes == 16 ? 256u : 64u;
    const std::string g =
        "level rule / sigma / weights at " + std::to_string(planes) + "x" + std::to_string(res);
    imp_query_config q = b.base_query;
    q.level_selection = b.base_query.level_selection == IMP_LEVEL_BY_FOOTPRINT
                            ? IMP_LEVEL_BY_ENVELOPE
                            : IMP_LEVEL_BY_FOOTPRINT;
    b.add(g, planes, res, u8, q, b.s0);
    for (float sigma : {0.25f, 0.35f, 0.7f, 1.0f}) b.add(g, planes, res, u8, b.base_query, sigma);
    imp_query_config w = b.base_query;
    w.weighting = b.base_query.weighting == IMP_WEIGHT_ABOVE_THRESHOLD ? IMP_WEIGHT_SIMILARITY
                                                                       : IMP_WEIGHT_ABOVE_THRESHOLD;
    b.add(g, planes, res, u8, w, b.s0);
  }
  for (uint32_t count : {1u, 3u, 8u}) {
    for (uint32_t policy :
         {uint32_t(IMP_FALLBACK_NEAREST_PLANES), uint32_t(IMP_FALLBACK_UNOCCLUDED)}) {
      if (policy == IMP_FALLBACK_UNOCCLUDED && count != 3) continue;
      imp_query_config q = b.with_threshold(0.995f);
      q.fallback = policy;
      q.fallback_plane_count = count;
      b.add("fallback at 144x64 t0.995", 144, 64, u8, q, b.s0);
    }
  }
}

}  // namespace

std::vector<Config> sweep_configs(const BakeSettings& base, const imp_query_config& base_query,
                                  const std::string& set) {
  if (set != "full" && set != "defaults") {
    throw std::invalid_argument("unknown sweep set '" + set + "' (full, defaults)");
  }
  SweepBuilder b{base, base_query, base.sigma_scale, {}};
  add_candidate_defaults(b);
  if (set == "defaults") return b.out;
  add_layouts_and_thresholds(b);
  add_query_rules(b);
  return b.out;
}

}  // namespace pcso::eval
