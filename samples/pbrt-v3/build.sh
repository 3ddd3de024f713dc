#!/usr/bin/env bash
# Builds pbrt-v3 with impostor soft shadows (pbrt-v3-impostor.patch) against an installed
# libimpostor, and prints the path of the renderer on stdout (progress goes to stderr).
#
#   build.sh [ARCHIVE]
#
# The pbrt-v3 source (commit 13d871f, with its submodules) comes from, in this order:
#   PBRT_V3_SRC          a source tree, copied (never modified);
#   ARCHIVE              a .tar.gz holding the folder pbrt-v3/;
#   PCSO_PBRT_ARCHIVE    the same, from the environment;
#   ../shared/renderers/pbrt-v3-13d871f.tar.gz relative to the repository.
# Other settings:
#   IMPOSTOR_PREFIX      where libimpostor is installed (cmake --install --prefix),
#                        default build/install of the repository;
#   PCSO_PBRT_BUILD      the work folder, default build-pbrt-v3 of the repository: src/pbrt-v3
#                        (the patched source), build/ (its CMake build, pbrt in build/pbrt).
# A second run reuses both: the patch is re-applied only when it changed (the files it touches
# are rebuilt, nothing else), and ccache is used when it is installed.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
patch_file="$here/pbrt-v3-impostor.patch"
archive=${1:-${PCSO_PBRT_ARCHIVE:-$root/../shared/renderers/pbrt-v3-13d871f.tar.gz}}
prefix=${IMPOSTOR_PREFIX:-$root/build/install}
work=${PCSO_PBRT_BUILD:-$root/build-pbrt-v3}
src="$work/src/pbrt-v3"

say() { echo "$*" >&2; }
fail() {
  say "build.sh: error: $*"
  exit 1
}

if [ ! -f "$prefix/include/impostor/impostor.h" ]; then
  fail "no libimpostor installed under IMPOSTOR_PREFIX=$prefix (run: cmake --install BUILD --prefix $prefix)"
fi
prefix=$(cd "$prefix" && pwd)

# 1. The pristine source, once. A stamp says where it came from, so a different source starts
# over instead of mixing trees.
origin=${PBRT_V3_SRC:-$archive}
if [ ! -f "$work/source.stamp" ] || [ "$(cat "$work/source.stamp")" != "$origin" ]; then
  rm -rf "$work/src" "$work/applied.patch"
  mkdir -p "$work/src"
  if [ -n "${PBRT_V3_SRC:-}" ]; then
    [ -f "$PBRT_V3_SRC/src/core/integrator.cpp" ] || fail "PBRT_V3_SRC=$PBRT_V3_SRC is not a pbrt-v3 source tree"
    [ -d "$PBRT_V3_SRC/src/ext/glog/cmake" ] || fail "PBRT_V3_SRC=$PBRT_V3_SRC lacks its submodules (git submodule update --init)"
    say "== copying $PBRT_V3_SRC"
    cp -a "$PBRT_V3_SRC" "$src"
  else
    [ -f "$archive" ] || fail "no pbrt-v3 archive at $archive (give a path, or set PBRT_V3_SRC)"
    say "== unpacking $archive"
    tar -xzf "$archive" -C "$work/src"
    [ -d "$src" ] || fail "$archive holds no folder pbrt-v3/"
  fi
  echo "$origin" >"$work/source.stamp"
fi

# 2. The patch: take back the one applied before when it differs from today's.
if [ ! -f "$work/applied.patch" ] || ! cmp -s "$work/applied.patch" "$patch_file"; then
  if [ -f "$work/applied.patch" ]; then
    say "== patch changed: reverting the previous one"
    patch -d "$src" -p1 -R -s <"$work/applied.patch" || fail "could not revert $work/applied.patch; remove $work to start over"
  fi
  say "== applying $(basename "$patch_file")"
  patch -d "$src" -p1 -s --no-backup-if-mismatch <"$patch_file" || fail "$patch_file does not apply to $src"
  cp "$patch_file" "$work/applied.patch"
fi

# 3. Configure (cheap when nothing changed) and build the renderer.
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
generator=()
if [ ! -f "$work/build/CMakeCache.txt" ] && command -v ninja >/dev/null; then
  generator=(-G Ninja)
fi
cmake -S "$src" -B "$work/build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" "${launcher[@]}" >"$work/configure.log" 2>&1 ||
  fail "configuring pbrt-v3 failed; see $work/configure.log"
cmake --build "$work/build" --target pbrt_exe -j "${PCSO_PBRT_JOBS:-$(nproc)}" >"$work/build.log" 2>&1 ||
  {
    tail -n 30 "$work/build.log" >&2
    fail "building pbrt-v3 failed; see $work/build.log"
  }
echo "$work/build/pbrt"
