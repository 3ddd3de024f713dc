#include "chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace pcso::eval {
namespace {

namespace fs = std::filesystem;

// gnuplot string literal (double quotes; backslash and quote escaped).
std::string gp_quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// POSIX shell single-quoted word.
std::string sh_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

bool usable(const ChartPoint& p) {
  return p.ns > 0 && p.rmse > 0 && std::isfinite(p.ns + p.rmse);
}

void write_points(std::ofstream& f, const std::vector<ChartPoint>& points) {
  for (const ChartPoint& p : points) {
    if (!usable(p)) continue;
    f << p.ns << ' ' << p.rmse << ' ' << gp_quote(p.label.empty() ? " " : p.label) << '\n';
  }
}

// Runs gnuplot on DIR/STEM.gp in DIR (its log in STEM.log, removed on success).
bool run_gnuplot(const std::string& dir, const std::string& stem, std::string* error) {
  const std::string gp_name = stem + ".gp";
  const std::string cmd =
      "cd " + sh_quote(dir) + " && gnuplot " + sh_quote(gp_name) + " 2>" + sh_quote(stem + ".log");
  if (std::system(cmd.c_str()) != 0) {
    *error = "gnuplot failed on " + (fs::path(dir) / gp_name).string() + " (see " + stem +
             ".log there; is gnuplot installed?)";
    return false;
  }
  std::error_code ec;
  fs::remove(fs::path(dir) / (stem + ".log"), ec);
  return true;
}

}  // namespace

bool write_chart(const Chart& chart, const std::string& dir, const std::string& stem,
                 std::string* error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const std::string mc_name = stem + "-mc.dat", imp_name = stem + "-impostor.dat";
  {
    std::ofstream f(fs::path(dir) / mc_name);
    f << "# Monte Carlo with N Embree rays per query: ns/query RMSE label\n";
    write_points(f, chart.monte_carlo);
    if (!f) {
      *error = "cannot write " + (fs::path(dir) / mc_name).string();
      return false;
    }
  }
  size_t blocks = 0;
  {
    std::ofstream f(fs::path(dir) / imp_name);
    f << "# Impostor configurations, one gnuplot index block per group: ns/query RMSE label\n";
    auto block = [&](const std::string& title, const std::vector<ChartPoint>& pts) {
      f << "# " << title << '\n';
      write_points(f, pts);
      f << "\n\n";
      ++blocks;
    };
    for (const ChartGroup& g : chart.impostor) block(g.title, g.points);
    if (!chart.highlight.empty()) block(chart.highlight_title, chart.highlight);
    if (!f) {
      *error = "cannot write " + (fs::path(dir) / imp_name).string();
      return false;
    }
  }
  const std::string gp_name = stem + ".gp";
  {
    std::ofstream f(fs::path(dir) / gp_name);
    f << "# Written by `pcso eval --sweep`; regenerate the images with `gnuplot " << gp_name
      << "` in this directory.\n";
    f << "mc = " << gp_quote(mc_name) << "\nimp = " << gp_quote(imp_name) << "\n";
    f << "set logscale xy\n"
         "set grid xtics ytics mxtics mytics lc rgb '#dddddd'\n"
         "set xlabel 'time per query (ns, one core)'\n"
         "set ylabel 'RMSE of visibility'\n"
         "set key outside right top box\n"
         "set format y '%g'\n";
    f << "set title " << gp_quote(chart.title) << " noenhanced\n";
    f << "set style line 1 lc rgb '#333333' lw 2 pt 7 ps 0.8\n";
    static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                   "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
    static const int types[] = {5, 9, 13, 11, 7, 15, 3, 1};
    std::string plot =
        "plot mc using 1:2 with linespoints ls 1 title 'Monte Carlo, N rays', \\\n"
        "     mc using 1:2:3 with labels offset 0.6,0.6 font ',8' notitle";
    for (size_t b = 0; b < blocks; ++b) {
      const bool hl = !chart.highlight.empty() && b + 1 == blocks;
      const std::string title = hl ? chart.highlight_title : chart.impostor[b].title;
      char style[160];
      std::snprintf(style, sizeof style, "pt %d ps %.1f lc rgb '%s'", hl ? 6 : types[b % 8],
                    hl ? 2.2 : 1.0, hl ? "#000000" : colors[b % 8]);
      plot += ", \\\n     imp index " + std::to_string(b) + " using 1:2 with points " + style +
              " title " + gp_quote(title) + " noenhanced";
      if (!hl && chart.impostor[b].labels) {
        plot += ", \\\n     imp index " + std::to_string(b) +
                " using 1:2:3 with labels offset 0,-0.7 font ',7' tc rgb '" + colors[b % 8] +
                "' noenhanced notitle";
      }
    }
    f << "set terminal pngcairo size 1200,800 font ',11'\nset output " << gp_quote(stem + ".png")
      << "\n"
      << plot << "\n";
    f << "set terminal svg size 1200,800 dynamic font ',11'\nset output " << gp_quote(stem + ".svg")
      << "\n"
      << "replot\nunset output\n";
    if (!f) {
      *error = "cannot write " + (fs::path(dir) / gp_name).string();
      return false;
    }
  }
  return run_gnuplot(dir, stem, error);
}

bool write_reliability_chart(const std::vector<ReliabilitySeries>& series, const std::string& title,
                             const std::string& dir, const std::string& stem, std::string* error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const std::string dat_name = stem + ".dat", gp_name = stem + ".gp";
  double lo = INFINITY, hi = 0;
  {
    std::ofstream f(fs::path(dir) / dat_name);
    f << "# Predicted error against observed error, one gnuplot index block per selection: mean "
         "sigma of a bin, RMS error of the bin\n";
    for (const ReliabilitySeries& s : series) {
      f << "# " << s.title << '\n';
      for (const ReliabilityPoint& p : s.points) {
        if (!(p.sigma > 0 && p.rmse > 0 && std::isfinite(p.sigma + p.rmse))) continue;
        f << p.sigma << ' ' << p.rmse << '\n';
        lo = std::min(lo, std::min(p.sigma, p.rmse));
        hi = std::max(hi, std::max(p.sigma, p.rmse));
      }
      f << "\n\n";
    }
    if (!f) {
      *error = "cannot write " + (fs::path(dir) / dat_name).string();
      return false;
    }
  }
  if (!(hi > 0)) lo = 1e-3, hi = 1;
  {
    std::ofstream f(fs::path(dir) / gp_name);
    f << "# Written by `pcso eval`; regenerate the images with `gnuplot " << gp_name
      << "` in this directory.\n";
    f << "dat = " << gp_quote(dat_name) << "\n";
    f << "set logscale xy\n"
         "set grid xtics ytics mxtics mytics lc rgb '#dddddd'\n"
         "set xlabel 'predicted sigma (bin mean)'\n"
         "set ylabel 'observed RMS error of the bin'\n"
         "set key outside right top box\n"
         "set format xy '%g'\n";
    f << "set xrange [" << lo / 1.5 << ":" << hi * 1.5 << "]\nset yrange [" << lo / 1.5 << ":"
      << hi * 1.5 << "]\n";
    f << "set title " << gp_quote(title) << " noenhanced\n";
    std::string plot =
        "plot x with lines lc rgb '#999999' dt 2 title 'calibrated (RMS error = sigma)'";
    for (size_t b = 0; b < series.size(); ++b) {
      plot += ", \\\n     dat index " + std::to_string(b) +
              " using 1:2 with linespoints pt 7 ps 0.7 title " + gp_quote(series[b].title) +
              " noenhanced";
    }
    f << "set terminal pngcairo size 1000,700 font ',11'\nset output " << gp_quote(stem + ".png")
      << "\n"
      << plot << "\n";
    f << "set terminal svg size 1000,700 dynamic font ',11'\nset output " << gp_quote(stem + ".svg")
      << "\nreplot\nunset output\n";
    if (!f) {
      *error = "cannot write " + (fs::path(dir) / gp_name).string();
      return false;
    }
  }
  return run_gnuplot(dir, stem, error);
}

}  // namespace pcso::eval
