"""Step 5's texels for one object: its UV set and textures sized to the scene's density
(``geometry.texture_layout.plan_texture``), the texture files they are written to (one per UDIM
tile, ``basecolor.<tile>.<ext>``), and the new UV values a new UV set is authored from."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..config import PipelineConfig
from ..datatypes import MeshData, UVSet
from ..geometry.texture_layout import TextureLayout

TEXTURE_STEM = "basecolor"
UV_VALUES = "st.npy"


def layout_object(
    mesh: MeshData, config: PipelineConfig, *, density: float, tileable: bool, tile_world: float
) -> tuple[MeshData, TextureLayout]:
    from ..geometry.texture_layout import plan_texture

    return plan_texture(mesh, density, config.bake, tileable=tileable, tile_world=tile_world)


def texture_path(folder: Path, fmt: str, tile: int | None) -> Path:
    """``basecolor.<fmt>``, or ``basecolor.<tile>.<fmt>`` for a UDIM tile."""
    return folder / (f"{TEXTURE_STEM}.{fmt}" if tile is None else f"{TEXTURE_STEM}.{tile}.{fmt}")


def write_textures(folder: Path, layout: TextureLayout, images: list[np.ndarray], formats) -> list[str]:
    """Every texture of ``layout`` in every format; the absolute paths, format by format, each
    format's tiles in the layout's order."""
    from ..io.images import write_texture

    written = []
    for fmt in formats:
        for tile, rgb in zip(layout.tiles, images, strict=True):
            path = texture_path(folder, fmt, tile.number if layout.kind == "udim" else None)
            write_texture(path, rgb, fmt)
            written.append(str(path.resolve()))
    return written


def carry_alpha(mesh: MeshData, layout: TextureLayout, images: list[np.ndarray], base_color, padding: int):
    """``images`` with the old look's cut-out alpha as a fourth channel, texel for texel through the
    new UVs (gutters padded like the colours), so the new texture keeps the card's silhouette once
    the material reads its alpha. As they are when the old look has no cut-out, and for a repeating
    ("tiled") texture, which cannot hold one surface's mask."""
    if base_color is None or getattr(base_color, "alpha", None) is None or layout.kind == "tiled":
        return images
    from ..uv_raster import pad_gutters, rasterize_uv

    out = []
    for tile, rgb in zip(layout.tiles, images, strict=True):
        raster = rasterize_uv(layout.tile_corners(mesh, tile), tile.side)
        covered = raster.covered
        alpha = np.ones((tile.side, tile.side, 1), np.float32)
        triangle = np.asarray(tile.triangles, np.int64)[raster.triangle[covered]]
        alpha[covered, 0] = base_color.opacity_at(triangle, raster.barycentric[covered])
        alpha = pad_gutters(alpha, covered, padding)
        out.append(np.concatenate([np.asarray(rgb, np.float32)[..., :3], alpha], axis=2))
    return out


def is_new_uv_set(mesh: MeshData) -> bool:
    """Whether the material reads UVs the run made (xatlas, repacked, tiled) rather than authored ones."""
    return not mesh.uv.source.startswith("existing:")


def save_new_uvs(folder: Path, mesh: MeshData) -> str | None:
    """The faceVarying values of a new UV set, saved for the output layer (``st.npy``), or None."""
    if not is_new_uv_set(mesh):
        return None
    from ..geometry.uv_unwrap import facevarying_st
    from ..io.atomic import atomic_path

    with atomic_path(folder / UV_VALUES) as tmp:
        np.save(tmp, facevarying_st(mesh).astype(np.float32), allow_pickle=False)
    return UV_VALUES


def new_uv_primvar(mesh: MeshData, names: tuple[str, str] | None) -> str:
    """The primvar the material reads: the authored set's own name, or for a new set the run's name
    for it (``scene.write_layer.new_uv_names``: never an authored primvar's)."""
    if not is_new_uv_set(mesh):
        return mesh.uv.name
    xatlas_name, other = names or ("st", "st_styletex")
    return xatlas_name if mesh.uv.source == "xatlas" else other


def field_mesh(mesh: MeshData, layout: TextureLayout) -> MeshData:
    """The mesh an optimised field trains on: a UDIM set's tiles packed side by side into [0, 1]^2
    (a UV field has one square), in a grid of ceil(sqrt(tiles)) cells; ``mesh`` otherwise."""
    if layout.kind != "udim":
        return mesh
    return dataclasses.replace(
        mesh, uv=UVSet(mesh.uv.name, mesh.uv.interpolation, packed_udim_corners(mesh, layout), mesh.uv.source)
    )


def packed_udim_corners(mesh: MeshData, layout: TextureLayout) -> np.ndarray:
    grid = math.ceil(math.sqrt(len(layout.tiles)))
    corners = np.empty_like(np.asarray(mesh.uv.corners, np.float32))
    for index, tile in enumerate(layout.tiles):
        cell = np.array([index % grid, index // grid], np.float64)
        corners[tile.triangles] = (layout.tile_corners(mesh, tile).astype(np.float64) + cell) / grid
    return corners


def field_options(config: PipelineConfig, layout: TextureLayout) -> dict:
    """The preset's field options with a UV field's finest level following the object's texture:
    ``max_resolution`` scaled by the texture's side over the preset's ``resolution`` (a power of two,
    at least the base level), so a prop's field is as fine, in texels per scene unit, as a counter's."""
    options = dict(config.field_options)
    if config.field_type != "uv_pyramid" or "max_resolution" not in options:
        return options
    grid = math.ceil(math.sqrt(len(layout.tiles))) if layout.kind == "udim" else 1
    side = max(t.side for t in layout.tiles) * grid
    wanted = options["max_resolution"] * side / config.bake.resolution
    base = int(options.get("base_resolution", 8))
    options["max_resolution"] = max(base, 1 << max(0, round(math.log2(max(wanted, 1.0)))))
    return options
