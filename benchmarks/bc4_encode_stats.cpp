// The BC4 encoder on real bakes (a table, not Google Benchmark): for each mesh given, bakes
// it at the default settings with float texels, encodes every level as BC4 and prints what
// the encoder did: blocks elided, how often the exhaustive search beat libsquish, the error
// of libsquish's blocks and of the blocks kept (in 8-bit steps), and the encode time.
//   pcso_bc4_encode_stats MESH...
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <vector>

#include "bake.h"
#include "bc4_encoder.h"
#include "impostor/impostor.hpp"
#include "mesh_loader.h"

namespace {

void print_row(const char* name, const pcso::Bc4Stats& s, double seconds) {
  const double stored = double(s.blocks - s.empty - s.full);
  const double texels = double(s.texels > 0 ? s.texels : 1);
  std::printf("| %s | %llu | %.1f%% | %.1f%% | %.1f%% | %.3f | %.3f | %u | %u | %.2f |\n", name,
              static_cast<unsigned long long>(s.blocks), 100.0 * double(s.empty) / double(s.blocks),
              100.0 * double(s.full) / double(s.blocks),
              100.0 * double(s.exhaustive_better) / (stored > 0 ? stored : 1.0),
              std::sqrt(s.squish_squared_error / texels),
              std::sqrt(s.chosen_squared_error / texels), s.squish_max_error, s.chosen_max_error,
              seconds);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MESH...\n", argv[0]);
    return 2;
  }
  std::printf(
      "| mesh | blocks | empty | full | search beats libsquish | RMS libsquish | RMS kept | max "
      "libsquish | max kept | encode s |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  pcso::Bc4Stats total;
  double total_seconds = 0;
  try {
    for (int i = 1; i < argc; ++i) {
      pcso::BakeSettings settings;
      settings.encoding = PCSO_ENCODING_FLOAT;  // the coverage the encoder starts from
      settings.depth = false;                   // the coverage's statistics only
      const std::vector<uint8_t> bytes = pcso::bake_impostor(pcso::load_mesh(argv[i]), settings);
      const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size());
      const imp_asset_info info = asset.info();
      pcso::Bc4Stats stats;
      double seconds = 0;
      for (uint32_t p = 0; p < info.plane_count; ++p) {
        for (uint32_t l = 0; l < info.level_count; ++l) {
          const imp_level_info li = asset.level(p, l);
          std::vector<float> texels;
          for (uint32_t y = 0; y < li.height; ++y) {
            const std::vector<float> row = asset.decode_row(p, l, y);
            texels.insert(texels.end(), row.begin(), row.end());
          }
          std::vector<uint8_t> payload;
          const auto start = std::chrono::steady_clock::now();
          pcso::encode_bc4(texels, li.width, li.height, &payload, &stats);
          seconds +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        }
      }
      print_row(info.source_name, stats, seconds);
      total.add(stats);
      total_seconds += seconds;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  print_row("all", total, total_seconds);
  return 0;
}
