// `pcso batch [DIR_OR_MESH...] [--manifest FILE] -o OUTDIR [--report FILE.json] [options]`:
// bakes a whole asset library into a mirror tree, incrementally, in parallel, one shard of it
// when run as a job array. docs/batch.md is the guide; tools/batch holds the logic.
#include <sys/ioctl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "asset_list.h"
#include "batch.h"
#include "batch_report.h"
#include "commands.h"
#include "shard.h"
#include "texel_encoding.h"

namespace pcso::cli {
namespace {

using batch::AssetResult;
using batch::AssetStatus;

struct BatchCommandOptions {
  std::vector<std::string> inputs;
  std::vector<std::string> manifests;
  std::string output;
  std::string report;
  std::string shard;
  uint32_t shard_count = 0;
  std::string encoding;  // "": the format's default
  BakeSettings settings;
  batch::BatchOptions run;
  bool quiet = false;
};

size_t terminal_columns() {
  winsize ws{};
  if (::ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 20) return ws.ws_col;
  return 80;
}

// Progress on stderr: a redrawn bar on a terminal (at most ten redraws a second, so that a
// run of up-to-date assets is not slowed down by the terminal), one line per asset otherwise
// (Slurm and Kubernetes logs). Failures always get a line of their own.
class Progress {
 public:
  Progress(bool terminal, bool quiet)
      : terminal_(terminal), quiet_(quiet), start_(std::chrono::steady_clock::now()) {}

  void operator()(const AssetResult& r, size_t done, size_t total) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const bool failed = r.status == AssetStatus::kFailed;
    if (terminal_) {
      if (failed) {
        std::fprintf(stderr, "\r\033[Kfailed: %s: %s\n", r.input.c_str(), r.error.c_str());
      }
      if (failed || done == total || elapsed - last_draw_ >= 0.1) {
        last_draw_ = elapsed;
        std::fprintf(
            stderr, "\r\033[K%s",
            batch::progress_line(done, total, elapsed, r.relative, terminal_columns() - 1).c_str());
        if (done == total) std::fprintf(stderr, "\r\033[K");
      }
    } else if (failed) {
      std::fprintf(stderr, "[%zu/%zu] failed %s: %s\n", done, total, r.input.c_str(),
                   r.error.c_str());
    } else if (!quiet_) {
      std::fprintf(stderr, "[%zu/%zu] %s %s -> %s (%s%s%.2f s)\n", done, total,
                   batch::status_name(r.status), r.input.c_str(), r.output.c_str(),
                   r.reason.c_str(), r.reason.empty() ? "" : ", ", r.seconds);
    }
    std::fflush(stderr);
  }

 private:
  bool terminal_, quiet_;
  std::chrono::steady_clock::time_point start_;
  double last_draw_ = -1;
};

int usage_error(const std::string& message) {
  std::fprintf(stderr, "pcso batch: error: %s\n", message.c_str());
  return 2;
}

int run_batch_command(BatchCommandOptions& o) {
  if (o.inputs.empty() && o.manifests.empty()) {
    return usage_error("give directories or mesh files to bake, or --manifest FILE");
  }
  if (o.output.empty()) return usage_error("give the output directory, -o OUTDIR");
  if (!resolve_encoding("pcso batch", o.encoding, o.settings, o.run.depth)) return 2;
  std::vector<batch::BatchAsset> all;
  batch::Shard shard;
  try {
    for (const std::string& in : o.inputs) {
      std::vector<batch::BatchAsset> found = batch::scan_input(in, o.settings);
      all.insert(all.end(), found.begin(), found.end());
    }
    for (const std::string& m : o.manifests) {
      std::vector<batch::BatchAsset> listed = batch::read_manifest(m, o.settings);
      all.insert(all.end(), listed.begin(), listed.end());
    }
    shard = batch::resolve_shard(o.shard, o.shard_count, [](const char* name) {
      return static_cast<const char*>(std::getenv(name));
    });
    if (o.run.exr && !batch::have_exr_support()) {
      throw batch::BatchInputError("--exr: this pcso was built without EXR support");
    }
  } catch (const batch::BatchInputError& e) {
    return usage_error(e.what());
  }
  // Outputs and collisions are decided on the whole list, so that every shard agrees.
  batch::assign_outputs(all, o.output);
  std::vector<batch::BatchAsset> mine;
  for (batch::BatchAsset& a : all) {
    if (batch::in_shard(a.relative, shard)) mine.push_back(std::move(a));
  }
  if (shard.count > 1 && !o.quiet) {
    std::fprintf(stderr, "pcso batch: shard %u/%u (from %s): %zu of %zu assets\n", shard.index,
                 shard.count, shard.source.c_str(), mine.size(), all.size());
  }
  if (all.empty()) std::fprintf(stderr, "pcso batch: warning: no mesh files found\n");

  Progress progress(stderr_is_terminal(), o.quiet);
  const batch::BatchResult result = batch::run_batch(
      mine, o.run,
      [&](const AssetResult& r, size_t done, size_t total) { progress(r, done, total); });
  std::printf("%s", batch::summary_table(result, shard).c_str());
  std::fflush(stdout);
  int status = result.failed ? 1 : 0;
  if (!o.report.empty()) {
    try {
      batch::write_report(o.report, result, shard);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pcso batch: error: cannot write the report: %s\n", e.what());
      status = 1;
    }
  }
  return status;
}

}  // namespace

void register_batch(CLI::App& app, int* status) {
  auto opts = std::make_shared<BatchCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Bake an asset library into a mirror tree of .pcso files: incremental, parallel, "
      "resumable, shardable over a Slurm job array or a Kubernetes Indexed Job");
  cmd->add_option("inputs", opts->inputs,
                  "Directories (searched recursively for .obj .ply .off .stl .gltf .glb) or mesh "
                  "files");
  cmd->add_option("--manifest", opts->manifests,
                  "Manifest of meshes and per-asset settings (JSON or text, see docs/batch.md); "
                  "may be repeated");
  cmd->add_option("-o,--output", opts->output,
                  "Output directory: OUTDIR/<relative dir>/<stem>.pcso for each mesh");
  cmd->add_option("--report", opts->report, "Write a JSON report of every asset to this file");
  cmd->add_flag("--exr", opts->run.exr, "Also write <stem>.exr beside each .pcso");
  cmd->add_option("-j,--jobs", opts->run.jobs,
                  "Meshes in flight (loaded or baking) at once (default: as many as threads)");
  cmd->add_option("--threads", opts->run.threads,
                  "Worker threads shared by all bakes (default: the CPUs this process may use)");
  cmd->add_option("--shard", opts->shard,
                  "Bake only shard I of N (I/N, 0-based); default: from SLURM_ARRAY_TASK_ID, "
                  "JOB_COMPLETION_INDEX or PCSO_SHARD_INDEX");
  cmd->add_option("--shard-count", opts->shard_count,
                  "Shard count for an index from the environment (default: PCSO_SHARD_COUNT, "
                  "else SLURM_ARRAY_TASK_COUNT)");
  cmd->add_flag("--force", opts->run.force, "Rebake every asset, even those up to date");
  cmd->add_flag("--upgrade", opts->run.upgrade,
                "Rebake outputs of an older format (1.0, 2.0; 2.1 with --depth) into the format "
                "asked for (2.1 or 2.2 by default, as measured); without it they count as up to "
                "date");
  cmd->add_flag("--verify-existing", opts->run.verify_existing,
                "Check every payload checksum of existing outputs before trusting them");
  cmd->add_flag("-q,--quiet", opts->quiet, "Print only failures and the summary");
  BakeSettings& s = opts->settings;
  cmd->add_option("--planes", s.planes, "Number of cross-section planes")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--resolution", s.resolution,
                  "Level-0 texels along the longer side of each plane's extent")
      ->capture_default_str()
      ->check(CLI::Range(4, 8192));
  cmd->add_option("--levels", s.levels,
                  "Pyramid levels per plane (0: enough for shafts as wide as the object)")
      ->capture_default_str()
      ->check(CLI::Range(0, 24));
  cmd->add_option("--supersample", s.supersample,
                  "Rasterizer sub-rows per texel (coverage is exact along rows)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--sigma-scale", s.sigma_scale,
                  "Gaussian sigma as a fraction of the level's blur radius")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 4.0));
  add_encoding_and_format_options(cmd, opts->encoding, s, opts->run.depth);
  cmd->callback([opts, status] { *status = run_batch_command(*opts); });
}

}  // namespace pcso::cli
