"""The seam measure: how visible an object's UV island borders are in its baked texture.

Kept apart from ``measures.py`` (the view measures): it reads the mesh and its texture, not views.
"""

from __future__ import annotations

import numpy as np

from styletex_usd.datatypes import MeshData
from styletex_usd.parallel import one_thread


def seam_score(mesh: MeshData, texture: np.ndarray, *, samples_per_edge: int = 8) -> float:
    """How visible the object's UV island borders are in its texture (``_seam_score`` says how)."""
    with one_thread():  # the same bits on any machine, as every measure
        return _seam_score(mesh, texture, samples_per_edge)


def _seam_score(mesh: MeshData, texture: np.ndarray, samples_per_edge: int) -> float:
    """Visible texture seams of one object, from its mesh (with UVs) and its baked texture:

        mean over seam edges e, weighted by world length, of mean_t || T(uv_1(t)) - T(uv_2(t)) ||
        --------------------------------------------------------------------------------------
        mean over neighbouring texel pairs (a, b) of one UV island of || T(a) - T(b) ||

    A seam edge is a mesh edge (vertices welded by position) shared by two triangles whose UVs
    differ on it: a UV island border, where one surface point is read from two places of the
    texture. T is the bilinear texture lookup (sRGB), t runs over ``samples_per_edge`` points along
    the edge, uv_1 and uv_2 are the edge's UVs in its two triangles. The denominator is the
    texture's own texel-to-texel variation inside islands, so 1 means "a seam is as different as
    neighbouring texels" and 0 "the seams are invisible"; a texture that is a function of the 3-D
    surface scores near 0 whatever its UV layout, the style pasted through the same UVs well above 1.
    """
    from styletex_usd.bake import sample_texture
    from styletex_usd.uv_raster import rasterize_uv

    if mesh.uv is None:
        raise ValueError(f"<{mesh.prim_path}>: seam_score needs UVs")
    texture = np.asarray(texture, dtype=np.float32)
    corners = np.asarray(mesh.uv.corners, dtype=np.float64)
    tris = np.asarray(mesh.triangles)
    welded = _weld(np.asarray(mesh.points, dtype=np.float64))[tris]  # (F, 3) position ids
    f = len(tris)
    # Every triangle edge (k, k+1) as (low id, high id), with its UVs in that order.
    a, b = welded, np.roll(welded, -1, axis=1)
    uv_a, uv_b = corners, np.roll(corners, -1, axis=1)
    swap = a > b
    lo, hi = np.where(swap, b, a).ravel(), np.where(swap, a, b).ravel()
    uv_lo = np.where(swap[..., None], uv_b, uv_a).reshape(-1, 2)
    uv_hi = np.where(swap[..., None], uv_a, uv_b).reshape(-1, 2)
    face = np.repeat(np.arange(f), 3)
    order = np.lexsort((hi, lo))
    lo, hi, uv_lo, uv_hi, face = lo[order], hi[order], uv_lo[order], uv_hi[order], face[order]
    same = (lo[1:] == lo[:-1]) & (hi[1:] == hi[:-1])
    # Manifold edges only: exactly two triangles on the edge.
    starts = np.flatnonzero(same)
    single = np.ones(len(starts), dtype=bool)
    if len(starts):
        prev = np.r_[False, same][starts]  # a third triangle before
        nxt = np.r_[same, False][starts + 1]  # a third after
        single = ~prev & ~nxt
    first, second = starts[single], starts[single] + 1
    gap = np.maximum(
        np.abs(uv_lo[first] - uv_lo[second]).max(axis=1), np.abs(uv_hi[first] - uv_hi[second]).max(axis=1)
    )
    seam = gap > 1e-5
    islands = _uv_islands(f, face[first[~seam]], face[second[~seam]])

    neighbour = _neighbour_difference(texture, rasterize_uv(corners, texture.shape[0]), islands)
    if not seam.any():
        return 0.0
    s, t = first[seam], second[seam]
    points = np.asarray(mesh.points, dtype=np.float64)
    # World length of each seam edge: its welded ids point at any of the coincident vertices.
    representative = np.zeros(welded.max() + 1, dtype=np.int64)
    representative[welded.ravel()] = tris.ravel()
    length = np.linalg.norm(points[representative[lo[s]]] - points[representative[hi[s]]], axis=1)
    steps = (np.arange(samples_per_edge) + 0.5) / samples_per_edge
    along = steps[None, :, None]
    side1 = uv_lo[s][:, None] * (1 - along) + uv_hi[s][:, None] * along
    side2 = uv_lo[t][:, None] * (1 - along) + uv_hi[t][:, None] * along
    c1 = sample_texture(texture, side1.astype(np.float32))
    c2 = sample_texture(texture, side2.astype(np.float32))
    per_edge = np.linalg.norm(c1 - c2, axis=-1).mean(axis=1)
    seam_difference = float((per_edge * length).sum() / max(float(length.sum()), 1e-30))
    return seam_difference / max(neighbour, 1.0 / 255.0)


def _weld(points: np.ndarray) -> np.ndarray:
    """An id per point, equal for points at the same position (to 1e-7 of the bounding box)."""
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) or 1.0
    keys = np.round((points - points.min(axis=0)) / (extent * 1e-7)).astype(np.int64)
    _, ids = np.unique(keys, axis=0, return_inverse=True)
    return ids.reshape(-1)


def _uv_islands(count: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per triangle, its UV island: triangles joined across edges where their UVs agree."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(count, count))
    _, labels = connected_components(graph, directed=False)
    return labels


def _neighbour_difference(texture: np.ndarray, raster, islands: np.ndarray) -> float:
    """Mean colour difference of horizontally and vertically neighbouring texels whose centres lie
    on triangles of one UV island."""
    inside = raster.inside
    island = np.where(inside, islands[np.maximum(raster.triangle, 0)], -1)
    diffs = []
    for axis in (0, 1):
        a = island[:-1, :] if axis == 0 else island[:, :-1]
        b = island[1:, :] if axis == 0 else island[:, 1:]
        ta = texture[:-1, :] if axis == 0 else texture[:, :-1]
        tb = texture[1:, :] if axis == 0 else texture[:, 1:]
        pair = (a >= 0) & (a == b)
        diffs.append(np.linalg.norm(ta[pair] - tb[pair], axis=-1))
    values = np.concatenate(diffs)
    return float(values.mean()) if values.size else 0.0
