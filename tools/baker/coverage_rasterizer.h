// Level 0 of a cross-section pyramid: the orthographic silhouette of a mesh seen along a
// plane normal, as per-texel coverage (the fraction of the texel's area inside the
// projected mesh), over the tight 2D bounding box of the silhouette.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh.h"
#include "planes.h"

namespace pcso {

// A grid of coverage values on a plane. Texel (i, j) covers plane coordinates
// [origin_u + i * texel_size, +texel_size] x [origin_v + j * texel_size, +texel_size].
struct CoverageImage {
  uint32_t width = 0, height = 0;
  double origin_u = 0, origin_v = 0;
  double texel_size = 0;
  std::vector<float> texels;  // row-major, row j at [j * width, (j + 1) * width)

  float at(uint32_t i, uint32_t j) const { return texels[size_t(j) * width + i]; }
};

// Rasterizes the union of the projected triangles. The tight extent's longer side gets
// `resolution` texels (square texels). Coverage is exact along u (each sub-row's spans are
// merged analytically) and sampled at `supersample` evenly spaced sub-rows per texel along v,
// so the error per texel is at most 1/supersample, only where edges run nearly along u.
CoverageImage rasterize_coverage(const Mesh& mesh, Vec3 center, const PlaneFrame& plane,
                                 uint32_t resolution, uint32_t supersample);

// The depth moment of the same grid as `coverage` (rasterize_coverage's output for this mesh,
// centre and plane): per texel, its coverage times the mean depth of its occluders along the
// plane normal, in length units from `center`. The mean is over point samples (the coverage's
// sub-rows, 8 sub-columns per texel) of the middle of the nearest and farthest surface each
// sample meets. Blurred like coverage and divided by the blurred coverage (depth_level,
// pyramid.h), it gives the coverage-weighted mean depth of every level.
CoverageImage rasterize_depth_moment(const Mesh& mesh, Vec3 center, const PlaneFrame& plane,
                                     const CoverageImage& coverage, uint32_t supersample);

}  // namespace pcso
