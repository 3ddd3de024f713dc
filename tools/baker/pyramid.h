// The cross-section pyramid of one plane: level 0 (the silhouette) and its blurred,
// padded and downsampled copies, following the kernel rule PCSO_KERNEL_GAUSS_POW2 of
// format/SPEC.md.
#pragma once

#include <cstdint>
#include <vector>

#include "coverage_rasterizer.h"

namespace pcso {

struct PyramidLevel {
  CoverageImage image;
  double blur_radius = 0;  // world units, R_i * level-0 texel size (0 at level 0)
  double sigma = 0;        // world units
};

// Blur radius R_i of level i in level-0 texels: 0, 1, 2, 4, 8, ...
inline double level_radius_texels(uint32_t level) {
  return level == 0 ? 0.0 : static_cast<double>(uint64_t(1) << (level - 1));
}

// Level i's texel size in level-0 texels: 1, 1, 1, 2, 4, ... (f = min(1, 1 / 2^(i-2))).
inline uint32_t level_stride(uint32_t level) {
  return level <= 2 ? 1u : (1u << (level - 2));
}

// Level `level` (>= 1) of the pyramid over `level0`: a truncated Gaussian of radius R_i and
// sigma = sigma_scale * R_i, normalised over its taps so it never raises the maximum and,
// at full resolution, conserves the covered area exactly.
PyramidLevel blur_level(const CoverageImage& level0, uint32_t level, double sigma_scale);

// The mean occluder depth of level `level` (>= 0) on the grid of `coverage` (that level of the
// coverage pyramid): the depth moment (rasterize_depth_moment) blurred with the coverage's
// kernel, divided by the blurred coverage; 0 (the plane itself) where nothing is covered.
CoverageImage depth_level(const CoverageImage& moment0, const CoverageImage& coverage,
                          uint32_t level, double sigma_scale);

}  // namespace pcso
