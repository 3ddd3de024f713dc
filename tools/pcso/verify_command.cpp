// `pcso verify ASSET_OR_DIR... [--quiet]`: one line per file, exit status 0 only if all pass.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "asset_verify.h"
#include "commands.h"

namespace pcso::cli {
namespace {

struct VerifyOptions {
  std::vector<std::string> paths;
  bool quiet = false;
};

int run_verify(const VerifyOptions& o) {
  const std::vector<AssetEntry> entries = collect_assets(o.paths);
  size_t failed = 0;
  for (const AssetEntry& entry : entries) {
    const VerifyResult r = entry.problem.empty() ? verify_asset(entry.path)
                                                 : VerifyResult{entry.path, false, entry.problem};
    if (!r.ok) ++failed;
    if (!r.ok || !o.quiet) std::printf("%s\n", r.line().c_str());
    std::fflush(stdout);
  }
  if (entries.size() > 1) {
    std::fprintf(stderr, "pcso verify: %zu checked, %zu failed\n", entries.size(), failed);
  }
  return failed == 0 ? 0 : 1;
}

}  // namespace

void register_verify(CLI::App& app, int* status) {
  auto opts = std::make_shared<VerifyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "verify", "Check .pcso files completely (structure and every payload checksum)");
  cmd->add_option("assets", opts->paths, ".pcso files, or directories searched recursively")
      ->required();
  cmd->add_flag("-q,--quiet", opts->quiet, "Print only the files that fail");
  cmd->callback([opts, status] { *status = run_verify(*opts); });
}

}  // namespace pcso::cli
