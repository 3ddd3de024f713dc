// The default bake's depth choice per mesh (tools/eval/depth_choice.h), and how stable it is in
// the truth's ray count and the shafts' seed (docs/results.md, "Depth where the asset needs
// it"). Not a test: it prints a markdown table.
//
//   build/benchmarks/pcso_depth_choice_table MESH... [--rays 256,512,1024] [--seeds 3]
//                                            [--shafts PER_KIND]
//   build/benchmarks/pcso_depth_choice_table MESH... --mc-check
//
// Per mesh: the default bake (144 planes x 64 texels, bc4) without depth and with it, the
// choice's two figures (far-field RMSE without depth and the 16-ray Monte Carlo budget) for each
// ray count and seed, the choice as the default (512 rays, its own seed) makes it, the bytes of
// the file it writes and of the 1.0 unorm8 bake (format 1, the "Compression" baseline).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "bake.h"
#include "depth_choice.h"
#include "evaluation.h"
#include "ground_truth.h"
#include "mesh_loader.h"

using namespace pcso;

namespace {

// --mc-check: the budget's formula against 16-ray Monte Carlo measured on the check's own
// shafts (fresh samples per timing pass, each shaft's mean squared error), with the same truth.
void mc_check(const std::vector<std::string>& meshes) {
  std::printf("| mesh | budget sqrt(mean(V (1 - V)) / 16) | MC-16 measured |\n|---|---:|---:|\n");
  for (const std::string& path : meshes) {
    const LoadedMesh mesh = load_mesh(path);
    const eval::DepthCheckOptions c;
    const eval::GroundTruth gt(mesh.mesh, 2);
    eval::EvalOptions eo;
    eo.queries.regimes = {eval::Regime::far};
    eo.queries.per_group = c.shafts_per_kind;
    eo.queries.seed = c.seed;
    eo.reference_rays = c.truth_rays;
    eo.mc_rays = {16};
    eo.threads = 2;
    const eval::GroundTruthSet set = eval::build_ground_truth(mesh.mesh, gt, eo);
    double variance = 0, squared = 0;
    size_t n = 0;
    for (const eval::GroundTruthSet::Group& g : set.groups) {
      if (g.kind == eval::Kind::p2p) continue;
      for (size_t i = g.begin; i < g.end; ++i, ++n) {
        const double v = set.reference_value[i];
        variance += v * (1 - v);
        squared += g.mc[0].squared_error[i - g.begin];
      }
    }
    std::printf("| %s | %.4f | %.4f |\n", std::filesystem::path(path).filename().c_str(),
                std::sqrt(variance / double(n) / 16), std::sqrt(squared / double(n)));
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> meshes;
  std::vector<uint32_t> rays = {256, 512, 1024};
  int seeds = 3;
  bool mc = false;
  uint32_t shafts = eval::DepthCheckOptions{}.shafts_per_kind;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--rays" && i + 1 < argc) {
      rays.clear();
      std::stringstream in(argv[++i]);
      for (std::string r; std::getline(in, r, ',');) rays.push_back(uint32_t(std::stoul(r)));
    } else if (a == "--shafts" && i + 1 < argc) {
      shafts = uint32_t(std::stoul(argv[++i]));
    } else if (a == "--mc-check") {
      mc = true;
    } else if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else {
      meshes.push_back(a);
    }
  }
  if (meshes.empty()) {
    std::fprintf(stderr, "usage: %s MESH... [--rays 256,512,1024] [--seeds 3] [--shafts N]\n",
                 argv[0]);
    return 2;
  }
  if (mc) {
    try {
      mc_check(meshes);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
    return 0;
  }
  std::printf("| mesh | no-depth RMSE | budget | decision | file bytes | / 1.0 unorm8 |");
  for (uint32_t r : rays) {
    std::printf(" %u rays, %u shafts: RMSE / budget, %d seeds |", r, 2 * shafts, seeds);
  }
  std::printf("\n|---|---:|---:|---|---:|---:|");
  for (size_t k = 0; k < rays.size(); ++k) std::printf("---|");
  std::printf("\n");
  try {
    for (const std::string& path : meshes) {
      const LoadedMesh mesh = load_mesh(path);
      BakeSettings s;
      s.threads = 2;
      s.depth = false;
      const std::vector<uint8_t> without = bake_impostor(mesh, s);
      const eval::ChosenBake chosen =
          eval::bake_choosing_depth(mesh, s, eval::DepthMode::automatic);
      BakeSettings v1 = s;
      v1.format_major = 1;
      v1.encoding = default_encoding(1);
      const size_t v1_bytes = bake_impostor(mesh, v1).size();
      const eval::DepthChoice& c = chosen.choice;
      std::printf("| %s | %.4f | %.4f | %s | %zu | %.3f |",
                  std::filesystem::path(path).filename().c_str(), c.rmse_without, c.budget,
                  c.depth ? "depth (2.2)" : "no depth (2.1)", chosen.bytes.size(),
                  double(chosen.bytes.size()) / double(v1_bytes));
      for (uint32_t r : rays) {
        std::string cell;
        for (int k = 0; k < seeds; ++k) {
          eval::DepthCheckOptions o;
          o.truth_rays = r;
          o.shafts_per_kind = shafts;
          o.seed = o.seed + uint64_t(k);
          o.threads = 2;
          const eval::DepthChoice d =
              eval::measure_depth_need(mesh, without, imp_query_config_default(), o);
          char buf[64];
          std::snprintf(buf, sizeof buf, "%s%.3f/%.3f%s", k ? ", " : " ", d.rmse_without, d.budget,
                        d.depth ? "+" : "");
          cell += buf;
        }
        std::printf("%s |", cell.c_str());
      }
      std::printf("\n");
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
