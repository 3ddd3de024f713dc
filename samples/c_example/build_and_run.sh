#!/usr/bin/env bash
# Builds the C example against an installed libimpostor, both ways a user would, and runs
# each build on an asset:
#   1. CMake:      find_package(impostor) with -DCMAKE_PREFIX_PATH=PREFIX
#   2. pkg-config: cc main.c $(pkg-config --cflags --libs impostor)
# Usage: build_and_run.sh PREFIX ASSET.pcso    (PREFIX as given to cmake --install --prefix)
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 PREFIX ASSET.pcso" >&2
  exit 2
fi
prefix=$(cd "$1" && pwd)
asset=$2
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== CMake build (find_package(impostor))"
cmake -S "$here" -B "$work/cmake" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release
cmake --build "$work/cmake"
"$work/cmake/c_example" "$asset"

echo "== pkg-config build"
pc_dir=""
for d in "$prefix"/lib*/pkgconfig "$prefix"/lib/*/pkgconfig; do
  if [ -f "$d/impostor.pc" ]; then pc_dir=$d; break; fi
done
if [ -z "$pc_dir" ]; then
  echo "impostor.pc not found under $prefix" >&2
  exit 1
fi
export PKG_CONFIG_PATH="$pc_dir${PKG_CONFIG_PATH:+:$PKG_CONFIG_PATH}"
libdir=$(pkg-config --variable=libdir impostor)
# shellcheck disable=SC2046  # pkg-config output is meant to be word-split
cc -std=c99 -Wall -Wextra -Wpedantic -Werror "$here/main.c" -o "$work/c_example_pc" \
  $(pkg-config --cflags --libs impostor) -Wl,-rpath,"$libdir"
"$work/c_example_pc" "$asset"

echo "== c_example: both builds ran"
