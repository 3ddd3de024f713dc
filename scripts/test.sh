#!/usr/bin/env bash
# Sets up, builds with warnings as errors, runs every test suite with ctest, then checks that
# an installed libimpostor is self-contained and usable from plain C.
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
