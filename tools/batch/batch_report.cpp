#include "batch_report.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "atomic_file.h"

namespace pcso::batch {
namespace {

std::string printf_string(const char* format, ...) __attribute__((format(printf, 1, 2)));

std::string printf_string(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}

double rate(size_t assets, double seconds) {
  return seconds > 0 ? double(assets) / seconds : 0;
}

std::string human_bytes(uint64_t bytes) {
  if (bytes < 1024) return std::to_string(bytes) + " B";
  const char* units[] = {"KiB", "MiB", "GiB", "TiB"};
  double v = double(bytes) / 1024;
  size_t u = 0;
  while (v >= 1024 && u + 1 < sizeof units / sizeof units[0]) {
    v /= 1024;
    ++u;
  }
  return printf_string("%.1f %s", v, units[u]);
}

}  // namespace

nlohmann::ordered_json report_json(const BatchResult& result, const Shard& shard) {
  nlohmann::ordered_json assets = nlohmann::ordered_json::array();
  for (const AssetResult& r : result.assets) {
    nlohmann::ordered_json a;
    a["input"] = r.input;
    a["relative"] = r.relative;
    a["output"] = r.output;
    if (!r.exr.empty()) a["exr"] = r.exr;
    a["status"] = status_name(r.status);
    a["reason"] = r.reason;
    a["error"] = r.status == AssetStatus::kFailed ? nlohmann::ordered_json(r.error) : nullptr;
    a["triangles"] = r.triangles;
    a["bytes"] = r.bytes;
    a["format"] = r.format.empty() ? nullptr : nlohmann::ordered_json(r.format);
    a["encoding"] = r.encoding.empty() ? nullptr : nlohmann::ordered_json(r.encoding);
    if (r.status == AssetStatus::kBaked) {
      a["depth"] = eval::depth_choice_json<nlohmann::ordered_json>(r.depth);
    }
    a["seconds"] = r.seconds;
    assets.push_back(std::move(a));
  }
  return {{"tool", std::string("pcso ") + PCSO_VERSION_STRING},
          {"shard", {{"index", shard.index}, {"count", shard.count}, {"source", shard.source}}},
          {"jobs", result.jobs},
          {"threads", result.threads},
          {"assets", std::move(assets)},
          {"totals",
           {{"assets", result.assets.size()},
            {"baked", result.baked},
            {"up_to_date", result.up_to_date},
            {"failed", result.failed},
            {"triangles", result.triangles},
            {"bytes_written", result.bytes_written},
            {"bytes_total", result.bytes_total},
            {"temporaries_removed", result.temporaries_removed},
            {"seconds", result.seconds},
            {"assets_per_second", rate(result.assets.size(), result.seconds)}}}};
}

void write_report(const std::string& path, const BatchResult& result, const Shard& shard) {
  const std::string text = report_json(result, shard).dump(2) + "\n";
  write_file_atomic(path, text.data(), text.size());
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 10) return printf_string("%.1fs", seconds);
  const long s = std::lround(seconds);
  if (s < 60) return printf_string("%lds", s);
  if (s < 3600) return printf_string("%ldm%02lds", s / 60, s % 60);
  return printf_string("%ldh%02ldm", s / 3600, (s % 3600) / 60);
}

std::string progress_line(size_t done, size_t total, double elapsed_seconds,
                          const std::string& last, size_t width) {
  constexpr size_t kBar = 24;
  const double fraction = total ? double(done) / double(total) : 1.0;
  const size_t filled = std::min(kBar, size_t(fraction * kBar));
  const double per_second = rate(done, elapsed_seconds);
  const std::string eta = done == total    ? "done"
                          : per_second > 0 ? format_duration(double(total - done) / per_second)
                                           : "?";
  std::string line =
      "[" + std::string(filled, '#') + std::string(kBar - filled, '.') + "] " +
      printf_string("%zu/%zu  %.1f assets/s  ETA %s", done, total, per_second, eta.c_str());
  if (!last.empty() && line.size() + 2 < width) {
    std::string name = last;
    const size_t room = width - line.size() - 2;
    // Keep the end of a long path: the file name says more than the top directories.
    if (name.size() > room) name = "..." + name.substr(name.size() - (room > 3 ? room - 3 : 0));
    line += "  " + name;
  }
  if (line.size() > width) line.resize(width);
  return line;
}

std::string summary_table(const BatchResult& result, const Shard& shard) {
  size_t count[3] = {result.baked, result.up_to_date, result.failed};
  uint64_t triangles[3] = {0, 0, 0}, bytes[3] = {0, 0, 0};
  for (const AssetResult& r : result.assets) {
    const int k = int(r.status);
    triangles[k] += r.triangles;
    bytes[k] += r.bytes;
  }
  std::string out =
      printf_string("%-12s %8s %14s %14s\n", "status", "assets", "triangles", "bytes");
  const AssetStatus order[3] = {AssetStatus::kBaked, AssetStatus::kUpToDate, AssetStatus::kFailed};
  for (AssetStatus s : order) {
    const int k = int(s);
    out += printf_string("%-12s %8zu %14llu %14llu\n", status_name(s), count[k],
                         (unsigned long long)triangles[k], (unsigned long long)bytes[k]);
  }
  out +=
      printf_string("%-12s %8zu %14llu %14llu\n", "total", result.assets.size(),
                    (unsigned long long)result.triangles, (unsigned long long)result.bytes_total);
  out += printf_string("%zu assets in %s (%.2f assets/s, %u jobs, %u threads)",
                       result.assets.size(), format_duration(result.seconds).c_str(),
                       rate(result.assets.size(), result.seconds), result.jobs, result.threads);
  if (shard.count > 1) out += printf_string(", shard %u/%u", shard.index, shard.count);
  out += "; " + human_bytes(result.bytes_written) + " written";
  if (result.temporaries_removed) {
    out += printf_string("; %zu stale temporaries removed", result.temporaries_removed);
  }
  out += "\n";
  if (result.failed) {
    out += "failed:\n";
    for (const AssetResult& r : result.assets) {
      if (r.status == AssetStatus::kFailed) out += "  " + r.input + ": " + r.error + "\n";
    }
  }
  return out;
}

}  // namespace pcso::batch
