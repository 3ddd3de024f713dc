// The harnesses' invariant check (fuzz_targets.h).
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.h"
#include "impostor/impostor.h"

namespace pcso::fuzz {

void check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant failed: %s\n", what);
  std::abort();
}

void check_opens_verified(const std::vector<uint8_t>& bytes, const char* what) {
  imp_open_options options = imp_open_options_default();
  options.flags = IMP_OPEN_VERIFY_PAYLOADS;
  imp_asset* asset = nullptr;
  char err[512] = "";
  const imp_result r =
      imp_asset_open_memory(bytes.data(), bytes.size(), &options, &asset, err, sizeof err);
  if (r != IMP_OK) std::fprintf(stderr, "%s asset refused: %s\n", what, err);
  check(r == IMP_OK, "a produced asset opens with payload verification");
  imp_asset_close(asset);
}

}  // namespace pcso::fuzz
