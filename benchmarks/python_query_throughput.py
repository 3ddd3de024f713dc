#!/usr/bin/env python3
"""Shaft queries from Python against the C batch call, per shaft, on the same shafts.

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_query_throughput.py \
        [--mesh MESH] [--count 1000000] [--repeat 5]

Bakes MESH with the default settings (default: tree.obj of the sample library, written by
build/samples/assets/pcso-make-samples), builds `count` point-to-sphere shafts (shading points
around the mesh, a spherical light above it), and times:
- C: imp_asset_query_batch over the shafts, built beforehand with imp_shaft_point_to_sphere
  (through ctypes: one call, so no Python per shaft);
- Python: Asset.query(a, 0, b, rb, threads=1), which converts and checks the arrays, builds
  the shafts and answers them;
- Python with every hardware thread (threads=0), for reference.
Prints the minimum over `repeat` runs of each in ns per shaft, and the ratio Python / C. The
answers of the two are compared bit for bit first.

Timing on a shared machine is noisy; instruction counts are not. `--once c` or `--once python`
runs one side once, for callgrind (docs/python.md reads the counts); `--asset tree.pcso` keeps
the bake (made on the first run, reused after), so that callgrind does not count it:
    valgrind --tool=callgrind --callgrind-out-file=cg.out /usr/bin/python3 \
        benchmarks/python_query_throughput.py --count 100000 --once python --asset tree.pcso
    callgrind_annotate --inclusive=yes --threshold=100 cg.out | grep -E 'imp_|_pcso'"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import pcso

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "python"))
import clib  # noqa: E402  (libimpostor through ctypes, shared with the tests)


def sample_tree(workdir):
    here = os.path.dirname(os.path.abspath(__file__))
    maker = os.path.join(here, "..", "build", "samples", "assets", "pcso-make-samples")
    subprocess.run([maker, workdir], check=True, stdout=subprocess.DEVNULL)
    return os.path.join(workdir, "tree.obj")


def shafts_around(info, count, seed=1):
    """Soft shadows on the ground (y = bbox_min.y) around the mesh from a spherical light high
    above it (radius a tenth of the mesh's size), the sample's setting: shading points
    uniform over the ground square of twice the mesh's size."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(info.bbox_min), np.array(info.bbox_max)
    centre, size = (lo + hi) / 2, float(np.max(hi - lo))
    a = np.empty((count, 3), dtype=np.float32)
    a[:, 0] = rng.uniform(centre[0] - size, centre[0] + size, count)
    a[:, 1] = lo[1] + 0.01 * size
    a[:, 2] = rng.uniform(centre[2] - size, centre[2] + size, count)
    light = centre + np.array([0.5 * size, 3 * size, 0.3 * size])
    b = np.tile(light.astype(np.float32), (count, 1))
    return a, np.float32(0), b, np.full(count, 0.1 * size, dtype=np.float32)


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mesh")
    parser.add_argument("--count", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--once", choices=("c", "python"))
    parser.add_argument("--asset", help="the bake's file, kept: baked when missing, else reused")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as work:
        path = args.asset or os.path.join(work, "mesh.pcso")
        if not os.path.exists(path):
            pcso.bake(args.mesh or sample_tree(work), path)
        asset = pcso.Asset.open(path)
        a, ra, b, rb = shafts_around(asset.info, args.count)
        if args.once == "python":
            asset.query(a, ra, b, rb, threads=1)
            return
        c_shafts = clib.shafts(a, ra, b, rb)
        c_asset = clib.CAsset(path)
        if args.once == "c":
            c_asset.query(c_shafts)
            return
        want, _ = c_asset.query(c_shafts)
        got, _ = asset.query(a, ra, b, rb, threads=1)
        assert np.array_equal(want.view(np.uint32), got.view(np.uint32)), "answers differ"
        c = best(lambda: c_asset.query(c_shafts), args.repeat)
        py = best(lambda: asset.query(a, ra, b, rb, threads=1), args.repeat)
        py_all = best(lambda: asset.query(a, ra, b, rb, threads=0), args.repeat)
        c_asset.close()
    n = args.count
    print(f"{asset.info.source_name}: {asset.info.plane_count} planes, "
          f"{asset.level_info(0, 0).width} x {asset.level_info(0, 0).height} texels at level 0 "
          f"of plane 0; {n} point-to-sphere shafts, mean visibility "
          f"{float(got.mean()):.3f}; min of {args.repeat} runs")
    print(f"C imp_asset_query_batch, 1 thread:  {1e9 * c / n:7.1f} ns/shaft")
    print(f"Python Asset.query, threads=1:      {1e9 * py / n:7.1f} ns/shaft ({py / c:.3f}x C)")
    print(f"Python Asset.query, threads=0 ({os.cpu_count()}): {1e9 * py_all / n:7.1f} ns/shaft")


if __name__ == "__main__":
    main()
