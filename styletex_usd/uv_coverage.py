"""How many triangles contain each texel centre, by scanline spans: the overlap check's raster.

``uv_raster.coverage_counts`` defines the counts: a texel centre counts for a triangle when it lies
on it (within ``uv_raster.ON_TRIANGLE`` texels, as ``_closest_point_barycentric`` measures it). Doing
that measure for every texel a triangle's 2x2 boxes touch costs some 30-60 ms per mesh at 256^2,
most of it for centres far inside a triangle, where the answer is plainly yes. Here each triangle's
row of texel centres is split by its three edge lines, offset by ``MARGIN`` texels inwards and
outwards: the columns inside the inner span are on the triangle, those outside the outer span are
not, and only the few columns between the two (a texel or so at each end of a row) are measured
exactly as before. The counts are therefore the same numbers, found in a fraction of the time.

Triangles this does not suit (degenerate ones, non-finite ones, ones that reach past the texture's
edge and wrap) are counted the old way, every candidate measured.
"""

from __future__ import annotations

import numpy as np

# How far (texels) from an edge line a centre must be for the span test to decide it. It must dwarf
# ON_TRIANGLE (1e-6) and the barycentric tolerance of the exact test (1e-9 of a triangle's height,
# at most ~1e-5 texels at 4096^2), and the float64 rounding of the edge equations (~1e-12).
MARGIN = 1e-3
# Below this |det| (twice the area, texels^2) a triangle is left to the exact test.
MIN_DET = 1e-6


def coverage_counts(corners: np.ndarray, resolution: int) -> np.ndarray:
    """(R, R) int32: how many triangles contain each texel centre; ``uv_raster.coverage_counts``."""
    r = int(resolution)
    row, lo, hi = _row_spans(corners, r)
    # +1 at each span's first column, -1 after its last, summed along each row.
    width = r + 1
    diff = np.bincount(row * width + lo, minlength=r * width) - np.bincount(row * width + hi + 1, minlength=r * width)
    return np.cumsum(diff.reshape(r, width)[:, :r], axis=1).astype(np.int32)


def covered_and_overlapped(corners: np.ndarray, resolution: int) -> tuple[int, int]:
    """(texel centres on some triangle, centres on two or more): ``(counts > 0).sum()`` and
    ``(counts > 1).sum()`` of ``coverage_counts``, from the spans alone, without a raster."""
    r = int(resolution)
    row, lo, hi = _row_spans(corners, r)
    if len(row) == 0:
        return 0, 0
    # A sweep along the rows laid end to end: depth changes at each span's ends.
    width = r + 1
    keys = np.concatenate([row * width + lo, row * width + hi + 1])
    steps = np.concatenate([np.ones(len(row), np.int64), np.full(len(row), -1, np.int64)])
    order = np.argsort(keys, kind="stable")
    keys, depth = keys[order], np.cumsum(steps[order])
    length = np.diff(keys)  # every span ends in its row, so the gaps between rows have depth 0
    return int(length[depth[:-1] >= 1].sum()), int(length[depth[:-1] >= 2].sum())


def _row_spans(corners: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle, the runs of texel centres on it: (row, first column, last column), int64,
    one run per triangle and row (a texel the exact test decides is a run of one)."""
    from .uv_raster import _candidates, _on_triangle, to_texel_space

    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 3, 2)
    empty = np.zeros(0, np.int64)
    if len(corners) == 0:
        return empty, empty, empty
    pts = to_texel_space(corners, r)
    # The same whole-tile shift as uv_raster._candidates, so that an exactly measured centre gets
    # the very same float64 operands as there.
    with np.errstate(invalid="ignore"):
        shift = np.floor((pts.min(axis=1) + 0.5) / r) * r
        pts = pts - shift[:, None, :]
    fast = _suited(pts, r)
    rows, los, his = [empty], [empty], [empty]
    if not fast.all():
        for cand in _candidates(corners[~fast], r):
            texel = cand.texel[_on_triangle(cand.distance)]
            rows.append(texel // r)
            los.append(texel % r)
            his.append(texel % r)
    if fast.any():
        for part, run in zip((rows, los, his), _spans(pts[fast], r, _on_triangle), strict=True):
            part.extend(run)
    return np.concatenate(rows), np.concatenate(los), np.concatenate(his)


def _suited(pts: np.ndarray, r: int) -> np.ndarray:
    """Triangles the span test decides: finite, not degenerate, inside the first tile (no wrap)."""
    finite = np.isfinite(pts).all(axis=(1, 2))
    safe = np.where(finite[:, None, None], pts, 0.0)
    ab, ac = safe[:, 1] - safe[:, 0], safe[:, 2] - safe[:, 0]
    det = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
    edges = np.linalg.norm(safe - np.roll(safe, 1, axis=1), axis=2).min(axis=1)
    # After the shift a triangle's lowest corner lies at >= -0.5 texels, half a texel from column
    # (row) -1; kept MARGIN clear of column (row) r at the top end, no centre it may touch wraps.
    inside = (safe.max(axis=1) < r - 2 * MARGIN).all(axis=1)
    return finite & (np.abs(det) > MIN_DET) & (edges > MIN_DET) & inside


def _spans(pts: np.ndarray, r: int, on_triangle) -> tuple[list, list, list]:
    """The runs of ``_row_spans`` of triangles ``_suited`` says the span test decides: each
    (triangle, row)'s inner span, and the centres between it and the outer span that are on it."""
    from .uv_raster import _closest_point_barycentric

    # Per triangle and edge (p -> q): the inward unit normal n and c = n . p, so that on row y a
    # centre at column x is n . (x, y) - c = nx * x + (ny * y - c) texels inside that edge's line.
    ab, ac = pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0]
    sign = np.sign(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])[:, None]  # inward whatever the winding
    d = np.roll(pts, -1, axis=1) - pts  # (F, 3, 2): edges 0->1, 1->2, 2->0
    length = np.hypot(d[..., 0], d[..., 1])
    nx, ny = -d[..., 1] * sign / length, d[..., 0] * sign / length
    c = nx * pts[..., 0] + ny * pts[..., 1]
    # One (triangle, row) pair per texel row within MARGIN of the triangle's height.
    row_lo = np.maximum(np.ceil(pts[:, :, 1].min(axis=1) - MARGIN), 0).astype(np.int64)
    row_hi = np.minimum(np.floor(pts[:, :, 1].max(axis=1) + MARGIN), r - 1).astype(np.int64)
    rows = np.maximum(row_hi - row_lo + 1, 0)
    tri = np.repeat(np.arange(len(pts)), rows)
    row = row_lo[tri] + (np.arange(len(tri)) - np.repeat(np.cumsum(rows) - rows, rows))
    pnx = nx[tri]  # (P, 3)
    k = ny[tri] * row[:, None] - c[tri]
    steep = np.abs(pnx) > 1e-9
    safe = np.where(steep, pnx, 1.0)
    bound_in, bound_out = (MARGIN - k) / safe, (-MARGIN - k) / safe
    left, right = steep & (pnx > 0), steep & (pnx < 0)  # x >= bound, x <= bound
    lo_in = _max3(np.where(left, bound_in, -np.inf))
    hi_in = _min3(np.where(right, bound_in, np.inf))
    # The outer span never leaves the triangle's box (offset lines of a sliver meet far away).
    lo_out = np.maximum(
        np.ceil(pts[:, :, 0].min(axis=1) - MARGIN)[tri], np.ceil(_max3(np.where(left, bound_out, -np.inf)))
    )
    hi_out = np.minimum(
        np.floor(pts[:, :, 0].max(axis=1) + MARGIN)[tri], np.floor(_min3(np.where(right, bound_out, np.inf)))
    )
    # An edge along the row decides the whole row: far inside, far outside, or near it.
    lo_in = np.where(_any3(~steep & (k < MARGIN)), np.inf, lo_in)
    hi_out = np.where(_any3(~steep & (k < -MARGIN)), -np.inf, hi_out)
    # Clipped to the texture (finite from here on): columns 0 .. r - 1.
    lo_out = np.clip(lo_out, 0.0, r)
    hi_out = np.clip(hi_out, -1.0, r - 1.0)
    lo_in = np.clip(np.ceil(lo_in), lo_out, r + 1.0)
    hi_in = np.clip(np.floor(hi_in), -2.0, hi_out)
    certain = hi_in >= lo_in
    # No inner span: the whole outer span is in question (the left range below; the right is empty).
    lo_in, hi_in = np.where(certain, lo_in, hi_out + 1), np.where(certain, hi_in, hi_out)

    # Between the spans (left: lo_out .. lo_in - 1, right: hi_in + 1 .. hi_out): measured exactly.
    starts = np.concatenate([lo_out, hi_in + 1])
    stops = np.concatenate([np.minimum(lo_in - 1, hi_out), hi_out])
    n = np.maximum(stops - starts + 1, 0).astype(np.int64)
    rows, los, his = [row[certain]], [lo_in[certain].astype(np.int64)], [hi_in[certain].astype(np.int64)]
    if n.sum():
        pair = np.repeat(np.tile(np.arange(len(tri)), 2), n)
        col = np.repeat(starts.astype(np.int64), n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        at = np.stack([col, row[pair]], axis=-1).astype(np.float64)
        t = tri[pair]
        _, dist = _closest_point_barycentric(at, pts[t, 0], pts[t, 1], pts[t, 2])
        on = on_triangle(dist)
        rows.append(row[pair][on])
        los.append(col[on])
        his.append(col[on])
    return rows, los, his


# Per (triangle, row) pair over its three edges. The same values as ``.max(axis=1)`` and the rest
# (a maximum is exact, whatever the order), without a reduction along a 3-wide axis, which numpy
# does element by element: most of the check's time on a mesh of a few thousand pairs.
def _max3(a: np.ndarray) -> np.ndarray:
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def _min3(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])


def _any3(a: np.ndarray) -> np.ndarray:
    return a[:, 0] | a[:, 1] | a[:, 2]
