// `pcso export-exr ASSET [-o OUT.exr] [--compression zip|piz|none] [--float]`
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "exr_layers.h"

namespace pcso::cli {
namespace {

struct ExportOptions {
  std::string asset;
  std::string output;
  std::string compression = "zip";
  bool all_float = false;
};

int run_export(const ExportOptions& o) {
  ExrExportOptions options;
  if (!exr_compression_from_name(o.compression, &options.compression)) {
    std::fprintf(stderr, "pcso export-exr: error: unknown compression '%s' (zip, piz, none)\n",
                 o.compression.c_str());
    return 2;
  }
  options.all_float = o.all_float;
  const std::string out = o.output.empty()
                              ? std::filesystem::path(o.asset).replace_extension(".exr").string()
                              : o.output;
  try {
    const ExrExportReport r = export_exr_file(o.asset, out, options);
    std::printf("%s -> %s: %u parts, %s, %llu bytes\n", o.asset.c_str(), out.c_str(), r.parts,
                o.compression.c_str(), (unsigned long long)r.bytes);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcso export-exr: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace

void register_export_exr(CLI::App& app, int* status) {
  auto opts = std::make_shared<ExportOptions>();
  CLI::App* cmd = app.add_subcommand(
      "export-exr",
      "Write a .pcso as a multi-part EXR: one part per plane and level (docs/exr.md)");
  cmd->add_option("asset", opts->asset, ".pcso file to export")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opts->output, "EXR file to write (default: ASSET with .exr)");
  cmd->add_option("--compression", opts->compression, "Lossless compression: zip, piz or none")
      ->capture_default_str();
  cmd->add_flag("--float", opts->all_float,
                "FLOAT channels for every level (default: HALF for unorm8 and half levels, FLOAT "
                "for unorm16 and float levels)");
  cmd->callback([opts, status] { *status = run_export(*opts); });
}

}  // namespace pcso::cli
