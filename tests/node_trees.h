// Impostor trees made for the tests: each node a real bake (the baker's rasterizer and
// pyramid) of a part of a mesh, so that format-2.0 files with several nodes exist without the
// hierarchical splitter.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "coverage_rasterizer.h"
#include "generated_meshes.h"
#include "pcso_writer.h"
#include "planes.h"
#include "pyramid.h"

namespace pcso::test {

// The node of `mesh` (its box and centre) storing levels [level_begin, level_end) of each
// plane of `frames`, level 0 `resolution` texels across, in `encoding`.
inline BakedNode bake_test_node(const Mesh& mesh, const std::vector<PlaneFrame>& frames,
                                uint32_t resolution, uint32_t level_begin, uint32_t level_end,
                                uint32_t encoding = PCSO_ENCODING_UNORM8) {
  BakedNode node;
  Vec3 lo = mesh.positions.at(0), hi = lo;
  for (const Vec3& p : mesh.positions) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  node.bbox_min = lo;
  node.bbox_max = hi;
  node.center = (lo + hi) * 0.5;
  node.level_begin = level_begin;
  node.triangle_count = mesh.triangles.size();
  for (const PlaneFrame& frame : frames) {
    BakedPlane plane;
    plane.frame = frame;
    const CoverageImage l0 = rasterize_coverage(mesh, node.center, frame, resolution, 4);
    double sum = 0;
    for (float c : l0.texels) sum += c;
    plane.covered_area = sum * l0.texel_size * l0.texel_size;
    for (uint32_t l = level_begin; l < level_end; ++l) {
      PyramidLevel level;
      if (l == 0) {
        level.image = l0;
      } else {
        level = blur_level(l0, l, 0.5);
      }
      plane.levels.push_back(level);
      plane.encodings.push_back(encoding);
    }
    node.planes.push_back(plane);
  }
  return node;
}

inline Mesh merged(const Mesh& a, const Mesh& b) {
  Mesh m = a;
  const uint32_t base = static_cast<uint32_t>(m.positions.size());
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (const auto& t : b.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  return m;
}

// Two spheres side by side (a gap between them): node 0 both, storing only the coarse levels
// [2, levels) with a cut-over radius; nodes 1 and 2 one sphere each, leaves storing every
// level. `planes` plane directions, level 0 `resolution` texels across.
inline BakedImpostor two_sphere_tree(uint32_t planes = 8, uint32_t resolution = 16,
                                     uint32_t levels = 5,
                                     uint32_t encoding = PCSO_ENCODING_UNORM8) {
  const Mesh left = uv_sphere(1.0, {-2, 0, 0}, 8, 16), right = uv_sphere(1.0, {2, 0, 0}, 8, 16);
  const std::vector<PlaneFrame> frames = make_planes(planes);
  BakedImpostor imp;
  imp.covering_similarity = covering_similarity(frames, 2000);
  imp.nodes.push_back(bake_test_node(merged(left, right), frames, resolution, 2, levels, encoding));
  imp.nodes[0].first_child = 1;
  imp.nodes[0].child_count = 2;
  imp.nodes[0].cutover_radius = 0.25;
  imp.nodes.push_back(bake_test_node(left, frames, resolution, 0, levels, encoding));
  imp.nodes.push_back(bake_test_node(right, frames, resolution, 0, levels, encoding));
  imp.bake_info.triangle_count = imp.nodes[0].triangle_count;
  imp.bake_info.setting_planes = planes;
  imp.bake_info.setting_resolution = resolution;
  imp.bake_info.setting_levels = levels;
  imp.bake_info.setting_encoding = encoding;
  imp.bake_info.setting_supersample = 4;
  return imp;
}

}  // namespace pcso::test
