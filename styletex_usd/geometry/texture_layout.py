"""Where an object's texels go: the UV set its material reads, and the texture(s) sized to give it
the scene's texel density (``texel_density.py``).

``plan_texture(mesh, density, bake, ...)`` decides, in this order:

1. UVs: the authored set when usable (``uv_unwrap.uv_problem``: a UDIM set is usable), else xatlas;
2. a UDIM set keeps its tiles, one texture per tile, each the power of two that reaches the density;
3. one texture otherwise: authored islands are packed anew (``uv_unwrap.repack_uvs``: a new UV set,
   the artist's cuts kept) with ``uv_repack = "always"``, or ``"auto"`` when they use less than
   ``repack_below`` of their square or would need more than ``max_resolution`` while a packed layout
   would need less;
4. a surface that still cannot reach the density within ``max_resolution`` (a ground plane) gets
   UVs in tile units (``tiled_uv``) when the guidance paints a tileable texture; otherwise its
   texture is capped at ``max_resolution`` and the run warns that the density is not reached.

Bounds: a texture smaller than ``min_resolution`` is raised to it (capped "min": a tiny prop gets
more than the density), one larger than ``max_resolution`` is cut to it (capped "max").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..config import BakeConfig
from ..datatypes import MeshData, UVSet
from .texel_density import (
    PACKED_FILL,
    layout_density,
    needed_side,
    power_of_two_at_least,
    size_texture,
    triangle_uv_areas,
    triangle_world_areas,
)
from .udim import tile_offset, udim_tiles
from .uv_unwrap import ensure_uvs, repack_uvs, uv_problem

KINDS = ("single", "udim", "tiled")


@dataclass(frozen=True)
class TextureTile:
    """One texture file of an object: the whole layout, or one UDIM tile of it."""

    number: int | None  # the UDIM tile (1001, ...); None for an object's one texture
    side: int
    triangles: np.ndarray  # (K,) the mesh triangles whose texels this texture holds
    density: float  # achieved texels per scene unit
    capped: str | None = None  # "min", "max" or None
    world_area: float = 0.0  # of its triangles, scene units squared

    @property
    def origin(self) -> tuple[int, int]:
        """The st offset of the tile's square: st - origin lies in [0, 1]^2."""
        return (0, 0) if self.number is None else tile_offset(self.number)


@dataclass(frozen=True)
class TextureLayout:
    """How one object is textured: its textures (``tiles``) and how its UVs came about."""

    kind: str  # "single", "udim" (one texture per tile) or "tiled" (one repeating texture)
    tiles: tuple[TextureTile, ...]
    target: float  # the scene's texel density (texels per scene unit)
    uv: str  # "authored", "xatlas", "repacked" or "tiled"
    tile_world: float = 0.0  # "tiled": the scene units one repeat of the texture covers

    @property
    def density(self) -> float:
        """The achieved density over the whole object (texels used per surface area, square-rooted)."""
        if len(self.tiles) == 1:
            return self.tiles[0].density
        texels = sum(t.density**2 * t.world_area for t in self.tiles)
        area = sum(t.world_area for t in self.tiles)
        return float(np.sqrt(texels / area)) if area > 0 else 0.0

    def tile_corners(self, mesh: MeshData, tile: TextureTile) -> np.ndarray:
        """(K, 3, 2) st of ``tile``'s triangles, moved into the tile's [0, 1]^2."""
        corners = np.asarray(mesh.uv.corners, np.float64)[tile.triangles]
        return (corners - np.asarray(tile.origin, np.float64)).astype(np.float32)

    def describe(self) -> dict:
        """What ``--json`` reports per object: size(s), achieved density, what capped it."""
        capped = sorted({t.capped for t in self.tiles if t.capped})
        out = {
            "size": self.tiles[0].side if self.kind != "udim" else max(t.side for t in self.tiles),
            "density": round(self.density, 4),
            "target": self.target,
            "capped": capped[0] if len(capped) == 1 else (",".join(capped) or None),
            "layout": self.kind,
            "uv": self.uv,
        }
        if self.kind == "udim":
            out["tiles"] = {
                str(t.number): {"size": t.side, "density": round(t.density, 4), "capped": t.capped} for t in self.tiles
            }
        if self.kind == "tiled":
            out["repeat"] = round(float(self.tile_world), 6)
        return out

    @property
    def texels(self) -> int:
        return sum(t.side * t.side for t in self.tiles)


def _tile(number, triangles, density, uv_area, world_area, bake: BakeConfig) -> TextureTile:
    sized = size_texture(density, uv_area, world_area, bake.min_resolution, bake.max_resolution)
    return TextureTile(number, sized.side, triangles, sized.density, sized.capped, world_area)


@dataclass(frozen=True)
class UVChoice:
    """How an object's texture goes on its surface, decided from the mesh before any UV is made
    (``choose_uvs``): what ``stylize`` does and what ``inspect`` says it will do.

    ``kind``: "authored" (the set as it is), "udim" (one texture per tile), "xatlas" (new UVs: the
    authored set is unusable, ``problem``, or missing), "repacked" (the authored islands packed anew)
    or "tiled" (tile units: a surface too large for one texture). ``uvs``: the UVs the size check
    ran on ("authored", "xatlas", "repacked"; None when the surface was tiled from the start).
    ``why``: one phrase for anything but "authored". ``estimated``: whether it is tiled or not was
    told with a made layout (xatlas, repacked) taken to fill ``PACKED_FILL`` of its square, its real
    fill unknown until made, and the surface is within a factor of two of ``max_resolution``."""

    kind: str
    uvs: str | None
    problem: str | None = None
    why: str = ""
    estimated: bool = False

    def source(self, authored: str | None) -> str:
        """The UV source a result records (``ObjectResult.uv``): ``existing:<name>``, ``xatlas``,
        ``repacked:<name>`` or ``tiled``."""
        if self.kind in ("authored", "udim"):
            return f"existing:{authored}"
        if self.kind == "repacked":
            return f"repacked:{authored}"
        return self.kind


_UNREAD = object()  # choose_uvs: the UV problem is still to be read


def choose_uvs(
    mesh: MeshData,
    density: float,
    bake: BakeConfig,
    *,
    tileable: bool,
    problem: object = _UNREAD,
    made_fill: float | None = None,
) -> UVChoice:
    """The UV decision of ``plan_texture`` (see the module docstring), on ``mesh`` as the run
    lays it out (cleaned), without making any UV. ``problem``: ``uv_unwrap.uv_problem`` of it
    when already known. ``made_fill``: the fill of the layout a run made (xatlas, repacked) for the
    size check; None takes ``PACKED_FILL`` (``estimated``)."""
    hi = bake.max_resolution
    area = float(triangle_world_areas(mesh).sum())
    authored_fill = _fill(mesh) if mesh.uv is not None else 0.0
    authored_fill = authored_fill if math.isfinite(authored_fill) else 0.0  # NaN UVs: xatlas below
    # 4, decided first where it is sure: no layout could reach the density, so no UVs are made for it.
    if tileable and needed_side(density, max(authored_fill, PACKED_FILL), area) > hi:
        return UVChoice("tiled", None, why=_too_large(density, max(authored_fill, PACKED_FILL), area, hi))
    if problem is _UNREAD:
        problem = uv_problem(mesh) if mesh.uv is not None else "no UVs"
    # 1. UVs; 2. UDIM tiles; 3. one texture, repacked where that is asked for or pays.
    if problem is not None:
        uvs, why = "xatlas", str(problem)
    elif udim_tiles(mesh.uv.corners) is not None:
        return UVChoice("udim", "authored", why="a UDIM set: one texture per tile")
    else:
        fill = _fill(mesh)
        uvs, why = "authored", ""
        need = needed_side(density, fill, area)
        if _repack(bake, fill, need):
            uvs, why = "repacked", _repack_why(bake, fill, need)
    if uvs != "authored":
        fill = PACKED_FILL if made_fill is None else made_fill
    # A made layout filling half of PACKED_FILL would need sqrt(2) times the side: only a surface
    # that near max_resolution can turn out tiled once its layout is made.
    estimated = tileable and uvs != "authored" and made_fill is None and needed_side(density, fill, area) * 2 > hi
    if tileable and needed_side(density, fill, area) > hi:
        return UVChoice("tiled", uvs, problem, _too_large(density, fill, area, hi), estimated)
    return UVChoice(uvs, uvs, problem, why, estimated)


def _too_large(density: float, fill: float, area: float, hi: int) -> str:
    side = power_of_two_at_least(needed_side(density, fill, area))
    return f"too large for one texture at the scene's density (it would need {side}^2, over max_resolution {hi})"


def _repack_why(bake: BakeConfig, fill: float, need: float) -> str:
    if bake.uv_repack == "always":
        return "uv_repack always"
    if fill < bake.repack_below:
        return f"its islands use {fill:.1%} of the UV square, under repack_below {bake.repack_below:.0%}"
    side = power_of_two_at_least(need)
    return f"at its fill of {fill:.0%} it would need {side}^2, over max_resolution {bake.max_resolution}"


def plan_texture(
    mesh: MeshData, density: float, bake: BakeConfig, *, tileable: bool, tile_world: float
) -> tuple[MeshData, TextureLayout]:
    """``mesh`` with the UV set its material will read, and its textures sized to ``density``
    (see the module docstring; the decision is ``choose_uvs``). ``tileable``: the guidance paints a
    repeating texture for surfaces too large for ``max_resolution``; ``tile_world`` is the width one
    repeat covers."""
    hi = bake.max_resolution
    area = float(triangle_world_areas(mesh).sum())
    choice = choose_uvs(mesh, density, bake, tileable=tileable)
    if choice.uvs is None:
        return _tiled(mesh, density, bake, tile_world)
    authored = mesh
    if choice.uvs == "xatlas":
        mesh = ensure_uvs(mesh, problem=choice.problem)
    elif choice.uvs == "repacked":
        mesh = repack_uvs(mesh)
    if choice.uvs != "authored":  # the size check again, on the fill of the layout just made
        choice = choose_uvs(authored, density, bake, tileable=tileable, problem=choice.problem, made_fill=_fill(mesh))
    if choice.kind == "tiled":
        return _tiled(mesh, density, bake, tile_world)
    triangles = np.arange(mesh.triangle_count)
    world = triangle_world_areas(mesh)

    if choice.kind == "udim":
        tiles = udim_tiles(mesh.uv.corners)
        uv = triangle_uv_areas(mesh.uv.corners)
        parts = []
        for number in np.unique(tiles).tolist():
            mine = triangles[tiles == number]
            parts.append(_tile(number, mine, density, float(uv[mine].sum()), float(world[mine].sum()), bake))
        return mesh, TextureLayout("udim", tuple(parts), density, "authored")

    fill = _fill(mesh)
    tile = _tile(None, triangles, density, fill, area, bake)
    if tile.capped == "max":
        mesh = dataclasses.replace(
            mesh,
            warnings=[
                *mesh.warnings,
                f"<{mesh.prim_path}>: its texture is capped at max_resolution {hi}: "
                f"{tile.density:.4g} texels per unit instead of the scene's {density:.4g} "
                f"(it would need {power_of_two_at_least(needed_side(density, fill, area))}^2).",
            ],
        )
    return mesh, TextureLayout("single", (tile,), density, choice.kind)


def single_layout(mesh: MeshData, side: int) -> TextureLayout:
    """One ``side``^2 texture through ``mesh.uv`` as it is (no sizing): what a caller that fixes the
    size itself gets."""
    fill = _fill(mesh)
    area = float(triangle_world_areas(mesh).sum())
    tile = TextureTile(None, int(side), np.arange(mesh.triangle_count), layout_density(side, fill, area), None, area)
    kind = "xatlas" if mesh.uv.source == "xatlas" else "authored"
    return TextureLayout("single", (tile,), tile.density, kind)


def _repack(bake: BakeConfig, fill: float, need: float) -> bool:
    if bake.uv_repack == "always":
        return True
    if bake.uv_repack != "auto":
        return False
    return fill < bake.repack_below or (need > bake.max_resolution and fill < PACKED_FILL)


def _fill(mesh: MeshData) -> float:
    """The fraction of the texture square the (single-tile) layout covers, at most 1."""
    return float(min(triangle_uv_areas(mesh.uv.corners).sum(), 1.0))


def _tiled(mesh: MeshData, density: float, bake: BakeConfig, tile_world: float) -> tuple[MeshData, TextureLayout]:
    from .tiled_uv import world_tile_uvs

    wanted = power_of_two_at_least(density * tile_world)
    side = min(max(wanted, bake.min_resolution), bake.max_resolution)
    capped = "max" if side < wanted else ("min" if side > wanted else None)
    uv = UVSet(
        name=mesh.uv.name if mesh.uv is not None else "st",
        interpolation="faceVarying",
        corners=world_tile_uvs(mesh, tile_world),
        source="tiled",
    )
    area = float(triangle_world_areas(mesh).sum())
    tile = TextureTile(None, side, np.arange(mesh.triangle_count), side / tile_world, capped, area)
    return dataclasses.replace(mesh, uv=uv), TextureLayout("tiled", (tile,), density, "tiled", tile_world)


__all__ = [
    "KINDS",
    "TextureLayout",
    "TextureTile",
    "UVChoice",
    "choose_uvs",
    "layout_density",
    "plan_texture",
    "single_layout",
]
