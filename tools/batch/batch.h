// Baking a list of assets: in parallel with a bounded number of meshes in memory,
// incrementally (an output is rebuilt only when its mesh, its settings or the format version
// changed), crash-safely (atomic writes; temporaries of a killed run are removed), and with
// one result per asset whatever happens to the others.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "asset_list.h"
#include "depth_choice.h"

namespace pcso::batch {

enum class AssetStatus { kBaked, kUpToDate, kFailed };

// "baked", "up-to-date", "failed": the spelling of the report and the summary.
const char* status_name(AssetStatus status);

struct AssetResult {
  std::string input, relative, output;
  std::string exr;  // the EXR beside the output, when asked for
  AssetStatus status = AssetStatus::kFailed;
  std::string reason;  // why it was baked ("new", "mesh changed", "settings changed: ...")
  std::string error;   // why it failed
  uint64_t triangles = 0;
  uint64_t bytes = 0;       // size of the .pcso (baked or up to date)
  std::string format;       // its format version, "2.1" (baked or up to date)
  std::string encoding;     // its levels' encoding, "bc4"
  eval::DepthChoice depth;  // baked: what was chosen and why (depth.measured: the figures)
  double seconds = 0;
};

struct BatchOptions {
  unsigned jobs = 0;     // meshes in flight at once; 0 = as many as threads
  unsigned threads = 0;  // worker threads shared by all bakes; 0 = CPUs this process may use
  bool force = false;    // rebake every asset, up to date or not
  bool upgrade = false;  // rebake outputs of an older format version (1.0, 2.0 -> 2.1)
  bool verify_existing = false;  // also check payload checksums of outputs before trusting them
  bool exr = false;              // write <stem>.exr beside every .pcso
  // The depth channel of every bake: measured per asset by default (eval::bake_choosing_depth).
  eval::DepthMode depth = eval::DepthMode::automatic;
};

struct BatchResult {
  std::vector<AssetResult> assets;  // in the order of the input list
  size_t baked = 0, up_to_date = 0, failed = 0;
  uint64_t triangles = 0;
  uint64_t bytes_written = 0;  // .pcso bytes baked by this run
  uint64_t bytes_total = 0;    // .pcso bytes of every output that is now up to date
  size_t temporaries_removed = 0;
  unsigned jobs = 0, threads = 0;  // as resolved
  double seconds = 0;
};

// Called once per finished asset, never concurrently, with the number done so far.
using ProgressCallback = std::function<void(const AssetResult& result, size_t done, size_t total)>;

// Whether `file_name` is a temporary of write_file_atomic() for the file `target_name`:
// "<target_name>.tmp.<pid>.<n>", digits only. Nothing else is ever deleted as a temporary.
bool is_temporary_of(const std::string& file_name, const std::string& target_name);

// Removes the temporaries that killed runs left beside the outputs of `assets` (and beside
// their EXRs), and returns how many. Only the listed outputs are looked at, so concurrent
// shards, which own disjoint outputs, never remove each other's files in flight.
size_t remove_stale_temporaries(const std::vector<BatchAsset>& assets);

// Bakes `assets` (outputs assigned) and returns one result per asset. Never throws for a
// problem with one asset; throws BatchInputError when options.exr is set but this build has
// no EXR support.
BatchResult run_batch(const std::vector<BatchAsset>& assets, const BatchOptions& options,
                      const ProgressCallback& progress = {});

// The EXR path beside an output: the same path with the extension .exr.
std::string exr_path_for(const std::string& output);

// Whether this build can write EXR files (tools/exr was built).
bool have_exr_support();

}  // namespace pcso::batch
