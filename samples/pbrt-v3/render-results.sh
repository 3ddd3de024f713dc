#!/usr/bin/env bash
# Regenerates the "pbrt-v3" section of docs/results.md: renders the sample scene (scene.sh)
# with ordinary shadow rays and with impostor shafts, times them, measures their error against
# a high-spp ray-traced reference, and writes the PNGs of docs/images/pbrt/.
#
#   render-results.sh [BUILD]     BUILD: a pcso build (default build/), installed to BUILD/install
#
# pbrt-v3 comes from build.sh (PBRT_V3_SRC or the shared archive). Times are CPU seconds (user +
# system) of whole pbrt runs on one thread (--nthreads 1: parsing, BVH build and render), the
# fastest of 3 runs; errors are idiff's RMS error over the image against the reference, which
# uses another sampler (sobol) than the measured runs (halton) so that their noise is
# independent of its own. Prints a markdown table; about 15 minutes on 2 shared cores.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
# shellcheck source=SCRIPTDIR/scene.sh
source "$here/scene.sh"

cmake --install "$build" --prefix "$build/install" >/dev/null
pbrt=$(IMPOSTOR_PREFIX="$build/install" "$here/build.sh")
work="$build/pbrt-v3-results"
images="$root/docs/images/pbrt"
prepare_tree "$build" "$work"
mkdir -p "$images"
cd "$work"

reference_spp=2048
ray_spp="16 32 64 128 256 512"
impostor_spp="16 64"

# render NAME VARIANT SPP [MODE]: writes NAME.exr and NAME.log, prints the CPU seconds of the
# fastest of 3 runs on one thread
render() {
  local name=$1 best="" t
  write_scene "$2" "$3" "$name.exr" "${4:-perlight}" >"$name.pbrt"
  for _ in 1 2 3; do
    t=$( { /usr/bin/time -f "%U %S" "$pbrt" --nthreads 1 "$name.pbrt" >"$name.log" 2>&1; } 2>&1 |
      awk '{ print $1 + $2 }')
    best=$(awk -v a="$best" -v b="$t" 'BEGIN { print (a == "" || b < a) ? b : a }')
  done
  echo "$best"
}
rms() { idiff -v -fail 1e9 -warn 1e9 reference.exr "$1" | awk '/RMS error/ { print $NF }'; }

# The reference: once, on every core, not timed.
write_scene rays "$reference_spp" reference.exr perlight sobol >reference.pbrt
"$pbrt" --quiet reference.pbrt
echo "| image | spp | CPU s (1 thread) | RMS error vs reference |"
echo "|---|---|---|---|"
for spp in $ray_spp; do
  t=$(render "rays-$spp" rays "$spp")
  echo "| ordinary shadow rays | $spp | $t | $(rms "rays-$spp.exr") |"
done
for spp in $impostor_spp; do
  for mode in perlight persample; do
    t=$(render "impostor-$mode-$spp" impostor "$spp" "$mode")
    echo "| impostor shafts ($mode) | $spp | $t | $(rms "impostor-$mode-$spp.exr") |"
  done
done
t=$(render none-16 none 16)
echo "| no occluder | 16 | $t | $(rms none-16.exr) |"
echo
echo "Impostor statistics of impostor-perlight-16 (pbrt's own counters):"
grep -E "Impostors|Shaft" impostor-perlight-16.log

for name in reference rays-16 impostor-perlight-16 none-16; do
  oiiotool "$name.exr" --colorconvert linear sRGB -o "$images/$name.png"
done
oiiotool rays-16.exr impostor-perlight-16.exr none-16.exr --mosaic 3x1 \
  --colorconvert linear sRGB -o "$images/side-by-side.png"
echo "PNGs in $images" >&2
