"""The data every layer passes around, with no USD, torch or file types in it.

``scene`` produces meshes and prompts, ``io`` produces style images, ``geometry``, the guidances and
the run consume them: defining them here, below all of those, lets each import them without
importing the others. Arrays are numpy. Nothing here may import a module of this package.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the types carry numpy arrays, but defining them needs no numpy (inspect uses none)
    import numpy as np


@dataclass
class UVSet:
    """Per-triangle-corner texture coordinates, already flattened through triangulation.

    ``corners[t, k]`` is the (s, t) of corner k of triangle t, in USD's convention: st (0, 0) is the
    bottom-left of the image, t grows upwards.
    """

    name: str  # primvar name without the "primvars:" prefix, e.g. "st", "map1", "st0"
    interpolation: str  # as authored: "vertex", "varying", "faceVarying", "uniform", "constant"
    corners: np.ndarray  # (F, 3, 2) float32
    source: str  # "existing:<name>" or "xatlas"


@dataclass
class Subset:
    """A GeomSubset of family ``materialBind`` (or another family), mapped to triangles."""

    path: str  # prim path of the GeomSubset
    family: str
    triangles: np.ndarray  # (K,) int64 indices into MeshData.triangles


@dataclass
class MeshData:
    """A mesh prim ready for texturing: everything downstream of the scan reads this, never ``pxr``.

    ``prim_path`` is where the texture is bound: the mesh itself, or for instanced geometry the
    prototype mesh's path as seen through its first instance (see ``instance_roots``). Triangles
    index ``points``.
    """

    prim_path: str
    name: str
    points: np.ndarray  # (V, 3) float64, world space at the requested time, stage units
    triangles: np.ndarray  # (F, 3) int64, counter-clockwise seen from the outside (right-handed)
    # For each triangle corner, the index into the prim's authored faceVertexIndices array. It is
    # what lets new faceVarying UVs (xatlas) be authored back onto the untouched polygon topology.
    corner_face_vertex: np.ndarray  # (F, 3) int64
    # For each triangle, the index of the authored polygon it came from.
    triangle_face: np.ndarray  # (F,) int64
    face_vertex_count: int  # len(faceVertexIndices) as authored
    uv: UVSet | None = None
    subsets: list[Subset] = field(default_factory=list)
    up_axis: str = "Y"  # stage upAxis
    meters_per_unit: float = 0.01
    # Instancing: when the mesh lives in a prototype, every instance root that shows it, and the
    # prototype's identity. Textured once; bound through each instance root.
    instanced: bool = False
    instance_roots: list[str] = field(default_factory=list)
    prototype_key: str | None = None
    bound_material: str | None = None  # currently bound material path (informative)
    double_sided: bool = False
    warnings: list[str] = field(default_factory=list)

    @property
    def triangle_count(self) -> int:
        return int(self.triangles.shape[0])

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre and radius of a sphere holding every referenced vertex."""
        import numpy as np

        used = self.points[np.unique(self.triangles)] if self.triangles.size else self.points
        lo, hi = used.min(axis=0), used.max(axis=0)
        centre = (lo + hi) / 2.0
        radius = float(np.linalg.norm(used - centre, axis=1).max())
        return centre, radius


@dataclass(frozen=True)
class StyleReference:
    """One reference style image, as loaded once per run."""

    path: str
    sha256: str  # of the file's bytes: the identity used by caches
    image: np.ndarray  # (H, W, 3) float32 sRGB in [0, 1], row 0 = top
    content_prompt: str  # y_ref: what the image shows ("a woman with an umbrella"); may be ""


@dataclass(frozen=True)
class ObjectPrompts:
    name: str  # readable object name
    prompt: str  # y: "a barrel, ink wash painting style"
    content_prompt: str  # y_ref of the style this object uses (the negative prompt)
