"""Opening, introspection and lifetimes of pcso.Asset; errors of every kind."""

import gc
import os

import pytest

np = pytest.importorskip("numpy")
pcso = pytest.importorskip("pcso")

import clib  # noqa: E402


def test_info_planes_and_levels_describe_the_bake(asset_path, mesh):
    with pcso.Asset.open(asset_path) as asset:
        info = asset.info
        planes = asset.planes
        level = asset.level_info(2, 1)
    assert (info.version_major, info.plane_count, info.setting_resolution) == (2, 16, 16)
    assert info.triangle_count == len(mesh[1]) and info.source_name == "boxes"
    assert info.file_size == os.path.getsize(asset_path)
    assert np.allclose(info.bbox_min, mesh[0].min(axis=0)) and np.allclose(info.bbox_max, mesh[0].max(axis=0))
    assert info.setting_encoding == pcso.ENCODING_UNORM8 and info.tool_version.startswith("pcso ")
    assert "planes=16" in repr(info) and "source_name='boxes'" in repr(info)
    assert len(planes) == 16 and abs(np.linalg.norm(planes[3].normal) - 1) < 1e-5
    assert planes[0].covered_area > 0 and "PlaneInfo(normal=" in repr(planes[0])
    assert (level.plane, level.level, level.encoding) == (2, 1, pcso.ENCODING_UNORM8)
    assert level.blur_radius > 0 and level.width > 0


def test_a_decoded_level_equals_the_c_texels(asset_path):
    c = clib.CAsset(asset_path)
    try:
        with pcso.Asset.open(asset_path) as asset:
            for plane, level in [(0, 0), (5, 2), (15, 4)]:
                array = asset.level(plane, level)
                li = asset.level_info(plane, level)
                assert array.dtype == np.float32 and array.shape == (li.height, li.width)
                want = [[c.texel(plane, level, x, y) for x in range(li.width)]
                        for y in range(li.height)]
                assert np.array_equal(array, np.array(want, dtype=np.float32))
                assert array.max() > 0
    finally:
        c.close()


def test_a_float_level_is_a_read_only_view_that_keeps_the_asset_alive(float_asset_path):
    asset = pcso.Asset.open(float_asset_path)
    view = asset.level(3, 0)
    assert not view.flags.writeable and not view.flags.owndata
    with pytest.raises(ValueError):
        view[0, 0] = 1.0
    copy = np.array(view)
    del asset
    gc.collect()
    assert np.array_equal(view, copy) and view.sum() > 0  # still mapped
    reopened = pcso.Asset.open(float_asset_path)
    other = reopened.level(3, 0)
    reopened.close()  # close() with a view alive: the view keeps the mapping
    assert np.array_equal(other, copy)
    with pytest.raises(pcso.Error):
        reopened.level(3, 0)


def test_levels_of_unorm8_assets_are_copies(asset_path):
    with pcso.Asset.open(asset_path) as asset:
        array = asset.level(0, 0)
    assert array.flags.owndata or array.base is not None
    array[0, 0] = 0.5  # a copy is ours to change


def test_out_of_range_planes_and_levels_raise(asset_path):
    with pcso.Asset.open(asset_path) as asset:
        with pytest.raises(pcso.Error) as e:
            asset.level(16, 0)
        assert e.value.code == "IMP_ERROR_OUT_OF_RANGE"
        with pytest.raises(pcso.Error):
            asset.level_info(0, 99)


def test_a_closed_asset_raises_everywhere(asset_path):
    asset = pcso.Asset.open(asset_path)
    asset.close()
    asset.close()  # twice is fine
    assert asset.closed and "closed" in repr(asset)
    for use in (lambda: asset.info, lambda: asset.planes, lambda: asset.level(0, 0),
                lambda: asset.query(np.zeros((1, 3)), 0, np.ones((1, 3)), 0),
                lambda: pcso.Scene().add(asset, np.eye(4))):
        with pytest.raises(pcso.Error) as e:
            use()
        assert "closed" in str(e.value) and asset_path in str(e.value)
    with pcso.Asset.open(asset_path) as inside:
        pass
    assert inside.closed


def test_error_is_an_exception_with_a_code():
    assert issubclass(pcso.Error, Exception) and not issubclass(pcso.Error, ValueError)
    with pytest.raises(pcso.Error) as e:
        pcso.Asset.open("/nonexistent/x.pcso")
    assert e.value.code == "IMP_ERROR_IO" and "/nonexistent/x.pcso" in str(e.value)


@pytest.fixture
def damaged(tmp_path, asset_path):
    """Writes a damaged copy of the asset: damage(name, change) -> path."""
    good = open(asset_path, "rb").read()

    def write(name, change):
        path = tmp_path / name
        path.write_bytes(change(bytearray(good)))
        return str(path)

    return write


def test_truncated_and_corrupt_files_raise_naming_the_file(damaged):
    cases = {
        "truncated.pcso": (lambda b: b[: len(b) // 2], "IMP_ERROR_TRUNCATED"),
        "header-only.pcso": (lambda b: b[:40], "IMP_ERROR_TRUNCATED"),
        "magic.pcso": (lambda b: b"XXXX" + b[4:], "IMP_ERROR_BAD_MAGIC"),
        "records.pcso": (lambda b: b[:200] + bytes([b[200] ^ 1]) + b[201:], "IMP_ERROR_CHECKSUM"),
        "empty.pcso": (lambda b: b"", "IMP_ERROR_TRUNCATED"),
    }
    for name, (change, code) in cases.items():
        path = damaged(name, change)
        with pytest.raises(pcso.Error) as e:
            pcso.Asset.open(path)
        assert e.value.code == code, (name, str(e.value))
        assert path in str(e.value)


def test_payload_damage_is_found_by_verify(damaged, asset_path):
    flipped = damaged("payload.pcso", lambda b: b[:-100] + bytes([b[-100] ^ 0x10]) + b[-99:])
    pcso.verify(asset_path)  # the good file passes
    pcso.Asset.open(flipped).close()  # payloads are not read by a plain open
    for check in (lambda: pcso.verify(flipped), lambda: pcso.Asset.open(flipped, verify=True)):
        with pytest.raises(pcso.Error) as e:
            check()
        assert e.value.code == "IMP_ERROR_CHECKSUM" and flipped in str(e.value)


def test_bad_query_inputs_raise_value_errors_naming_the_argument(asset_path):
    good = np.zeros((5, 3)), np.ones((5, 3))
    nan = np.zeros((5, 3))
    nan[2, 1] = np.nan
    inf = np.ones((5, 3))
    inf[4, 0] = np.inf
    cases = [
        ((np.zeros((5, 2)), 0, good[1], 0), "a: expected shape (N, 3), got (5, 2)"),
        ((good[0], 0, np.ones((4, 3)), 0), "b: expected shape (5, 3) like a, got (4, 3)"),
        ((good[0], 0, np.ones(3), 0), "b: expected shape (N, 3), got (3,)"),
        ((good[0], np.zeros(4), good[1], 0), "ra: expected a scalar or shape (5,), got (4,)"),
        ((nan, 0, good[1], 0), "a[2]: coordinates must be finite"),
        ((good[0], 0, inf, 0), "b[4]: coordinates must be finite"),
        ((good[0], -1.0, good[1], 0), "ra: radius must be finite and >= 0"),
        ((good[0], 0, good[1], np.array([0, 0, 0, np.nan, 0])), "rb[3]: radius must be finite"),
        ((good[0], 0, good[0], 0), "a[0] and b[0]: the end points coincide"),
        ((np.zeros((2, 3)), 1e5, np.array([[0, 0, 1], [0, 0, 1e30]]), 1e5),
         "a[1] and b[1]: the shaft from (0, 0, 0) to (0, 0, 1e+30) with radii 100000 and 100000 "
         "cannot be held in float"),
        ((np.array([["x", "y", "z"]]), 0, good[1][:1], 0), "a: expected numbers"),
    ]
    with pcso.Asset.open(asset_path) as asset:
        for args, message in cases:
            with pytest.raises(ValueError) as e:
                asset.query(*args)
            assert message in str(e.value), (message, str(e.value))
        with pytest.raises(ValueError, match="threads"):
            asset.query(*good[:1], 0, good[1], 0, threads=-1)
        with pytest.raises(ValueError, match="query config"):
            asset.query(good[0], 0, good[1], 0, fallback_plane_count=20)
        with pytest.raises(ValueError, match="similarity_threshold"):
            asset.query(good[0], 0, good[1], 0, similarity_threshold="high")
        with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
            asset.query(good[0], 0, good[1], 0, colour=1)


def test_scene_matrices_are_checked(asset_path):
    scene = pcso.Scene()
    with pcso.Asset.open(asset_path) as asset:
        with pytest.raises(ValueError, match=r"expected shape \(3, 4\) or \(4, 4\), got \(3, 3\)"):
            scene.add(asset, np.eye(3))
        projective = np.eye(4)
        projective[3, 2] = 0.5
        with pytest.raises(ValueError, match="last row of a 4x4 matrix must be 0 0 0 1"):
            scene.add(asset, projective)
        with pytest.raises(ValueError, match="finite and invertible"):
            scene.add(asset, np.zeros((3, 4)))
        nan = np.eye(4)
        nan[0, 3] = np.nan
        with pytest.raises(ValueError, match="finite and invertible"):
            scene.add(asset, nan)
        assert scene.add(asset, np.eye(4)) == 0 and len(scene) == 1


def test_a_scene_keeps_its_assets_alive(float_asset_path):
    shafts = np.array([[0.5, 1.0, -6.0]] * 3), np.array([[0.5, 1.0, 6.0]] * 3)
    asset = pcso.Asset.open(float_asset_path)
    scene = pcso.Scene()
    scene.add(asset, np.eye(4))
    scene.commit()
    before, _ = scene.query(shafts[0], [0, 0.2, 0.5], shafts[1], 0.4)
    del asset
    gc.collect()
    after, _ = scene.query(shafts[0], [0, 0.2, 0.5], shafts[1], 0.4)
    assert np.array_equal(before, after) and before.min() < 0.5
