// pcso_scene_benchmark: shafts through forests of N instances of the sample tree against
// Embree instanced rays, one thread, fixed seeds. Per N one table row:
//   shaft ns     imp_scene_query_batch, per shaft
//   1-by-1 ns    imp_scene_query, one call per shaft in the set's (random) order: what a
//                caller that asks one shaft at a time pays (no coherent order of the batch)
//   cut ns       imp_scene_query_batch with the opacity cut min_visibility = kCut (the
//                traversal stops once the product falls below it; such answers are below
//                kCut, and at least the full product)
//   ray ns       rtcOccluded1 on a two-level Embree scene (one bottom-level scene of the
//                tree's triangles, N instances), one ray to the light's centre
//   MC16 ns      16 such rays to uniform points of the light's ball (a Monte Carlo estimate)
//   shaft/ray    the median over the repetitions of shaft time / ray time, the two timed
//                back to back in each repetition (so both see the same state of a machine
//                whose clock or load changes between repetitions)
//   flagged      share of shafts with a bit of IMP_FLAG_UNRELIABLE_MASK
//   RMSE         of the shaft answers and of 16-ray Monte Carlo against a 1024-ray Monte Carlo
//                reference, over the first --accuracy shafts
// Times are the minimum over --repetitions runs of the whole set (std::chrono::steady_clock;
// with --cpu-time the thread's CPU time instead, which leaves out the time the thread waits
// for a core on a loaded machine).
//
// The forest: trees on a square grid 1.2 crown widths apart, each moved by up to a quarter
// of the spacing and turned about the up axis at random. The shafts: from ground points
// 3 cm above the ground, uniform over the forest's cells (under and between trees), to a
// sky cluster, a ball of radius 20 at 200 units towards a fixed sun direction.
//
//   pcso_scene_benchmark [--min N] [--max N] [--shafts S] [--accuracy A] [--repetitions R]
//                        [--cpu-time] [--assets DIR] [--pcso TREE.pcso] [--decode]
//   pcso_scene_benchmark --profile forest/N PASSES   (shafts only, for callgrind_per_query.sh)
// --pcso opens an impostor of the tree baked before (e.g. `pcso bake tree.obj -o tree.pcso`,
// the default settings) instead of baking it at start-up; --decode opens it with
// IMP_OPEN_DECODE_BLOCKS (BC4 levels decoded into memory at open).
#include <time.h>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "bake.h"
#include "impostor/impostor.hpp"
#include "mesh_loader.h"
#include "random.h"
#include "ray_scene.h"
#include "sample_assets.h"
#include "vec3.h"

namespace {

namespace fs = std::filesystem;
using pcso::Vec3;
using Clock = std::chrono::steady_clock;

struct Options {
  uint64_t min_instances = 1;
  uint64_t max_instances = 1000000;
  uint32_t shafts = 20000;
  uint32_t accuracy = 1000;
  uint32_t repetitions = 5;
  bool cpu_time = false;  // CLOCK_THREAD_CPUTIME_ID instead of the steady clock
  std::string assets = "scene-benchmark-assets";
  std::string pcso;     // an impostor of the tree baked before, instead of baking it
  bool decode = false;  // IMP_OPEN_DECODE_BLOCKS
  std::string profile;  // forest/N
  int passes = 1;
};

constexpr double kGroundHeight = 0.03;
constexpr double kLightDistance = 200.0;
constexpr double kLightRadius = 20.0;
constexpr uint64_t kSeed = 1;
constexpr float kCut = 0.05f;

Vec3 sun_direction() {  // 50 degrees above the horizon
  const double elevation = 50.0 * pcso::eval::kPi / 180.0, azimuth = 0.6;
  return {std::cos(elevation) * std::cos(azimuth), std::sin(elevation),
          std::cos(elevation) * std::sin(azimuth)};
}

struct Forest {
  std::vector<std::array<float, 12>> transforms;
  std::vector<Vec3> cells;  // the lower corner (x, z) of each tree's grid cell, y = 0
  double spacing = 0;
};

Forest make_forest(uint64_t n, double spacing) {
  Forest f;
  f.spacing = spacing;
  const uint64_t side = static_cast<uint64_t>(std::ceil(std::sqrt(static_cast<double>(n))));
  pcso::eval::Rng rng(pcso::eval::stream_seed(kSeed, n, 1));
  for (uint64_t i = 0; i < n; ++i) {
    const Vec3 cell{static_cast<double>(i % side) * spacing, 0,
                    static_cast<double>(i / side) * spacing};
    const double x = cell.x + spacing * (0.5 + rng.uniform(-0.25, 0.25));
    const double z = cell.z + spacing * (0.5 + rng.uniform(-0.25, 0.25));
    const double angle = rng.uniform(0, 2 * pcso::eval::kPi);
    const float c = static_cast<float>(std::cos(angle)), s = static_cast<float>(std::sin(angle));
    f.transforms.push_back(
        {c, 0, s, static_cast<float>(x), 0, 1, 0, 0, -s, 0, c, static_cast<float>(z)});
    f.cells.push_back(cell);
  }
  return f;
}

// A shaft's two ends: the ground point and the light ball's centre.
struct Query {
  Vec3 a, b;
};

std::vector<Query> make_queries(const Forest& f, uint32_t count) {
  pcso::eval::Rng rng(pcso::eval::stream_seed(kSeed, f.cells.size(), 2));
  const Vec3 sun = sun_direction();
  std::vector<Query> out;
  for (uint32_t i = 0; i < count; ++i) {
    const Vec3 cell = f.cells[rng.index(f.cells.size())];
    const Vec3 a{cell.x + rng.uniform() * f.spacing, kGroundHeight,
                 cell.z + rng.uniform() * f.spacing};
    out.push_back({a, a + sun * kLightDistance});
  }
  return out;
}

std::vector<imp_shaft> make_shafts(const std::vector<Query>& queries) {
  std::vector<imp_shaft> out;
  for (const Query& q : queries) {
    out.push_back(impostor::Shaft::point_to_sphere(
        {static_cast<float>(q.a.x), static_cast<float>(q.a.y), static_cast<float>(q.a.z)},
        {static_cast<float>(q.b.x), static_cast<float>(q.b.y), static_cast<float>(q.b.z)},
        static_cast<float>(kLightRadius)));
  }
  return out;
}

// The fraction of `n` rays from a to uniform points of the light's ball that nothing blocks.
double monte_carlo(const pcso::samples::InstancedRayScene& rays, const Query& q, uint32_t n,
                   pcso::eval::Rng& rng) {
  uint32_t unblocked = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 to = q.b + pcso::eval::uniform_in_ball(rng) * kLightRadius - q.a;
    const double d = pcso::length(to);
    unblocked += rays.occluded(q.a, to * (1 / d), 0.0, d) ? 0u : 1u;
  }
  return static_cast<double>(unblocked) / n;
}

// The thread's CPU time so far, in seconds.
double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The least of o.repetitions runs of `body`, in seconds (of o.cpu_time's clock).
template <class Body>
double min_seconds(const Options& o, Body&& body) {
  double best = INFINITY;
  for (uint32_t r = 0; r < o.repetitions; ++r) {
    if (o.cpu_time) {
      const double start = thread_seconds();
      body();
      best = std::min(best, thread_seconds() - start);
    } else {
      const auto start = Clock::now();
      body();
      best = std::min(best, std::chrono::duration<double>(Clock::now() - start).count());
    }
  }
  return best;
}

// `first` and `second` in turn, o.repetitions times: the least time of each, in seconds, and
// the median of their ratios (first / second) per repetition.
struct Paired {
  double first = INFINITY, second = INFINITY, ratio = 0;
};
template <class First, class Second>
Paired paired_seconds(const Options& o, First&& first, Second&& second) {
  Paired p;
  std::vector<double> ratios;
  Options once = o;
  once.repetitions = 1;
  for (uint32_t r = 0; r < o.repetitions; ++r) {
    const double a = min_seconds(once, first), b = min_seconds(once, second);
    p.first = std::min(p.first, a);
    p.second = std::min(p.second, b);
    ratios.push_back(a / b);
  }
  std::sort(ratios.begin(), ratios.end());
  const size_t m = ratios.size() / 2;
  p.ratio = ratios.size() % 2 == 1 ? ratios[m] : 0.5 * (ratios[m - 1] + ratios[m]);
  return p;
}

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Tree {
  pcso::LoadedMesh mesh;
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
  double crown = 0;  // the wider horizontal side of the tree's box
};

Tree load_tree(const Options& o) {
  Tree t;
  const fs::path dir = pcso::samples::ensure_sample_assets(o.assets);
  t.mesh = pcso::load_mesh((dir / "tree.obj").string());
  const auto start = Clock::now();
  imp_open_options open = imp_open_options_default();
  if (o.decode) open.flags |= IMP_OPEN_DECODE_BLOCKS;
  if (o.pcso.empty()) {
    pcso::BakeSettings settings;
    settings.depth = false;  // the forest's trees as 2.1 (their measured choice, `pcso bake`)
    t.bytes = pcso::bake_impostor(t.mesh, settings);
    t.asset = impostor::Asset::open_memory(t.bytes.data(), t.bytes.size(), open);
  } else {
    t.asset = impostor::Asset::open_file(o.pcso, open);
  }
  const imp_asset_info info = t.asset.info();
  t.crown = std::max(info.bbox_max[0] - info.bbox_min[0], info.bbox_max[2] - info.bbox_min[2]);
  std::printf(
      "# tree: %s, %llu triangles, box %.2f x %.2f x %.2f; %s: %u planes x %u "
      "levels, %.2f MB%s, %.1f s\n",
      (dir / "tree.obj").string().c_str(), static_cast<unsigned long long>(info.triangle_count),
      double(info.bbox_max[0] - info.bbox_min[0]), double(info.bbox_max[1] - info.bbox_min[1]),
      double(info.bbox_max[2] - info.bbox_min[2]), o.pcso.empty() ? "default bake" : o.pcso.c_str(),
      info.plane_count, info.level_count, double(info.file_size) / 1e6,
      o.decode ? " (decoded at open)" : "", seconds_since(start));
  return t;
}

impostor::Scene make_scene(const Tree& tree, const Forest& f, double* commit_seconds) {
  impostor::Scene scene;
  for (const auto& x : f.transforms) scene.add(tree.asset, x);
  const auto start = Clock::now();
  scene.commit();
  *commit_seconds = seconds_since(start);
  return scene;
}

void run_row(const Options& o, const Tree& tree, uint64_t n) {
  const Forest forest = make_forest(n, 1.2 * tree.crown);
  double commit_s = 0;
  const impostor::Scene scene = make_scene(tree, forest, &commit_s);
  const auto embree_start = Clock::now();
  const pcso::samples::InstancedRayScene rays(tree.mesh.mesh, forest.transforms, 1);
  const double embree_s = seconds_since(embree_start);
  const std::vector<Query> queries = make_queries(forest, o.shafts);
  const std::vector<imp_shaft> shafts = make_shafts(queries);
  const size_t count = shafts.size();

  std::vector<float> visibility(count);
  std::vector<uint32_t> flags(count);
  size_t blocked = 0;
  const Paired shaft_ray = paired_seconds(
      o, [&] { scene.query_batch(shafts, visibility.data(), flags.data()); },
      [&] {
        blocked = 0;
        for (const Query& q : queries) {
          const Vec3 to = q.b - q.a;
          const double d = pcso::length(to);
          blocked += rays.occluded(q.a, to * (1 / d), 0.0, d) ? 1 : 0;
        }
      });
  const double shaft_s = shaft_ray.first, ray_s = shaft_ray.second;
  std::vector<float> one_by_one(count);
  const double single_s = min_seconds(o, [&] {
    for (size_t i = 0; i < count; ++i)
      imp_scene_query(scene.get(), nullptr, &shafts[i], &one_by_one[i], nullptr);
  });
  for (size_t i = 0; i < count; ++i) {
    if (one_by_one[i] != visibility[i])
      throw std::runtime_error("shaft " + std::to_string(i) +
                               ": the batch and the one-shaft query answer differently");
  }
  imp_query_config cut = imp_query_config_default();
  cut.min_visibility = kCut;
  std::vector<float> cut_visibility(count);
  const double cut_s =
      min_seconds(o, [&] { scene.query_batch(shafts, cut_visibility.data(), nullptr, &cut); });
  double mc_sum = 0;
  const double mc_s = min_seconds(o, [&] {
    mc_sum = 0;
    for (size_t i = 0; i < count; ++i) {
      pcso::eval::Rng rng(pcso::eval::stream_seed(kSeed, i, 16));
      mc_sum += monte_carlo(rays, queries[i], 16, rng);
    }
  });
  size_t flagged = 0;
  for (uint32_t f : flags) flagged += (f & IMP_FLAG_UNRELIABLE_MASK) != 0;

  const size_t subset = std::min<size_t>(o.accuracy, count);
  double shaft_se = 0, mc_se = 0;
  for (size_t i = 0; i < subset; ++i) {
    pcso::eval::Rng ref_rng(pcso::eval::stream_seed(kSeed, i, 1024));
    pcso::eval::Rng mc_rng(pcso::eval::stream_seed(kSeed, i, 16));
    const double reference = monte_carlo(rays, queries[i], 1024, ref_rng);
    const double mc = monte_carlo(rays, queries[i], 16, mc_rng);
    shaft_se += (visibility[i] - reference) * (visibility[i] - reference);
    mc_se += (mc - reference) * (mc - reference);
  }
  const double ns = 1e9 / static_cast<double>(count);
  std::printf(
      "| %7llu | %8.0f | %6.0f | %6.0f | %6.0f | %7.0f | %5.2f | %5.1f %% | %6.3f | %6.3f | %7.3f "
      "| %6.2f |\n",
      static_cast<unsigned long long>(n), shaft_s * ns, single_s * ns, cut_s * ns, ray_s * ns,
      mc_s * ns, shaft_ray.ratio, 100.0 * double(flagged) / double(count),
      std::sqrt(shaft_se / double(subset)), std::sqrt(mc_se / double(subset)), commit_s, embree_s);
  std::fflush(stdout);
  (void)blocked;
  (void)mc_sum;
}

}  // namespace

// Kept out of line, so that callgrind (--toggle-collect=pcso_profile_passes) counts the
// queries alone.
extern "C" __attribute__((noinline)) void pcso_profile_passes(const imp_scene* scene,
                                                              const imp_shaft* shafts, size_t count,
                                                              float* visibility, uint32_t* flags,
                                                              int passes) {
  for (int p = 0; p < passes; ++p) {
    imp_scene_query_batch(scene, nullptr, shafts, count, visibility, flags);
  }
}

namespace {

int run_profile(const Options& o, const Tree& tree) {
  const std::string prefix = "forest/";
  if (o.profile.compare(0, prefix.size(), prefix) != 0) return 2;
  const uint64_t n = std::strtoull(o.profile.c_str() + prefix.size(), nullptr, 10);
  if (n == 0) return 2;
  const Forest forest = make_forest(n, 1.2 * tree.crown);
  double commit_s = 0;
  const impostor::Scene scene = make_scene(tree, forest, &commit_s);
  const std::vector<imp_shaft> shafts = make_shafts(make_queries(forest, o.shafts));
  std::vector<float> visibility(shafts.size());
  std::vector<uint32_t> flags(shafts.size());
  pcso_profile_passes(scene.get(), shafts.data(), shafts.size(), visibility.data(), flags.data(),
                      o.passes);
  double sum = 0;
  for (float v : visibility) sum += v;
  std::printf("%s: %zu queries x %d passes, mean visibility %.6f\n", o.profile.c_str(),
              shafts.size(), o.passes, sum / static_cast<double>(shafts.size()));
  return 0;
}

bool parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--min" && has_value) {
      o.min_instances = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--max" && has_value) {
      o.max_instances = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--shafts" && has_value) {
      o.shafts = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--accuracy" && has_value) {
      o.accuracy = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--repetitions" && has_value) {
      o.repetitions = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--cpu-time") {
      o.cpu_time = true;
    } else if (arg == "--assets" && has_value) {
      o.assets = argv[++i];
    } else if (arg == "--pcso" && has_value) {
      o.pcso = argv[++i];
    } else if (arg == "--decode") {
      o.decode = true;
    } else if (arg == "--profile" && i + 2 < argc) {
      o.profile = argv[++i];
      o.passes = std::atoi(argv[++i]);
    } else {
      return false;
    }
  }
  return o.shafts > 0 && o.repetitions > 0 && o.passes > 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse(argc, argv, o)) {
    std::fprintf(stderr,
                 "usage: %s [--min N] [--max N] [--shafts S] [--accuracy A] [--repetitions R] "
                 "[--cpu-time] [--assets DIR] [--pcso TREE.pcso] [--decode]\n"
                 "       %s [--assets DIR] [--pcso TREE.pcso] [--decode] [--shafts S] --profile "
                 "forest/N "
                 "PASSES\n",
                 argv[0], argv[0]);
    return 2;
  }
  try {
    std::printf("# pcso_scene_benchmark, built with %s (%s), run as:", PCSO_BUILD_DESCRIPTION,
                PCSO_BUILD_TYPE);
    for (int i = 0; i < argc; ++i) std::printf(" %s", argv[i]);
    std::printf("\n");
    const Tree tree = load_tree(o);
    if (!o.profile.empty()) {
      const int status = run_profile(o, tree);
      if (status == 2)
        std::fprintf(stderr, "--profile: expected forest/N, got '%s'\n", o.profile.c_str());
      return status;
    }
    std::printf(
        "# %u shafts per row (one thread; times: min of %u runs, %s; shaft/ray: the median of the "
        "runs' ratios, shafts and rays timed in turn), accuracy over the first %u against "
        "1024-ray Monte Carlo\n",
        o.shafts, o.repetitions, o.cpu_time ? "thread CPU time" : "wall clock",
        std::min(o.accuracy, o.shafts));
    std::printf(
        "| instances | shaft ns | 1-by-1 ns | cut ns | ray ns | MC16 ns | shaft/ray | flagged "
        "| RMSE shaft | RMSE MC16 | commit s | Embree build s |\n");
    std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (uint64_t n : {1ull, 100ull, 1000ull, 10000ull, 100000ull, 1000000ull}) {
      if (n >= o.min_instances && n <= o.max_instances) run_row(o, tree, n);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
