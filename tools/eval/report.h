// What `pcso eval` writes: the console tables, the per-query CSV, summary.json and the
// Markdown tables of docs/results.md (collected from several runs' summary.json).
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chart.h"
#include "evaluation.h"

namespace pcso::eval {

// Two tables: accuracy and speed per row, then the Monte Carlo curve per row.
void print_tables(std::FILE* out, const std::vector<Row>& rows);

// Several impostors (or samplings) on the same queries, as one markdown table: per row of
// rows[0] (regime and kind), Monte Carlo's RMSE at 16 and 64 rays, then RMSE and bias of
// each; rows[i] are summarize()'s rows of the impostor named names[i].
void print_variant_table(std::FILE* out, const std::vector<std::string>& names,
                         const std::vector<std::vector<Row>>& rows);

// One line per query: inputs, regime, kind, reference and its standard error, the impostor's
// value, error and flags. Throws std::runtime_error when the file cannot be written.
void write_queries_csv(const std::string& path, const GroundTruthSet& set,
                       const ImpostorResult& result);

nlohmann::json row_json(const Row& row);
nlohmann::json calibration_json(const Calibration& c);

// The calibration of the predicted errors per row: share of errors within 1 and 2 sigma, the
// RMSE against the mean and RMS sigma.
void print_calibration(std::FILE* out, const std::vector<Row>& rows);
// The reliability chart (chart.h) of the rows' calibration bins, one series per row.
bool write_reliability_chart(const std::vector<Row>& rows, const std::string& title,
                             const std::string& dir, const std::string& stem, std::string* error);
// The calibration rows of a summary.json ("calibration"), as a Markdown table.
std::string markdown_calibration_table(const nlohmann::json& summary);
nlohmann::json config_json(const ConfigResult& r);
// Every query setting by the names the command-line options use ("footprint", "nearest",
// "above-threshold", ...); the similarity threshold as given (IMP_SIMILARITY_AUTO is -1).
nlohmann::json query_config_json(const imp_query_config& q);

// "culled|no_candidate|..." for a flag set ("" for none).
std::string flag_names(uint32_t flags);

// A one-line description of this machine (CPU model and core count, from /proc/cpuinfo).
std::string machine_description();

// Markdown tables for docs/results.md from the summary.json of several `pcso eval` runs:
// the far-field comparison across meshes, and the per-regime breakdown of each run.
std::string markdown_far_field_table(const std::vector<nlohmann::json>& summaries);
std::string markdown_regime_table(const nlohmann::json& summary);
std::string markdown_sweep_table(const nlohmann::json& summary);
// The "candidate defaults" sweep group across meshes: one row per mesh, one column per
// configuration; `what` is "rmse" (far p2c+c2c, with Monte Carlo's 16 and 64 rays), "size"
// (KiB) or "ns" (per query). Runs without that group are left out.
std::string markdown_candidates_table(const std::vector<nlohmann::json>& summaries,
                                      const std::string& what);

}  // namespace pcso::eval
