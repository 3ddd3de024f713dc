#!/usr/bin/env python3
"""Soft shadows of a small forest on the ground, from Python: bake, instance, query, plot.

    PYTHONPATH=build/python /usr/bin/python3 samples/python/forest_shadow.py \
        [--mesh MESH] [--out forest_shadow.png] [--size 384] [--trees 7]

Bakes MESH (default: tree.obj of the procedural sample library, written by
build/samples/assets/pcso-make-samples) into an impostor, places --trees instances of it on a
jittered ring with random heading and size, and asks, for every texel of a square of ground
around them, how much of a spherical light (the sun, low in the sky) each ground point sees:
one point-to-sphere shaft per texel, all of them in one vectorised Scene.query. Writes the
visibility as a grey-scale PNG (white: fully lit) and prints what it did."""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import pcso


def sample_tree(workdir):
    """tree.obj of the sample library, generated into workdir."""
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    maker = os.path.join(root, "build", "samples", "assets", "pcso-make-samples")
    if not os.path.exists(maker):
        sys.exit(f"{maker} not found: build it (cmake --build build --target pcso-make-samples) "
                 "or pass --mesh")
    subprocess.run([maker, workdir], check=True, stdout=subprocess.DEVNULL)
    return os.path.join(workdir, "tree.obj")


def yaw_scale_translate(yaw, scale, x, z):
    """A 4x4 object-to-world matrix: uniform scale, a turn about +y, then a move on the ground."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[scale * c, 0, scale * s, x],
                     [0, scale, 0, 0],
                     [-scale * s, 0, scale * c, z],
                     [0, 0, 0, 1]])


def forest(asset, trees, rng):
    """A scene of `trees` instances on a jittered ring around the origin, and its radius."""
    lo, hi = np.array(asset.info.bbox_min), np.array(asset.info.bbox_max)
    spacing = 1.2 * float(max(hi[0] - lo[0], hi[2] - lo[2]))
    radius = spacing * max(1.0, trees / (2 * np.pi))
    scene = pcso.Scene()
    for i in range(trees):
        angle = 2 * np.pi * i / trees + rng.uniform(-0.2, 0.2)
        r = radius * rng.uniform(0.7, 1.1) if i else 0.0  # one tree in the middle
        scene.add(asset, yaw_scale_translate(rng.uniform(0, 2 * np.pi), rng.uniform(0.8, 1.2),
                                             r * np.cos(angle), r * np.sin(angle)))
    scene.commit()
    return scene, radius + spacing


def ground_points(half, size):
    """Texel centres of a size x size grid over the ground square [-half, half]^2, y = 0.01."""
    t = (np.arange(size) + 0.5) / size * 2 * half - half
    x, z = np.meshgrid(t, t)
    return np.stack([x.ravel(), np.full(x.size, 0.01), z.ravel()], axis=1)


def write_png(path, image):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(path, image, cmap="gray", vmin=0.0, vmax=1.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mesh", help="mesh to plant (default: the sample library's tree.obj)")
    parser.add_argument("--out", default="forest_shadow.png")
    parser.add_argument("--size", type=int, default=384, help="shadow map texels per side")
    parser.add_argument("--trees", type=int, default=7)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as work:
        mesh = args.mesh or sample_tree(work)
        impostor = os.path.join(work, "tree.pcso")
        report = pcso.bake(mesh, impostor)
        print(f"baked {mesh}: {report['triangles']} triangles -> {report['planes']} planes x "
              f"{report['resolution']} texels, {report['bytes']} bytes, {report['seconds']:.2f} s")
        with pcso.Asset.open(impostor) as asset:
            scene, half = forest(asset, args.trees, rng)
    # The scene keeps the impostor open; the temporary directory may go.
    points = ground_points(half, args.size)
    sun_direction = np.array([0.5, 0.6, 0.3]) / np.linalg.norm([0.5, 0.6, 0.3])
    sun = 1000.0 * half * sun_direction  # far away, about 4 degrees across (radius / distance)
    sun_radius = 0.035 * 1000.0 * half
    start = time.perf_counter()
    visibility, flags = scene.query(points, 0.0, np.broadcast_to(sun, points.shape), sun_radius)
    seconds = time.perf_counter() - start
    write_png(args.out, visibility.reshape(args.size, args.size))
    unreliable = np.count_nonzero(flags & pcso.FLAG_UNRELIABLE_MASK) / len(flags)
    print(f"{len(scene)} trees, {len(points)} ground points: {1e9 * seconds / len(points):.0f} "
          f"ns per shaft (all threads), mean visibility {visibility.mean():.3f}, "
          f"{100 * unreliable:.1f} % flagged unreliable -> {args.out}")


if __name__ == "__main__":
    main()
