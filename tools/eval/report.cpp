#include "report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace pcso::eval {
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

double mc_at(const Row& row, uint32_t rays, bool ns) {
  for (const McPoint& p : row.mc) {
    if (p.rays == rays) return ns ? p.ns_per_query : p.rmse;
  }
  return NAN;
}

double json_mc_at(const nlohmann::json& row, uint32_t rays, const char* field) {
  for (const auto& p : row.at("mc")) {
    if (p.at("rays").get<uint32_t>() == rays) return p.at(field).get<double>();
  }
  return NAN;
}

std::string md_num(const nlohmann::json& j, const char* key, const char* f) {
  if (!j.contains(key) || !j.at(key).is_number()) return "-";
  return fmt(f, j.at(key).get<double>());
}

const char* level_selection_name(uint32_t rule) {
  return rule == IMP_LEVEL_BY_ENVELOPE ? "envelope" : "footprint";
}
const char* fallback_name(uint32_t policy) {
  return policy == IMP_FALLBACK_UNOCCLUDED ? "unoccluded" : "nearest";
}

const char* speedup_kind_name(Speedup::Kind k) {
  switch (k) {
    case Speedup::Kind::interpolated: return "interpolated";
    case Speedup::Kind::above_range: return "above_range";
    default: return "below_range";
  }
}

}  // namespace

std::string flag_names(uint32_t flags) {
  static const struct {
    uint32_t bit;
    const char* name;
  } names[] = {{IMP_FLAG_CULLED, "culled"},
               {IMP_FLAG_NO_CANDIDATE, "no_candidate"},
               {IMP_FLAG_WIDER_THAN_PYRAMID, "wider_than_pyramid"},
               {IMP_FLAG_ENDPOINT_INSIDE, "endpoint_inside"},
               {IMP_FLAG_SHORT_SHAFT, "short_shaft"}};
  std::string s;
  for (const auto& n : names) {
    if (flags & n.bit) {
      if (!s.empty()) s += '|';
      s += n.name;
    }
  }
  return s;
}

void print_variant_table(std::FILE* out, const std::vector<std::string>& names,
                         const std::vector<std::vector<Row>>& rows) {
  std::fprintf(out, "| regime | kind | MC-16 | MC-64 |");
  for (const std::string& n : names) std::fprintf(out, " %s RMSE | bias |", n.c_str());
  std::fprintf(out, "\n|---|---|---:|---:|");
  for (size_t i = 0; i < names.size(); ++i) std::fprintf(out, "---:|---:|");
  std::fprintf(out, "\n");
  for (size_t r = 0; r < rows.front().size(); ++r) {
    const Row& first = rows.front()[r];
    std::fprintf(out, "| %s | %s | %.4f | %.4f |", first.regime.c_str(), first.kind.c_str(),
                 mc_at(first, 16, false), mc_at(first, 64, false));
    for (const std::vector<Row>& v : rows)
      std::fprintf(out, " %.4f | %+.4f |", v[r].error.rmse, v[r].error.bias);
    std::fprintf(out, "\n");
  }
}

void print_tables(std::FILE* out, const std::vector<Row>& rows) {
  std::fprintf(out, "%-10s %-7s %5s  %7s %8s %7s %6s  %8s  %6s %6s  %7s %7s  %-22s %6s %6s\n",
               "regime", "kind", "n", "RMSE", "bias", "p99", ">0.1", "ns/query", "culled", "unrel",
               "MC-16", "MC-64", "equal-error speed-up", "refSE", "partial");
  for (const Row& r : rows) {
    std::fprintf(out,
                 "%-10s %-7s %5zu  %7.4f %+8.4f %7.4f %5.1f%%  %8.1f  %5.1f%% %5.1f%%  %7.4f "
                 "%7.4f  %-22s %6.4f %5.1f%%\n",
                 r.regime.c_str(), r.kind.c_str(), r.count, r.error.rmse, r.error.bias, r.error.p99,
                 100 * r.error.over_0_1, r.ns, 100 * r.culled, 100 * r.unreliable,
                 mc_at(r, 16, false), mc_at(r, 64, false), r.speedup.text().c_str(),
                 r.reference_se_rms, 100 * r.partial);
  }
  if (rows.empty()) return;
  std::fprintf(out, "\nMonte Carlo on the same queries: RMSE | ns/query, by rays per query\n");
  std::fprintf(out, "%-10s %-7s ", "regime", "kind");
  for (const McPoint& p : rows.front().mc)
    std::fprintf(out, " %7s", ("N=" + std::to_string(p.rays)).c_str());
  std::fprintf(out, "  |");
  for (const McPoint& p : rows.front().mc)
    std::fprintf(out, " %9s", ("N=" + std::to_string(p.rays)).c_str());
  std::fprintf(out, "\n");
  for (const Row& r : rows) {
    std::fprintf(out, "%-10s %-7s ", r.regime.c_str(), r.kind.c_str());
    for (const McPoint& p : r.mc) std::fprintf(out, " %7.4f", p.rmse);
    std::fprintf(out, "  |");
    for (const McPoint& p : r.mc) std::fprintf(out, " %9.0f", p.ns_per_query);
    std::fprintf(out, "\n");
  }
}

void write_queries_csv(const std::string& path, const GroundTruthSet& set,
                       const ImpostorResult& result) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f.precision(9);
  f << "index,regime,kind,ax,ay,az,ra,bx,by,bz,rb,half_angle_deg,distance_a_h,distance_b_h,"
       "reference,reference_se,reference_rays,impostor,error,flags,flag_names,sigma,"
       "sigma_kind,candidates,spread,best_similarity,threshold,footprint,end_distance,contact,"
       "partial\n";
  for (size_t i = 0; i < set.queries.size(); ++i) {
    const Query& q = set.queries[i];
    const ShaftQuery& s = q.shaft;
    f << i << ',' << regime_name(q.regime) << ',' << kind_name(s.kind) << ',' << s.a.x << ','
      << s.a.y << ',' << s.a.z << ',' << s.ra << ',' << s.b.x << ',' << s.b.y << ',' << s.b.z << ','
      << s.rb << ',' << q.half_angle_deg << ',' << q.distance_a << ',' << q.distance_b << ','
      << set.reference[i].value << ',' << set.reference[i].std_error << ',' << set.reference[i].rays
      << ',' << result.visibility[i] << ',' << result.visibility[i] - set.reference[i].value << ','
      << result.flags[i] << ',' << flag_names(result.flags[i]) << ','
      << (result.sigma.empty() ? 0.0 : result.sigma[i]);
    const imp_sigma_terms t =
        i < result.sigma_terms.size() ? result.sigma_terms[i] : imp_sigma_terms{};
    f << ',' << t.kind << ',' << t.candidates << ',' << t.spread << ',' << t.best_similarity << ','
      << t.threshold << ',' << t.footprint << ',' << t.end_distance << ',' << t.contact << ','
      << t.partial << '\n';
  }
  if (!f) throw std::runtime_error("error writing " + path);
}

nlohmann::json row_json(const Row& r) {
  nlohmann::json mc = nlohmann::json::array();
  for (const McPoint& p : r.mc)
    mc.push_back({{"rays", p.rays}, {"rmse", p.rmse}, {"ns", p.ns_per_query}});
  return {{"regime", r.regime},
          {"kind", r.kind},
          {"count", r.count},
          {"rmse", r.error.rmse},
          {"bias", r.error.bias},
          {"p99", r.error.p99},
          {"over_0_1", r.error.over_0_1},
          {"ns", r.ns},
          {"query_only_ns", r.query_only_ns},
          {"mc", mc},
          {"speedup",
           {{"kind", speedup_kind_name(r.speedup.kind)},
            {"value", r.speedup.value},
            {"extrapolated", r.speedup.extrapolated},
            {"mc_ns", r.speedup.mc_ns},
            {"text", r.speedup.text()}}},
          {"culled", r.culled},
          {"culled_but_blocked", r.culled_but_blocked},
          {"unreliable", r.unreliable},
          {"no_candidate", r.no_candidate},
          {"reference_se_rms", r.reference_se_rms},
          {"mean_reference", r.mean_reference},
          {"partial", r.partial},
          {"calibration", calibration_json(r.calibration)}};
}

nlohmann::json calibration_json(const Calibration& c) {
  nlohmann::json bins = nlohmann::json::array();
  for (const CalibrationBin& b : c.bins)
    bins.push_back({{"count", b.count}, {"mean_sigma", b.mean_sigma}, {"rmse", b.rmse}});
  return {{"count", c.count},
          {"within_1_sigma", c.within_1},
          {"within_2_sigma", c.within_2},
          {"mean_sigma", c.mean_sigma},
          {"rms_sigma", c.rms_sigma},
          {"rmse", c.rmse},
          {"bins", bins}};
}

void print_calibration(std::FILE* out, const std::vector<Row>& rows) {
  std::fprintf(out, "%-10s %-8s %5s  %8s %8s  %7s %7s %9s\n", "regime", "kind", "n", "<=1 sigma",
               "<=2 sigma", "RMSE", "mean sigma", "RMS sigma");
  for (const Row& r : rows) {
    const Calibration& c = r.calibration;
    std::fprintf(out, "%-10s %-8s %5zu  %8.1f%% %8.1f%%  %7.4f %10.4f %9.4f\n", r.regime.c_str(),
                 r.kind.c_str(), c.count, 100 * c.within_1, 100 * c.within_2, c.rmse, c.mean_sigma,
                 c.rms_sigma);
  }
}

bool write_reliability_chart(const std::vector<Row>& rows, const std::string& title,
                             const std::string& dir, const std::string& stem, std::string* error) {
  std::vector<ReliabilitySeries> series;
  for (const Row& r : rows) {
    ReliabilitySeries s{r.regime + " " + r.kind, {}};
    for (const CalibrationBin& b : r.calibration.bins) s.points.push_back({b.mean_sigma, b.rmse});
    series.push_back(s);
  }
  return write_reliability_chart(series, title, dir, stem, error);
}

std::string markdown_calibration_table(const nlohmann::json& s) {
  std::ostringstream o;
  if (!s.contains("calibration")) return "";
  o << "| regime | kind | n | within 1 sigma | within 2 sigma | RMSE | mean sigma | RMS sigma |\n"
       "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : s.at("calibration")) {
    const auto& c = r.at("calibration");
    o << "| " << r.at("regime").get<std::string>() << " | " << r.at("kind").get<std::string>()
      << " | " << c.at("count").get<uint64_t>() << " | "
      << fmt("%.1f%%", 100 * c.at("within_1_sigma").get<double>()) << " | "
      << fmt("%.1f%%", 100 * c.at("within_2_sigma").get<double>()) << " | "
      << md_num(c, "rmse", "%.4f") << " | " << md_num(c, "mean_sigma", "%.4f") << " | "
      << md_num(c, "rms_sigma", "%.4f") << " |\n";
  }
  return o.str();
}

nlohmann::json config_json(const ConfigResult& r) {
  const Config& c = r.config;
  return {{"group", c.group},
          {"label", c.label()},
          {"planes", c.bake.planes},
          {"resolution", c.bake.resolution},
          {"levels", c.bake.levels},
          {"encoding", c.bake.encoding},
          {"sigma_scale", c.bake.sigma_scale},
          {"threshold", r.threshold},
          {"level_selection", level_selection_name(c.query.level_selection)},
          {"fallback", fallback_name(c.query.fallback)},
          {"bytes", r.bytes},
          {"bake_seconds", r.bake_seconds},
          {"far", row_json(r.far)},
          {"far_by_kind",
           [&] {
             nlohmann::json j = nlohmann::json::object();
             for (const Row& row : r.rows) {
               if (row.regime == "far")
                 j[row.kind] = {{"rmse", row.error.rmse}, {"bias", row.error.bias}};
             }
             return j;
           }()},
          {"all", row_json(r.all)}};
}

nlohmann::json query_config_json(const imp_query_config& q) {
  return {{"similarity_threshold", q.similarity_threshold},
          {"level_selection", level_selection_name(q.level_selection)},
          {"fallback", fallback_name(q.fallback)},
          {"fallback_plane_count", q.fallback_plane_count},
          {"wide_rule", q.wide_rule == IMP_WIDE_CLAMP_TOP ? "clamp" : "area"},
          {"weighting", q.weighting == IMP_WEIGHT_SIMILARITY ? "similarity" : "above-threshold"}};
}

std::string machine_description() {
  std::ifstream f("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(f, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) model = line.substr(colon + 2);
      break;
    }
  }
  if (model.empty()) model = "unknown CPU";
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " logical cores";
}

std::string markdown_far_field_table(const std::vector<nlohmann::json>& summaries) {
  std::ostringstream o;
  o << "| mesh | triangles | impostor | KiB | p2c RMSE | c2c RMSE | p2c+c2c RMSE | bias | MC-16 | "
       "MC-64 | / MC-16 | / MC-64 | ns/query | MC-16 ns | equal-error speed-up |\n"
       "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const nlohmann::json& s : summaries) {
    const nlohmann::json* p2c = nullptr;
    const nlohmann::json* c2c = nullptr;
    for (const auto& r : s.at("rows")) {
      if (r.at("regime") == "far" && r.at("kind") == "p2c") p2c = &r;
      if (r.at("regime") == "far" && r.at("kind") == "c2c") c2c = &r;
    }
    const nlohmann::json& h = s.at("headline");
    const double rmse = h.at("rmse").get<double>();
    const double mc16 = json_mc_at(h, 16, "rmse"), mc64 = json_mc_at(h, 64, "rmse");
    o << "| " << s.at("mesh").at("name").get<std::string>() << " | "
      << s.at("mesh").at("triangles").get<uint64_t>() << " | "
      << s.at("impostor").at("label").get<std::string>() << " | "
      << fmt("%.0f", s.at("impostor").at("bytes").get<double>() / 1024.0) << " | "
      << (p2c ? md_num(*p2c, "rmse", "%.4f") : "-") << " | "
      << (c2c ? md_num(*c2c, "rmse", "%.4f") : "-") << " | " << fmt("%.4f", rmse) << " | "
      << fmt("%+.4f", h.at("bias").get<double>()) << " | " << fmt("%.4f", mc16) << " | "
      << fmt("%.4f", mc64) << " | " << fmt("%.2f", rmse / mc16) << " | " << fmt("%.2f", rmse / mc64)
      << " | " << fmt("%.0f", h.at("ns").get<double>()) << " | "
      << fmt("%.0f", json_mc_at(h, 16, "ns")) << " | "
      << h.at("speedup").at("text").get<std::string>() << " |\n";
  }
  return o.str();
}

std::string markdown_regime_table(const nlohmann::json& s) {
  std::ostringstream o;
  o << "| regime | kind | n | RMSE | bias | p99 | >0.1 | ns/query | MC-1 | MC-16 | MC-64 | "
       "MC-1024 | speed-up | culled | unreliable | ref. SE |\n"
       "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|\n";
  for (const auto& r : s.at("rows")) {
    o << "| " << r.at("regime").get<std::string>() << " | " << r.at("kind").get<std::string>()
      << " | " << r.at("count").get<uint64_t>() << " | " << md_num(r, "rmse", "%.4f") << " | "
      << md_num(r, "bias", "%+.4f") << " | " << md_num(r, "p99", "%.3f") << " | "
      << fmt("%.1f%%", 100 * r.at("over_0_1").get<double>()) << " | " << md_num(r, "ns", "%.0f")
      << " | " << fmt("%.4f", json_mc_at(r, 1, "rmse")) << " | "
      << fmt("%.4f", json_mc_at(r, 16, "rmse")) << " | " << fmt("%.4f", json_mc_at(r, 64, "rmse"))
      << " | " << fmt("%.4f", json_mc_at(r, 1024, "rmse")) << " | "
      << r.at("speedup").at("text").get<std::string>() << " | "
      << fmt("%.1f%%", 100 * r.at("culled").get<double>()) << " | "
      << fmt("%.1f%%", 100 * r.at("unreliable").get<double>()) << " | "
      << md_num(r, "reference_se_rms", "%.4f") << " |\n";
  }
  return o.str();
}

std::string markdown_sweep_table(const nlohmann::json& s) {
  std::ostringstream o;
  if (!s.contains("sweep")) return "";
  o << "| varies | configuration | KiB | far RMSE | far bias | ns/query | speed-up | all-regime "
       "RMSE | bake s |\n"
       "|---|---|---:|---:|---:|---:|---|---:|---:|\n";
  for (const auto& c : s.at("sweep")) {
    const auto& far = c.at("far");
    o << "| " << c.at("group").get<std::string>() << " | " << c.at("label").get<std::string>()
      << " | " << fmt("%.0f", c.at("bytes").get<double>() / 1024.0) << " | "
      << md_num(far, "rmse", "%.4f") << " | " << md_num(far, "bias", "%+.4f") << " | "
      << md_num(far, "ns", "%.0f") << " | " << far.at("speedup").at("text").get<std::string>()
      << " | " << md_num(c.at("all"), "rmse", "%.4f") << " | " << md_num(c, "bake_seconds", "%.1f")
      << " |\n";
  }
  return o.str();
}

std::string markdown_candidates_table(const std::vector<nlohmann::json>& summaries,
                                      const std::string& what) {
  std::vector<std::string> labels;
  for (const nlohmann::json& s : summaries) {
    if (!s.contains("sweep")) continue;
    for (const auto& c : s.at("sweep")) {
      if (c.at("group") != "candidate defaults") continue;
      const std::string l = c.at("label").get<std::string>();
      if (std::find(labels.begin(), labels.end(), l) == labels.end()) labels.push_back(l);
    }
  }
  if (labels.empty()) return "";
  std::ostringstream o;
  const bool rmse = what == "rmse";
  o << "| mesh |" << (rmse ? " MC-16 | MC-64 |" : "");
  for (const std::string& l : labels) o << ' ' << l << " |";
  o << "\n|---|" << (rmse ? "---:|---:|" : "");
  for (size_t i = 0; i < labels.size(); ++i) o << "---:|";
  o << '\n';
  for (const nlohmann::json& s : summaries) {
    if (!s.contains("sweep")) continue;
    o << "| " << s.at("mesh").at("name").get<std::string>() << " |";
    const nlohmann::json& h = s.at("headline");
    const double mc16 = json_mc_at(h, 16, "rmse");
    if (rmse)
      o << ' ' << fmt("%.4f", mc16) << " | " << fmt("%.4f", json_mc_at(h, 64, "rmse")) << " |";
    for (const std::string& l : labels) {
      std::string cell = "-";
      for (const auto& c : s.at("sweep")) {
        if (c.at("group") != "candidate defaults" || c.at("label") != l) continue;
        if (rmse) {
          const double e = c.at("far").at("rmse").get<double>();
          cell = fmt("%.4f", e);
          if (e <= mc16) cell = "**" + cell + "**";
        } else if (what == "size") {
          cell = fmt("%.0f", c.at("bytes").get<double>() / 1024.0);
        } else {
          cell = fmt("%.0f", c.at("far").at("ns").get<double>());
        }
      }
      o << ' ' << cell << " |";
    }
    o << '\n';
  }
  return o.str();
}

}  // namespace pcso::eval
