// The harnesses' invariant check (fuzz_targets.h).
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.h"

namespace pcso::fuzz {

void check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant failed: %s\n", what);
  std::abort();
}

}  // namespace pcso::fuzz
