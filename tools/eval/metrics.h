// Error statistics, timing and the equal-error speed-up of docs/results.md ("How we measure").
//
// Timing runs on the calling thread only (one core), with std::chrono::steady_clock. A pass
// over a group's queries is cut into chunks of about half a millisecond, each chunk is
// repeated and its fastest repetition kept, and the sum over the chunks gives the time of one
// undisturbed pass: on a shared machine a chunk that short usually runs between two
// preemptions, while a 10 ms pass almost never does (wall time would then count other
// processes' time slices, and Monte Carlo with many rays would look slower per ray).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ground_truth.h"
#include "impostor/impostor.h"
#include "shaft_query.h"

namespace pcso::eval {

// Over errors e_i = estimate_i - reference_i.
struct ErrorStats {
  size_t count = 0;
  double rmse = 0;
  double bias = 0;      // mean signed error: > 0 means visibility too high
  double p99 = 0;       // 99th percentile of |e| (linear interpolation between order statistics)
  double over_0_1 = 0;  // share of |e| > 0.1
};
ErrorStats error_stats(const std::vector<double>& errors);

// How well predicted errors sigma_i (imp_asset_query_batch_sigma) match the errors e_i.
struct CalibrationBin {
  size_t count = 0;
  double mean_sigma = 0;  // mean predicted sigma of the bin
  double rmse = 0;        // observed RMS error of the bin
};
struct Calibration {
  size_t count = 0;
  double within_1 = 0;    // share of |e| <= sigma
  double within_2 = 0;    // share of |e| <= 2 sigma
  double mean_sigma = 0;  // mean of sigma
  double rms_sigma = 0;   // root of the mean of sigma^2: the RMSE when sigma is right on average
  double rmse = 0;        // of the errors
  // By predicted sigma, in increasing order, of (nearly) equal counts: the reliability chart.
  std::vector<CalibrationBin> bins;
};
// Over errors[i] and sigmas[i] (same length); `bin_count` bins at most (fewer when there are
// fewer errors).
Calibration calibration_stats(const std::vector<double>& errors, const std::vector<double>& sigmas,
                              size_t bin_count = 10);

// Root of the mean of squared errors given as a list of squares.
double rms_of_squares(const std::vector<double>& squares);

struct TimingOptions {
  double min_seconds = 0.05;  // about the total time spent repeating each measurement
  uint32_t min_reps = 3;      // repetitions of every chunk, at least
  uint32_t max_reps = 100000;
  double chunk_seconds = 0.5e-3;  // target duration of one timed chunk
};

// Seconds of one undisturbed pass of `run` over items [0, n) (see above). `run(begin, end,
// rep)` processes items [begin, end) for repetition `rep`: rep 0 is one untimed-for-the-result
// calibration pass over all items (it sizes the chunks), reps 1..R repeat every chunk.
// *passes (may be NULL) receives 1 + R, the number of times every item was processed.
double timed_pass(size_t n, const std::function<void(size_t, size_t, uint32_t)>& run,
                  const TimingOptions& options, uint32_t* passes);

// One point of the Monte Carlo curve.
struct McPoint {
  uint32_t rays = 0;
  double rmse = 0;
  double ns_per_query = 0;
};

// The Monte Carlo estimator with `rays` rays on each of `queries`: squared errors against
// `reference` (averaged over the passes the timing made, each with fresh samples, so each
// query's entry is its mean squared error) and the time per query of an undisturbed pass.
struct McRun {
  uint32_t rays = 0;
  std::vector<double> squared_error;  // per query
  double ns_per_query = 0;
  uint32_t reps = 0;
};
McRun run_monte_carlo(const GroundTruth& gt, const std::vector<ShaftQuery>& queries,
                      const std::vector<double>& reference, uint32_t rays, uint64_t seed,
                      const TimingOptions& timing);

// The impostor on `queries`: values and flags, and the undisturbed time per query of building
// the shafts and answering them with imp_asset_query_batch (what a renderer pays per query).
struct ImpostorRun {
  std::vector<double> visibility;
  std::vector<uint32_t> flags;
  double ns_per_query = 0;
  double query_only_ns = 0;  // imp_asset_query_batch alone, shafts built beforehand
};
ImpostorRun run_impostor(const imp_asset* asset, const imp_query_config& config,
                         const std::vector<ShaftQuery>& queries, const TimingOptions& timing);

// The impostor's answers to `queries`, untimed (imp_asset_query_batch).
std::vector<double> impostor_visibility(const imp_asset* asset, const imp_query_config& config,
                                        const std::vector<ShaftQuery>& queries);

// The predicted error (imp_asset_query_batch_sigma) of the impostor's answer to each query,
// and with `terms` non-null what it was computed from (imp_asset_sigma_terms), for refitting.
std::vector<double> predicted_errors(const imp_asset* asset, const imp_query_config& config,
                                     const std::vector<ShaftQuery>& queries,
                                     std::vector<imp_sigma_terms>* terms = nullptr);

// The equal-error speed-up: the time Monte Carlo needs to reach `rmse` (interpolated log-log
// between the bracketing points of `mc`, sorted by rays) divided by `ns`.
struct Speedup {
  enum class Kind {
    interpolated,  // value is the speed-up
    above_range,   // better than the largest N: value = t(N_max) / ns is a lower bound,
                   // extrapolated continues the last segment of the curve
    below_range,   // worse than N = 1 (or Monte Carlo is exact): no equal-error point
  };
  Kind kind = Kind::below_range;
  double value = 0;
  double extrapolated = 0;
  double mc_ns = 0;  // Monte Carlo's time at the impostor's error (interpolated/extrapolated)
  std::string text() const;  // "12.3", "> 45.6 (extrap. 80)", "n/a"
};
Speedup equal_error_speedup(const std::vector<McPoint>& mc, double rmse, double ns);

}  // namespace pcso::eval
