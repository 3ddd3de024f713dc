// pcso: bake, inspect and query prefiltered cross-section occluders.
#include <unistd.h>

#include <cstdio>
#include <exception>

#include "commands.h"
#include "pcso_format.h"

namespace pcso::cli {
bool stderr_is_terminal() {
  return ::isatty(STDERR_FILENO) == 1;
}
}  // namespace pcso::cli

int main(int argc, char** argv) {
  CLI::App app{
      "pcso: prefiltered cross-section occluders (bake meshes, inspect and query impostors)"};
  app.set_version_flag("--version", std::string("pcso ") + PCSO_VERSION_STRING + " (format " +
                                        std::to_string(PCSO_VERSION_MAJOR) + "." +
                                        std::to_string(PCSO_VERSION_MINOR) + ")");
  app.require_subcommand(1);
  int status = 0;
  pcso::cli::register_bake(app, &status);
  pcso::cli::register_batch(app, &status);
  pcso::cli::register_export_exr(app, &status);
  pcso::cli::register_import_exr(app, &status);
  pcso::cli::register_inspect(app, &status);
  pcso::cli::register_verify(app, &status);
  pcso::cli::register_eval(app, &status);
  pcso::cli::register_query(app, &status);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 2 (CLI11's own codes, 105 to 115,
    // say which rule failed, which the message already does).
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcso: error: %s\n", e.what());
    return 1;
  }
  return status;
}
