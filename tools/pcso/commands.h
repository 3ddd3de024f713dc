// Sub-commands of `pcso`. Each registers its options on the app and returns the callback's
// exit status through `*status`.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>

#include "bake.h"
#include "config_search.h"
#include "depth_choice.h"

namespace pcso::cli {

void register_bake(CLI::App& app, int* status);
void register_batch(CLI::App& app, int* status);
void register_export_exr(CLI::App& app, int* status);
void register_import_exr(CLI::App& app, int* status);
void register_inspect(CLI::App& app, int* status);
void register_verify(CLI::App& app, int* status);
void register_eval(CLI::App& app, int* status);
void register_query(CLI::App& app, int* status);

// The options of a hierarchical bake (--leaf-triangles, --max-depth, --cutover-fraction),
// for every command that bakes.
void add_hierarchy_options(CLI::App* cmd, BakeSettings& settings);

// --encoding NAME (into `encoding`, "" until given), --format 1|2 (into settings) and --depth /
// --no-depth (into `depth`, automatic until given), for the commands that write files.
void add_encoding_and_format_options(CLI::App* cmd, std::string& encoding, BakeSettings& settings,
                                     eval::DepthMode& depth);

// Sets settings.encoding from `encoding` ("": the default of settings.format_major, see
// default_encoding). False, after printing "COMMAND: error: ..." to stderr, for an unknown name
// or for `depth` on with format 1 (which has no depth channel).
bool resolve_encoding(const char* command, const std::string& encoding, BakeSettings& settings,
                      eval::DepthMode depth = eval::DepthMode::automatic);

// --target-error E|mcN (into `target`, nullopt until given): a far-field RMSE, or N-ray Monte
// Carlo's on the same shafts (N: 1, 4, 16, 64, 256 or 1024), for pcso bake and pcso eval.
CLI::Option* add_target_error_option(CLI::App* cmd, std::optional<eval::TargetError>& target,
                                     const std::string& what);

// True when standard error is a terminal (progress lines are drawn only there).
bool stderr_is_terminal();

}  // namespace pcso::cli
