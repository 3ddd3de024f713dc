#include "bake.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "atomic_file.h"
#include "coverage_rasterizer.h"
#include "mesh_loader.h"
#include "pcso_writer.h"
#include "planes.h"
#include "pyramid.h"
#include "text_scan.h"

namespace pcso {
namespace {

constexpr uint32_t kMaxLevels = 24;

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
  if (pcso_encoding_texel_bytes(s.encoding) == 0)
    bad("unknown encoding " + std::to_string(s.encoding));
  if (!(s.sigma_scale > 0.0f && s.sigma_scale <= 4.0f)) bad("sigma scale must be in (0, 4]");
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

std::vector<uint8_t> bake_impostor(const LoadedMesh& loaded, const BakeSettings& settings) {
  check_settings(settings);
  const Mesh& mesh = loaded.mesh;
  if (mesh.triangles.empty()) throw InputError(loaded.source_name + ": no triangles to bake");

  BakedImpostor imp;
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const auto& t : mesh.triangles) {
    for (uint32_t k : t) {
      const Vec3 p = mesh.positions[k];
      lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
      hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
  }
  const double magnitude = std::max({std::fabs(lo.x), std::fabs(lo.y), std::fabs(lo.z),
                                     std::fabs(hi.x), std::fabs(hi.y), std::fabs(hi.z)});
  if (!(magnitude <= kMaxCoordinate)) {
    throw InputError(loaded.source_name + ": a vertex coordinate of magnitude " +
                     detail::format_number(magnitude) +
                     " is beyond the 1e18 that .pcso floats hold");
  }
  imp.nodes.resize(1);
  BakedNode& root = imp.nodes[0];
  root.bbox_min = lo;
  root.bbox_max = hi;
  root.center = (lo + hi) * 0.5;
  root.triangle_count = mesh.triangles.size();
  imp.sigma_scale = settings.sigma_scale;

  const std::vector<PlaneFrame> frames = make_planes(settings.planes);
  imp.covering_similarity = covering_similarity(frames);
  const uint32_t levels =
      settings.levels ? settings.levels : default_level_count(settings.resolution);
  root.planes.resize(frames.size());

  // Planes and levels are independent; each output is computed by one task in a fixed
  // order, so the bytes do not depend on the thread count.
  auto work = [&] {
    tbb::parallel_for(size_t(0), frames.size(), [&](size_t p) {
      BakedPlane& bp = root.planes[p];
      bp.frame = frames[p];
      bp.levels.resize(levels);
      bp.encodings.assign(levels, settings.encoding);
      bp.levels[0].image = rasterize_coverage(mesh, root.center, bp.frame, settings.resolution,
                                              settings.supersample);
      const CoverageImage& l0 = bp.levels[0].image;
      double sum = 0;
      for (float c : l0.texels) sum += c;
      bp.covered_area = sum * l0.texel_size * l0.texel_size;
      tbb::parallel_for(uint32_t(1), levels, [&](uint32_t l) {
        bp.levels[l] = blur_level(l0, l, settings.sigma_scale);
      });
    });
  };
  if (settings.threads > 0) {
    tbb::task_arena arena(settings.threads);
    arena.execute(work);
  } else {
    work();
  }

  pcso_bake_info& info = imp.bake_info;
  copy_string(info.source_name, sizeof info.source_name, loaded.source_name);
  info.source_hash = loaded.source_hash;
  info.triangle_count = mesh.triangles.size();
  info.degenerate_count = loaded.stats.degenerate_dropped;
  info.skipped_primitives = loaded.stats.primitives_skipped;
  info.setting_planes = settings.planes;
  info.setting_resolution = settings.resolution;
  info.setting_levels = levels;
  info.setting_encoding = settings.encoding;
  info.setting_supersample = settings.supersample;
  copy_string(info.tool_version, sizeof info.tool_version,
              std::string("pcso ") + PCSO_VERSION_STRING);
  return serialize_pcso(imp);
}

BakeReport bake_file(const std::string& mesh_path, const std::string& out_path,
                     const BakeSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh loaded = load_mesh(mesh_path, settings.load_limits);
  const double load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  BakeReport report = bake_mesh_file(loaded, mesh_path, out_path, settings);
  report.seconds += load_seconds;
  return report;
}

BakeReport bake_mesh_file(const LoadedMesh& mesh, const std::string& input_name,
                          const std::string& out_path, const BakeSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<uint8_t> bytes = bake_impostor(mesh, settings);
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
