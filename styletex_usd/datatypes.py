"""The data every layer passes around, with no USD, torch or file types in it.

``scene`` produces meshes and prompts, ``io`` produces style images, ``geometry``, the guidances and
the run consume them: defining them here, below all of those, lets each import them without
importing the others. Arrays are numpy. Nothing here may import a module of this package.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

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
class UnreadableInput:
    """An input of a prim's old look that could not be read (its file does not resolve, or it
    resolves to a file that cannot be opened): the look is read without it, and the run says so."""

    prim: str  # the mesh, or the materialBind GeomSubset whose material reads it
    material: str  # the material's path ("" for none)
    input: str  # the material input that reads it: "diffuseColor", "opacity", "base_color", ...
    path: str  # the asset path as authored
    reason: str  # "not found" or "cannot be opened: <why>"

    def message(self) -> str:
        """The warning line: prim, material input, path and what the object is painted from."""
        where = f" (material <{self.material}>)" if self.material else ""
        return (
            f"<{self.prim}>: its old look's {self.input}{where} cannot be read, @{self.path}@ {self.reason}; "
            "painted from the rest of its look (fix the asset path; --strict fails the run for it)"
        )

    def to_json(self) -> dict[str, str]:
        return {"prim": self.prim, "material": self.material, "input": self.input, "path": self.path,
                "reason": self.reason}  # fmt: skip


@dataclass
class BaseColor:
    """What a mesh showed before restyling, per surface point: its albedo in sRGB in [0, 1].

    A painter reads it through :meth:`color_at`. The arrays describe the surface in one of three ways:

    - neither ``corner_colors`` nor ``texture``: nothing was shown (``source`` "none"); every point
      is ``NONE_GREY``, a mid grey that favours no tone;
    - ``corner_colors`` alone: a colour per triangle corner, interpolated across the triangle (a
      constant material is the same colour at every corner; displayColor as authored);
    - ``texture`` with ``texture_uv``: the triangles ``textured`` marks (every triangle when it is
      None) read the texture at their interpolated st; the others read ``corner_colors``. A mesh
      shows one texture at most here: when its materials (per GeomSubset) use several, the first
      readable one in triangle order is kept and the others' triangles get that material's
      fallback colour in ``corner_colors``. ``corner_colors`` also holds, under textured
      triangles, the colour the material falls back to without its texture.

    ``identity`` is a hex sha256 of everything that determines the colours (values, the texture
    file's bytes and how it is applied, st, which triangles are textured), not of paths or names:
    two meshes that look the same share it, and caches key on it.
    """

    NONE_GREY: ClassVar[float] = 0.5

    source: str  # readable: "diffuseColor (constant)", "diffuse texture @tex.png@", "displayColor (vertex)", "none"
    identity: str
    corner_colors: np.ndarray | None = None  # (F, 3, 3) float32 sRGB per triangle corner
    texture: np.ndarray | None = None  # (H, W, 3) float32 sRGB, row 0 = top (t = 1)
    texture_uv: np.ndarray | None = None  # (F, 3, 2) float32 st per triangle corner (USD convention, t up)
    textured: np.ndarray | None = None  # (F,) bool: the triangles that read ``texture``; None = all
    # A cut-out: the opacity the material reads from ``texture``'s own alpha (scale and bias applied),
    # same size as ``texture``, and its opacityThreshold (0: blended, not cut).
    alpha: np.ndarray | None = None  # (H, W) float32 in [0, 1]
    opacity_threshold: float = 0.0
    # The inputs of the look that could not be read (a texture moved, renamed or corrupt): the
    # colours above are what the look shows without them.
    unreadable: tuple[UnreadableInput, ...] = ()

    def color_at(self, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        """(N, 3) float32 sRGB at surface points given as triangle index (N,) and barycentric (N, 2)
        = weights of corners 1 and 2 (corner 0 gets 1 - u - v), the convention of
        ``uv_raster.UVRaster`` and ``geometry.gbuffer.GBuffer``. Texture lookups are bilinear between
        texel centres and wrap (repeat) in s and t."""
        import numpy as np

        tri = np.asarray(triangle, dtype=np.int64).reshape(-1)
        uv = np.asarray(barycentric, dtype=np.float64).reshape(-1, 2)
        weights = np.stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)  # (N, 3)
        if self.corner_colors is None:
            out = np.full((tri.size, 3), self.NONE_GREY, dtype=np.float64)
        else:
            out = np.einsum("nk,nkc->nc", weights, self.corner_colors[tri].astype(np.float64))
        if self.texture is not None and self.texture_uv is not None:
            use = np.ones(tri.size, dtype=bool) if self.textured is None else self.textured[tri]
            st = np.einsum("nk,nkc->nc", weights[use], self.texture_uv[tri[use]].astype(np.float64))
            out[use] = _bilinear_wrap(self.texture, st)
        return out.astype(np.float32)

    def visibility_at(self, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        """(N,) float32 in [0, 1]: how much of each surface point the old material shows. 1 without a
        cut-out; with one, the texture's alpha, or 0/1 against ``opacity_threshold`` when that is
        above 0 (UsdPreviewSurface's masked mode). A transparent point is no part of the old look."""
        import numpy as np

        opacity = self.opacity_at(triangle, barycentric)
        if self.opacity_threshold > 0.0:
            return (opacity >= self.opacity_threshold).astype(np.float32)
        return opacity

    def opacity_at(self, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        """(N,) float32: the alpha the old material reads at each point (1 off the texture)."""
        import numpy as np

        tri = np.asarray(triangle, dtype=np.int64).reshape(-1)
        out = np.ones(tri.size, dtype=np.float64)
        if self.alpha is None or self.texture_uv is None:
            return out.astype(np.float32)
        uv = np.asarray(barycentric, dtype=np.float64).reshape(-1, 2)
        weights = np.stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)
        use = np.ones(tri.size, dtype=bool) if self.textured is None else self.textured[tri]
        st = np.einsum("nk,nkc->nc", weights[use], self.texture_uv[tri[use]].astype(np.float64))
        out[use] = _bilinear_wrap(self.alpha[..., None], st)[:, 0]
        return np.clip(out, 0.0, 1.0).astype(np.float32)


def _bilinear_wrap(texture: np.ndarray, st: np.ndarray) -> np.ndarray:
    """(N, 3) float64 of the (H, W, 3) image at (N, 2) st: texel (row i, column j) has its centre at
    s = (j + 0.5) / W, t = 1 - (i + 0.5) / H; between centres the four nearest blend; st wraps."""
    import numpy as np

    h, w = texture.shape[:2]
    x = st[:, 0] * w - 0.5
    y = (1.0 - st[:, 1]) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    c0, r0 = x0.astype(np.int64) % w, y0.astype(np.int64) % h
    c1, r1 = (c0 + 1) % w, (r0 + 1) % h

    def texel(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return texture[rows, cols].astype(np.float64)  # gathered first: the image is never copied whole

    top = texel(r0, c0) * (1.0 - fx) + texel(r0, c1) * fx
    bottom = texel(r1, c0) * (1.0 - fx) + texel(r1, c1) * fx
    return top * (1.0 - fy) + bottom * fy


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
