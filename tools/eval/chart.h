// The accuracy/speed chart of docs/results.md ("Error against time"): RMSE against nanoseconds per
// query, log-log, one curve for Monte Carlo and points for impostor configurations. Written as
// plain data files and a gnuplot script beside the images, so anyone can restyle or regenerate them
// with `gnuplot NAME.gp` in that directory.
#pragma once

#include <string>
#include <vector>

namespace pcso::eval {

struct ChartPoint {
  double ns = 0;  // per query
  double rmse = 0;
  std::string label;  // drawn next to the point ("16x256", "N=64")
};

struct ChartGroup {
  std::string title;  // legend entry ("impostor, unorm8")
  std::vector<ChartPoint> points;
  bool labels = true;  // draw each point's label (off for dense groups)
};

struct Chart {
  std::string title;
  std::vector<ChartPoint> monte_carlo;  // the curve, in order of N
  std::vector<ChartGroup> impostor;     // one point style per group
  std::vector<ChartPoint> highlight;    // e.g. the default bake, drawn larger
  std::string highlight_title;
};

// Writes DIR/STEM-mc.dat, DIR/STEM-impostor.dat, DIR/STEM.gp and, when gnuplot is on the
// PATH, runs it to draw DIR/STEM.png (pngcairo) and DIR/STEM.svg. Returns false with `error`
// set when a file cannot be written or gnuplot fails (the data and script are kept).
bool write_chart(const Chart& chart, const std::string& dir, const std::string& stem,
                 std::string* error);

// The reliability chart of predicted errors: observed RMS error against the mean predicted
// sigma of bins of queries, log-log, one series per selection, with the diagonal a calibrated
// sigma follows. Files as write_chart's (DIR/STEM.dat, .gp, .png, .svg).
struct ReliabilityPoint {
  double sigma = 0, rmse = 0;
};
struct ReliabilitySeries {
  std::string title;
  std::vector<ReliabilityPoint> points;
};
bool write_reliability_chart(const std::vector<ReliabilitySeries>& series, const std::string& title,
                             const std::string& dir, const std::string& stem, std::string* error);

}  // namespace pcso::eval
