#!/usr/bin/env bash
# Writes the seed corpus of one fuzz target into OUT_DIR (created, emptied first):
#   tests/fuzz/make_seed_corpus.sh TARGET OUT_DIR
# Seeds come from the repository (tests/golden, the kept regressions, a few hand-written
# files), from the procedural sample assets (pcso-make-samples) and, when present, from
# ../shared/testdata (never copied into the repository). .pcso and EXR seeds are baked and
# exported with the pcso command line. Tools are found through the environment:
#   PCSO=path/to/pcso  PCSO_MAKE_SAMPLES=path/to/pcso-make-samples  PCSO_TESTDATA=dir
# Files larger than PCSO_SEED_MAX_BYTES (default 65536) are cut to that size: libFuzzer
# mutates small inputs far faster, and a cut mesh is still a good start for a parser.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
target="${1:?usage: make_seed_corpus.sh TARGET OUT_DIR}"
out="${2:?usage: make_seed_corpus.sh TARGET OUT_DIR}"
testdata="${PCSO_TESTDATA:-$root/../shared/testdata}"
max_bytes="${PCSO_SEED_MAX_BYTES:-65536}"

rm -rf "$out"
mkdir -p "$out"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT

# add FILE...: copies each regular file into the corpus, cut to max_bytes.
add() {
  local f dest
  for f in "$@"; do
    [ -f "$f" ] || continue
    dest="$out/$(basename "$f")"
    [ -e "$dest" ] && dest="$out/$(find "$out" -type f | wc -l)-$(basename "$f")"
    head -c "$max_bytes" "$f" >"$dest"
  done
}

# Files of testdata and the repository with one of the given extensions.
add_by_extension() {
  local ext
  for ext in "$@"; do
    add "$root"/tests/golden/*."$ext"
    [ -d "$testdata" ] && add $(find "$testdata" -type f -name "*.$ext" | sort)
    [ -d "$scratch/samples" ] && add "$scratch"/samples/*."$ext"
  done
  return 0
}

need_tool() {
  if [ -z "${!1:-}" ] || [ ! -x "${!1}" ]; then
    echo "make_seed_corpus.sh: $1 is not set to an executable; $target seeds will be fewer" >&2
    return 1
  fi
}

samples() {
  need_tool PCSO_MAKE_SAMPLES || return 0
  "$PCSO_MAKE_SAMPLES" "$scratch/samples" >/dev/null
}

# baked_assets PLANES RESOLUTION LEVELS: small impostors of every encoding from the sample
# assets and the golden source mesh, in $scratch/baked.
baked_assets() {
  need_tool PCSO || return 0
  mkdir -p "$scratch/baked"
  local mesh encoding
  for mesh in "$root/tests/golden/golden_source.obj" "$scratch"/samples/*; do
    [ -f "$mesh" ] || continue
    for encoding in unorm8 unorm16 half float bc4; do
      "$PCSO" bake "$mesh" -o "$scratch/baked/$(basename "$mesh").$encoding.pcso" \
        --planes "$1" --resolution "$2" --levels "$3" --encoding "$encoding" >/dev/null
    done
  done
}

case "$target" in
  pcso_reader)
    samples
    baked_assets 4 12 4
    # Beside the default bakes (format 2.0): 1.0 files and trees of several nodes.
    if need_tool PCSO; then
      for args in "--format 1" "--leaf-triangles 4" "--leaf-triangles 6 --encoding bc4"; do
        # shellcheck disable=SC2086
        "$PCSO" bake "$root/tests/golden/golden_source.obj" --planes 4 --resolution 12 \
          --levels 4 $args -o "$scratch/baked/golden.${args//[ -]/}.pcso" >/dev/null
      done
    fi
    add "$root"/tests/golden/*.pcso "$scratch"/baked/*.pcso
    ;;
  exr_import)
    # Few parts and texels: OpenEXR's parsing dominates each run, so small files run faster.
    samples
    baked_assets 2 4 3
    if need_tool PCSO; then
      for asset in "$root"/tests/golden/pcso-v1.0-half.pcso "$scratch"/baked/golden_source.obj.*.pcso \
        "$scratch"/baked/rocks.glb.half.pcso; do
        [ -f "$asset" ] || continue
        for compression in none zip piz; do
          "$PCSO" export-exr "$asset" -o "$scratch/$(basename "$asset").$compression.exr" \
            --compression "$compression" >/dev/null
        done
        "$PCSO" export-exr "$asset" -o "$scratch/$(basename "$asset").float.exr" --float \
          --compression none >/dev/null
      done
      add "$scratch"/*.exr
    fi
    ;;
  mesh_obj)
    samples
    add_by_extension obj
    ;;
  mesh_ply)
    samples
    add_by_extension ply
    ;;
  mesh_gltf)
    samples
    add_by_extension gltf
    # The harness reads no external file: also seed the testdata files with their external
    # buffers inlined as data URIs, so that the fuzzer starts from files that load.
    if [ -d "$testdata" ]; then
      find "$testdata" -type f -name '*.gltf' | sort | python3 -c '
import base64, json, os, sys
out = sys.argv[1]
for path in sys.stdin.read().split():
    try:
        doc = json.load(open(path, encoding="utf-8"))
        for buf in doc.get("buffers", []):
            uri = buf.get("uri", "")
            if uri and not uri.startswith("data:"):
                data = open(os.path.join(os.path.dirname(path), uri), "rb").read()
                buf["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
        json.dump(doc, open(os.path.join(out, "inlined-" + os.path.basename(path)), "w"))
    except (OSError, ValueError):
        pass
' "$scratch"
      add "$scratch"/inlined-*.gltf
    fi
    ;;
  mesh_glb)
    samples
    add_by_extension glb
    ;;
  mesh_off)
    add_by_extension off
    printf 'OFF\n# a quad and a triangle\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n4 0 1 2 3\n3 0 1 4 255 0 0\n' \
      >"$out/quad.off"
    printf 'COFF 3 1 0\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n' >"$out/coff.off"
    printf 'STNOFF\n3 1 0\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n0 1 0 0 0 1 0 1\n3 0 1 2\n' \
      >"$out/stnoff.off"
    ;;
  mesh_stl)
    add_by_extension stl
    printf 'solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n' \
      >"$out/ascii.stl"
    # Binary: 80-byte header, count 2, two 50-byte triangles.
    python3 - "$out/binary.stl" <<'EOF'
import struct, sys
tris = [((0, 0, 1), (0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 1), (1, 0, 0), (1, 1, 0), (0, 1, 0))]
with open(sys.argv[1], "wb") as f:
    f.write(b"solid binary".ljust(80, b" ") + struct.pack("<I", len(tris)))
    for t in tris:
        f.write(struct.pack("<12fH", *(c for v in t for c in v), 0))
EOF
    ;;
  *)
    echo "make_seed_corpus.sh: unknown target '$target'" >&2
    exit 2
    ;;
esac
# Kept findings are seeds too: they sit at the edges the fuzzer found.
add "$root"/tests/fuzz/regressions/"$target"/*
echo "$target: $(find "$out" -type f | wc -l) seeds in $out"
