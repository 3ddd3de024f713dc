"""libimpostor through ctypes: the C library's own answers, to compare the bindings with.

The library is the one the pcso extension loaded (found in /proc/self/maps), so both sides
run the same code; shafts are built here with the C constructors, not by the bindings."""

import ctypes

import numpy as np

import pcso


class Shaft(ctypes.Structure):
    _fields_ = [("origin", ctypes.c_float * 3), ("dir", ctypes.c_float * 3),
                ("t0", ctypes.c_float), ("t1", ctypes.c_float), ("r0", ctypes.c_float),
                ("k", ctypes.c_float), ("c0", ctypes.c_float), ("c1", ctypes.c_float),
                ("c2", ctypes.c_float), ("reserved", ctypes.c_float * 3)]


class QueryConfig(ctypes.Structure):
    """imp_query_config as first published; struct_size tells the library which fields we set,
    later fields take their defaults."""
    _fields_ = [("struct_size", ctypes.c_uint32), ("similarity_threshold", ctypes.c_float),
                ("level_selection", ctypes.c_uint32), ("fallback", ctypes.c_uint32),
                ("fallback_plane_count", ctypes.c_uint32), ("wide_rule", ctypes.c_uint32),
                ("weighting", ctypes.c_uint32)]


class SceneQueryConfig(QueryConfig):
    """imp_query_config with the fields scene queries read."""
    _fields_ = [("instance_mask", ctypes.c_uint32), ("skip_instance", ctypes.c_uint32),
                ("min_visibility", ctypes.c_float)]


def default_config(**fields):
    scene = any(k in fields for k in ("instance_mask", "skip_instance", "min_visibility"))
    kind = SceneQueryConfig if scene else QueryConfig
    c = kind(ctypes.sizeof(kind), pcso.SIMILARITY_AUTO, 0, 0, 3, 0, 0)
    if scene:
        c.instance_mask, c.skip_instance, c.min_visibility = pcso.MASK_ALL, pcso.INSTANCE_NONE, 0
    for k, v in fields.items():
        setattr(c, k, v)
    return c


def _library_path():
    with open("/proc/self/maps") as maps:
        for line in maps:
            path = line.split()[-1]
            if "libimpostor.so" in path:
                return path
    raise RuntimeError("libimpostor is not loaded by the pcso extension")


lib = ctypes.CDLL(_library_path())
_vec3 = ctypes.c_float * 3
_p = ctypes.c_void_p
lib.imp_shaft_point_to_point.argtypes = [_vec3, _vec3, ctypes.POINTER(Shaft)]
lib.imp_shaft_point_to_sphere.argtypes = [_vec3, _vec3, ctypes.c_float, ctypes.POINTER(Shaft)]
lib.imp_shaft_sphere_to_sphere.argtypes = [_vec3, ctypes.c_float, _vec3, ctypes.c_float,
                                           ctypes.POINTER(Shaft)]
lib.imp_asset_open_file.argtypes = [ctypes.c_char_p, _p, ctypes.POINTER(_p), ctypes.c_char_p,
                                    ctypes.c_size_t]
lib.imp_asset_close.argtypes = [_p]
lib.imp_asset_query_batch.argtypes = [_p, _p, ctypes.POINTER(Shaft), ctypes.c_size_t, _p, _p]
lib.imp_scene_create.argtypes = [ctypes.POINTER(_p)]
lib.imp_scene_add_instance.argtypes = [_p, _p, ctypes.c_float * 12, _p]
lib.imp_scene_query_batch.argtypes = [_p, _p, ctypes.POINTER(Shaft), ctypes.c_size_t, _p, _p]
lib.imp_scene_destroy.argtypes = [_p]
lib.imp_scene_commit.argtypes = [_p]
lib.imp_scene_set_instance_mask.argtypes = [_p, ctypes.c_uint32, ctypes.c_uint32]
lib.imp_level_texel.argtypes = [_p, ctypes.c_uint32, ctypes.c_uint32, ctypes.c_uint32,
                                ctypes.c_uint32]
lib.imp_level_texel.restype = ctypes.c_float


def _check(result, what):
    if result != 0:
        raise RuntimeError(f"{what} failed with imp_result {result}")


def shafts(a, ra, b, rb):
    """One C shaft per row, the kind chosen by the radii as the bindings document it."""
    n = len(a)
    ra, rb = np.broadcast_to(ra, (n,)), np.broadcast_to(rb, (n,))
    out = (Shaft * n)()
    for i in range(n):
        pa, pb = _vec3(*a[i]), _vec3(*b[i])
        if ra[i] == 0 and rb[i] == 0:
            _check(lib.imp_shaft_point_to_point(pa, pb, out[i]), "imp_shaft_point_to_point")
        elif ra[i] == 0:
            _check(lib.imp_shaft_point_to_sphere(pa, pb, rb[i], out[i]), "point_to_sphere")
        elif rb[i] == 0:
            _check(lib.imp_shaft_point_to_sphere(pb, pa, ra[i], out[i]), "point_to_sphere")
        else:
            _check(lib.imp_shaft_sphere_to_sphere(pa, ra[i], pb, rb[i], out[i]), "sphere_to_sphere")
    return out


def _batch(fn, handle, config, shaft_array):
    n = len(shaft_array)
    vis = np.empty(n, dtype=np.float32)
    flags = np.empty(n, dtype=np.uint32)
    _check(fn(handle, ctypes.addressof(config), shaft_array, n, vis.ctypes.data,
              flags.ctypes.data),
           fn.__name__)
    return vis, flags


class CAsset:
    """An imp_asset opened by the C library itself."""

    def __init__(self, path):
        self.handle = _p()
        err = ctypes.create_string_buffer(512)
        _check(lib.imp_asset_open_file(path.encode(), None, ctypes.byref(self.handle), err, 512),
               "imp_asset_open_file " + err.value.decode())

    def query(self, shaft_array, config=None):
        return _batch(lib.imp_asset_query_batch, self.handle, config or default_config(),
                      shaft_array)

    def texel(self, plane, level, x, y):
        return lib.imp_level_texel(self.handle, plane, level, x, y)

    def close(self):
        lib.imp_asset_close(self.handle)


class CScene:
    """An imp_scene over CAssets (which must outlive it)."""

    def __init__(self):
        self.handle = _p()
        _check(lib.imp_scene_create(ctypes.byref(self.handle)), "imp_scene_create")

    def add(self, asset, matrix):
        rows = (ctypes.c_float * 12)(*np.asarray(matrix, dtype=np.float32)[:3].ravel())
        _check(lib.imp_scene_add_instance(self.handle, asset.handle, rows, None), "add_instance")

    def set_mask(self, instance, mask):
        _check(lib.imp_scene_set_instance_mask(self.handle, instance, mask), "set_instance_mask")

    def commit(self):
        _check(lib.imp_scene_commit(self.handle), "imp_scene_commit")

    def query(self, shaft_array, config=None):
        return _batch(lib.imp_scene_query_batch, self.handle, config or default_config(),
                      shaft_array)

    def close(self):
        lib.imp_scene_destroy(self.handle)
