#include "bake.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "atomic_file.h"
#include "coverage_rasterizer.h"
#include "in_arena.h"
#include "mesh_loader.h"
#include "pcso_writer.h"
#include "planes.h"
#include "pyramid.h"
#include "text_scan.h"
#include "triangle_tree.h"

namespace pcso {
namespace {

constexpr uint32_t kMaxLevels = 24;

// The deepest node a hierarchical bake makes (the root at depth 0); libimpostor opens trees
// up to 64 deep.
constexpr uint32_t kMaxTreeDepth = 48;

// The .pcso format stores floats: coordinates up to 1e18 keep every derived quantity (plane
// coordinates, texel grids, covered areas up to (2e18)^2, a query's squared widths) finite.
constexpr double kMaxCoordinate = 1e18;

void check_settings(const BakeSettings& s) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("bake settings: " + what); };
  if (s.planes < 1 || s.planes > 1024)
    bad("planes must be in [1, 1024], got " + std::to_string(s.planes));
  if (s.resolution < 4 || s.resolution > 8192) {
    bad("resolution must be in [4, 8192], got " + std::to_string(s.resolution));
  }
  if (s.levels > kMaxLevels) bad("levels must be at most 24, got " + std::to_string(s.levels));
  if (s.supersample < 1 || s.supersample > 256) {
    bad("supersample must be in [1, 256], got " + std::to_string(s.supersample));
  }
  if (!pcso_encoding_is_known(s.encoding)) bad("unknown encoding " + std::to_string(s.encoding));
  if (!(s.sigma_scale > 0.0f && s.sigma_scale <= 4.0f)) bad("sigma scale must be in (0, 4]");
  if (s.max_depth > kMaxTreeDepth) {
    bad("max depth must be at most " + std::to_string(kMaxTreeDepth) + ", got " +
        std::to_string(s.max_depth));
  }
  if (!(s.cutover_fraction > 0.0f && s.cutover_fraction <= 4.0f))
    bad("cut-over fraction must be in (0, 4]");
}

void copy_string(char* dst, size_t size, const std::string& src) {
  std::memset(dst, 0, size);
  std::memcpy(dst, src.data(), std::min(size - 1, src.size()));
}

}  // namespace

uint32_t default_level_count(uint32_t resolution) {
  // The top level's blur radius 2^(L-2) level-0 texels reaches the longer side of the extent:
  // a shaft as wide as the object itself still finds a level.
  uint32_t levels = 2;
  while ((uint64_t(1) << (levels - 2)) < resolution && levels < kMaxLevels) ++levels;
  return levels;
}

namespace {

// The runtime blends a node's answer with its children's from PCSO_CUTOVER_BAND of its cut-over
// radius up (pcso_format.h), so a node keeps every level down to that radius.
constexpr double kCutoverBand = PCSO_CUTOVER_BAND;

// Level-0 texels along the longer side of a node's extent. A leaf keeps the root's texel
// size (its resolution shrinks with its diagonal). An interior node answers only shafts at
// least kCutoverBand c wide, so its texel is half of that (the narrowest shaft it answers
// reads level 2); a bake of one node is `resolution` itself.
uint32_t node_resolution(const BakeSettings& s, const TriangleTree& tree, const TriangleNode& n,
                         double root_diagonal) {
  if (tree.nodes.size() == 1) return s.resolution;
  const double diagonal = length(n.bbox_max - n.bbox_min);
  const double ratio = root_diagonal > 0 ? diagonal / root_diagonal : 1.0;
  double r = std::ceil(s.resolution * ratio);
  if (n.child_count != 0) r = std::min(r, std::ceil(2.0 / (kCutoverBand * s.cutover_fraction)));
  return static_cast<uint32_t>(std::clamp(r, 4.0, double(s.resolution)));
}

// Rasterizer sub-rows per texel of an interior node. Its coarsest answer reads level 2, a blur
// of radius two texels, so a coverage error of 1/4 per texel along v averages out; and the
// rasterizer's cost per small triangle is the sub-rows it crosses, so interior nodes, which
// see every triangle again at each depth, cost a fraction of the leaves.
constexpr uint32_t kInteriorSupersample = 4;

// What one node's bake needs, set up before the per-plane work.
struct NodeJob {
  Mesh own;  // its triangles (unused by node 0, which reads the whole mesh)
  uint32_t resolution = 0, levels = 0;
  std::vector<CoverageImage> level0;  // per plane
};

// The node's rasterizer sub-rows per texel (see kInteriorSupersample).
uint32_t node_supersample(const BakeSettings& s, const TriangleNode& n) {
  return n.child_count == 0 ? s.supersample : std::min(s.supersample, kInteriorSupersample);
}

// The depth channel of one plane of a node (BakedPlane::depth) from its triangles and its
// level-0 coverage, which weighs the depth moments: only the levels the file's depth channel
// holds (the others stay empty).
void bake_plane_depth(const Mesh& triangles, const BakedNode& node, const CoverageImage& coverage0,
                      uint32_t supersample, float sigma_scale, BakedPlane& bp) {
  const uint32_t count = static_cast<uint32_t>(bp.levels.size());
  const uint32_t levels = node.level_begin + count;
  const uint32_t first = std::max<uint32_t>(node.level_begin, PCSO_DEPTH_LEVEL_BEGIN);
  const CoverageImage moment0 =
      rasterize_depth_moment(triangles, node.center, bp.frame, coverage0, supersample);
  bp.depth.assign(count, CoverageImage{});
  bp.depth_payloads.clear();
  bp.depth_as_texels = false;
  tbb::parallel_for(std::min(first, levels), levels, [&](uint32_t l) {
    bp.depth[l - node.level_begin] =
        depth_level(moment0, bp.levels[l - node.level_begin].image, l, sigma_scale);
  });
}

}  // namespace

BakedImpostor bake_nodes(const LoadedMesh& loaded, const BakeSettings& settings) {
  check_settings(settings);
  const Mesh& mesh = loaded.mesh;
  if (mesh.triangles.empty()) throw InputError(loaded.source_name + ": no triangles to bake");

  const TriangleTree tree = split_triangles(mesh, settings.leaf_triangles, settings.max_depth);
  const TriangleNode& top = tree.nodes[0];
  const Vec3 lo = top.bbox_min, hi = top.bbox_max;
  const double magnitude = std::max({std::fabs(lo.x), std::fabs(lo.y), std::fabs(lo.z),
                                     std::fabs(hi.x), std::fabs(hi.y), std::fabs(hi.z)});
  if (!(magnitude <= kMaxCoordinate)) {
    throw InputError(loaded.source_name + ": a vertex coordinate of magnitude " +
                     detail::format_number(magnitude) +
                     " is beyond the 1e18 that .pcso floats hold");
  }
  BakedImpostor imp;
  imp.sigma_scale = settings.sigma_scale;
  const std::vector<PlaneFrame> frames = make_planes(settings.planes);
  imp.covering_similarity = covering_similarity(frames);
  const size_t N = tree.nodes.size(), P = frames.size();
  const double root_diagonal = length(hi - lo);
  imp.nodes.resize(N);
  std::vector<NodeJob> jobs(N);
  for (size_t n = 0; n < N; ++n) {
    const TriangleNode& tn = tree.nodes[n];
    BakedNode& node = imp.nodes[n];
    node.bbox_min = tn.bbox_min;
    node.bbox_max = tn.bbox_max;
    node.center = (tn.bbox_min + tn.bbox_max) * 0.5;
    node.first_child = tn.first_child;
    node.child_count = tn.child_count;
    node.triangle_count = tn.end - tn.begin;
    if (tn.child_count != 0) {
      node.cutover_radius = settings.cutover_fraction * length(tn.bbox_max - tn.bbox_min);
    }
    node.planes.resize(P);
    jobs[n].resolution = node_resolution(settings, tree, tn, root_diagonal);
    jobs[n].levels = settings.levels ? settings.levels : default_level_count(jobs[n].resolution);
    jobs[n].level0.resize(P);
  }

  // Every (node, plane) and then every (node, plane, level) is computed by one task in a
  // fixed order, so the bytes do not depend on the thread count.
  auto work = [&] {
    tbb::parallel_for(size_t(1), N, [&](size_t n) {
      jobs[n].own = sub_mesh(mesh, tree.order, tree.nodes[n].begin, tree.nodes[n].end);
    });
    tbb::parallel_for(size_t(0), N * P, [&](size_t i) {
      const size_t n = i / P, p = i % P;
      BakedPlane& bp = imp.nodes[n].planes[p];
      bp.frame = frames[p];
      CoverageImage& l0 = jobs[n].level0[p];
      const Mesh& own = n == 0 ? mesh : jobs[n].own;
      l0 = rasterize_coverage(own, imp.nodes[n].center, bp.frame, jobs[n].resolution,
                              node_supersample(settings, tree.nodes[n]));
      double sum = 0;
      for (float c : l0.texels) sum += c;
      bp.covered_area = sum * l0.texel_size * l0.texel_size;
    });
    // An interior node keeps its levels from the finest one whose blur radius, on every
    // plane, is still at most kCutoverBand c (the narrowest shaft it answers).
    for (size_t n = 0; n < N; ++n) {
      BakedNode& node = imp.nodes[n];
      if (node.child_count == 0) continue;
      uint32_t begin = jobs[n].levels - 1;
      for (const CoverageImage& l0 : jobs[n].level0) {
        uint32_t l = 0;
        while (l + 1 < jobs[n].levels &&
               level_radius_texels(l + 1) * l0.texel_size <= kCutoverBand * node.cutover_radius)
          ++l;
        begin = std::min(begin, l);
      }
      node.level_begin = begin;
    }
    tbb::parallel_for(size_t(0), N * P, [&](size_t i) {
      const size_t n = i / P, p = i % P;
      BakedNode& node = imp.nodes[n];
      BakedPlane& bp = node.planes[p];
      const uint32_t count = jobs[n].levels - node.level_begin;
      bp.levels.resize(count);
      bp.encodings.assign(count, settings.encoding);
      if (node.level_begin == 0) bp.levels[0].image = std::move(jobs[n].level0[p]);
      const CoverageImage& l0 = node.level_begin == 0 ? bp.levels[0].image : jobs[n].level0[p];
      tbb::parallel_for(std::max(node.level_begin, 1u), jobs[n].levels, [&](uint32_t l) {
        bp.levels[l - node.level_begin] = blur_level(l0, l, settings.sigma_scale);
      });
      if (settings.depth) {
        bake_plane_depth(n == 0 ? mesh : jobs[n].own, node, l0,
                         node_supersample(settings, tree.nodes[n]), settings.sigma_scale, bp);
      }
    });
  };
  in_arena(settings.threads, work);

  pcso_bake_info& info = imp.bake_info;
  copy_string(info.source_name, sizeof info.source_name, loaded.source_name);
  info.source_hash = loaded.source_hash;
  info.triangle_count = mesh.triangles.size();
  info.degenerate_count = loaded.stats.degenerate_dropped;
  info.skipped_primitives = loaded.stats.primitives_skipped;
  info.setting_planes = settings.planes;
  info.setting_resolution = settings.resolution;
  info.setting_levels = jobs[0].levels;
  info.setting_encoding = settings.encoding;
  info.setting_supersample = settings.supersample;
  copy_string(info.tool_version, sizeof info.tool_version,
              std::string("pcso ") + PCSO_VERSION_STRING);
  return imp;
}

void add_depth(const LoadedMesh& loaded, const BakeSettings& settings, BakedImpostor& imp) {
  check_settings(settings);
  const Mesh& mesh = loaded.mesh;
  const TriangleTree tree = split_triangles(mesh, settings.leaf_triangles, settings.max_depth);
  const size_t N = tree.nodes.size(), P = imp.nodes.empty() ? 0 : imp.nodes[0].planes.size();
  if (imp.nodes.size() != N) {
    throw std::invalid_argument("add_depth: the impostor is not a bake of this mesh and settings");
  }
  const double root_diagonal = length(tree.nodes[0].bbox_max - tree.nodes[0].bbox_min);
  std::vector<Mesh> own(N);  // each node's triangles (node 0 reads the whole mesh)
  in_arena(settings.threads, [&] {
    tbb::parallel_for(size_t(1), N, [&](size_t n) {
      own[n] = sub_mesh(mesh, tree.order, tree.nodes[n].begin, tree.nodes[n].end);
    });
    tbb::parallel_for(size_t(0), N * P, [&](size_t i) {
      const size_t n = i / P, p = i % P;
      const TriangleNode& tn = tree.nodes[n];
      BakedNode& node = imp.nodes[n];
      BakedPlane& bp = node.planes[p];
      const Mesh& triangles = n == 0 ? mesh : own[n];
      const uint32_t supersample = node_supersample(settings, tn);
      // The depth moments are weighted by the level-0 coverage, which a node that stores no
      // level 0 (an interior node of a tree) rasterizes again, exactly as its bake did.
      const CoverageImage l0 =
          node.level_begin == 0
              ? CoverageImage{}
              : rasterize_coverage(triangles, node.center, bp.frame,
                                   node_resolution(settings, tree, tn, root_diagonal), supersample);
      bake_plane_depth(triangles, node, node.level_begin == 0 ? bp.levels[0].image : l0,
                       supersample, settings.sigma_scale, bp);
    });
  });
}

std::vector<uint8_t> bake_impostor(const LoadedMesh& loaded, const BakeSettings& settings) {
  return serialize_pcso(bake_nodes(loaded, settings), settings.format_major);
}

BakeReport bake_file(const std::string& mesh_path, const std::string& out_path,
                     const BakeSettings& settings, const ImpostorBaker& baker) {
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh loaded = load_mesh(mesh_path, settings.load_limits);
  const double load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  BakeReport report = bake_mesh_file(loaded, mesh_path, out_path, settings, baker);
  report.seconds += load_seconds;
  return report;
}

BakeReport bake_mesh_file(const LoadedMesh& mesh, const std::string& input_name,
                          const std::string& out_path, const BakeSettings& settings,
                          const ImpostorBaker& baker) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<uint8_t> bytes;
  try {
    bytes = baker ? baker(mesh, settings) : bake_impostor(mesh, settings);
  } catch (const std::invalid_argument& e) {  // settings, or what the chosen format cannot hold
    throw std::invalid_argument(input_name + ": " + e.what());
  }
  write_file_atomic(out_path, bytes);
  return bake_report(
      input_name, out_path, mesh, settings, bytes,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

BakeReport bake_report(const std::string& mesh_path, const std::string& out_path,
                       const LoadedMesh& mesh, const BakeSettings& settings,
                       const std::vector<uint8_t>& bytes, double seconds) {
  BakeReport r;
  r.input = mesh_path;
  r.output = out_path;
  r.triangles = mesh.mesh.triangles.size();
  r.degenerate = mesh.stats.degenerate_dropped;
  r.skipped_primitives = mesh.stats.primitives_skipped;
  r.planes = settings.planes;
  r.levels = settings.levels ? settings.levels : default_level_count(settings.resolution);
  r.bytes = bytes.size();
  pcso_file_header header;
  std::memcpy(&header, bytes.data(), sizeof header);
  r.covering_similarity = header.covering_similarity;
  r.seconds = seconds;
  return r;
}

}  // namespace pcso
