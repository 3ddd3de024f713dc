#include "metrics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "random.h"

namespace pcso::eval {

ErrorStats error_stats(const std::vector<double>& errors) {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) return s;
  double sq = 0, sum = 0;
  size_t over = 0;
  std::vector<double> abs_err;
  abs_err.reserve(errors.size());
  for (double e : errors) {
    sq += e * e;
    sum += e;
    over += std::fabs(e) > 0.1 ? 1 : 0;
    abs_err.push_back(std::fabs(e));
  }
  const double n = static_cast<double>(errors.size());
  s.rmse = std::sqrt(sq / n);
  s.bias = sum / n;
  s.over_0_1 = static_cast<double>(over) / n;
  std::sort(abs_err.begin(), abs_err.end());
  const double pos = 0.99 * (n - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  s.p99 = i + 1 < abs_err.size() ? abs_err[i] + f * (abs_err[i + 1] - abs_err[i]) : abs_err[i];
  return s;
}

Calibration calibration_stats(const std::vector<double>& errors, const std::vector<double>& sigmas,
                              size_t bin_count) {
  Calibration c;
  c.count = errors.size();
  if (errors.empty() || errors.size() != sigmas.size()) return c;
  const double n = static_cast<double>(errors.size());
  double e2 = 0, s_sum = 0, s2 = 0;
  size_t in1 = 0, in2 = 0;
  for (size_t i = 0; i < errors.size(); ++i) {
    const double e = std::fabs(errors[i]), s = sigmas[i];
    in1 += e <= s ? 1 : 0;
    in2 += e <= 2 * s ? 1 : 0;
    e2 += e * e;
    s_sum += s;
    s2 += s * s;
  }
  c.within_1 = static_cast<double>(in1) / n;
  c.within_2 = static_cast<double>(in2) / n;
  c.mean_sigma = s_sum / n;
  c.rms_sigma = std::sqrt(s2 / n);
  c.rmse = std::sqrt(e2 / n);
  std::vector<size_t> order(errors.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return sigmas[a] < sigmas[b]; });
  const size_t bins = std::min(bin_count, errors.size());
  for (size_t b = 0; b < bins; ++b) {
    const size_t begin = b * errors.size() / bins, end = (b + 1) * errors.size() / bins;
    CalibrationBin bin;
    bin.count = end - begin;
    double bs = 0, be2 = 0;
    for (size_t k = begin; k < end; ++k) {
      bs += sigmas[order[k]];
      be2 += errors[order[k]] * errors[order[k]];
    }
    bin.mean_sigma = bs / static_cast<double>(bin.count);
    bin.rmse = std::sqrt(be2 / static_cast<double>(bin.count));
    c.bins.push_back(bin);
  }
  return c;
}

double rms_of_squares(const std::vector<double>& squares) {
  if (squares.empty()) return 0;
  double sum = 0;
  for (double s : squares) sum += s;
  return std::sqrt(sum / static_cast<double>(squares.size()));
}

double timed_pass(size_t n, const std::function<void(size_t, size_t, uint32_t)>& run,
                  const TimingOptions& options, uint32_t* passes) {
  using clock = std::chrono::steady_clock;
  auto seconds = [](clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  if (passes) *passes = 1;
  if (n == 0) return 0;
  auto t = clock::now();
  run(0, n, 0);
  const double calibration = std::max(1e-9, seconds(t, clock::now()));
  const size_t chunk = std::clamp<size_t>(
      static_cast<size_t>(options.chunk_seconds / calibration * static_cast<double>(n)), 1, n);
  const uint32_t reps = static_cast<uint32_t>(std::clamp<double>(
      std::ceil(options.min_seconds / calibration), options.min_reps, options.max_reps));
  double total = 0;
  for (size_t begin = 0; begin < n; begin += chunk) {
    const size_t end = std::min(n, begin + chunk);
    double best = INFINITY;
    for (uint32_t r = 1; r <= reps; ++r) {
      t = clock::now();
      run(begin, end, r);
      best = std::min(best, seconds(t, clock::now()));
    }
    total += best;
  }
  if (passes) *passes = 1 + reps;
  return total;
}

McRun run_monte_carlo(const GroundTruth& gt, const std::vector<ShaftQuery>& queries,
                      const std::vector<double>& reference, uint32_t rays, uint64_t seed,
                      const TimingOptions& timing) {
  McRun r;
  r.rays = rays;
  r.squared_error.assign(queries.size(), 0.0);
  if (queries.empty()) return r;
  Rng rng(seed);
  // Every repetition draws fresh samples, so each one is an independent estimate; the error
  // bookkeeping is a few ns per query, noise next to one Embree ray.
  const double seconds = timed_pass(
      queries.size(),
      [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
          const double e = gt.monte_carlo(queries[i], rays, rng) - reference[i];
          r.squared_error[i] += e * e;
        }
      },
      timing, &r.reps);
  for (double& s : r.squared_error) s /= r.reps;
  r.ns_per_query = seconds * 1e9 / static_cast<double>(queries.size());
  return r;
}

ImpostorRun run_impostor(const imp_asset* asset, const imp_query_config& config,
                         const std::vector<ShaftQuery>& queries, const TimingOptions& timing) {
  ImpostorRun r;
  const size_t n = queries.size();
  std::vector<imp_shaft> shafts(n);
  std::vector<float> vis(n);
  r.flags.assign(n, 0);
  auto build_and_query = [&](size_t begin, size_t end, uint32_t) {
    for (size_t i = begin; i < end; ++i) make_shaft(queries[i], &shafts[i]);
    imp_asset_query_batch(asset, &config, shafts.data() + begin, end - begin, vis.data() + begin,
                          r.flags.data() + begin);
  };
  const double both = timed_pass(n, build_and_query, timing, nullptr);
  r.visibility.assign(vis.begin(), vis.end());
  const double query_only = timed_pass(
      n,
      [&](size_t begin, size_t end, uint32_t) {
        imp_asset_query_batch(asset, &config, shafts.data() + begin, end - begin,
                              vis.data() + begin, r.flags.data() + begin);
      },
      timing, nullptr);
  if (n > 0) {
    r.ns_per_query = both * 1e9 / static_cast<double>(n);
    r.query_only_ns = query_only * 1e9 / static_cast<double>(n);
  }
  return r;
}

std::vector<double> impostor_visibility(const imp_asset* asset, const imp_query_config& config,
                                        const std::vector<ShaftQuery>& queries) {
  const size_t n = queries.size();
  std::vector<imp_shaft> shafts(n);
  for (size_t i = 0; i < n; ++i) make_shaft(queries[i], &shafts[i]);
  std::vector<float> vis(n);
  const imp_result r = imp_asset_query_batch(asset, &config, shafts.data(), n, vis.data(), nullptr);
  if (r != IMP_OK)
    throw std::runtime_error(std::string("imp_asset_query_batch: ") + imp_result_string(r));
  return std::vector<double>(vis.begin(), vis.end());
}

std::vector<double> predicted_errors(const imp_asset* asset, const imp_query_config& config,
                                     const std::vector<ShaftQuery>& queries,
                                     std::vector<imp_sigma_terms>* terms) {
  const size_t n = queries.size();
  std::vector<imp_shaft> shafts(n);
  for (size_t i = 0; i < n; ++i) make_shaft(queries[i], &shafts[i]);
  std::vector<float> vis(n), sigma(n);
  const imp_result r = imp_asset_query_batch_sigma(asset, &config, shafts.data(), n, vis.data(),
                                                   nullptr, sigma.data());
  if (r != IMP_OK)
    throw std::runtime_error(std::string("imp_asset_query_batch_sigma: ") + imp_result_string(r));
  if (terms != nullptr) {
    terms->assign(n, imp_sigma_terms{});
    for (size_t i = 0; i < n; ++i) {
      (*terms)[i].struct_size = sizeof(imp_sigma_terms);
      const imp_result tr = imp_asset_sigma_terms(asset, &config, &shafts[i], &(*terms)[i]);
      if (tr != IMP_OK)
        throw std::runtime_error(std::string("imp_asset_sigma_terms: ") + imp_result_string(tr));
    }
  }
  return std::vector<double>(sigma.begin(), sigma.end());
}

std::string Speedup::text() const {
  char buf[96];
  switch (kind) {
    case Kind::interpolated: std::snprintf(buf, sizeof buf, "%.3g", value); break;
    case Kind::above_range:
      std::snprintf(buf, sizeof buf, "> %.3g (extrap. %.3g)", value, extrapolated);
      break;
    default: std::snprintf(buf, sizeof buf, "n/a"); break;
  }
  return buf;
}

Speedup equal_error_speedup(const std::vector<McPoint>& mc_in, double rmse, double ns) {
  Speedup s;
  std::vector<McPoint> mc;
  for (const McPoint& p : mc_in) {
    if (p.rmse > 0 && p.ns_per_query > 0) mc.push_back(p);
  }
  std::sort(mc.begin(), mc.end(),
            [](const McPoint& a, const McPoint& b) { return a.rays < b.rays; });
  if (mc.empty() || !(ns > 0) || !(rmse > 0) || rmse >= mc.front().rmse) return s;  // n/a
  auto log_interp = [&](const McPoint& p, const McPoint& q) {
    const double le = std::log(rmse), lp = std::log(p.rmse), lq = std::log(q.rmse);
    const double f = lq != lp ? (le - lp) / (lq - lp) : 0.0;
    return std::exp(std::log(p.ns_per_query) +
                    f * (std::log(q.ns_per_query) - std::log(p.ns_per_query)));
  };
  // The first point that reaches the impostor's error brackets it with its predecessor (the
  // measured curve may wiggle at its noisy tail; the first crossing is the honest one).
  for (size_t i = 1; i < mc.size(); ++i) {
    if (mc[i].rmse <= rmse) {
      s.kind = Speedup::Kind::interpolated;
      s.mc_ns = log_interp(mc[i - 1], mc[i]);
      s.value = s.mc_ns / ns;
      return s;
    }
  }
  s.kind = Speedup::Kind::above_range;
  s.value = mc.back().ns_per_query / ns;
  // Extrapolate along the last segment when it falls, else with Monte Carlo's own law
  // (error ~ N^-1/2 at time ~ N).
  const McPoint& last = mc.back();
  if (mc.size() >= 2 && mc[mc.size() - 2].rmse > last.rmse) {
    s.mc_ns = log_interp(mc[mc.size() - 2], last);
  } else {
    const double ratio = last.rmse / rmse;
    s.mc_ns = last.ns_per_query * ratio * ratio;
  }
  s.extrapolated = s.mc_ns / ns;
  return s;
}

}  // namespace pcso::eval
