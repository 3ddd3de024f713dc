// The project's procedural sample assets (samples/assets) for the renderers that draw them.
#pragma once

#include <filesystem>

namespace pcso::samples {

// Runs pcso-make-samples (the one source of the sample assets) into `dir` unless `dir` holds
// its tree.obj already; returns `dir`. Throws std::runtime_error when the generator is not
// built or fails.
std::filesystem::path ensure_sample_assets(const std::filesystem::path& dir);

}  // namespace pcso::samples
