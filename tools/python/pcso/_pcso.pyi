"""Type stubs of the pcso extension module (pcso._pcso); the package pcso re-exports it all."""

from typing import Any, Dict, List, Literal, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Vec3 = List[float]

SIMILARITY_AUTO: float
LEVEL_BY_FOOTPRINT: int
LEVEL_BY_ENVELOPE: int
FALLBACK_NEAREST_PLANES: int
FALLBACK_UNOCCLUDED: int
WIDE_AREA_LIMIT: int
WIDE_CLAMP_TOP: int
WEIGHT_ABOVE_THRESHOLD: int
WEIGHT_SIMILARITY: int
FLAG_CULLED: int
FLAG_NO_CANDIDATE: int
FLAG_WIDER_THAN_PYRAMID: int
FLAG_ENDPOINT_INSIDE: int
FLAG_SHORT_SHAFT: int
FLAG_UNRELIABLE_MASK: int
MASK_ALL: int
INSTANCE_NONE: int
ENCODING_UNORM8: int
ENCODING_UNORM16: int
ENCODING_HALF: int
ENCODING_FLOAT: int
ENCODING_BC4: int

class Error(Exception):
    """A failure of libimpostor, the baker or the EXR tools: str(e) names the file and the
    offending values; code is the imp_result name ('IMP_ERROR_TRUNCATED', ...) or
    'INPUT_ERROR', 'EXR_ERROR', 'IO_ERROR'."""

    code: str

class AssetInfo:
    """What an asset's header and bake record say (imp_asset_info)."""

    @property
    def version_major(self) -> int: ...
    @property
    def version_minor(self) -> int: ...
    @property
    def file_size(self) -> int: ...
    @property
    def records_checksum(self) -> int: ...
    @property
    def plane_count(self) -> int: ...
    @property
    def level_count(self) -> int: ...
    @property
    def bbox_min(self) -> Vec3: ...
    @property
    def bbox_max(self) -> Vec3: ...
    @property
    def center(self) -> Vec3: ...
    @property
    def kernel_rule(self) -> int: ...
    @property
    def sigma_scale(self) -> float: ...
    @property
    def covering_similarity(self) -> float: ...
    @property
    def source_name(self) -> str: ...
    @property
    def source_hash(self) -> int: ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def degenerate_count(self) -> int: ...
    @property
    def skipped_primitives(self) -> int: ...
    @property
    def setting_planes(self) -> int: ...
    @property
    def setting_resolution(self) -> int: ...
    @property
    def setting_levels(self) -> int: ...
    @property
    def setting_encoding(self) -> int: ...
    @property
    def setting_supersample(self) -> int: ...
    @property
    def tool_version(self) -> str: ...

class PlaneInfo:
    """One cross-section plane (imp_plane_info)."""

    @property
    def normal(self) -> Vec3: ...
    @property
    def axis_u(self) -> Vec3: ...
    @property
    def axis_v(self) -> Vec3: ...
    @property
    def covered_area(self) -> float: ...

class LevelInfo:
    """One pyramid level's grid and encoding (imp_level_info)."""

    @property
    def plane(self) -> int: ...
    @property
    def level(self) -> int: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def encoding(self) -> int: ...
    @property
    def bytes_per_texel(self) -> int: ...
    @property
    def origin_u(self) -> float: ...
    @property
    def origin_v(self) -> float: ...
    @property
    def texel_size(self) -> float: ...
    @property
    def blur_radius(self) -> float: ...
    @property
    def sigma(self) -> float: ...
    @property
    def payload_offset(self) -> int: ...
    @property
    def payload_size(self) -> int: ...
    @property
    def payload_checksum(self) -> int: ...

Radii = Union[float, ArrayLike]
# (visibility, flags), and with sigma=True (visibility, flags, sigma).
QueryResult = Union[
    Tuple[npt.NDArray[np.float32], npt.NDArray[np.uint32]],
    Tuple[npt.NDArray[np.float32], npt.NDArray[np.uint32], npt.NDArray[np.float32]],
]

class Asset:
    """An open, validated .pcso impostor. Level arrays and scenes keep the file mapped while
    they live, even after close() or del."""

    @staticmethod
    def open(path: str, verify: bool = False, decode: bool = False) -> "Asset":
        """Opens and validates path; verify=True also checks every payload (pcso.Error);
        decode=True decodes BC4 levels into memory (the same answers, faster queries)."""
    @property
    def path(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    @property
    def info(self) -> AssetInfo: ...
    @property
    def planes(self) -> List[PlaneInfo]: ...
    def level_info(self, plane: int, level: int) -> LevelInfo: ...
    def level(self, plane: int, level: int) -> npt.NDArray[np.float32]:
        """Coverage (height, width): a read-only view for float32 levels, else a copy."""
    def similarity_threshold(
        self,
        *,
        similarity_threshold: float = ...,
        level_selection: int = ...,
        fallback: int = ...,
        fallback_plane_count: int = ...,
        wide_rule: int = ...,
        weighting: int = ...,
    ) -> float: ...
    def query(
        self,
        a: ArrayLike,
        ra: Radii,
        b: ArrayLike,
        rb: Radii,
        *,
        threads: int = 0,
        sigma: bool = False,
        similarity_threshold: float = ...,
        level_selection: int = ...,
        fallback: int = ...,
        fallback_plane_count: int = ...,
        wide_rule: int = ...,
        weighting: int = ...,
    ) -> QueryResult:
        """Visibility and flags of N shafts (a, b: (N, 3); ra, rb: (N,) or scalars); with
        sigma=True also the predicted RMS error of each answer."""
    def end_inside(self, center: Vec3, radius: float = 0.0) -> bool:
        """Would a shaft with an end in this ball (object space) be flagged
        FLAG_ENDPOINT_INSIDE? The query's own test."""
    def close(self) -> None: ...
    def __enter__(self) -> "Asset": ...
    def __exit__(self, *args: Any) -> None: ...

class Scene:
    """Instances of assets in world space; keeps its assets open."""

    def __init__(self) -> None: ...
    def add(self, asset: Asset, matrix: ArrayLike) -> int:
        """Adds an instance under a 3x4 or 4x4 object-to-world matrix; returns its id."""
    def set_mask(self, id: int, mask: int) -> None:
        """Sets instance id's 32-bit mask (MASK_ALL when added)."""
    def commit(self) -> None:
        """Builds the BVH; required before queries and after add() or set_mask()."""
    def query(
        self,
        a: ArrayLike,
        ra: Radii,
        b: ArrayLike,
        rb: Radii,
        *,
        threads: int = 0,
        sigma: bool = False,
        similarity_threshold: float = ...,
        level_selection: int = ...,
        fallback: int = ...,
        fallback_plane_count: int = ...,
        wide_rule: int = ...,
        weighting: int = ...,
        mask: int = ...,
        skip: Optional[int] = None,
        min_visibility: float = 0.0,
    ) -> QueryResult:
        """As Asset.query through the committed scene; mask, skip and min_visibility select
        instances and cut the traversal (imp_query_config)."""
    def __len__(self) -> int: ...

BakeReport = Dict[str, Any]

def bake(
    mesh_path: str,
    out_path: str,
    *,
    planes: int = 144,
    resolution: int = 64,
    levels: int = 0,
    encoding: str = "bc4",
    supersample: int = 16,
    sigma_scale: float = 0.5,
    threads: int = 0,
    depth: Union[bool, Literal["auto"]] = "auto",
    max_triangles: int = ...,
    max_mesh_bytes: int = ...,
) -> BakeReport:
    """Bakes a mesh file into an impostor; returns the report of `pcso bake --json`."""

def bake_mesh(
    vertices: ArrayLike,
    triangles: ArrayLike,
    out_path: str,
    *,
    source_name: str = "",
    source_hash: int = 0,
    planes: int = 144,
    resolution: int = 64,
    levels: int = 0,
    encoding: str = "bc4",
    supersample: int = 16,
    sigma_scale: float = 0.5,
    threads: int = 0,
    depth: Union[bool, Literal["auto"]] = "auto",
    max_triangles: int = ...,
    max_mesh_bytes: int = ...,
) -> BakeReport:
    """Bakes vertices (V, 3) and triangles (T, 3) into an impostor."""

def export_exr(
    pcso_path: str, exr_path: str, *, compression: str = "zip", all_float: bool = False
) -> Dict[str, int]: ...
def import_exr(exr_path: str, pcso_path: str) -> int: ...
def verify(path: str) -> None: ...
def checksum64(data: Any, seed: int = 0) -> int: ...
