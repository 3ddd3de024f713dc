#!/usr/bin/env bash
# Sets up, builds with warnings as errors, runs every test suite with ctest, then checks that
# an installed libimpostor is self-contained and usable from plain C; last, builds and runs
# the suite again under AddressSanitizer + UndefinedBehaviorSanitizer (docs/robustness.md).
#   scripts/test.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-test"
jobs="$(nproc)"

"$root/scripts/build.sh" "$build" -DPCSO_WERROR=ON

echo "== unit tests"
ctest --test-dir "$build" --output-on-failure -j "$jobs"

echo "== installed libimpostor"
prefix="$build/install"
rm -rf "$prefix"
cmake --install "$build" --prefix "$prefix" >/dev/null
lib="$(find "$prefix" -name 'libimpostor.so*' -type f | head -n 1)"
# The runtime links nothing but the C/C++ runtime: no baker dependency may leak into it.
extra="$(ldd "$lib" | awk '{print $1}' | grep -vE '^(linux-vdso|/lib64/ld-linux|libstdc\+\+|libm|libgcc_s|libc)[.-]' || true)"
if [ -n "$extra" ]; then
  echo "libimpostor depends on more than the C++ runtime: $extra" >&2
  exit 1
fi
echo "libimpostor dependencies: $(ldd "$lib" | awk '{print $1}' | tr '\n' ' ')"
"$root/samples/c_example/build_and_run.sh" "$prefix" "$root/tests/golden/pcso-v1.0-unorm8.pcso"
# pbrt-v3 patched for impostor shadows, built against that prefix (skipped without its source).
"$root/samples/pbrt-v3/test.sh" "$build" "$prefix"

echo "== unit tests under AddressSanitizer + UndefinedBehaviorSanitizer"
# -O1 -g1 halves the compile time of -O2 -g and keeps file:line in every report. The samples
# are left out: their renderer tests are the slowest and read no untrusted input; with them off
# the default target is exactly the libraries, pcso and the tests. LeakSanitizer works in our
# CI containers, so leaks fail the run; UBSan findings abort (-fno-sanitize-recover). The
# options are exported before the build because gtest_discover_tests runs the test binaries
# there. Cost on 2 cores: about 10 minutes of build and 3 of tests (docs/robustness.md).
export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
asan="$root/build-test-asan"
"$root/scripts/build.sh" "$asan" -DPCSO_WERROR=ON -DPCSO_SANITIZE=address \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DPCSO_BUILD_SAMPLES=OFF
# LeakSanitizer's stop-the-world tracer itself sometimes crashes at process exit ("Tracer
# caught signal 11", "LeakSanitizer has encountered a fatal error"), after a test body that
# passed: a known flake of the sanitizer runtime, seen in this project's CI once, in test_exr
# (whose OpenImageIO worker threads exit with the process). When that signature is in the
# output, the failed tests run once more, alone; they must pass then. Any other failure fails
# the run.
log="$asan/ctest-output.txt"
if ! ctest --test-dir "$asan" --output-on-failure -j "$jobs" 2>&1 | tee "$log"; then
  if grep -q 'LeakSanitizer has encountered a fatal error' "$log"; then
    echo "== LeakSanitizer's tracer crashed at exit; the failed tests once more, one at a time"
    ctest --test-dir "$asan" --rerun-failed --output-on-failure -j 1
  else
    exit 1
  fi
fi
