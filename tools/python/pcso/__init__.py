"""pcso: bake, inspect and query prefiltered cross-section occluders from Python.

An impostor (a .pcso file) answers "how much of this shaft is blocked?" for conical shafts
between points and spheres. Open one with :meth:`Asset.open`, ask with :meth:`Asset.query`
(numpy arrays in, numpy arrays out), group instances in a :class:`Scene`, and make impostors
with :func:`bake` (a mesh file) or :func:`bake_mesh` (numpy arrays). docs/python.md is the
guide.
"""

from ._pcso import (
    ENCODING_BC4,
    ENCODING_FLOAT,
    ENCODING_HALF,
    ENCODING_UNORM8,
    ENCODING_UNORM16,
    FALLBACK_NEAREST_PLANES,
    FALLBACK_UNOCCLUDED,
    FLAG_CULLED,
    FLAG_ENDPOINT_INSIDE,
    FLAG_NO_CANDIDATE,
    FLAG_SHORT_SHAFT,
    FLAG_UNRELIABLE_MASK,
    FLAG_WIDER_THAN_PYRAMID,
    INSTANCE_NONE,
    LEVEL_BY_ENVELOPE,
    LEVEL_BY_FOOTPRINT,
    MASK_ALL,
    SIMILARITY_AUTO,
    WEIGHT_ABOVE_THRESHOLD,
    WEIGHT_SIMILARITY,
    WIDE_AREA_LIMIT,
    WIDE_CLAMP_TOP,
    Asset,
    AssetInfo,
    Error,
    LevelInfo,
    PlaneInfo,
    Scene,
    __version__,
    bake,
    bake_mesh,
    checksum64,
    export_exr,
    import_exr,
    verify,
)

__all__ = [name for name in dir() if not name.startswith("_")]
