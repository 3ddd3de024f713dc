// Query and open speed of libimpostor, and the exact ray it competes with. Not a test: it
// prints figures.
//
//   build-perf/benchmarks/pcso_query_benchmark [--mesh PATH] [--planes P] [--resolution N]
//                                              [--depth] [--asset-cache DIR] [benchmark flags]
//
// Assets are baked at start-up with the real baker (the default BakeSettings, format 2.1
// without the depth channel, unless --planes, --resolution or --depth, format 2.2, say otherwise;
// one bake per encoding, only those the selected benchmarks use), from a generated blob or from
// --mesh; with
// --asset-cache DIR, a bake is read from DIR when an earlier run left it there (named by mesh,
// planes, resolution and encoding) and written there otherwise, so that runs under valgrind need
// not bake. Every query benchmark walks a fixed, seeded set of shafts around the object, so
// successive runs and builds time the same work:
//   query/KIND/ENC         one imp_asset_query call per shaft
//   batch/KIND/ENC         imp_asset_query_batch over the whole set
//   scene_batch/KIND/ENC   imp_scene_query_batch, a scene of one instance (rotated, scaled)
//   grid_batch/KIND/unorm8 imp_scene_query_batch, 100 instances on a 10 x 10 grid, shafts
//                          between random points over the grid (KIND p2p, p2c or c2c)
//   ray/p2p                one Embree rtcOccluded1 ray per shaft of the p2p set, against the
//                          mesh the assets were baked from (a renderer's default scene: the
//                          samples' RayScene without its ground)
//   shaft/KIND             building the shafts (imp_shaft_*), which `pcso query` also pays
//   open/SIZE              imp_asset_open_file + imp_asset_close of a baked file
//   open_decode/SIZE       the same with IMP_OPEN_DECODE_BLOCKS (every BC4 level decoded)
// ENC is an encoding (unorm8, unorm16, half, float, bc4) or bc4-decoded: the bc4 bake opened
// with IMP_OPEN_DECODE_BLOCKS.
// KIND is p2p, p2c or c2c with shafts that meet the object (never culled), or `culled` for
// p2p shafts that pass beside its box. The `per_query` counter is CPU time per query.
// Pin it to one core (taskset -c 1) on a shared machine; see docs/results.md.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "atomic_file.h"
#include "bake.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "mesh_loader.h"
#include "ray_scene.h"

namespace {

constexpr size_t kShaftCount = 4096;  // per set: large enough to defeat branch memorisation,
                                      // small enough (256 KiB) to stay in L2 with the texels

struct Options {
  std::string mesh_path;  // empty: the generated blob
  uint32_t planes = pcso::BakeSettings{}.planes;
  uint32_t resolution = pcso::BakeSettings{}.resolution;
  bool depth = false;  // the depth channel with --depth (stated, not the tools' measured default)
  std::string asset_cache;  // empty: bake every run
};
Options g_options;

// A closed, star-shaped blob: a sphere whose radius wobbles with a few low-frequency lobes,
// so silhouettes have concave parts and partial coverage at every level, like a real asset.
pcso::LoadedMesh make_blob(int segments_u, int segments_v) {
  pcso::LoadedMesh m;
  const double pi = 3.14159265358979323846;
  auto radius = [](double theta, double phi) {
    return 1.0 + 0.25 * std::sin(3 * theta) * std::cos(2 * phi) + 0.15 * std::cos(5 * phi) +
           0.1 * std::sin(7 * theta + phi);
  };
  m.mesh.positions.push_back({0, 0, radius(0, 0)});  // north pole
  for (int i = 1; i < segments_v; ++i) {
    const double theta = pi * i / segments_v;
    for (int j = 0; j < segments_u; ++j) {
      const double phi = 2 * pi * j / segments_u;
      const double r = radius(theta, phi);
      m.mesh.positions.push_back({r * std::sin(theta) * std::cos(phi) * 1.3,
                                  r * std::sin(theta) * std::sin(phi) * 0.9, r * std::cos(theta)});
    }
  }
  m.mesh.positions.push_back({0, 0, -radius(pi, 0)});  // south pole
  const auto ring = [&](int i, int j) {
    return static_cast<uint32_t>(1 + (i - 1) * segments_u + (j % segments_u));
  };
  const uint32_t south = static_cast<uint32_t>(m.mesh.positions.size() - 1);
  for (int j = 0; j < segments_u; ++j) {
    m.mesh.triangles.push_back({0u, ring(1, j), ring(1, j + 1)});
    m.mesh.triangles.push_back({south, ring(segments_v - 1, j + 1), ring(segments_v - 1, j)});
  }
  for (int i = 1; i + 1 < segments_v; ++i) {
    for (int j = 0; j < segments_u; ++j) {
      m.mesh.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.mesh.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  m.stats.triangles_read = m.mesh.triangles.size();
  m.source_name = "blob";
  return m;
}

const pcso::LoadedMesh& mesh() {
  static const pcso::LoadedMesh m =
      g_options.mesh_path.empty() ? make_blob(96, 48) : pcso::load_mesh(g_options.mesh_path);
  return m;
}

// The benchmarks' encoding keys: a pcso_encoding, or it with this bit, opened with
// IMP_OPEN_DECODE_BLOCKS.
constexpr uint32_t kDecodedAtOpen = 0x100;

// Where --asset-cache keeps the bake of `encoding` ("" without the option).
std::string cache_path(uint32_t encoding) {
  if (g_options.asset_cache.empty()) return "";
  const std::string mesh_name = g_options.mesh_path.empty()
                                    ? std::string("blob")
                                    : std::filesystem::path(g_options.mesh_path).stem().string();
  return g_options.asset_cache + "/" + mesh_name + "-" + std::to_string(g_options.planes) + "x" +
         std::to_string(g_options.resolution) + "-encoding" + std::to_string(encoding) +
         (g_options.depth ? "-depth" : "") + ".pcso";
}

struct BakedAsset {
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
  impostor::Scene scene;
};

// Baked on first use, so that a filtered run bakes only what it times.
const BakedAsset& baked(uint32_t encoding) {
  static std::map<uint32_t, std::unique_ptr<BakedAsset>> cache;
  auto& slot = cache[encoding];
  if (!slot) {
    pcso::BakeSettings settings;
    settings.planes = g_options.planes;
    settings.resolution = g_options.resolution;
    settings.encoding = encoding & ~kDecodedAtOpen;
    settings.depth = g_options.depth;
    slot = std::make_unique<BakedAsset>();
    const std::string cached = cache_path(settings.encoding);
    if (!cached.empty() && std::filesystem::exists(cached)) {
      std::ifstream in(cached, std::ios::binary);
      slot->bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    } else {
      slot->bytes = pcso::bake_impostor(mesh(), settings);
      if (!cached.empty()) pcso::write_file_atomic(cached, slot->bytes);
    }
    imp_open_options open = imp_open_options_default();
    if (encoding & kDecodedAtOpen) open.flags |= IMP_OPEN_DECODE_BLOCKS;
    slot->asset = impostor::Asset::open_memory(slot->bytes.data(), slot->bytes.size(), open);
    // What is timed, on stderr (the benchmark table goes to stdout).
    const imp_asset_info info = slot->asset.info();
    std::fprintf(stderr,
                 "baked %s (%llu triangles, box %.3g x %.3g x %.3g), encoding %u%s: %u planes x "
                 "%u levels, %.2f MB\n",
                 info.source_name, static_cast<unsigned long long>(info.triangle_count),
                 double(info.bbox_max[0] - info.bbox_min[0]),
                 double(info.bbox_max[1] - info.bbox_min[1]),
                 double(info.bbox_max[2] - info.bbox_min[2]), settings.encoding,
                 encoding & kDecodedAtOpen ? " (decoded at open)" : "", info.plane_count,
                 info.level_count, double(info.file_size) / 1e6);
    // A rotated, uniformly scaled and moved instance: the scene path carries every shaft
    // into object space, which is what is timed. The shafts are generated in world space.
    const float c = std::cos(0.5f), s = std::sin(0.5f), k = 1.5f;
    slot->scene.add(slot->asset, {k * c, -k * s, 0, 1.0f, k * s, k * c, 0, -2.0f, 0, 0, k, 0.5f});
    slot->scene.commit();
  }
  return *slot;
}

enum class Kind { p2p, p2c, c2c, culled };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::p2p: return "p2p";
    case Kind::p2c: return "p2c";
    case Kind::c2c: return "c2c";
    default: return "culled";
  }
}

struct Query {
  std::array<float, 3> a, b;
  float ra, rb;
};

std::array<float, 3> unit_vector(std::mt19937& rng) {
  std::normal_distribution<float> n;
  for (;;) {
    const float x = n(rng), y = n(rng), z = n(rng), l = std::sqrt(x * x + y * y + z * z);
    if (l > 1e-3f) return {x / l, y / l, z / l};
  }
}

imp_shaft make_shaft(Kind kind, const Query& q) {
  switch (kind) {
    case Kind::p2c: return impostor::Shaft::point_to_sphere(q.a, q.b, q.rb);
    case Kind::c2c: return impostor::Shaft::sphere_to_sphere(q.a, q.ra, q.b, q.rb);
    default: return impostor::Shaft::point_to_point(q.a, q.b);
  }
}

// Far-field queries (both ends well outside the object's box) around a box of centre `c` and
// half-diagonal `R`: a at 3R from the centre, the centre line through a point within 0.7R of the
// centre, b at 3R beyond it. p2c puts a ball of 0.5R at b, c2c also one of 0.25R at a. `culled`
// moves both ends 4R sideways, past the grown box.
std::vector<Query> make_queries(Kind kind, const std::array<float, 3>& c, float R, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<Query> out(kShaftCount);
  for (Query& q : out) {
    const auto u = unit_vector(rng), w = unit_vector(rng);
    const float through = 0.7f * R * std::cbrt(uniform(rng));
    std::array<float, 3> p, d;
    for (int i = 0; i < 3; ++i) {
      q.a[static_cast<size_t>(i)] = c[static_cast<size_t>(i)] + 3 * R * u[static_cast<size_t>(i)];
      p[static_cast<size_t>(i)] = c[static_cast<size_t>(i)] + through * w[static_cast<size_t>(i)];
    }
    float len = 0;
    for (size_t i = 0; i < 3; ++i) {
      d[i] = p[i] - q.a[i];
      len += d[i] * d[i];
    }
    len = std::sqrt(len);
    for (size_t i = 0; i < 3; ++i) q.b[i] = p[i] + d[i] / len * 3 * R;
    if (kind == Kind::culled) {
      // Sideways: perpendicular to the centre line, so the whole segment moves off the box.
      std::array<float, 3> side = {d[1] * w[2] - d[2] * w[1], d[2] * w[0] - d[0] * w[2],
                                   d[0] * w[1] - d[1] * w[0]};
      const float sl =
          std::sqrt(side[0] * side[0] + side[1] * side[1] + side[2] * side[2]) + 1e-20f;
      for (size_t i = 0; i < 3; ++i) {
        q.a[i] += 4 * R * side[i] / sl;
        q.b[i] += 4 * R * side[i] / sl;
      }
    }
    q.ra = kind == Kind::c2c ? 0.25f * R : 0.0f;
    q.rb = kind == Kind::c2c || kind == Kind::p2c ? 0.5f * R : 0.0f;
  }
  return out;
}

// The shaft set of a kind in object space (asset benchmarks) or world space (scene ones).
// Non-culled sets keep only shafts the asset does not cull, so they time the full query.
const std::vector<imp_shaft>& shafts(Kind kind, bool world) {
  static std::map<std::pair<int, bool>, std::vector<imp_shaft>> cache;
  auto& slot = cache[{static_cast<int>(kind), world}];
  if (!slot.empty()) return slot;
  const BakedAsset& b = baked(PCSO_ENCODING_UNORM8);
  const imp_asset_info info = b.asset.info();
  std::array<float, 3> c;
  float R2 = 0;
  for (size_t i = 0; i < 3; ++i) {
    c[i] = 0.5f * (info.bbox_min[i] + info.bbox_max[i]);
    R2 += 0.25f * (info.bbox_max[i] - info.bbox_min[i]) * (info.bbox_max[i] - info.bbox_min[i]);
  }
  float R = std::sqrt(R2);
  if (world) {
    // The instance of baked(): x' = 1.5 Rz(0.5) x + (1, -2, 0.5).
    const float cs = std::cos(0.5f), sn = std::sin(0.5f);
    c = {1.5f * (cs * c[0] - sn * c[1]) + 1.0f, 1.5f * (sn * c[0] + cs * c[1]) - 2.0f,
         1.5f * c[2] + 0.5f};
    R *= 1.5f;
  }
  for (uint32_t seed = 1; slot.size() < kShaftCount; ++seed) {
    for (const Query& q : make_queries(kind, c, R, seed)) {
      const imp_shaft s = make_shaft(kind, q);
      const impostor::Visibility v = world ? b.scene.query(s) : b.asset.query(s);
      const bool culled = (v.flags & IMP_FLAG_CULLED) != 0;
      if (culled == (kind == Kind::culled) && slot.size() < kShaftCount) slot.push_back(s);
    }
  }
  return slot;
}

void set_per_query(benchmark::State& state, size_t queries_per_iteration) {
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(queries_per_iteration));
  // Seconds per query, printed with an SI prefix ("41.2n" is 41.2 ns).
  state.counters["per_query"] = benchmark::Counter(
      static_cast<double>(queries_per_iteration),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void bm_query(benchmark::State& state, Kind kind, uint32_t encoding) {
  const imp_asset* asset = baked(encoding).asset.get();
  const std::vector<imp_shaft>& set = shafts(kind, false);
  size_t i = 0;
  for (auto _ : state) {
    float v;
    uint32_t f;
    imp_asset_query(asset, nullptr, &set[i], &v, &f);
    benchmark::DoNotOptimize(v);
    benchmark::DoNotOptimize(f);
    i = i + 1 == set.size() ? 0 : i + 1;
  }
  set_per_query(state, 1);
}

void bm_batch(benchmark::State& state, Kind kind, uint32_t encoding, bool scene) {
  const BakedAsset& b = baked(encoding);
  const std::vector<imp_shaft>& set = shafts(kind, scene);
  std::vector<float> visibility(set.size());
  std::vector<uint32_t> flags(set.size());
  for (auto _ : state) {
    if (scene) {
      imp_scene_query_batch(b.scene.get(), nullptr, set.data(), set.size(), visibility.data(),
                            flags.data());
    } else {
      imp_asset_query_batch(b.asset.get(), nullptr, set.data(), set.size(), visibility.data(),
                            flags.data());
    }
    benchmark::DoNotOptimize(visibility.data());
    benchmark::ClobberMemory();
  }
  set_per_query(state, set.size());
}

// The exact answer to a p2p shaft: one occlusion ray along its centre line over [t0, t1].
void bm_ray(benchmark::State& state) {
  static const pcso::samples::RayScene rays(mesh().mesh, 0.0, 1);
  const std::vector<imp_shaft>& set = shafts(Kind::p2p, false);
  size_t i = 0, blocked = 0;
  for (auto _ : state) {
    const imp_shaft& s = set[i];
    blocked += rays.occluded({s.origin[0], s.origin[1], s.origin[2]},
                             {s.dir[0], s.dir[1], s.dir[2]}, s.t0, s.t1);
    i = i + 1 == set.size() ? 0 : i + 1;
  }
  benchmark::DoNotOptimize(blocked);
  set_per_query(state, 1);
}

void bm_shaft(benchmark::State& state, Kind kind) {
  const std::vector<Query> queries = make_queries(kind, {0, 0, 0}, 1.0f, 1);
  size_t i = 0;
  for (auto _ : state) {
    const Query& q = queries[i];
    imp_shaft s;
    switch (kind) {
      case Kind::p2c: imp_shaft_point_to_sphere(q.a.data(), q.b.data(), q.rb, &s); break;
      case Kind::c2c: imp_shaft_sphere_to_sphere(q.a.data(), q.ra, q.b.data(), q.rb, &s); break;
      default: imp_shaft_point_to_point(q.a.data(), q.b.data(), &s); break;
    }
    benchmark::DoNotOptimize(s);
    i = i + 1 == queries.size() ? 0 : i + 1;
  }
  set_per_query(state, 1);
}

// A bake for the open benchmarks, in memory and in a file removed at exit.
struct OpenAsset {
  std::vector<uint8_t> bytes;
  std::string path;
  ~OpenAsset() {
    if (!path.empty()) std::remove(path.c_str());
  }
};

const OpenAsset& open_asset(uint32_t planes, uint32_t resolution) {
  static std::map<std::pair<uint32_t, uint32_t>, OpenAsset> cache;
  OpenAsset& slot = cache[{planes, resolution}];
  if (slot.path.empty()) {
    pcso::BakeSettings settings;
    settings.planes = planes;
    settings.resolution = resolution;
    settings.depth = false;  // format 2.1: the query without the depth channel
    slot.bytes = pcso::bake_impostor(mesh(), settings);
    char name[] = "/tmp/pcso_bench_XXXXXX";
    const int fd = mkstemp(name);
    if (fd < 0) throw std::runtime_error("mkstemp failed");
    const ssize_t written = write(fd, slot.bytes.data(), slot.bytes.size());
    close(fd);
    slot.path = name;
    if (written != static_cast<ssize_t>(slot.bytes.size()))
      throw std::runtime_error("write failed");
  }
  return slot;
}

enum class OpenMode { file, memory, verify, decode };

// file: imp_asset_open_file + imp_asset_close (mmap, validation of the header and records,
// munmap); memory: imp_asset_open_memory (the validation alone); verify: open_file with
// IMP_OPEN_VERIFY_PAYLOADS (every payload checksum: reads the whole file); decode: open_file
// with IMP_OPEN_DECODE_BLOCKS (every BC4 level decoded into memory).
void bm_open(benchmark::State& state, uint32_t planes, uint32_t resolution, OpenMode mode) {
  const OpenAsset& file = open_asset(planes, resolution);
  imp_open_options options = imp_open_options_default();
  if (mode == OpenMode::verify) options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  if (mode == OpenMode::decode) options.flags |= IMP_OPEN_DECODE_BLOCKS;
  for (auto _ : state) {
    imp_asset* asset = nullptr;
    const imp_result r = mode == OpenMode::memory
                             ? imp_asset_open_memory(file.bytes.data(), file.bytes.size(), &options,
                                                     &asset, nullptr, 0)
                             : imp_asset_open_file(file.path.c_str(), &options, &asset, nullptr, 0);
    if (r != IMP_OK) {
      state.SkipWithError("open failed");
      break;
    }
    imp_asset_close(asset);
  }
  state.counters["file_bytes"] = static_cast<double>(file.bytes.size());
}

const std::pair<uint32_t, const char*> kEncodings[] = {
    {PCSO_ENCODING_UNORM8, "unorm8"}, {PCSO_ENCODING_UNORM16, "unorm16"},
    {PCSO_ENCODING_HALF, "half"},     {PCSO_ENCODING_FLOAT, "float"},
    {PCSO_ENCODING_BC4, "bc4"},       {PCSO_ENCODING_BC4 | kDecodedAtOpen, "bc4-decoded"}};

// With --benchmark_repetitions=N, also report the fastest repetition: on a shared machine
// the minimum is the figure least disturbed by other work.
benchmark::internal::Benchmark* with_min(benchmark::internal::Benchmark* b) {
  return b->ComputeStatistics(
      "min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
}

void register_all() {
  for (Kind kind : {Kind::p2p, Kind::p2c, Kind::c2c, Kind::culled}) {
    for (const auto& [encoding, name] : kEncodings) {
      // The culled path never reads a texel: one encoding says it all.
      if (kind == Kind::culled && encoding != PCSO_ENCODING_UNORM8) continue;
      const std::string suffix = std::string(kind_name(kind)) + "/" + name;
      with_min(benchmark::RegisterBenchmark(("query/" + suffix).c_str(), bm_query, kind, encoding));
      with_min(benchmark::RegisterBenchmark(("batch/" + suffix).c_str(), bm_batch, kind, encoding,
                                            false));
      with_min(benchmark::RegisterBenchmark(("scene_batch/" + suffix).c_str(), bm_batch, kind,
                                            encoding, true));
    }
  }
  with_min(benchmark::RegisterBenchmark("ray/p2p", bm_ray));
  for (Kind kind : {Kind::p2p, Kind::p2c, Kind::c2c}) {
    with_min(benchmark::RegisterBenchmark((std::string("shaft/") + kind_name(kind)).c_str(),
                                          bm_shaft, kind));
  }
  // A small, the default and a large bake: 16 and 144 planes at 64 texels, 64 planes at 512.
  const std::pair<OpenMode, const char*> modes[] = {{OpenMode::file, "open"},
                                                    {OpenMode::memory, "open_memory"},
                                                    {OpenMode::verify, "open_verify"},
                                                    {OpenMode::decode, "open_decode"}};
  for (const auto& [mode, name] : modes) {
    for (const auto& [planes, resolution] :
         {std::pair{16u, 64u}, std::pair{144u, 64u}, std::pair{64u, 512u}}) {
      const std::string label =
          std::string(name) + "/" + std::to_string(planes) + "x" + std::to_string(resolution);
      with_min(benchmark::RegisterBenchmark(label.c_str(), bm_open, planes, resolution, mode))
          ->Unit(benchmark::kMicrosecond);
    }
  }
}

// A scene of many instances: 100 blobs on a 10 x 10 grid in the z = 0 plane, 4 units apart
// (the blob is about 2.6 x 1.8 x 2), each turned about z and scaled a little.
constexpr int kGridSide = 10;
constexpr float kGridSpacing = 4.0f;

const impostor::Scene& grid_scene() {
  static const impostor::Scene scene = [] {
    const BakedAsset& b = baked(PCSO_ENCODING_UNORM8);
    impostor::Scene s;
    for (int i = 0; i < kGridSide * kGridSide; ++i) {
      const float angle = 0.37f * float(i), k = 0.9f + 0.02f * float(i % 7);
      const float c = std::cos(angle), sn = std::sin(angle);
      s.add(b.asset, {k * c, -k * sn, 0, kGridSpacing * float(i % kGridSide), k * sn, k * c, 0,
                      kGridSpacing * float(i / kGridSide), 0, 0, k, 0});
    }
    s.commit();
    return s;
  }();
  return scene;
}

// Shafts between two random points over the grid's footprint at heights in [-1.5, 1.5]: most
// cross several instances' boxes and pass near many more. p2c puts a ball of 1 at b, c2c also
// one of 0.5 at a.
const std::vector<imp_shaft>& grid_shafts(Kind kind) {
  static std::map<int, std::vector<imp_shaft>> cache;
  auto& slot = cache[static_cast<int>(kind)];
  if (!slot.empty()) return slot;
  std::mt19937 rng(7);
  const float extent = kGridSpacing * float(kGridSide - 1);
  std::uniform_real_distribution<float> xy(-2.0f, extent + 2.0f), z(-1.5f, 1.5f);
  while (slot.size() < kShaftCount) {
    Query q;
    q.a = {xy(rng), xy(rng), z(rng)};
    q.b = {xy(rng), xy(rng), z(rng)};
    q.ra = kind == Kind::c2c ? 0.5f : 0.0f;
    q.rb = kind == Kind::c2c || kind == Kind::p2c ? 1.0f : 0.0f;
    const float dx = q.b[0] - q.a[0], dy = q.b[1] - q.a[1];
    if (dx * dx + dy * dy < 1.0f) continue;
    slot.push_back(make_shaft(kind, q));
  }
  return slot;
}

void bm_grid(benchmark::State& state, Kind kind) {
  const imp_scene* scene = grid_scene().get();
  const std::vector<imp_shaft>& set = grid_shafts(kind);
  std::vector<float> visibility(set.size());
  std::vector<uint32_t> flags(set.size());
  for (auto _ : state) {
    imp_scene_query_batch(scene, nullptr, set.data(), set.size(), visibility.data(), flags.data());
    benchmark::DoNotOptimize(visibility.data());
    benchmark::ClobberMemory();
  }
  set_per_query(state, set.size());
}

void register_grid() {
  for (Kind kind : {Kind::p2p, Kind::p2c, Kind::c2c}) {
    with_min(benchmark::RegisterBenchmark(
        (std::string("grid_batch/") + kind_name(kind) + "/unorm8").c_str(), bm_grid, kind));
  }
}

// --profile NAME PASSES: runs one benchmark's work PASSES times over its shaft set outside
// Google Benchmark, inside this one function, so that an instruction counter can count just
// that work: valgrind --tool=callgrind --toggle-collect=pcso_profile_passes (see
// benchmarks/callgrind_per_query.sh, which divides by the query count).
extern "C" __attribute__((noinline)) void pcso_profile_passes(const imp_asset* asset,
                                                              const imp_scene* scene, int mode,
                                                              const imp_shaft* set, size_t count,
                                                              float* visibility, uint32_t* flags,
                                                              int passes) {
  for (int p = 0; p < passes; ++p) {
    if (mode == 0) {
      for (size_t i = 0; i < count; ++i) {
        imp_asset_query(asset, nullptr, &set[i], &visibility[i], &flags[i]);
      }
    } else if (mode == 1) {
      imp_asset_query_batch(asset, nullptr, set, count, visibility, flags);
    } else {
      imp_scene_query_batch(scene, nullptr, set, count, visibility, flags);
    }
  }
}

int run_profile(const std::string& name, int passes, const std::string& out_path) {
  // NAME is MODE/KIND/ENCODING as in the benchmark names.
  const size_t s1 = name.find('/'), s2 = name.find('/', s1 + 1);
  if (s1 == std::string::npos || s2 == std::string::npos) return 2;
  const std::string mode_name = name.substr(0, s1), kind_str = name.substr(s1 + 1, s2 - s1 - 1),
                    encoding_str = name.substr(s2 + 1);
  const int mode = mode_name == "query" ? 0 : mode_name == "batch" ? 1 : 2;
  Kind kind = Kind::p2p;
  for (Kind k : {Kind::p2p, Kind::p2c, Kind::c2c, Kind::culled}) {
    if (kind_str == kind_name(k)) kind = k;
  }
  uint32_t encoding = 0;
  for (const auto& [e, n] : kEncodings) {
    if (encoding_str == n) encoding = e;
  }
  const bool grid = mode_name == "grid_batch";
  if (encoding == 0 || (mode == 2 && mode_name != "scene_batch" && !grid)) return 2;
  const BakedAsset& b = baked(encoding);
  const std::vector<imp_shaft>& set = grid ? grid_shafts(kind) : shafts(kind, mode == 2);
  std::vector<float> visibility(set.size());
  std::vector<uint32_t> flags(set.size());
  pcso_profile_passes(b.asset.get(), grid ? grid_scene().get() : b.scene.get(), mode, set.data(),
                      set.size(), visibility.data(), flags.data(), passes);
  double sum = 0;
  for (float v : visibility) sum += v;
  std::printf("%s: %zu queries x %d passes, mean visibility %.6f\n", name.c_str(), set.size(),
              passes, sum / static_cast<double>(set.size()));
  if (!out_path.empty()) {  // every answer, to compare two builds of the library
    FILE* f = std::fopen(out_path.c_str(), "w");
    if (f == nullptr) return 1;
    for (size_t i = 0; i < set.size(); ++i) std::fprintf(f, "%.9g %u\n", visibility[i], flags[i]);
    std::fclose(f);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  std::string profile, profile_out;
  int passes = 1;
  // Our own flags, after Google Benchmark has taken its --benchmark_* ones.
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--mesh" && i + 1 < argc) {
      g_options.mesh_path = argv[++i];
    } else if (arg == "--planes" && i + 1 < argc) {
      g_options.planes = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--resolution" && i + 1 < argc) {
      g_options.resolution = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--asset-cache" && i + 1 < argc) {
      g_options.asset_cache = argv[++i];
    } else if (arg == "--depth") {
      g_options.depth = true;
    } else if (arg == "--profile" && i + 2 < argc) {
      profile = argv[++i];
      passes = std::atoi(argv[++i]);
    } else if (arg == "--profile-out" && i + 1 < argc) {
      profile_out = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: %s [--mesh PATH] [--planes P] [--resolution N] [--depth] "
                   "[--asset-cache DIR] "
                   "[--benchmark_filter=REGEX ...]\n"
                   "       %s [--mesh PATH] [--planes P] [--resolution N] [--asset-cache DIR] "
                   "--profile "
                   "MODE/KIND/ENCODING PASSES\n"
                   "          [--profile-out FILE]\n",
                   argv[0], argv[0]);
      return 2;
    }
  }
  try {
    if (!profile.empty()) {
      const int status = run_profile(profile, passes, profile_out);
      if (status == 2) std::fprintf(stderr, "--profile: unknown benchmark '%s'\n", profile.c_str());
      return status;
    }
    register_all();
    register_grid();
    benchmark::RunSpecifiedBenchmarks();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
