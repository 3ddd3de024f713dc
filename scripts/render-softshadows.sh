#!/usr/bin/env bash
# Regenerates the "Soft shadows" section of docs/results.md: pcso-softshadows (samples/
# softshadows) on the project's sample tree (samples/assets, generated here) and on
# ../shared/testdata/meshes/lsys_tree.obj (skipped when that folder is absent), each
#   1. with the default bake and query (144 planes x 64 texels, automatic similarity
#      threshold) against a 4096-ray reference, with a sweep of distributed ray tracing from 1
#      to 2048 rays per pixel;
#   2. with the paper's layout (16 planes x 256 texels, threshold 0.85) against the same
#      reference;
# timed on one render thread (CPU time, medians of 3 runs for the runs under 30 s), and the
# sample tree once more on two threads. It writes the run directories, copies a few PNGs to
# docs/images/softshadows-*.png, and rewrites the generated tables of docs/results.md (the
# text between `<!-- BEGIN softshadows-... -->` and `<!-- END softshadows-... -->`; everything
# else on the page is left alone).
#
#   scripts/render-softshadows.sh [BUILD_DIR]        # default build/; configures if needed
#
# Environment: PCSO_TESTDATA (default <repo>/../shared/testdata), PCSO_SOFTSHADOWS_OUT (run
# directories, default BUILD_DIR/softshadows), PCSO_SOFTSHADOWS_ARGS (extra options for every
# run, e.g. "--width 160 --height 120 --reference 1024" for a quick look; then also set
# PCSO_SOFTSHADOWS_DOCS=0 so that docs/ is left alone), PCSO_SOFTSHADOWS_RENDER=0 (render
# nothing: rewrite the tables and images of docs/ from the run directories already there).
# On 2 shared cores the whole script took 13 minutes (the references and the
# 1024- and 2048-ray runs are most of it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
testdata="${PCSO_TESTDATA:-$root/../shared/testdata}"
out="${PCSO_SOFTSHADOWS_OUT:-$build/softshadows}"
extra=(${PCSO_SOFTSHADOWS_ARGS:-})
docs="${PCSO_SOFTSHADOWS_DOCS:-1}"
render_runs="${PCSO_SOFTSHADOWS_RENDER:-1}"

scenes=(tree)
if [ -f "$testdata/meshes/lsys_tree.obj" ]; then
  scenes+=(lsys)
else
  echo "note: $testdata/meshes/lsys_tree.obj not found; lsys_tree skipped" >&2
fi

if [ "$render_runs" != "0" ]; then
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build" -j 2 --target pcso-softshadows pcso-make-samples
bin="$build/samples/softshadows/pcso-softshadows"
mkdir -p "$out"
"$build/samples/assets/pcso-make-samples" "$out/assets" >/dev/null

sweep="rays:1,rays:2,rays:4,rays:8,rays:16,rays:32,rays:64,rays:128,rays:256,rays:512"
sweep="$sweep,rays:1024,rays:2048"
shafts="shaft@none,shaft@rays,shafts:4@none,shafts:4@rays"
# --max-sigma 0: the shaft methods fall back where flagged only (the tables' "fallback").
timing=(--threads 1 --repeat 3 --repeat-limit 30 --max-sigma 0)

# render NAME MESH_ARGS...: the default bake with the full sweep, then the paper's layout.
render() {
  local name="$1"
  shift
  mkdir -p "$out/$name" "$out/$name-paper"
  "$bin" "$@" "${timing[@]}" --reference 4096 --reference-noise --methods "$sweep,$shafts" \
    -o "$out/$name" "${extra[@]}" | tee "$out/$name/log.txt"
  # The paper layout's equal-error point lies among few rays: a shorter sweep.
  "$bin" "$@" "${timing[@]}" --planes 16 --resolution 256 --threshold 0.85 \
    --reference-exr "$out/$name/reference.exr" \
    --methods "rays:2,rays:4,rays:8,rays:16,rays:32,rays:64,$shafts" \
    -o "$out/$name-paper" "${extra[@]}" | tee "$out/$name-paper/log.txt"
}

render tree --mesh "$out/assets/tree.obj"
mkdir -p "$out/tree-2threads"
"$bin" --mesh "$out/assets/tree.obj" --threads 2 --repeat 3 --repeat-limit 30 --max-sigma 0 \
  --reference-exr "$out/tree/reference.exr" --no-images \
  --methods "rays:16,rays:32,rays:64,rays:2048,shaft@none,shaft@rays" \
  -o "$out/tree-2threads" "${extra[@]}" | tee "$out/tree-2threads/log.txt"

if [ "${#scenes[@]}" -gt 1 ]; then
  # A flat L-system tree (all z = 0) drawn with y down: stand it up, light it from behind so its
  # silhouette falls towards the camera, and use a smaller light so that twigs still cast a
  # shadow.
  render lsys --mesh "$testdata/meshes/lsys_tree.obj" --up=-y --light-pos -2.5 8 -6 \
    --light-radius 0.5 --eye 3 5.5 9.5 --target 0.8 1.2 2
fi
fi  # render_runs

if [ "$docs" = "0" ]; then
  echo "PCSO_SOFTSHADOWS_DOCS=0: docs/ left alone; runs in $out"
  exit 0
fi

images="$root/docs/images"
mkdir -p "$images"
for scene in "${scenes[@]}"; do
  for f in reference rays-16 rays-64 shaft shaft-diff shaft-fallback shaft-fallback-diff; do
    cp "$out/$scene/$f.png" "$images/softshadows-$scene-$f.png"
  done
  for f in shaft shaft-diff; do
    cp "$out/$scene-paper/$f.png" "$images/softshadows-$scene-paper-$f.png"
  done
done
for f in "$images"/softshadows-*.png; do
  if [ "$(stat -c %s "$f")" -ge 204800 ]; then
    echo "error: $f is 200 KB or more; use a smaller image" >&2
    exit 1
  fi
done

# The generated tables: one per run directory, from its results.csv.
python3 - "$root/docs/results.md" "$out" "${scenes[@]}" <<'EOF'
import csv, re, sys
path, out, scenes = sys.argv[1], sys.argv[2], sys.argv[3:]

def table(run):
    rows = list(csv.DictReader(open(f"{out}/{run}/results.csv")))
    lines = ["| method | rays / shafts per px | shadow CPU s | shadow wall s | total CPU s "
             "| RMSE image | RMSE penumbra | RMSE penumbra, ground | bias penumbra "
             "| fell back to rays |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        px = int(r["lit_ground"]) + int(r["lit_mesh"])
        per = (f"{int(r['rays']) / px:.1f} rays" if r["method"].startswith("rays")
               else f"{int(r['shafts']) / px:.0f} shaft(s) + {int(r['rays']) / px:.1f} rays")
        fb = int(r["fallback_ground"]) + int(r["fallback_mesh"])
        lines.append(f"| {r['method']} | {per} | {float(r['shadow_cpu_s']):.3f} | "
                     f"{float(r['shadow_wall_s']):.3f} | {float(r['total_cpu_s']):.3f} | {float(r['rmse_image']):.4f} | "
                     f"{float(r['rmse_penumbra']):.4f} | {float(r['rmse_penumbra_ground']):.4f} | "
                     f"{float(r['bias_penumbra']):+.4f} | "
                     + (f"{fb} px ({r['fallback_mesh']} on the mesh)" if fb else "-") + " |")
    return "\n".join(lines)

def summary(run):
    log = open(f"{out}/{run}/log.txt").read().splitlines()
    keep = [l for l in log if l.startswith(("mesh ", "image ", "reference", "shaft"))
            and ("vs rays-2048" in l or "equal-error" in l or "outside" in l
                 or l.startswith(("mesh ", "image ", "reference")))]
    keep = [l.replace(out + "/", "") for l in keep]  # run directories, not this machine's
    return "```\n" + "\n".join(keep) + "\n```"

text = open(path).read()
runs = []
for s in scenes:
    runs += [s, s + "-paper"]
if "tree" in scenes:
    runs.append("tree-2threads")
for run in runs:
    block = table(run) + "\n\n" + summary(run)
    name = f"softshadows-{run}"
    pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pattern.search(text):
        print(f"note: no <!-- BEGIN {name} --> marker in {path}; table not written", file=sys.stderr)
        continue
    text = pattern.sub(lambda m: m.group(1) + block + "\n" + m.group(2), text)
open(path, "w").write(text)
EOF
echo "docs/results.md tables and docs/images/softshadows-*.png updated; runs in $out"
