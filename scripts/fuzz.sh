#!/usr/bin/env bash
# Builds one libFuzzer harness with clang (-fsanitize=fuzzer,address,undefined) and runs it
# for SECONDS on its seed corpus (docs/robustness.md):
#   scripts/fuzz.sh TARGET SECONDS [libFuzzer options...]
#   scripts/fuzz.sh list
# TARGET: pcso_reader, mesh_obj, mesh_ply, mesh_off, mesh_stl, mesh_gltf, mesh_glb, exr_import.
# Reproduce a finding:  build-fuzz/tests/fuzz/fuzz_TARGET path/to/crash-file
#
# Environment: PCSO_FUZZ_BUILD (build directory, default build-fuzz), PCSO_FUZZ_JOBS (build
# jobs, default 2), PCSO_FUZZ_NICE (niceness of the run, default 10), PCSO_FUZZ_MAX_LEN
# (largest input, default 65536), PCSO_FUZZ_RESEED=1 (rebuild the seed corpus),
# PCSO_TESTDATA (../shared/testdata by default; used when present).
#
# The corpus the fuzzer grows is kept in BUILD/fuzz-corpus/TARGET between runs; findings go
# to BUILD/fuzz-artifacts/TARGET/. A finding makes the script exit non-zero.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
targets="pcso_reader mesh_obj mesh_ply mesh_off mesh_stl mesh_gltf mesh_glb exr_import"

usage() {
  echo "usage: scripts/fuzz.sh TARGET SECONDS [libFuzzer options...] | scripts/fuzz.sh list" >&2
  echo "targets: $targets" >&2
  exit 2
}
[ $# -ge 1 ] || usage
if [ "$1" = list ]; then
  printf '%s\n' $targets
  exit 0
fi
[ $# -ge 2 ] || usage
target="$1"
seconds="$2"
shift 2
case " $targets " in *" $target "*) ;; *) echo "unknown target '$target'" >&2; usage ;; esac
[[ "$seconds" =~ ^[0-9]+$ ]] || usage

build="${PCSO_FUZZ_BUILD:-$root/build-fuzz}"
jobs="${PCSO_FUZZ_JOBS:-2}"
for tool in clang clang++; do
  command -v "$tool" >/dev/null || { echo "scripts/fuzz.sh needs $tool (apt-get install clang)" >&2; exit 1; }
done

# Everything instrumented for coverage and built with ASan+UBSan (PCSO_SANITIZE=address);
# libimpostor static so that the harness and the library are one instrumented image.
if [ ! -f "$build/CMakeCache.txt" ]; then
  generator=()
  command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" "${generator[@]}" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPCSO_BUILD_FUZZERS=ON -DPCSO_SANITIZE=address \
    -DPCSO_BUILD_TESTS=OFF -DIMPOSTOR_BUILD_SHARED=OFF -DPCSO_WERROR=ON
fi
build_targets=("fuzz_$target")
seeds="$build/fuzz-seeds/$target"
need_seeds=0
if [ ! -d "$seeds" ] || [ "${PCSO_FUZZ_RESEED:-0}" = 1 ]; then
  need_seeds=1
  # .pcso and EXR seeds are baked and exported by the pcso command line; meshes come from
  # the sample asset generator.
  build_targets+=(pcso-make-samples)
  case "$target" in pcso_reader | exr_import) build_targets+=(pcso) ;; esac
fi
cmake --build "$build" --target "${build_targets[@]}" -j "$jobs"

if [ "$need_seeds" = 1 ]; then
  PCSO="$build/tools/pcso/pcso" PCSO_MAKE_SAMPLES="$build/samples/assets/pcso-make-samples" \
    ASAN_OPTIONS="detect_leaks=0" "$root/tests/fuzz/make_seed_corpus.sh" "$target" "$seeds"
fi

corpus="$build/fuzz-corpus/$target"
artifacts="$build/fuzz-artifacts/$target"
mkdir -p "$corpus" "$artifacts"
dict=""
case "$target" in
  pcso_reader) dict=pcso ;;
  mesh_gltf | mesh_glb) dict=gltf ;;
  exr_import) dict=exr ;;
  *) dict="${target#mesh_}" ;;
esac
options=(-max_total_time="$seconds" -max_len="${PCSO_FUZZ_MAX_LEN:-65536}" -print_final_stats=1
  -artifact_prefix="$artifacts/" -dict="$root/tests/fuzz/dict/$dict.dict")
echo "== fuzz_$target for $seconds s (corpus $corpus, seeds $seeds)"
status=0
nice -n "${PCSO_FUZZ_NICE:-10}" "$build/tests/fuzz/fuzz_$target" "${options[@]}" "$@" \
  "$corpus" "$seeds" || status=$?
if [ "$status" -ne 0 ]; then
  echo "fuzz_$target found a problem (exit $status); inputs in $artifacts:" >&2
  ls -1 "$artifacts" >&2 || true
  echo "reproduce: $build/tests/fuzz/fuzz_$target $artifacts/<file>" >&2
fi
exit "$status"
