// The samples' images, written with OpenImageIO (atomically, like every pcso output): linear
// float EXR with named channels, and 8-bit PNG for looking at. This header includes no
// OpenImageIO.
#pragma once

#include <string>
#include <vector>

namespace pcso::samples {

// `pixels` holds channels.size() floats per pixel, row 0 at the top. Throws
// std::runtime_error naming the path.
void write_exr(const std::string& path, int width, int height,
               const std::vector<std::string>& channels, const std::vector<float>& pixels);

// Reads channel `channel` of the EXR at `path`, which must be width x height (a reference
// image written by an earlier run of the same view). Throws std::runtime_error naming the
// path.
std::vector<float> read_exr_channel(const std::string& path, const std::string& channel, int width,
                                    int height);

// `pixels` holds `channels` (1 or 3) floats per pixel in [0, 1] (clamped); `srgb` applies the
// sRGB transfer curve first (for linear radiance).
void write_png(const std::string& path, int width, int height, int channels,
               const std::vector<float>& pixels, bool srgb);

}  // namespace pcso::samples
