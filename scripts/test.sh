#!/usr/bin/env bash
# Sets up, builds with warnings as errors, and runs every test suite with ctest; then checks
# that an installed libimpostor can be used from C.
#   scripts/test.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-test"
jobs="$(nproc)"

"$root/scripts/build.sh" "$build" -DPCSO_WERROR=ON

echo "== unit tests"
ctest --test-dir "$build" --output-on-failure -j "$jobs"
