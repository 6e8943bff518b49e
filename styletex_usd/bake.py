"""Bake a trained texture field into a (R, R, 3) sRGB image, and the texture lookup everyone shares.

Shared helpers (one definition, so training, rendering and baking agree):
- ``normalize_positions(mesh, points)``: world points -> the field's [-1, 1] bounding-sphere frame;
- ``sample_texture(texture, uv)``: bilinear lookup of a row-0-is-top image at USD st.

Baking: every texel that a bilinear lookup at any surface point can read is written with the field's
value at the nearest surface point (conservative rasterisation, ``uv_raster``); the gutters around
the islands are then padded with the nearest written color (``padding`` texels), and whatever lies
further away is filled smoothly by push-pull, so mipmaps do not pull in black.
"""

from __future__ import annotations

import numpy as np
import torch

from .datatypes import MeshData
from .errors import MeshError
from .fields.base import TextureField
from .uv_raster import UVRaster, interpolate_corners, pad_gutters, rasterize_uv, surface_points, surface_samples

# Surface samples sent to the field at once (bounds memory for large textures).
QUERY_CHUNK = 1 << 16


def normalize_positions(mesh: MeshData, points: np.ndarray | torch.Tensor) -> np.ndarray | torch.Tensor:
    """(..., 3) world points -> (p - centre) / radius of ``mesh.bounding_sphere()``: the frame the
    texture fields are defined in (the surface lies in the unit ball). numpy in, float32 numpy out
    (computed in float64); torch in, torch out (same dtype and device)."""
    centre, radius = mesh.bounding_sphere()
    radius = radius if radius > 0 else 1.0
    if isinstance(points, torch.Tensor):
        c = torch.as_tensor(centre, dtype=torch.float64, device=points.device)
        return ((points.to(torch.float64) - c) / radius).to(points.dtype)
    return ((np.asarray(points, dtype=np.float64) - centre) / radius).astype(np.float32)


def sample_texture(
    texture: torch.Tensor | np.ndarray, uv: torch.Tensor | np.ndarray, *, wrap: str = "repeat"
) -> torch.Tensor | np.ndarray:
    """Bilinear lookup of ``texture`` (H, W, C), row 0 = top (t = 1), at USD st ``uv`` (..., 2).

    Texel centres sit at st = ((j + 0.5) / W, 1 - (i + 0.5) / H), exactly like
    ``torch.nn.functional.grid_sample(align_corners=False)`` with grid x = 2s - 1, y = 1 - 2t; inside
    the image the two agree (a test checks it). Out of range: ``wrap="repeat"`` tiles the image (the
    output layer should author wrapS/wrapT = "repeat"), ``"clamp"`` = grid_sample's "border".
    Differentiable with respect to ``texture``. Returns (..., C) of the same kind as ``texture``.
    """
    as_numpy = isinstance(texture, np.ndarray)
    tex = torch.as_tensor(texture)
    st = torch.as_tensor(uv, device=tex.device)
    h, w, channels = tex.shape
    flat_st = st.reshape(-1, 2).to(torch.float64 if tex.dtype == torch.float64 else torch.float32)
    x = flat_st[:, 0] * w - 0.5
    y = (1.0 - flat_st[:, 1]) * h - 0.5
    x0f, y0f = torch.floor(x), torch.floor(y)
    fx = (x - x0f).unsqueeze(-1).to(tex.dtype)
    fy = (y - y0f).unsqueeze(-1).to(tex.dtype)
    x0, y0 = x0f.long(), y0f.long()
    x1, y1 = x0 + 1, y0 + 1
    if wrap == "repeat":
        x0, x1, y0, y1 = x0 % w, x1 % w, y0 % h, y1 % h
    elif wrap == "clamp":
        x0, x1 = x0.clamp(0, w - 1), x1.clamp(0, w - 1)
        y0, y1 = y0.clamp(0, h - 1), y1.clamp(0, h - 1)
    else:
        raise ValueError(f"wrap must be 'repeat' or 'clamp', not {wrap!r}")
    flat = tex.reshape(h * w, channels)
    top = flat[y0 * w + x0] * (1 - fx) + flat[y0 * w + x1] * fx
    bottom = flat[y1 * w + x0] * (1 - fx) + flat[y1 * w + x1] * fx
    out = (top * (1 - fy) + bottom * fy).reshape(*st.shape[:-1], channels)
    return out.numpy() if as_numpy else out


def bake_texture(field: TextureField, mesh: MeshData, resolution: int, padding: int) -> np.ndarray:
    """(R, R, 3) float32 sRGB in [0, 1], row 0 = the top of the image (t = 1)."""
    if mesh.uv is None:
        raise MeshError(f"<{mesh.prim_path}>: cannot bake without UVs; run ensure_uvs first.")
    raster = rasterize_uv(mesh.uv.corners, resolution)
    covered = raster.covered
    rgb = np.zeros((resolution, resolution, 3), dtype=np.float32)
    with torch.no_grad():
        image = field.texture(resolution)
        if image is not None:
            values = image.detach().to("cpu", torch.float32).numpy()
            if values.shape != rgb.shape:
                raise ValueError(f"field.texture({resolution}) returned {values.shape}, expected {rgb.shape}")
            rgb[covered] = values[covered]
        else:
            rgb[covered] = _query_field(field, mesh, raster)
    rgb = np.nan_to_num(np.clip(rgb, 0.0, 1.0), nan=0.0)
    return pad_gutters(rgb, covered, padding)


def bake_layout(field: TextureField, mesh: MeshData, layout, padding: int, *, field_uv=None) -> list[np.ndarray]:
    """Every texture of ``layout`` (``geometry.texture_layout``): one ``bake_texture``, or per UDIM
    tile the field queried at the tile's covered texels' surface points, with the st the field was
    trained on (``field_uv``: (F, 3, 2) per triangle corner; the mesh's own st when None)."""
    if layout.kind != "udim":
        return [bake_texture(field, mesh, layout.tiles[0].side, padding)]
    field_uv = np.asarray(mesh.uv.corners if field_uv is None else field_uv, np.float32)
    device = next((p.device for p in field.parameters()), torch.device("cpu"))
    images = []
    for tile in layout.tiles:
        raster = rasterize_uv(layout.tile_corners(mesh, tile), tile.side)
        covered = raster.covered
        triangle = np.asarray(tile.triangles, np.int64)[raster.triangle[covered]]
        barycentric = raster.barycentric[covered]
        positions = normalize_positions(mesh, surface_points(mesh, triangle, barycentric))
        st = interpolate_corners(field_uv, triangle, barycentric).astype(np.float32)
        rgb = np.zeros((tile.side, tile.side, 3), dtype=np.float32)
        rgb[covered] = _query(field, positions, st, device)
        images.append(pad_gutters(np.nan_to_num(np.clip(rgb, 0.0, 1.0), nan=0.0), covered, padding))
    return images


def _query_field(field: TextureField, mesh: MeshData, raster: UVRaster) -> np.ndarray:
    points, st = surface_samples(mesh, raster)
    positions = normalize_positions(mesh, points)
    device = next((p.device for p in field.parameters()), torch.device("cpu"))
    return _query(field, positions, st, device)


def _query(field: TextureField, positions: np.ndarray, st: np.ndarray, device) -> np.ndarray:
    out = np.empty((len(positions), 3), dtype=np.float32)
    with torch.no_grad():
        for start in range(0, len(positions), QUERY_CHUNK):
            stop = start + QUERY_CHUNK
            pos = torch.from_numpy(positions[start:stop]).to(device)
            uv = torch.from_numpy(st[start:stop]).to(device)
            out[start:stop] = field(pos, uv).detach().to("cpu", torch.float32).numpy()
    return out
