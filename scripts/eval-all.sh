#!/usr/bin/env bash
# Regenerates the figures of docs/results.md: `pcso eval` on the procedural sample assets and on
# every mesh of ../shared/testdata/meshes (skipped when that folder is absent), each with the
# default bake and the candidate default bakes (`--sweep-set defaults`, the previous default
# among them), the full sweep charts of stanford-bunny.obj and lsys_tree.obj into docs/images/,
# and the generated tables of docs/results.md (the text between its `<!-- BEGIN name -->` and
# `<!-- END name -->` markers; everything else on the page is left alone).
#
#   scripts/eval-all.sh [BUILD_DIR]          # default build/; configures and builds if needed
#
# Environment: PCSO_TESTDATA (default <repo>/../shared/testdata), PCSO_EVAL_OUT (run
# directories, default BUILD_DIR/eval), PCSO_EVAL_ARGS (extra `pcso eval` options for every run,
# e.g. "--queries 50" for a quick look), PCSO_EVAL_SWEEP=0 to skip the sweeps (the slow part).
# On 2 cores a run takes 20-140 s (igea_binary.ply, 270k triangles, is the slowest), a full
# sweep 2-5 minutes; the whole script about 15-20 minutes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
testdata="${PCSO_TESTDATA:-$root/../shared/testdata}"
out="${PCSO_EVAL_OUT:-$build/eval}"
extra=(${PCSO_EVAL_ARGS:-})
sweep="${PCSO_EVAL_SWEEP:-1}"
images="$root/docs/images"
results="$root/docs/results.md"

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build" -j 2 --target pcso pcso-make-samples
pcso="$build/tools/pcso/pcso"

mkdir -p "$out/md" "$images"
"$build/samples/assets/pcso-make-samples" "$out/sample-assets" >/dev/null
meshes=()
for f in tree.obj fence.ply blob.gltf rocks.glb leafcard.obj pillar.ply; do
  meshes+=("$out/sample-assets/$f")
done
if [ -d "$testdata/meshes" ]; then
  for f in "$testdata"/meshes/*; do meshes+=("$f"); done
else
  echo "eval-all: $testdata/meshes not found; sample assets only" >&2
fi

dirs=()
for m in "${meshes[@]}"; do
  name="$(basename "$m")"
  stem="${name%.*}"
  ext="${name##*.}"
  run="$out/runs/${stem}-${ext}"
  echo "== $name" >&2
  # Every run also scores the candidate default bakes (the previous default 16 x 256 among
  # them) on the same queries; the two meshes of the chart get the full sweep.
  sweep_args=(--sweep --sweep-set defaults --chart-dir "$run")
  if [ "$sweep" = 0 ]; then
    sweep_args=()
  elif [ "$name" = stanford-bunny.obj ] || [ "$name" = lsys_tree.obj ]; then
    sweep_args=(--sweep --sweep-set full --chart-dir "$images" --chart-name "eval-${stem}")
  fi
  mkdir -p "$run"
  "$pcso" eval "$m" --out "$run" -q "${sweep_args[@]}" "${extra[@]}" >"$run.txt" 2>&1 ||
    { cat "$run.txt" >&2; exit 1; }
  dirs+=("$run")
  grep -E '^(far +p2c\+c2c +[0-9]|wrote)' "$run.txt" >&2 || true
  case "$name" in
    stanford-bunny.obj | lsys_tree.obj | tree.obj)
      "$pcso" eval --collect --table regimes "$run" >"$out/md/regimes-${stem}.md"
      "$pcso" eval --collect --table sweep "$run" >"$out/md/sweep-${stem}.md"
      ;;
  esac
done

"$pcso" eval --collect "${dirs[@]}" >"$out/md/far-field.md"
for t in rmse size ns; do
  "$pcso" eval --collect --table "candidates-$t" "${dirs[@]}" >"$out/md/candidates-$t.md"
done
{
  echo "Measured on: $(grep -m1 '"machine"' "${dirs[0]}/summary.json" | sed 's/.*: "\(.*\)",*/\1/'),"
  echo "$(date -u +%Y-%m-%d), $("$pcso" --version),"
  echo "\`scripts/eval-all.sh\`${extra[*]:+ with PCSO_EVAL_ARGS='${extra[*]}'}; run times:"
  for d in "${dirs[@]}"; do
    printf '%s %.0f s; ' "$(basename "$d")" \
      "$(grep -m1 '"total"' "$d/summary.json" | sed 's/[^0-9.]//g')"
  done
  echo
} >"$out/md/machine.md"

# Replace the text between <!-- BEGIN name --> and <!-- END name --> with $out/md/name.md.
for f in "$out"/md/*.md; do
  name="$(basename "$f" .md)"
  grep -qF "<!-- BEGIN $name -->" "$results" || continue
  awk -v begin="<!-- BEGIN $name -->" -v end="<!-- END $name -->" -v file="$f" '
    $0 == begin { print; while ((getline line < file) > 0) print line; skip = 1; next }
    $0 == end { skip = 0 }
    !skip { print }' "$results" >"$results.tmp"
  mv "$results.tmp" "$results"
done
echo "eval-all: updated $results and $images" >&2
