#!/usr/bin/env bash
# The main job: set up, build, generate the project's sample asset library (OBJ, PLY, glTF,
# GLB), bake every asset into a .pcso impostor and print a summary.
#   scripts/bake-samples.sh [OUTPUT_DIR]      (default: build/sample-library)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
out="${1:-$build/sample-library}"

"$root/scripts/build.sh" "$build"

assets="$build/sample-assets"
"$build/samples/assets/pcso-make-samples" "$assets"
mkdir -p "$out"
echo
echo "Baking the sample library from $assets into $out"
"$build/tools/pcso/pcso" bake "$assets"/*.obj "$assets"/*.ply "$assets"/*.gltf "$assets"/*.glb -o "$out"
echo
ls -l "$out"
