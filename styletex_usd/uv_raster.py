"""Rasterise a UV layout into texels, conservatively, with numpy.

Texel space: texel (row i, col j) has its centre at st = ((j + 0.5) / R, 1 - (i + 0.5) / R), i.e. at
continuous coordinates X = s * R - 0.5 = j and Y = (1 - t) * R - 0.5 = i (row 0 is the top, t = 1).

Coverage is *conservative for bilinear lookups*: a bilinear sample at (X, Y) reads the texels whose
centres are less than one texel away along both axes, so a texel is covered by a triangle when the
2x2-texel square centred on it overlaps the triangle (separating-axis test). Each covered texel
records the triangle point closest to its centre (its own centre when inside), so the baker can
evaluate the true surface value there. Where several triangles cover a texel, the nearest wins,
then the lowest triangle index (deterministic).

UVs outside [0, 1] wrap (repeat), matching ``bake.sample_texture``'s default.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

# Candidate (texel, triangle) pairs processed at once: bounds memory at ~100 MB whatever the mesh.
CHUNK_PAIRS = 1 << 21
_EPS = 1e-9


@dataclass
class UVRaster:
    resolution: int
    triangle: np.ndarray  # (R, R) int64, -1 where no triangle covers the texel
    barycentric: np.ndarray  # (R, R, 2) float32 (u, v): weights of corners 1 and 2 of the point used
    distance: np.ndarray  # (R, R) float32, texels from the texel centre to its triangle (0 inside)

    @property
    def covered(self) -> np.ndarray:
        return self.triangle >= 0

    @property
    def inside(self) -> np.ndarray:
        """Texels whose centre lies on a triangle (plain, non-conservative coverage)."""
        return self.covered & (self.distance <= 1e-6)


@dataclass
class _Candidates:
    texel: np.ndarray  # (N,) flat texel index row * R + col
    triangle: np.ndarray  # (N,) int64
    barycentric: np.ndarray  # (N, 2) float64
    distance: np.ndarray  # (N,) float64


def to_texel_space(corners: np.ndarray, resolution: int) -> np.ndarray:
    st = np.asarray(corners, dtype=np.float64)
    x = st[..., 0] * resolution - 0.5
    y = (1.0 - st[..., 1]) * resolution - 0.5
    return np.stack([x, y], axis=-1)


def rasterize_uv(corners: np.ndarray, resolution: int) -> UVRaster:
    """Conservative rasterisation of (F, 3, 2) st corners at ``resolution`` x ``resolution``."""
    r = int(resolution)
    best_dist = np.full(r * r, np.inf)
    best_tri = np.full(r * r, -1, dtype=np.int64)
    best_bary = np.zeros((r * r, 2), dtype=np.float64)
    for cand in _candidates(corners, r):
        # Best per texel within the chunk: sort by (texel, distance, triangle), keep the first.
        order = np.lexsort((cand.triangle, cand.distance, cand.texel))
        texel = cand.texel[order]
        first = np.ones(len(texel), dtype=bool)
        first[1:] = texel[1:] != texel[:-1]
        pick = order[first]
        tex = cand.texel[pick]
        # Chunks go in increasing triangle order, so a strict "<" keeps the lower index on ties.
        better = cand.distance[pick] < best_dist[tex]
        tex = tex[better]
        pick = pick[better]
        best_dist[tex] = cand.distance[pick]
        best_tri[tex] = cand.triangle[pick]
        best_bary[tex] = cand.barycentric[pick]
    best_dist[best_tri < 0] = 0.0
    return UVRaster(
        resolution=r,
        triangle=best_tri.reshape(r, r),
        barycentric=best_bary.astype(np.float32).reshape(r, r, 2),
        distance=best_dist.astype(np.float32).reshape(r, r),
    )


def coverage_counts(corners: np.ndarray, resolution: int) -> np.ndarray:
    """(R, R) int32: how many triangles contain each texel centre (no conservative dilation)."""
    r = int(resolution)
    counts = np.zeros(r * r, dtype=np.int64)
    for cand in _candidates(corners, r):
        inside = cand.distance <= 1e-9
        counts += np.bincount(cand.texel[inside], minlength=r * r)
    return counts.reshape(r, r).astype(np.int32)


def _candidates(corners: np.ndarray, r: int) -> Iterator[_Candidates]:
    """Every (texel, triangle) pair passing the conservative overlap test, in chunks, in increasing
    triangle order."""
    pts = to_texel_space(corners, r)  # (F, 3, 2)
    if pts.shape[0] == 0:
        return
    # Shift each triangle by whole tiles so its lower-left lies in the first tile; wrapping the
    # texel indices afterwards handles triangles that straddle a tile edge.
    shift = np.floor((pts.min(axis=1) + 0.5) / r) * r  # (F, 2)
    pts = pts - shift[:, None, :]
    lo = np.ceil(pts.min(axis=1) - 1.0).astype(np.int64)
    hi = np.floor(pts.max(axis=1) + 1.0).astype(np.int64)
    hi = np.minimum(hi, lo + r + 2)  # a triangle wider than the texture covers it all anyway
    nx = hi[:, 0] - lo[:, 0] + 1
    ny = hi[:, 1] - lo[:, 1] + 1

    # (triangle, row) pairs, each with nx columns; chunk them by the number of texels.
    pair_tri = np.repeat(np.arange(len(pts)), ny)
    pair_row = lo[pair_tri, 1] + (np.arange(len(pair_tri)) - np.repeat(np.cumsum(ny) - ny, ny))
    pair_len = nx[pair_tri]
    bounds = np.cumsum(pair_len)
    start = 0
    while start < len(pair_tri):
        limit = (bounds[start - 1] if start else 0) + CHUNK_PAIRS
        stop = max(start + 1, int(np.searchsorted(bounds, limit, side="right")))
        yield _chunk(pts, lo, pair_tri[start:stop], pair_row[start:stop], pair_len[start:stop], r)
        start = stop


def _chunk(pts, lo, pair_tri, pair_row, pair_len, r) -> _Candidates:
    tri = np.repeat(pair_tri, pair_len)
    row = np.repeat(pair_row, pair_len)
    offsets = np.arange(len(tri)) - np.repeat(np.cumsum(pair_len) - pair_len, pair_len)
    col = lo[tri, 0] + offsets
    p = np.stack([col, row], axis=-1).astype(np.float64)  # texel centres (N, 2)
    a, b, c = pts[tri, 0], pts[tri, 1], pts[tri, 2]

    # Separating axes beyond the bounding box: the three edge normals.
    overlap = np.ones(len(tri), dtype=bool)
    for e0, e1 in ((a, b), (b, c), (c, a)):
        n = np.stack([e0[:, 1] - e1[:, 1], e1[:, 0] - e0[:, 0]], axis=-1)
        proj = np.stack([np.einsum("ij,ij->i", n, q) for q in (a, b, c)], axis=-1)
        centre = np.einsum("ij,ij->i", n, p)
        half = np.abs(n).sum(axis=1)
        slack = _EPS * (1.0 + half)
        overlap &= ~((centre - half > proj.max(axis=1) + slack) | (centre + half < proj.min(axis=1) - slack))
    tri, p, a, b, c = tri[overlap], p[overlap], a[overlap], b[overlap], c[overlap]
    col, row = col[overlap], row[overlap]

    bary, dist = _closest_point_barycentric(p, a, b, c)
    texel = np.mod(row, r) * r + np.mod(col, r)
    return _Candidates(texel=texel, triangle=tri, barycentric=bary, distance=dist)


def _closest_point_barycentric(p, a, b, c) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) barycentrics (weights of b and c) of the triangle point closest to p, and the distance."""
    ab, ac, ap = b - a, c - a, p - a
    det = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
    safe = np.where(np.abs(det) > 1e-12, det, 1.0)
    u = (ap[:, 0] * ac[:, 1] - ap[:, 1] * ac[:, 0]) / safe
    v = (ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0]) / safe
    tol = 1e-9
    inside = (np.abs(det) > 1e-12) & (u >= -tol) & (v >= -tol) & (u + v <= 1.0 + tol)
    bary = np.stack([u, v], axis=-1)
    dist = np.zeros(len(p))

    outside = ~inside
    if outside.any():
        po, ao, bo, co = p[outside], a[outside], b[outside], c[outside]
        best_d2 = np.full(len(po), np.inf)
        best = np.zeros((len(po), 2))
        # Edge (start, end) with the barycentric (u, v) at each end.
        for start, end, w_start, w_end in (
            (ao, bo, (0.0, 0.0), (1.0, 0.0)),
            (bo, co, (1.0, 0.0), (0.0, 1.0)),
            (co, ao, (0.0, 1.0), (0.0, 0.0)),
        ):
            d = end - start
            length2 = np.einsum("ij,ij->i", d, d)
            t = np.einsum("ij,ij->i", po - start, d) / np.where(length2 > 0, length2, 1.0)
            t = np.clip(np.where(length2 > 0, t, 0.0), 0.0, 1.0)
            q = start + t[:, None] * d
            d2 = np.einsum("ij,ij->i", po - q, po - q)
            w = (1.0 - t)[:, None] * np.array(w_start) + t[:, None] * np.array(w_end)
            closer = d2 < best_d2
            best_d2[closer] = d2[closer]
            best[closer] = w[closer]
        bary[outside] = best
        dist[outside] = np.sqrt(best_d2)
    bary = np.clip(bary, 0.0, 1.0)
    return bary, dist
