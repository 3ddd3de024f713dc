// `pcso import-exr IN.exr -o OUT.pcso`
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "exr_layers.h"

namespace pcso::cli {
namespace {

struct ImportOptions {
  std::string exr;
  std::string output;
};

int run_import(const ImportOptions& o) {
  try {
    const uint64_t bytes = import_exr_file(o.exr, o.output);
    std::printf("%s -> %s: %llu bytes\n", o.exr.c_str(), o.output.c_str(),
                (unsigned long long)bytes);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcso import-exr: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace

void register_import_exr(CLI::App& app, int* status) {
  auto opts = std::make_shared<ImportOptions>();
  CLI::App* cmd = app.add_subcommand(
      "import-exr", "Turn an EXR written by export-exr (possibly edited) back into a .pcso");
  cmd->add_option("exr", opts->exr, "EXR file to import")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opts->output, ".pcso file to write (atomically)")->required();
  cmd->callback([opts, status] { *status = run_import(*opts); });
}

}  // namespace pcso::cli
