#!/usr/bin/env bash
# Throughput of `pcso query` on a generated CSV: wall and user seconds from /usr/bin/time for
#   through  N shafts through the asset's box (a third each p2p, p2c, c2c): parsing + queries;
#   culled   N shafts far outside the box (every one culled, so the queries cost next to
#            nothing): parsing, output and process start-up.
# The parse cost per line is about culled / N (minus the start-up of `pcso query` on an empty
# file, also printed). Each case runs R times; the line shows the fastest run (wall and user
# seconds are each their minimum). The machine's load moves wall time most: compare binaries
# in one invocation, which interleaves them on the same files.
#
#   benchmarks/query_csv_throughput.sh [-n LINES] [-r REPEATS] [-m MESH] [PCSO_BINARY...]
# defaults: 1000000 lines, 5 repeats, tests/golden/golden_source.obj, build/tools/pcso/pcso.
set -euo pipefail
cd "$(dirname "$0")/.."
n=1000000 repeats=5 mesh=tests/golden/golden_source.obj
while getopts n:r:m: opt; do
  case $opt in
    n) n=$OPTARG ;;
    r) repeats=$OPTARG ;;
    m) mesh=$OPTARG ;;
    *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))
binaries=("${@:-build/tools/pcso/pcso}")
pcso=${binaries[0]}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$pcso" bake "$mesh" -o "$work/asset.pcso" > /dev/null
# The box from inspect's JSON: shafts join points on a sphere of its diagonal around its centre.
"$pcso" inspect --json "$work/asset.pcso" > "$work/info.json"
python3 - "$work" "$n" <<'EOF'
import json, math, random, sys
work, n = sys.argv[1], int(sys.argv[2])
info = json.load(open(f"{work}/info.json"))
lo, hi = info["bbox_min"], info["bbox_max"]
c = [(a + b) / 2 for a, b in zip(lo, hi)]
r = math.dist(lo, hi)
rng = random.Random(1)

def on_sphere(radius):
    while True:
        v = [rng.uniform(-1, 1) for _ in range(3)]
        s = math.sqrt(sum(x * x for x in v))
        if 0.1 < s <= 1:
            return [ci + radius * x / s for ci, x in zip(c, v)]

def line(kind, a, ar, b, br):
    return "%s,%.7g,%.7g,%.7g,%.4g,%.7g,%.7g,%.7g,%.4g\n" % (kind, *a, ar, *b, br)

kinds = ["p2p", "p2c", "c2c"]
with open(f"{work}/through.csv", "w") as f:
    f.write("kind,ax,ay,az,ar,bx,by,bz,br\n")
    for i in range(n):
        k = kinds[i % 3]
        ar = 0.05 * r if k == "c2c" else 0
        br = 0.05 * r if k != "p2p" else 0
        f.write(line(k, on_sphere(r), ar, on_sphere(r), br))
with open(f"{work}/culled.csv", "w") as f:
    f.write("kind,ax,ay,az,ar,bx,by,bz,br\n")
    far = [ci + 100 * r for ci in c]  # both ends beside each other, far from the box
    for i in range(n):
        k = kinds[i % 3]
        ar = 0.05 * r if k == "c2c" else 0
        br = 0.05 * r if k != "p2p" else 0
        a = [x + rng.uniform(-r, r) for x in far]
        b = [x + rng.uniform(-r, r) + 3 * r for x in far]
        f.write(line(k, a, ar, b, br))
open(f"{work}/empty.csv", "w").close()
EOF
run() {  # binary case
  for ((i = 0; i < repeats; ++i)); do
    /usr/bin/time -f "%e %U %S %M" -o "$work/time" \
      "$1" query "$work/asset.pcso" --in "$work/$2.csv" --out "$work/$2.out"
    cat "$work/time"
  done | awk -v name="$2" 'NR == 1 || $1 < w { w = $1 } NR == 1 || $2 < u { u = $2 }
      NR == 1 || $3 < s { s = $3 } { m = $4 }
      END { printf "  %-8s %.2f s wall, %.2f s user, %.2f s sys, %d KiB peak\n", name, w, u, s, m }'
}
echo "$n lines, $(sed -n 2p "$work/through.csv" | wc -c) bytes a line; fastest of $repeats runs"
for b in "${binaries[@]}"; do
  echo "$b"
  for f in empty culled through; do run "$b" "$f"; done
  echo "  results: $(wc -l < "$work/through.out") lines; culled flags: $(cut -d, -f2 "$work/culled.out" | sort -u | tr '\n' ' ')"
done
