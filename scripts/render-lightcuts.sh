#!/usr/bin/env bash
# Regenerates the lightcuts table and images of docs/results.md: pcso-lightcuts (samples/lightcuts) on its
# three scenes (airwar, colonnade, forest) and the colonnade with its building as four
# separately baked slabs (colonnade-slabs, for comparison), each in the modes accurate, smooth and bound
# against a brute-force reference (every light, a ray each), with the default bake settings
# of the baker (BakeSettings) and the default query configuration. It writes the run
# directories, copies the PNGs to docs/images/lightcuts/, and rewrites the generated table of
# docs/results.md (the text between `<!-- BEGIN lightcuts-table -->` and
# `<!-- END lightcuts-table -->`; everything else on the page is left alone).
#
#   scripts/render-lightcuts.sh [BUILD_DIR]        # default build/; configures if needed
#
# Environment: PCSO_LIGHTCUTS_OUT (run directories, default BUILD_DIR/lightcuts),
# PCSO_LIGHTCUTS_ARGS (extra options for every run, e.g. "--width 96 --height 72" for a quick
# look; then also set PCSO_LIGHTCUTS_DOCS=0 so that docs/ is left alone),
# PCSO_LIGHTCUTS_RENDER=0 (render nothing: rewrite the table and images from the run
# directories already there), PCSO_LIGHTCUTS_THREADS (render threads, default 2).
# On 2 shared cores the whole script takes about 15 minutes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
out="${PCSO_LIGHTCUTS_OUT:-$build/lightcuts}"
extra=(${PCSO_LIGHTCUTS_ARGS:-})
docs="${PCSO_LIGHTCUTS_DOCS:-1}"
render_runs="${PCSO_LIGHTCUTS_RENDER:-1}"
threads="${PCSO_LIGHTCUTS_THREADS:-2}"
scenes=(airwar colonnade colonnade-slabs forest)

# The settings of the table: 256 x 192, one sample per pixel, 2 % error threshold, at most
# 1000 nodes per cut, 2048 sky + 64 sun directional lights and 2048 VPL paths.
settings=(--width 256 --height 192 --error 0.02 --max-cut 1000 --sky 2048 --sun 64 --vpls 2048
          --threads "$threads")

if [ "$render_runs" != "0" ]; then
  if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release
  fi
  cmake --build "$build" -j 2 --target pcso-lightcuts pcso-make-samples
  bin="$build/samples/lightcuts/pcso-lightcuts"
  mkdir -p "$out"
  "$build/samples/assets/pcso-make-samples" "$out/assets" >/dev/null
  for scene in "${scenes[@]}"; do
    mkdir -p "$out/$scene"
    nice "$bin" --scene "$scene" --assets "$out/assets" "${settings[@]}" \
      --modes accurate,smooth,bound -o "$out/$scene" "${extra[@]}" | tee "$out/$scene/log.txt"
  done
fi

if [ "$docs" = "0" ]; then
  echo "PCSO_LIGHTCUTS_DOCS=0: docs/ left alone; runs in $out"
  exit 0
fi

images="$root/docs/images/lightcuts"
mkdir -p "$images"
for scene in "${scenes[@]}"; do
  for f in reference accurate smooth bound accurate-cuts bound-cuts; do
    cp "$out/$scene/$f.png" "$images/$scene-$f.png"
  done
done
for f in "$images"/*.png; do
  if [ "$(stat -c %s "$f")" -ge 153600 ]; then
    echo "error: $f is 150 KB or more; use a smaller image" >&2
    exit 1
  fi
done

python3 - "$root/docs/results.md" "$out" "${scenes[@]}" <<'PY'
import csv, re, sys
path, out, scenes = sys.argv[1], sys.argv[2], sys.argv[3:]
names = {"airwar": "Air War", "colonnade": "Colonnade", "colonnade-slabs": "Colonnade (slabs)",
         "forest": "Forest"}
lines = ["| scene | accurate: time (s) | cut size | smooth: time (s) | cut size | rel. error "
         "| bound: time (s) | cut size | rel. error | speed-up (bound) | cut ratio "
         "| accurate rel. error |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
for s in scenes:
    rows = {r["mode"]: r for r in csv.DictReader(open(f"{out}/{s}/results.csv"))}
    a, m, b = rows["accurate"], rows["smooth"], rows["bound"]
    t = lambda r: float(r["cpu_s"])
    cut = lambda r: float(r["mean_cut"])
    err = lambda r: f"{float(r['relative_rmse']):.3f} ({float(r['mean_signed']):+.3f})"
    lines.append(f"| {names.get(s, s)} | {t(a):.1f} | {cut(a):.1f} | {t(m):.1f} | {cut(m):.1f} "
                 f"| {err(m)} | {t(b):.1f} | {cut(b):.1f} | {err(b)} | {t(a) / t(b):.2f}x "
                 f"| {cut(a) / cut(b):.2f}x | {err(a)} |")
details = ["| scene | mode | CPU s | wall s | mean cut | rays | shafts | shafts refused/flagged "
           "| pixels with rays only | rel. RMSE | mean rel. error | bias | pixels > 2 eps |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
for s in scenes:
    for r in csv.DictReader(open(f"{out}/{s}/results.csv")):
        details.append(
            f"| {names.get(s, s)} | {r['mode']} | {float(r['cpu_s']):.1f} | {float(r['wall_s']):.1f} "
            f"| {float(r['mean_cut']):.1f} | {int(r['rays']):,} | {int(r['shafts']):,} "
            f"| {int(r['fallbacks']):,} | {r['rays_only_px']} of {r['shaded_px']} "
            f"| {float(r['relative_rmse']):.4f} | {float(r['mean_relative']):.4f} "
            f"| {float(r['mean_signed']):+.4f} | {float(r['over_2eps']):.3f} |")
logs = []
for s in scenes:
    for l in open(f"{out}/{s}/log.txt").read().splitlines():
        if l.startswith(("scene ", "lights:", "reference brute", "bound:")):
            logs.append(l)
block = ("\n".join(lines) + "\n\n" + "\n".join(details) + "\n\n```\n" + "\n".join(logs) +
         "\n```\n")
text = open(path).read()
pattern = re.compile(r"(<!-- BEGIN lightcuts-table -->\n).*?(<!-- END lightcuts-table -->)", re.S)
if not pattern.search(text):
    sys.exit(f"error: no <!-- BEGIN lightcuts-table --> marker in {path}")
text = pattern.sub(lambda m: m.group(1) + block + m.group(2), text)
open(path, "w").write(text)
PY
echo "docs/results.md lightcuts table and docs/images/lightcuts/*.png updated; runs in $out"
