// The libFuzzer entry point of one harness: built once per target with PCSO_FUZZ_TARGET set
// to its entry function in fuzz_targets.h (tests/fuzz/CMakeLists.txt).
#include "fuzz_targets.h"

#ifndef PCSO_FUZZ_TARGET
#error "PCSO_FUZZ_TARGET must name an entry function of fuzz_targets.h"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pcso::fuzz::PCSO_FUZZ_TARGET(data, size);
}
