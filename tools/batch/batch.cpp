#include "batch.h"

#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <new>
#include <optional>
#include <set>
#include <system_error>

#include "atomic_file.h"
#include "bake.h"
#include "incremental.h"
#include "mesh_loader.h"
#include "texel_encoding.h"

#if PCSO_BATCH_HAVE_EXR
#include "exr_layers.h"
#endif

namespace pcso::batch {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool all_digits(const std::string& s, size_t begin, size_t end) {
  if (begin >= end) return false;
  for (size_t i = begin; i < end; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
  }
  return true;
}

void write_exr(const std::string& pcso_path, const std::string& exr_path) {
#if PCSO_BATCH_HAVE_EXR
  export_exr_file(pcso_path, exr_path);
#else
  (void)pcso_path;
  (void)exr_path;
  throw BatchInputError("this pcso was built without EXR support (tools/exr)");
#endif
}

void make_parent_directory(const std::string& path) {
  const fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  // Concurrent shards create the same directories: losing that race is not an error.
  if (ec && !fs::is_directory(dir)) {
    throw std::runtime_error(dir.string() + ": cannot create the directory: " + ec.message());
  }
}

// Why the output of `asset` must be baked, or "" when it is up to date (then `*record` says
// what it holds). A glTF mesh is loaded to learn its hash (only the loader knows every file
// it reads); it is kept in `*mesh` so that a stale one is not loaded twice.
std::string stale_because(const BatchAsset& asset, const BakeSettings& settings,
                          const BatchOptions& options, OutputRecord* record,
                          std::optional<LoadedMesh>* mesh) {
  std::string why;
  if (!read_output_record(asset.output, options.verify_existing, record, &why)) return why;
  why = stale_reason(*record, settings, options.depth, options.upgrade);
  if (!why.empty()) return why;
  std::optional<uint64_t> hash =
      single_file_source_hash(asset.mesh, settings.load_limits.max_file_bytes);
  if (!hash) {
    *mesh = load_mesh(asset.mesh, settings.load_limits);
    hash = (*mesh)->source_hash;
  }
  return *hash == record->source_hash ? "" : "mesh changed";
}

// One asset, start to finish. Every failure is caught here: one bad mesh must not stop the
// others, and the pipeline must not see an exception.
AssetResult process_asset(const BatchAsset& asset, const BatchOptions& options) {
  const Clock::time_point start = Clock::now();
  AssetResult r;
  r.input = asset.mesh;
  r.relative = asset.relative;
  r.output = asset.output;
  if (options.exr && !asset.output.empty()) r.exr = exr_path_for(asset.output);
  try {
    if (!asset.error.empty()) throw std::runtime_error(asset.error);
    BakeSettings settings = asset.settings;
    settings.threads = 0;  // bake in the batch's arena, beside the other meshes in flight
    std::optional<LoadedMesh> mesh;
    OutputRecord record;
    const std::string why =
        options.force ? "forced" : stale_because(asset, settings, options, &record, &mesh);
    if (why.empty()) {
      r.status = AssetStatus::kUpToDate;
      r.triangles = record.triangle_count;
      r.bytes = record.file_size;
      r.format = version_text(record.version_major, record.version_minor);
      r.encoding = encoding_name(record.encoding);
      std::error_code ec;
      if (options.exr && !fs::exists(r.exr, ec)) {
        write_exr(asset.output, r.exr);
        r.reason = "EXR missing";
      }
      r.seconds = seconds_since(start);
      return r;
    }
    if (!mesh) mesh = load_mesh(asset.mesh, settings.load_limits);
    eval::ChosenBake baked = eval::bake_choosing_depth(*mesh, settings, options.depth);
    const std::vector<uint8_t>& bytes = baked.bytes;
    make_parent_directory(asset.output);
    if (options.exr) {
      // Remove the old EXR first: a crash between the two writes then leaves no EXR, which the
      // next run notices and exports, rather than an EXR of the previous bake.
      std::error_code ec;
      fs::remove(r.exr, ec);
    }
    write_file_atomic(asset.output, bytes);
    if (options.exr) write_exr(asset.output, r.exr);
    r.status = AssetStatus::kBaked;
    r.reason = why;
    r.triangles = mesh->mesh.triangles.size();
    r.bytes = bytes.size();
    r.format = version_text(settings.format_major,
                            newest_minor(settings.format_major, baked.choice.depth));
    r.depth = baked.choice;
    r.encoding = encoding_name(settings.encoding);
  } catch (const std::bad_alloc&) {
    r.status = AssetStatus::kFailed;
    r.error = "out of memory";
  } catch (const std::exception& e) {
    r.status = AssetStatus::kFailed;
    r.error = e.what();
  }
  r.seconds = seconds_since(start);
  return r;
}

}  // namespace

const char* status_name(AssetStatus status) {
  switch (status) {
    case AssetStatus::kBaked: return "baked";
    case AssetStatus::kUpToDate: return "up-to-date";
    case AssetStatus::kFailed: return "failed";
  }
  return "failed";
}

bool is_temporary_of(const std::string& file_name, const std::string& target_name) {
  const std::string prefix = target_name + ".tmp.";
  if (file_name.size() <= prefix.size() || file_name.compare(0, prefix.size(), prefix) != 0) {
    return false;
  }
  const size_t dot = file_name.find('.', prefix.size());
  return dot != std::string::npos && all_digits(file_name, prefix.size(), dot) &&
         all_digits(file_name, dot + 1, file_name.size());
}

std::string exr_path_for(const std::string& output) {
  return fs::path(output).replace_extension(".exr").string();
}

bool have_exr_support() {
  return PCSO_BATCH_HAVE_EXR != 0;
}

size_t remove_stale_temporaries(const std::vector<BatchAsset>& assets) {
  // One listing per output directory, not one per asset: libraries keep thousands of
  // outputs in a directory.
  std::map<fs::path, std::set<std::string>> targets;
  for (const BatchAsset& a : assets) {
    if (a.output.empty()) continue;
    const fs::path out(a.output);
    std::set<std::string>& names = targets[out.parent_path()];
    names.insert(out.filename().string());
    names.insert(fs::path(exr_path_for(a.output)).filename().string());
  }
  size_t removed = 0;
  for (const auto& [dir, names] : targets) {
    std::error_code ec;
    fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec);
    if (ec) continue;  // no directory yet: nothing to clean
    for (; it != fs::directory_iterator(); it.increment(ec)) {
      if (ec) break;
      const std::string name = it->path().filename().string();
      const size_t tmp = name.find(".tmp.");
      if (tmp == std::string::npos) continue;
      const auto target = names.find(name.substr(0, tmp));
      if (target == names.end() || !is_temporary_of(name, *target)) continue;
      std::error_code rm_ec;
      if (fs::remove(it->path(), rm_ec)) ++removed;
    }
  }
  return removed;
}

BatchResult run_batch(const std::vector<BatchAsset>& assets, const BatchOptions& options,
                      const ProgressCallback& progress) {
  if (options.exr && !have_exr_support()) {
    throw BatchInputError("--exr: this pcso was built without EXR support (tools/exr)");
  }
  const Clock::time_point start = Clock::now();
  BatchResult result;
  // TBB's default honours the process's CPU affinity (a Slurm task or a container given 8 of
  // a node's 64 cores gets 8), which std::thread::hardware_concurrency() does not.
  result.threads = options.threads ? options.threads : unsigned(tbb::info::default_concurrency());
  result.jobs = options.jobs ? options.jobs : result.threads;
  result.temporaries_removed = remove_stale_temporaries(assets);
  result.assets.resize(assets.size());

  // A pipeline with `jobs` tokens: at most that many meshes are loaded or baking at once, so
  // memory stays bounded by the largest few meshes, never the library. Each bake's own
  // parallel loops run on the same arena and use threads the pipeline leaves idle. Results
  // go to their list position, so the report's order does not depend on timing.
  size_t next = 0, done = 0;
  tbb::task_arena arena(int(result.threads));
  arena.execute([&] {
    tbb::parallel_pipeline(
        result.jobs,
        tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                       [&](tbb::flow_control& fc) -> size_t {
                                         if (next == assets.size()) {
                                           fc.stop();
                                           return 0;
                                         }
                                         return next++;
                                       }) &
            tbb::make_filter<size_t, size_t>(tbb::filter_mode::parallel,
                                             [&](size_t i) {
                                               result.assets[i] = process_asset(assets[i], options);
                                               return i;
                                             }) &
            tbb::make_filter<size_t, void>(tbb::filter_mode::serial_out_of_order, [&](size_t i) {
              ++done;
              if (progress) progress(result.assets[i], done, assets.size());
            }));
  });

  for (const AssetResult& r : result.assets) {
    switch (r.status) {
      case AssetStatus::kBaked:
        ++result.baked;
        result.bytes_written += r.bytes;
        break;
      case AssetStatus::kUpToDate: ++result.up_to_date; break;
      case AssetStatus::kFailed: ++result.failed; break;
    }
    result.triangles += r.triangles;
    result.bytes_total += r.bytes;
  }
  result.seconds = seconds_since(start);
  return result;
}

}  // namespace pcso::batch
