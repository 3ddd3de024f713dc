#!/bin/sh
# Instructions per query of one benchmark, counted by callgrind: repeatable on a loaded
# machine where nanoseconds are not. Usage (from the build directory):
#   benchmarks/callgrind_per_query.sh MODE/KIND/ENCODING [PASSES] [benchmark options...]
# e.g. ../benchmarks/callgrind_per_query.sh batch/p2p/unorm8 4
# With PCSO_QUERY_BENCHMARK=benchmarks/pcso_scene_benchmark, MODE is forest/N (a forest of N
# instances, docs/results.md "Scenes").
# Counts only pcso_profile_passes (the bake and the shaft set-up are left out) and prints
# Ir / (PASSES x queries per pass), and the mispredicted branches per query of callgrind's
# simulated predictor (conditional + indirect): a repeatable stand-in for what a branchy
# loop costs beyond its instructions.
set -eu
name=$1
passes=${2:-2}
[ $# -ge 2 ] && shift 2 || shift 1
bench=${PCSO_QUERY_BENCHMARK:-benchmarks/pcso_query_benchmark}
out=$(mktemp /tmp/pcso_callgrind.XXXXXX)
trap 'rm -f "$out"' EXIT
line=$(valgrind --tool=callgrind --branch-sim=yes --callgrind-out-file="$out" \
  --toggle-collect=pcso_profile_passes "$bench" "$@" --profile "$name" "$passes" 2>/dev/null)
queries=$(echo "$line" | sed -n 's/.*: \([0-9]*\) queries x \([0-9]*\) passes.*/\1 \2/p')
summary=$(sed -n 's/^summary: *//p' "$out")  # Ir Bc Bcm Bi Bim
echo "$line" >&2
echo "$queries $summary" | awk -v name="$name" \
  '{ q = $1 * $2; printf "%s: %.0f Ir/query, %.2f mispredicted branches/query\n", name, $3 / q, ($5 + $7) / q }'
