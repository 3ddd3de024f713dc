#!/usr/bin/env bash
# Regenerates the "pbrt-v3" section of docs/results.md: renders the sample scene (scene.sh)
# with ordinary shadow rays and with impostor shafts, times them, measures their error against
# a high-spp ray-traced reference, and writes the PNGs of docs/images/pbrt/.
#
#   render-results.sh [BUILD]     BUILD: a pcso build (default build/), installed to BUILD/install
#
# pbrt-v3 comes from build.sh (PBRT_V3_SRC or the shared archive). Times are CPU seconds (user +
# system) of whole pbrt runs on one thread (--nthreads 1: parsing, BVH build and render), the
# fastest of 3 runs (one run for those over 5 s); errors are idiff's RMS error (image, ground)
# against the reference, which uses another sampler (sobol) than the measured runs (halton) so
# that their noise is independent of its own. The reference is rendered once and kept (delete
# BUILD/pbrt-v3-results/reference.exr to render it again). Prints a markdown table and the
# equal-error lines; it took 50 minutes on 2 cores shared with other builds, two thirds of it
# the reference.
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
ray_spp="4 8 16 32 64 128 256"
impostor_spp="4 16 64"

# render NAME VARIANT SPP [MODE]: writes NAME.exr and NAME.log, prints the CPU seconds of the
# fastest of 3 runs on one thread (one run when it takes over 5 s)
render() {
  local name=$1 best="" t
  write_scene "$2" "$3" "$name.exr" "${4:-perlight}" >"$name.pbrt"
  for _ in 1 2 3; do
    /usr/bin/time -o "$name.time" -f "%U %S" "$pbrt" --nthreads 1 "$name.pbrt" >"$name.log" 2>&1
    t=$(awk '{ print $1 + $2 }' "$name.time")
    best=$(awk -v a="$best" -v b="$t" 'BEGIN { print (a == "" || b < a) ? b : a }')
    awk -v t="$t" 'BEGIN { exit !(t > 5) }' && break
  done
  echo "$best"
}
# rms IMAGE [REGION]: idiff's RMS error against the reference, over the image or over REGION
# (an oiiotool --cut geometry)
rms() {
  if [ $# -eq 1 ]; then
    idiff -v -fail 1e9 -warn 1e9 reference.exr "$1" | awk '/RMS error/ { print $NF }'
  else
    oiiotool reference.exr --cut "$2" -o cut-reference.exr
    oiiotool "$1" --cut "$2" -o cut-image.exr
    idiff -v -fail 1e9 -warn 1e9 cut-reference.exr cut-image.exr | awk '/RMS error/ { print $NF }'
  fi
}
# The ground in front of the tree, where its shadow falls (the lower third of the image).
ground=160x40+0+80

# 1. The timed runs.
: >runs.dat # label, file, spp, CPU s
for spp in $ray_spp; do
  echo "rays rays-$spp $spp $(render "rays-$spp" rays "$spp")" >>runs.dat
done
for spp in $impostor_spp; do
  for mode in perlight persample; do
    echo "$mode impostor-$mode-$spp $spp $(render "impostor-$mode-$spp" impostor "$spp" "$mode")" >>runs.dat
  done
done
echo "none none-16 16 $(render none-16 none 16)" >>runs.dat

# 2. The reference: once, on every core, not timed.
if [ ! -f reference.exr ]; then
  write_scene rays "$reference_spp" reference.exr perlight sobol >reference.pbrt
  "$pbrt" --quiet reference.pbrt
fi

# 3. Errors, the table and the equal-error lines: the spp at which ray runs reach the error of
# an impostor run, interpolated in log spp against log error between the two bracketing ray
# runs (time likewise).
echo "| image | spp | CPU s (1 thread) | RMS error, image | RMS error, ground |"
echo "|---|---|---|---|---|"
: >errors.dat # label, spp, CPU s, RMS image, RMS ground
while read -r label file spp t; do
  case $label in
    rays) what="ordinary shadow rays" ;;
    none) what="no occluder" ;;
    *) what="impostor shafts ($label)" ;;
  esac
  echo "$label $spp $t $(rms "$file.exr") $(rms "$file.exr" "$ground")" >>errors.dat
  echo "| $what | $spp | $t | $(rms "$file.exr") | $(rms "$file.exr" "$ground") |"
done <runs.dat
echo
for spp in $impostor_spp; do
  for column in 4 5; do
    awk -v spp="$spp" -v c="$column" '
      $1 == "perlight" && $2 == spp { e = $c; ti = $3 }
      $1 == "rays" { n[++k] = $2; t[k] = $3; r[k] = $c }
      END {
        what = (c == 4) ? "image" : "ground"
        for (i = 1; i < k; i++)
          if (r[i] >= e && r[i + 1] <= e) {
            f = log(e / r[i]) / log(r[i + 1] / r[i])
            printf "equal error, %s: impostor (perlight) %s spp, RMS %s, %s CPU s; ordinary shadow rays need ~%.0f spp, ~%.2f CPU s\n",
              what, spp, e, ti, exp(log(n[i]) + f * log(n[i + 1] / n[i])), exp(log(t[i]) + f * log(t[i + 1] / t[i]))
            exit
          }
        printf "equal error, %s: impostor (perlight) %s spp, RMS %s: outside the ray runs (%s to %s spp)\n",
          what, spp, e, n[1], n[k]
      }' errors.dat
  done
done
echo
echo "Impostor statistics of impostor-perlight-16 (pbrt's own counters):"
grep -E "Impostors|Shaft" impostor-perlight-16.log

for name in reference rays-16 impostor-perlight-16 none-16; do
  oiiotool "$name.exr" --colorconvert linear sRGB -o "$images/$name.png"
done
echo "PNGs in $images" >&2
