"""Shared fixtures of the pcso Python tests: a small procedural mesh baked once per session,
and libimpostor itself through ctypes (clib.py) as the reference the bindings must match."""

import pytest

try:  # each test module skips itself (pytest.importorskip) when these are missing
    import numpy as np

    import pcso
except ImportError:
    np = pcso = None


def box(lo, hi):
    """The 8 corners and 12 outward triangles of an axis-aligned box."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array(
        [[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)], dtype=np.float64
    )
    t = np.array(
        [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
         [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]],
        dtype=np.int32,
    )
    return v, t


def box_cluster():
    """A few boxes of different sizes: enough silhouette structure for the blur levels."""
    parts = [box((0, 0, 0), (1, 2, 0.5)), box((1.5, 0.2, -0.3), (2.1, 1.1, 0.7)),
             box((-0.8, 1.4, 0.1), (-0.1, 2.6, 0.4))]
    vertices, triangles, base = [], [], 0
    for v, t in parts:
        vertices.append(v)
        triangles.append(t + base)
        base += len(v)
    return np.concatenate(vertices), np.concatenate(triangles)


SMALL = dict(planes=16, resolution=16)


@pytest.fixture(scope="session")
def mesh():
    return box_cluster()


@pytest.fixture(scope="session")
def asset_path(tmp_path_factory, mesh):
    """A unorm8 bake without the depth channel (which the EXR view does not hold): levels
    are decoded copies."""
    path = tmp_path_factory.mktemp("assets") / "boxes.pcso"
    pcso.bake_mesh(mesh[0], mesh[1], str(path), source_name="boxes", encoding="unorm8",
                   depth=False, **SMALL)
    return str(path)


@pytest.fixture(scope="session")
def bc4_asset_path(tmp_path_factory, mesh):
    """A bc4 bake with the depth channel (format 2.0's default encoding)."""
    path = tmp_path_factory.mktemp("assets") / "boxes-bc4.pcso"
    pcso.bake_mesh(mesh[0], mesh[1], str(path), encoding="bc4", depth=True, **SMALL)
    return str(path)


@pytest.fixture(scope="session")
def float_asset_path(tmp_path_factory, mesh):
    """A float32 bake: levels are zero-copy views of the mapping."""
    path = tmp_path_factory.mktemp("assets") / "boxes-float.pcso"
    pcso.bake_mesh(mesh[0], mesh[1], str(path), encoding="float", **SMALL)
    return str(path)


def random_shafts(n, seed=1, kinds=("p2p", "p2c", "c2p", "c2c")):
    """n shafts through and around the box cluster, cycling through the kinds: a points on a
    sphere of radius 6 around it, b on the opposite side; radii by kind."""
    rng = np.random.default_rng(seed)
    centre = np.array([0.6, 1.3, 0.2])
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    a = centre + 6 * d + rng.uniform(-2.5, 2.5, size=(n, 3))
    b = centre - 6 * d + rng.uniform(-2.5, 2.5, size=(n, 3))
    ra = np.zeros(n)
    rb = np.zeros(n)
    for i in range(n):
        kind = kinds[i % len(kinds)]
        if kind in ("c2p", "c2c"):
            ra[i] = rng.uniform(0.05, 1.0)
        if kind in ("p2c", "c2c"):
            rb[i] = rng.uniform(0.05, 1.0)
    return a, ra, b, rb
