#!/usr/bin/env bash
# Integration test of impostor soft shadows in pbrt-v3: builds the patched renderer against an
# installed libimpostor (build.sh), bakes the sample tree, renders the tree on a ground plane
# under a spherical area light three ways at the same samples per pixel (ordinary shadow rays,
# impostor shadows, no occluder) and checks with idiff that the impostor image is close to the
# ray-traced one while the image without the occluder is not, so the shadow provably comes from
# the impostor. Also: the tree placed as an object instance renders the same image, a
# shadow-only impostor casts the same shadow, and a missing or corrupt .pcso stops pbrt with a
# message naming the file.
#
#   test.sh BUILD PREFIX
#     BUILD   a pcso build with pcso and pcso-make-samples (scripts/build.sh)
#     PREFIX  libimpostor installed from it (cmake --install BUILD --prefix PREFIX)
# The pbrt-v3 source: PBRT_V3_SRC, or the archive of build.sh (PCSO_PBRT_ARCHIVE, default
# ../shared/renderers/pbrt-v3-13d871f.tar.gz); without either the test is skipped.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD PREFIX" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
prefix=$(cd "$2" && pwd)
archive=${PCSO_PBRT_ARCHIVE:-$root/../shared/renderers/pbrt-v3-13d871f.tar.gz}
if [ -z "${PBRT_V3_SRC:-}" ] && [ ! -f "$archive" ]; then
  echo "pbrt-v3 test skipped: no pbrt-v3 source (set PBRT_V3_SRC to a pbrt-v3 checkout at" \
    "13d871f with submodules, or PCSO_PBRT_ARCHIVE to its .tar.gz; $archive is absent)"
  exit 0
fi
# shellcheck source=SCRIPTDIR/scene.sh
source "$here/scene.sh"

# Thresholds on idiff's RMS error (linear radiance, every channel), about twice or half the
# values measured at 16 spp (samples/pbrt-v3/README.md). The renders are deterministic (the
# halton sampler), so the margins cover changes of compiler, libimpostor and bake, not noise.
# "ground" is the image's lower third, ground only, where the tree's shadow falls: without the
# occluder that region differs only by the shadow.
spp=16
image_close=0.02  # impostor against rays, whole image: measured 0.0087
ground_close=0.03 # impostor (shadow-only) against rays, ground: measured 0.0140 (0.0152)
ground_far=0.05   # no occluder against rays, ground: measured 0.1057
same=0.0001       # instanced against impostor, whole image: measured 0

echo "== building pbrt-v3 with impostor shadows"
pbrt=$(IMPOSTOR_PREFIX="$prefix" PCSO_PBRT_BUILD="$build/pbrt-v3" "$here/build.sh" "$archive")
work="$build/pbrt-v3-test"
prepare_tree "$build" "$work"
cd "$work"

echo "== rendering at $spp samples per pixel"
variants="rays impostor none instanced shadowonly"
for variant in $variants; do
  write_scene "$variant" "$spp" "$variant.exr" >"$variant.pbrt"
  # Without --quiet pbrt prints its statistics, the impostors' among them.
  "$pbrt" "$variant.pbrt" >"$variant.log" 2>&1 || {
    cat "$variant.log" >&2
    exit 1
  }
done
grep -E "Impostors|Shaft" impostor.log || {
  echo "the impostor render reports no impostor statistics" >&2
  exit 1
}

rms() { # RMS error between two images, as idiff prints it
  idiff -v -fail 1e9 -warn 1e9 "$1" "$2" | awk '/RMS error/ { print $NF }'
}
check() { # check WHAT VALUE OP LIMIT: OP is < or >
  if awk -v v="$2" -v l="$4" -v op="$3" 'BEGIN { exit !((op == "<") ? v < l : v > l) }'; then
    echo "   $1: RMS $2 ($3 $4: ok)"
  else
    echo "   $1: RMS $2, expected $3 $4" >&2
    exit 1
  fi
}
for variant in $variants; do
  oiiotool "$variant.exr" --cut 160x40+0+80 -o "$variant-ground.exr"
done
echo "== idiff against the ray-traced image"
check "impostor shadows, image " "$(rms rays.exr impostor.exr)" "<" "$image_close"
check "impostor shadows, ground" "$(rms rays-ground.exr impostor-ground.exr)" "<" "$ground_close"
check "no occluder, ground     " "$(rms rays-ground.exr none-ground.exr)" ">" "$ground_far"
check "shadow-only, ground     " "$(rms rays-ground.exr shadowonly-ground.exr)" "<" "$ground_close"
check "instanced vs impostor   " "$(rms impostor.exr instanced.exr)" "<" "$same"

echo "== bad impostor files stop pbrt with a message"
expect_error() { # expect_error NAME PCSO PATTERN
  sed "s#\"tree.pcso\"#\"$2\"#" impostor.pbrt >"$1.pbrt"
  if timeout 120 "$pbrt" --quiet "$1.pbrt" >"$1.log" 2>&1; then
    echo "   $1: pbrt succeeded" >&2
    exit 1
  fi
  grep -qE -- "$3" "$1.log" || {
    echo "   $1: the message does not say '$3':" >&2
    cat "$1.log" >&2
    exit 1
  }
  echo "   $1: $(grep -m1 -E -- "$3" "$1.log")"
}
head -c 4000 tree.pcso >truncated.pcso
expect_error missing missing.pcso 'Error: Impostor .*missing\.pcso.*No such file'
expect_error corrupt truncated.pcso 'Error: Impostor .*truncated\.pcso.*\(truncated\)'
echo "== pbrt-v3 impostor shadows: ok"
