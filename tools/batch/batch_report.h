// What a batch tells its users: the JSON report for machines, and for people a progress line
// while it runs and a summary table at the end.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "batch.h"
#include "shard.h"

namespace pcso::batch {

// The report: {"tool", "shard": {index, count, source}, "jobs", "threads",
// "assets": [{input, relative, output, exr?, status, reason, error, triangles, bytes,
// seconds}], "totals": {assets, baked, up_to_date, failed, triangles, bytes_written,
// bytes_total, temporaries_removed, seconds, assets_per_second}}. `error` is null unless
// the asset failed; docs/batch.md describes every field.
nlohmann::ordered_json report_json(const BatchResult& result, const Shard& shard);

// Writes report_json() to `path` atomically (a reader polling the file never sees half a
// report). Throws std::runtime_error.
void write_report(const std::string& path, const BatchResult& result, const Shard& shard);

// "1m05s", "3.2s", "2h03m": short durations for the progress line.
std::string format_duration(double seconds);

// One terminal line, at most `width` columns:
// "[########......]  41/120  3.4 assets/s  ETA 23s  trees/oak.obj".
std::string progress_line(size_t done, size_t total, double elapsed_seconds,
                          const std::string& last, size_t width);

// The summary table printed at the end: counts, triangles and bytes per status, assets per
// second, and the failed assets with their errors.
std::string summary_table(const BatchResult& result, const Shard& shard);

}  // namespace pcso::batch
