// Sub-commands of `pcso`. Each registers its options on the app and returns the callback's
// exit status through `*status`.
#pragma once

#include <CLI/CLI.hpp>

#include "bake.h"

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

// True when standard error is a terminal (progress lines are drawn only there).
bool stderr_is_terminal();

}  // namespace pcso::cli
