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
from .uv_unwrap import ensure_uvs, repack_uvs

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


def plan_texture(
    mesh: MeshData, density: float, bake: BakeConfig, *, tileable: bool, tile_world: float
) -> tuple[MeshData, TextureLayout]:
    """``mesh`` with the UV set its material will read, and its textures sized to ``density``
    (see the module docstring). ``tileable``: the guidance paints a repeating texture for surfaces too
    large for ``max_resolution``; ``tile_world`` is the width one repeat covers."""
    hi = bake.max_resolution
    world = triangle_world_areas(mesh)
    area = float(world.sum())
    authored_fill = _fill(mesh) if mesh.uv is not None else 0.0
    authored_fill = authored_fill if math.isfinite(authored_fill) else 0.0  # NaN UVs: xatlas below
    # 4, decided first where it is sure: no layout could reach the density, so no UVs are made for it.
    if tileable and needed_side(density, max(authored_fill, PACKED_FILL), area) > hi:
        return _tiled(mesh, density, bake, tile_world)

    # 1. UVs.
    mesh = ensure_uvs(mesh)
    uv_kind = "xatlas" if mesh.uv.source == "xatlas" else "authored"
    triangles = np.arange(mesh.triangle_count)

    # 2. UDIM tiles.
    tiles = udim_tiles(mesh.uv.corners) if uv_kind == "authored" else None
    if tiles is not None:
        uv = triangle_uv_areas(mesh.uv.corners)
        parts = []
        for number in np.unique(tiles).tolist():
            mine = triangles[tiles == number]
            parts.append(_tile(number, mine, density, float(uv[mine].sum()), float(world[mine].sum()), bake))
        return mesh, TextureLayout("udim", tuple(parts), density, uv_kind)

    # 3. One texture, repacked where that is asked for or pays.
    fill = _fill(mesh)
    if uv_kind == "authored" and _repack(bake, fill, needed_side(density, fill, area)):
        mesh = repack_uvs(mesh)
        uv_kind, fill = "repacked", _fill(mesh)
    if tileable and needed_side(density, fill, area) > hi:
        return _tiled(mesh, density, bake, tile_world)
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
    return mesh, TextureLayout("single", (tile,), density, uv_kind)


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


__all__ = ["KINDS", "TextureLayout", "TextureTile", "layout_density", "plan_texture", "single_layout"]
