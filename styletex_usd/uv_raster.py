"""Rasterise a UV layout into texels, conservatively, with numpy; the surface point and st each
covered texel shows (``surface_samples``), and the gutters between islands padded (``pad_gutters``).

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
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .datatypes import MeshData

# Candidate (texel, triangle) pairs processed at once: bounds memory at ~100 MB whatever the mesh.
CHUNK_PAIRS = 1 << 21
_EPS = 1e-9
# Triangles are rasterised over at most this many texture tiles in each direction.
MAX_TILES = 4
# A texel centre this close to a triangle (in texels) lies on it: UVs a rounding error off a texel
# centre still cover it. The one criterion of ``UVRaster.inside`` and ``uv_coverage.coverage_counts``, applied to
# the float32 distance ``UVRaster`` stores, so the two always agree on every texel.
ON_TRIANGLE = np.float32(1e-6)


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
        return self.covered & _on_triangle(self.distance)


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
    # One int64 key per candidate orders by (distance, triangle): a non-negative float32's bit
    # pattern sorts like the float, and the triangle index breaks ties towards the lowest.
    best_key = np.full(r * r, np.iinfo(np.int64).max, dtype=np.int64)
    best_tri = np.full(r * r, -1, dtype=np.int64)
    # Stored as they are returned (float32): a 4096^2 raster's float64 copies would be 400 MB more.
    best_dist = np.zeros(r * r, dtype=np.float32)
    best_bary = np.zeros((r * r, 2), dtype=np.float32)
    for cand in _candidates(corners, r):
        dist32 = cand.distance.astype(np.float32)
        key = (dist32.view(np.int32).astype(np.int64) << 32) | cand.triangle
        np.minimum.at(best_key, cand.texel, key)
        win = key == best_key[cand.texel]
        tex = cand.texel[win]
        best_tri[tex] = cand.triangle[win]
        best_dist[tex] = dist32[win]
        best_bary[tex] = cand.barycentric[win]
    best_dist[best_tri < 0] = 0.0
    return UVRaster(
        resolution=r,
        triangle=best_tri.reshape(r, r),
        barycentric=best_bary.reshape(r, r, 2),
        distance=best_dist.reshape(r, r),
    )


def _on_triangle(distance: np.ndarray) -> np.ndarray:
    """Whether texel centres at these distances (texels) from a triangle lie on it."""
    return np.asarray(distance, dtype=np.float32) <= ON_TRIANGLE


def _candidates(corners: np.ndarray, r: int) -> Iterator[_Candidates]:
    """Every (texel, triangle) pair whose 2x2 box overlaps the triangle, in chunks, in increasing
    triangle order.

    Scanline form of the overlap test: for texel row i the boxes span the band Y in [i - 1, i + 1];
    the triangle's part inside that band is convex, so the boxes of that row overlapping it are
    exactly the columns within one texel of its x-extent. No candidate is generated in vain.
    """
    pts = to_texel_space(corners, r)  # (F, 3, 2)
    if pts.shape[0] == 0:
        return
    # Shift each triangle by whole tiles so its lower-left lies in the first tile; wrapping the
    # texel indices afterwards handles triangles that straddle a tile edge.
    shift = np.floor((pts.min(axis=1) + 0.5) / r) * r  # (F, 2)
    pts = pts - shift[:, None, :]
    row_lo = np.ceil(pts[:, :, 1].min(axis=1) - 1.0 - _EPS).astype(np.int64)
    row_hi = np.floor(pts[:, :, 1].max(axis=1) + 1.0 + _EPS).astype(np.int64)
    # Wrapped rows get their own column spans, so a triangle taller than the texture must be walked
    # over its whole height; only absurd ones (repeating UVs over more than MAX_TILES tiles, which
    # ensure_uvs replaces anyway) are cut short to bound the work.
    row_hi = np.minimum(row_hi, row_lo + MAX_TILES * r)
    ny = row_hi - row_lo + 1

    # (triangle, row) pairs in triangle order, processed a bounded number at a time.
    pair_tri = np.repeat(np.arange(len(pts)), ny)
    pair_row = row_lo[pair_tri] + (np.arange(len(pair_tri)) - np.repeat(np.cumsum(ny) - ny, ny))
    pairs_per_chunk = max(1, CHUNK_PAIRS // 8)
    for start in range(0, len(pair_tri), pairs_per_chunk):
        tri = pair_tri[start : start + pairs_per_chunk]
        row = pair_row[start : start + pairs_per_chunk]
        col_lo, col_hi = _row_spans(pts[tri], row)
        col_hi = np.minimum(col_hi, col_lo + MAX_TILES * r)
        count = np.maximum(col_hi - col_lo + 1, 0)
        # Split further so that one chunk holds at most ~CHUNK_PAIRS texels.
        bounds = np.cumsum(count)
        sub = 0
        while sub < len(tri):
            limit = (bounds[sub - 1] if sub else 0) + CHUNK_PAIRS
            stop = max(sub + 1, int(np.searchsorted(bounds, limit, side="right")))
            yield _chunk(pts, tri[sub:stop], row[sub:stop], col_lo[sub:stop], count[sub:stop], r)
            sub = stop


def _row_spans(tri_pts: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each (triangle, row): the first and last column whose box overlaps the triangle
    (last < first when none)."""
    band_lo = row - 1.0 - _EPS
    band_hi = row + 1.0 + _EPS
    x_min = np.full(len(row), np.inf)
    x_max = np.full(len(row), -np.inf)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        p, q = tri_pts[:, i], tri_pts[:, j]
        dy = q[:, 1] - p[:, 1]
        flat = np.abs(dy) < 1e-12
        safe = np.where(flat, 1.0, dy)
        ta = (band_lo - p[:, 1]) / safe
        tb = (band_hi - p[:, 1]) / safe
        t0 = np.clip(np.minimum(ta, tb), 0.0, 1.0)
        t1 = np.clip(np.maximum(ta, tb), 0.0, 1.0)
        # A horizontal edge is wholly inside the band or wholly outside it.
        flat_in = flat & (p[:, 1] >= band_lo) & (p[:, 1] <= band_hi)
        t0 = np.where(flat, 0.0, t0)
        t1 = np.where(flat, 1.0, t1)
        valid = np.where(flat, flat_in, t0 <= t1)
        # Does the clipped segment really lie in the band (not just clamped onto an end)?
        y0 = p[:, 1] + t0 * dy
        y1 = p[:, 1] + t1 * dy
        valid &= (np.maximum(y0, y1) >= band_lo) & (np.minimum(y0, y1) <= band_hi)
        dx = q[:, 0] - p[:, 0]
        xa, xb = p[:, 0] + t0 * dx, p[:, 0] + t1 * dx
        x_min = np.where(valid, np.minimum(x_min, np.minimum(xa, xb)), x_min)
        x_max = np.where(valid, np.maximum(x_max, np.maximum(xa, xb)), x_max)
    empty = ~np.isfinite(x_min)
    col_lo = np.ceil(np.where(empty, 0.0, x_min) - 1.0 - _EPS).astype(np.int64)
    col_hi = np.floor(np.where(empty, -10.0, x_max) + 1.0 + _EPS).astype(np.int64)
    return col_lo, col_hi


def _chunk(pts, tri, row, col_lo, count, r) -> _Candidates:
    tri = np.repeat(tri, count)
    row = np.repeat(row, count)
    col = np.repeat(col_lo, count) + (np.arange(len(tri)) - np.repeat(np.cumsum(count) - count, count))
    p = np.stack([col, row], axis=-1).astype(np.float64)
    bary, dist = _closest_point_barycentric(p, pts[tri, 0], pts[tri, 1], pts[tri, 2])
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


# -- what the texels show: their surface points, and the gutters between islands ------------------

#: Texels whose surface points are computed at once (bounded temporaries for 4096^2 textures).
POINT_CHUNK = 1 << 16


def surface_samples(mesh: MeshData, raster: UVRaster) -> tuple[np.ndarray, np.ndarray]:
    """World positions (N, 3) float64 and st (N, 2) float32 of the covered texels, row-major."""
    covered = raster.covered
    tri = raster.triangle[covered]
    bary = raster.barycentric[covered]
    return surface_points(mesh, tri, bary), interpolate_corners(np.asarray(mesh.uv.corners), tri, bary).astype(
        np.float32
    )


def surface_points(mesh: MeshData, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
    """(N, 3) float64 world points at (triangle, barycentric (u, v) = weights of corners 1 and 2)."""
    triangles = np.asarray(mesh.triangles)
    points = np.asarray(mesh.points, dtype=np.float64)
    out = np.empty((len(triangle), 3))
    for start in range(0, len(triangle), POINT_CHUNK):  # bounded temporaries for 4096^2 textures
        stop = start + POINT_CHUNK
        corners = points[triangles[triangle[start:stop]]]  # (n, 3, 3)
        out[start:stop] = np.einsum("nk,nkd->nd", _weights(barycentric[start:stop]), corners)
    return out


def _weights(barycentric: np.ndarray) -> np.ndarray:
    bary = np.asarray(barycentric, dtype=np.float64)
    return np.stack([1.0 - bary[:, 0] - bary[:, 1], bary[:, 0], bary[:, 1]], axis=-1)  # (N, 3)


def interpolate_corners(values: np.ndarray, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
    """(N, D) of per-corner ``values`` (F, 3, D) at (triangle, barycentric)."""
    return np.einsum("nk,nkd->nd", _weights(barycentric), np.asarray(values, dtype=np.float64)[triangle])


def pad_gutters(image: np.ndarray, covered: np.ndarray, padding: int) -> np.ndarray:
    """Fill uncovered texels: nearest covered value within ``padding`` texels, push-pull beyond.

    One fill for every plane a bake writes: ``image`` is (H, W) or (H, W, C) with any channel count
    (colours, a cut-out's alpha, both together), and the result has ``image``'s own shape, so a
    one-channel alpha never comes back as three channels."""
    from scipy.ndimage import distance_transform_edt

    out = image.copy()
    if covered.all():
        return out
    if not covered.any():
        out[:] = 0.5
        return out
    distance, (rows, cols) = distance_transform_edt(~covered, return_indices=True)
    near = ~covered & (distance <= padding)
    out[near] = image[rows[near], cols[near]]
    del distance, rows, cols  # before the push-pull's own full-size buffers
    filled = covered | near
    if filled.all():
        return out
    return _pushpull(out, filled)


def _pushpull(image: np.ndarray, known: np.ndarray) -> np.ndarray:
    """``image`` (H, W) or (H, W, C) with its unknown texels filled by OIIO's push-pull, which fills
    each channel on its own: one (C + 1)-channel image, the last channel the alpha that marks the
    known texels."""
    import OpenImageIO as oiio

    # One full-size copy alive at a time where possible: a 4096^2 RGBA float image is 256 MB.
    height, width = image.shape[:2]
    values = image[..., None] if image.ndim == 2 else image
    channels = values.shape[2]
    spec = oiio.ImageSpec(width, height, channels + 1, oiio.FLOAT)
    if channels != 3:  # three colours: OIIO's own RGBA names, alpha last already
        spec.channelnames = (*(f"c{i}" for i in range(channels)), "A")
        spec.alpha_channel = channels
    premultiplied = np.empty((height, width, channels + 1), np.float32)  # associated alpha, holes at 0
    premultiplied[..., channels] = known
    np.multiply(values, premultiplied[..., channels:], out=premultiplied[..., :channels])
    src = oiio.ImageBuf(spec)
    src.set_pixels(oiio.ROI(), premultiplied)
    del premultiplied
    dst = oiio.ImageBufAlgo.fillholes_pushpull(src)
    del src
    if dst.has_error:
        raise RuntimeError(f"push-pull fill failed: {dst.geterror()}")
    filled = dst.get_pixels(oiio.FLOAT).reshape(height, width, channels + 1)
    del dst
    out = filled[..., :channels] / np.maximum(filled[..., channels:], 1e-12)
    del filled
    np.clip(out, 0.0, 1.0, out=out)
    out[known] = values[known]
    return out.reshape(image.shape).astype(np.float32, copy=False)
