"""Baking from files and from numpy arrays, the EXR view and verification."""

import pytest

np = pytest.importorskip("numpy")
pcso = pytest.importorskip("pcso")

from conftest import SMALL  # noqa: E402


def write_obj(path, vertices, triangles):
    with open(path, "w") as f:
        for v in vertices:
            f.write("v %r %r %r\n" % tuple(float(x) for x in v))  # repr: exact doubles
        for t in triangles:
            f.write("f %d %d %d\n" % tuple(int(i) + 1 for i in t))


REPORT_KEYS = {"input", "output", "triangles", "degenerate", "skipped_primitives", "planes",
               "levels", "resolution", "encoding", "covering_similarity", "bytes", "seconds",
               "depth"}


def test_baking_arrays_equals_baking_the_same_mesh_from_a_file(tmp_path, mesh):
    vertices, triangles = mesh
    # A degenerate triangle and an unused vertex: both paths clean them the same way.
    vertices = np.vstack([vertices, [[9.0, 9.0, 9.0]]])
    triangles = np.vstack([triangles, [[0, 0, 1]]])
    obj = tmp_path / "boxes.obj"
    write_obj(obj, vertices, triangles)
    from_file = pcso.bake(str(obj), str(tmp_path / "file.pcso"), threads=2, **SMALL)
    from_arrays = pcso.bake_mesh(vertices, triangles.astype(np.uint16),
                                 str(tmp_path / "arrays.pcso"), source_name="boxes.obj",
                                 source_hash=pcso.checksum64(obj.read_bytes()), threads=1, **SMALL)
    assert (tmp_path / "file.pcso").read_bytes() == (tmp_path / "arrays.pcso").read_bytes()
    assert set(from_file) == set(from_arrays) == REPORT_KEYS
    assert from_file["triangles"] == from_arrays["triangles"] == len(mesh[1])
    assert from_file["degenerate"] == from_arrays["degenerate"] == 1
    assert from_arrays["input"] == "<arrays>" and from_file["input"] == str(obj)
    assert from_arrays["bytes"] == (tmp_path / "arrays.pcso").stat().st_size
    assert from_file["encoding"] == "bc4" and from_file["planes"] == 16  # the default
    info = pcso.Asset.open(str(tmp_path / "file.pcso")).info
    assert info.source_hash == pcso.checksum64(obj.read_bytes()) and info.degenerate_count == 1


def test_settings_reach_the_baker(tmp_path, mesh):
    out = str(tmp_path / "half.pcso")
    report = pcso.bake_mesh(*mesh, out, planes=9, resolution=8, levels=3, encoding="half",
                            supersample=4, sigma_scale=0.75)
    info = pcso.Asset.open(out).info
    assert (info.plane_count, info.level_count, info.setting_resolution) == (9, 3, 8)
    assert (info.setting_encoding, info.setting_supersample) == (pcso.ENCODING_HALF, 4)
    assert info.sigma_scale == 0.75 and report["levels"] == 3 and report["encoding"] == "half"


def test_bad_meshes_and_settings_raise(tmp_path, mesh):
    out = str(tmp_path / "never.pcso")
    v, t = mesh
    value_errors = [
        ((v[:, :2], t), "vertices: expected shape (V, 3), got (24, 2)"),
        ((v, t[:, :2]), "triangles: expected shape (T, 3), got (36, 2)"),
        ((v, t.astype(np.float64)), "triangles: expected an integer array, got dtype float64"),
        ((v, t - 1), "triangles[0]: vertex index -1 out of range"),
        ((v, t + 100), "bake_mesh: triangle 0: vertex index"),
        ((np.where(v == 1.0, np.nan, v), t), "bake_mesh: vertex"),
        ((v, t[:0]), "bake_mesh: "),
    ]
    for args, message in value_errors:
        with pytest.raises(ValueError) as e:
            pcso.bake_mesh(*args, out)
        assert message in str(e.value), (message, str(e.value))
    with pytest.raises(ValueError, match="planes must be in"):
        pcso.bake_mesh(v, t, out, planes=0)
    with pytest.raises(ValueError, match="encoding: unknown 'bc7'"):
        pcso.bake_mesh(v, t, out, encoding="bc7")
    with pytest.raises(TypeError, match="unexpected keyword argument 'plane'"):
        pcso.bake_mesh(v, t, out, plane=4)
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    with pytest.raises(pcso.Error) as e:
        pcso.bake(str(bad), out)
    assert e.value.code == "INPUT_ERROR" and "bad.obj:4" in str(e.value)
    with pytest.raises(pcso.Error) as e:
        pcso.bake_mesh(v, t, str(tmp_path / "no-such-dir" / "x.pcso"))
    assert e.value.code == "IO_ERROR" and "no-such-dir" in str(e.value)
    assert not (tmp_path / "never.pcso").exists()


def test_exr_round_trip_gives_the_original_bytes(tmp_path, asset_path):
    exr = str(tmp_path / "boxes.exr")
    back = str(tmp_path / "back.pcso")
    report = pcso.export_exr(asset_path, exr, compression="piz")
    assert report["parts"] == 16 * pcso.Asset.open(asset_path).info.level_count
    assert report["bytes"] == (tmp_path / "boxes.exr").stat().st_size
    written = pcso.import_exr(exr, back)
    assert open(back, "rb").read() == open(asset_path, "rb").read() and written > 0
    pcso.verify(back)
    with pytest.raises(ValueError, match="compression: unknown 'lzma'"):
        pcso.export_exr(asset_path, exr, compression="lzma")
    (tmp_path / "junk.exr").write_bytes(b"not an exr at all")
    with pytest.raises(pcso.Error) as e:
        pcso.import_exr(str(tmp_path / "junk.exr"), back)
    assert e.value.code == "EXR_ERROR" and "junk.exr" in str(e.value)


def test_checksum64_is_the_format_checksum(asset_path):
    with open(asset_path, "rb") as f:
        data = f.read()
    info = pcso.Asset.open(asset_path).info
    assert pcso.checksum64(b"") == 0xEF46DB3751D8E999  # XXH64 of nothing, seed 0
    assert pcso.checksum64(data) == pcso.checksum64(memoryview(data))
    assert pcso.checksum64(data, seed=1) != pcso.checksum64(data)
    assert isinstance(info.records_checksum, int)


def test_bake_chooses_the_depth_by_default_and_takes_true_false_or_auto(tmp_path, mesh):
    vertices, triangles = mesh
    reports = {}
    for depth in ("auto", True, False):
        reports[depth] = pcso.bake_mesh(vertices, triangles, str(tmp_path / ("%s.pcso" % depth)),
                                        depth=depth, **SMALL)
    default = pcso.bake_mesh(vertices, triangles, str(tmp_path / "default.pcso"), **SMALL)
    assert default["depth"] == reports["auto"]["depth"] | {"seconds": default["depth"]["seconds"]}
    auto = reports["auto"]["depth"]
    assert auto["mode"] == "auto" and auto["shafts"] > 0 and auto["budget"] > 0
    assert auto["written"] == (auto["rmse_without_depth"] > auto["budget"])
    same = tmp_path / ("%s.pcso" % auto["written"])
    assert (tmp_path / "auto.pcso").read_bytes() == same.read_bytes()
    assert reports[True]["depth"] == {"mode": "on", "written": True}
    assert reports[False]["depth"] == {"mode": "off", "written": False}
    with pytest.raises(ValueError, match="depth"):
        pcso.bake_mesh(vertices, triangles, str(tmp_path / "x.pcso"), depth="yes", **SMALL)
