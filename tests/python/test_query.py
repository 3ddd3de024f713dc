"""Queries from numpy against libimpostor's own answers, bit for bit."""

import threading

import pytest

np = pytest.importorskip("numpy")
pcso = pytest.importorskip("pcso")

import clib  # noqa: E402  (needs pcso loaded first)
from conftest import random_shafts  # noqa: E402


def bits(x):
    return np.asarray(x, dtype=np.float32).view(np.uint32)


@pytest.mark.parametrize("threads", [1, 3, 0])
def test_asset_query_equals_the_c_batch_call_bit_for_bit(asset_path, threads):
    a, ra, b, rb = random_shafts(3000)
    c = clib.CAsset(asset_path)
    try:
        want_v, want_f = c.query(clib.shafts(a, ra, b, rb))
    finally:
        c.close()
    with pcso.Asset.open(asset_path) as asset:
        v, f = asset.query(a, ra, b, rb, threads=threads)
    assert v.dtype == np.float32 and f.dtype == np.uint32 and v.shape == f.shape == (3000,)
    assert np.array_equal(bits(v), bits(want_v))
    assert np.array_equal(f, want_f)
    # The shafts really exercise the impostor: some blocked, some culled, some partial.
    assert (v < 0.5).any() and (f & pcso.FLAG_CULLED).any() and ((v > 0.05) & (v < 0.95)).any()


def test_negative_zero_radii_and_shared_radii_equal_the_c_batch_call(asset_path):
    a, ra, b, rb = random_shafts(600)
    ra = np.where(ra == 0, -0.0, ra)  # -0 is a point, as 0 is
    rb[::5] = -0.0
    c = clib.CAsset(asset_path)
    try:
        want_v, want_f = c.query(clib.shafts(a, ra, b, rb))
        want_shared, _ = c.query(clib.shafts(a, 0.3, b, rb))
    finally:
        c.close()
    with pcso.Asset.open(asset_path) as asset:
        v, f = asset.query(a, ra, b, rb, threads=1)
        shared, _ = asset.query(a, 0.3, b, rb, threads=1)
    assert np.array_equal(bits(v), bits(want_v)) and np.array_equal(f, want_f)
    assert np.array_equal(bits(shared), bits(want_shared))


def test_decoded_bc4_levels_answer_like_the_mapped_file(bc4_asset_path):
    a, ra, b, rb = random_shafts(2000, seed=9)
    with pcso.Asset.open(bc4_asset_path) as mapped, \
            pcso.Asset.open(bc4_asset_path, decode=True) as decoded:
        want = mapped.query(a, ra, b, rb, threads=1, sigma=True)
        got = decoded.query(a, ra, b, rb, threads=0, sigma=True)
        assert decoded.level_info(0, 0).encoding == mapped.level_info(0, 0).encoding == pcso.ENCODING_BC4
        assert np.array_equal(decoded.level(2, 1), mapped.level(2, 1))
    for w, g in zip(want, got):
        assert np.array_equal(np.asarray(w).view(np.uint32), np.asarray(g).view(np.uint32))
    assert (want[0] < 0.5).any() and ((want[0] > 0.05) & (want[0] < 0.95)).any()


@pytest.mark.parametrize("threads", [1, 0])
def test_sigma_is_a_third_array_and_leaves_the_answers_alone(asset_path, threads):
    a, ra, b, rb = random_shafts(2000, seed=5)
    with pcso.Asset.open(asset_path) as asset:
        v, f = asset.query(a, ra, b, rb, threads=threads)
        v2, f2, s = asset.query(a, ra, b, rb, threads=threads, sigma=True)
        scene = pcso.Scene()
        scene.add(asset, np.eye(4))
        scene.commit()
        sv, sf, ss = scene.query(a, ra, b, rb, threads=threads, sigma=True)
    assert s.dtype == np.float32 and s.shape == (2000,)
    assert np.array_equal(bits(v), bits(v2)) and np.array_equal(f, f2)
    assert np.isfinite(s).all() and (s >= 0).all() and (s <= 1).all()
    culled = (f & pcso.FLAG_CULLED) != 0
    assert culled.any() and (s[culled] == 0).all() and (s[~culled] > 0).all()
    assert np.allclose(sv, v, atol=1e-5) and np.allclose(ss, s, rtol=1e-3, atol=1e-5)


def test_config_keywords_reach_the_library(asset_path):
    a, ra, b, rb = random_shafts(1000, seed=2)
    config = dict(similarity_threshold=0.9, level_selection=pcso.LEVEL_BY_ENVELOPE,
                  fallback=pcso.FALLBACK_UNOCCLUDED, fallback_plane_count=2,
                  wide_rule=pcso.WIDE_CLAMP_TOP, weighting=pcso.WEIGHT_SIMILARITY)
    c = clib.CAsset(asset_path)
    try:
        want_v, want_f = c.query(clib.shafts(a, ra, b, rb), clib.default_config(**config))
        default_v, _ = c.query(clib.shafts(a, ra, b, rb))
    finally:
        c.close()
    with pcso.Asset.open(asset_path) as asset:
        v, f = asset.query(a, ra, b, rb, **config)
        assert asset.similarity_threshold(similarity_threshold=0.9) == pytest.approx(0.9)
    assert np.array_equal(bits(v), bits(want_v)) and np.array_equal(f, want_f)
    assert not np.array_equal(bits(v), bits(default_v))  # the config changed the answers


def test_scalar_radii_lists_and_float64_inputs_convert(asset_path):
    a, _, b, _ = random_shafts(64, seed=3)
    with pcso.Asset.open(asset_path) as asset:
        v1, f1 = asset.query(a, 0.0, b, 0.3)
        v2, f2 = asset.query(a.astype(np.float32), np.zeros(64), b.tolist(), np.full(64, 0.3))
        empty_v, empty_f = asset.query(np.zeros((0, 3)), 0, np.zeros((0, 3)), 0)
    assert np.array_equal(bits(v1), bits(v2)) and np.array_equal(f1, f2)
    assert empty_v.shape == empty_f.shape == (0,)


def test_sphere_to_sphere_is_symmetric(asset_path):
    a, ra, b, rb = random_shafts(500, seed=4, kinds=("c2c",))
    with pcso.Asset.open(asset_path) as asset:
        ab, _ = asset.query(a, ra, b, rb)
        ba, _ = asset.query(b, rb, a, ra)
    assert np.array_equal(bits(ab), bits(ba))


def test_scene_query_equals_the_c_scene(asset_path, float_asset_path):
    a, ra, b, rb = random_shafts(2000, seed=5)
    a, b = a * 2, b * 2  # the instances spread over a wider area
    matrices = [np.eye(4)[:3], np.array([[0, 0, 1.5, 2], [0, 1, 0, 0.5], [-1.5, 0, 0, -1]]),
                np.array([[0.5, 0, 0, -2], [0, 0.7, 0, 1], [0, 0, 0.5, 1], [0, 0, 0, 1]])]
    ca, cf = clib.CAsset(asset_path), clib.CAsset(float_asset_path)
    cs = clib.CScene()
    try:
        for m, c in zip(matrices, (ca, cf, ca)):
            cs.add(c, m)
        cs.commit()
        c_shafts = clib.shafts(a, ra, b, rb)
        want_v, want_f = cs.query(c_shafts)
        want_skip, _ = cs.query(c_shafts, clib.default_config(skip_instance=1))
        want_cut, _ = cs.query(c_shafts, clib.default_config(min_visibility=0.5))
        cs.set_mask(2, 0b10)
        cs.commit()
        want_masked, want_masked_f = cs.query(c_shafts, clib.default_config(instance_mask=0b01))
    finally:
        cs.close()
        ca.close()
        cf.close()
    scene = pcso.Scene()
    with pcso.Asset.open(asset_path) as asset, pcso.Asset.open(float_asset_path) as fa:
        ids = [scene.add(x, m) for m, x in zip(matrices, (asset, fa, asset))]
    assert ids == [0, 1, 2] and len(scene) == 3
    with pytest.raises(pcso.Error) as e:
        scene.query(a, ra, b, rb)
    assert e.value.code == "IMP_ERROR_SCENE_NOT_COMMITTED"
    scene.commit()
    v, f = scene.query(a, ra, b, rb, threads=2)  # the assets are closed: the scene holds them
    assert np.array_equal(bits(v), bits(want_v)) and np.array_equal(f, want_f)
    assert (v < 0.9).any()
    skip, _ = scene.query(a, ra, b, rb, skip=1)
    cut, _ = scene.query(a, ra, b, rb, min_visibility=0.5)
    assert np.array_equal(bits(skip), bits(want_skip)) and not np.array_equal(skip, v)
    assert np.array_equal(bits(cut), bits(want_cut))
    assert np.array_equal(bits(scene.query(a, ra, b, rb, skip=None)[0]), bits(v))
    scene.set_mask(2, 0b10)
    with pytest.raises(pcso.Error, match="SCENE_NOT_COMMITTED"):
        scene.query(a, ra, b, rb)
    scene.commit()
    masked, masked_f = scene.query(a, ra, b, rb, mask=0b01)
    assert np.array_equal(bits(masked), bits(want_masked)) and np.array_equal(masked_f, want_masked_f)
    assert not np.array_equal(masked, v)
    with pytest.raises(pcso.Error) as e:
        scene.set_mask(3, 1)
    assert e.value.code == "IMP_ERROR_OUT_OF_RANGE"
    with pytest.raises(ValueError, match="min_visibility"):
        scene.query(a, ra, b, rb, min_visibility=2.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'mask'"):
        pcso.Asset.open(asset_path).query(a, ra, b, rb, mask=1)


def test_an_empty_committed_scene_answers_one():
    scene = pcso.Scene()
    scene.commit()
    v, f = scene.query(np.zeros((2, 3)), 0, np.ones((2, 3)), 0.5)
    assert np.array_equal(v, [1, 1])


def test_answers_do_not_depend_on_the_thread_count(asset_path):
    a, ra, b, rb = random_shafts(20000, seed=6)
    with pcso.Asset.open(asset_path) as asset:
        results = [asset.query(a, ra, b, rb, threads=t) for t in (1, 2, 5, 0)]
    for v, f in results[1:]:
        assert np.array_equal(bits(v), bits(results[0][0])) and np.array_equal(f, results[0][1])


def test_concurrent_queries_from_python_threads(asset_path):
    """The GIL is released during queries; threads sharing one asset get the same answers."""
    a, ra, b, rb = random_shafts(5000, seed=7)
    asset = pcso.Asset.open(asset_path)
    want, _ = asset.query(a, ra, b, rb, threads=1)
    got = [None] * 4

    def work(i):
        got[i] = asset.query(a, ra, b, rb, threads=2)[0]

    workers = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    asset.close()
    for g in got:
        assert np.array_equal(bits(g), bits(want))


def test_end_inside_predicts_the_endpoint_flag(asset_path):
    # Ends anywhere in and around the box cluster's box, shafts to far points: the flag of
    # each p2p shaft that meets the box is what end_inside says of its near end (the far end
    # is out of the box).
    rng = np.random.default_rng(5)
    a = rng.uniform([-1.0, -0.2, -0.5], [2.3, 2.8, 0.9], size=(400, 3)).astype(np.float32)
    b = np.tile(np.array([[9.0, 9.5, 8.0]], dtype=np.float32), (400, 1))
    with pcso.Asset.open(asset_path) as asset:
        _, flags = asset.query(a, 0.0, b, 0.0)
        predicted = np.array([asset.end_inside(p) for p in a])
        # in a box of the cluster; beside the boxes inside the cluster's box
        assert asset.end_inside((0.5, 1.0, 0.2)) and not asset.end_inside((2.0, 2.5, -0.4))
        with pytest.raises(pcso.Error):
            asset.end_inside((0.0, 0.0, 0.0), -1.0)
    inside = (flags & pcso.FLAG_ENDPOINT_INSIDE) != 0
    met = (flags & pcso.FLAG_CULLED) == 0  # a culled shaft is never flagged
    assert np.array_equal(predicted[met], inside[met])
    assert inside.any() and not inside.all()
