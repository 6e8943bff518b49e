"""The minimum-error cuts of image quilting: where a new block replaces the canvas under its overlap.

A path through the overlap's error (the squared difference of the old and new pixels) is found by
dynamic programming, one column per row (a vertical cut) or an L of two paths meeting in the corner
square (a block overlapped on its left and its top); the new block's pixels are kept on and beyond
the cut, optionally feathered across it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def _dynamic_program(cost: np.ndarray) -> np.ndarray:
    """Cumulative cost of the cheapest 8-connected path from row 0 down to each cell, for a stack
    of (rows, cols) arrays at once."""
    n, rows, cols = cost.shape
    # Infinite side columns stand for "no such step", so each row is three whole-row operations.
    total = np.full((n, rows, cols + 2), np.inf)
    total[:, 0, 1:-1] = cost[:, 0]
    best = np.empty((n, cols))
    for r in range(1, rows):
        previous = total[:, r - 1]
        np.minimum(previous[:, :-2], previous[:, 2:], out=best)
        np.minimum(best, previous[:, 1:-1], out=best)
        np.add(cost[:, r], best, out=total[:, r, 1:-1])
    return total[:, :, 1:-1]


def _trace(total: np.ndarray, row: int, col: int) -> np.ndarray:
    """Columns of the cheapest path ending at (row, col), for rows 0..row, read back from the
    cumulative costs; ties go to the straight step, then the left one."""
    rows = total[: row + 1].tolist()  # a few dozen scalar steps: Python lists beat numpy indexing
    last = len(rows[0]) - 1
    path = [0] * (row + 1)
    path[row] = col
    for r in range(row, 0, -1):
        above = rows[r - 1]
        best = col
        if col > 0 and above[col - 1] < above[best]:
            best = col - 1
        if col < last and above[col + 1] < above[best]:
            best = col + 1
        col = path[r - 1] = best
    return np.array(path, np.int64)


def min_cut_path(cost: np.ndarray) -> np.ndarray:
    """The cheapest top-to-bottom path through ``cost`` (rows, cols): one column per row, moving at
    most one column between rows; returns the column of each row (int64, length rows)."""
    cost = np.asarray(cost, np.float64)
    if cost.ndim != 2 or cost.size == 0:
        raise ValueError(f"cost must be a non-empty 2-D array, got shape {cost.shape}")
    if not np.isfinite(cost).all():
        raise ValueError("cost must be finite")
    total = _dynamic_program(cost[None])[0]
    return _trace(total, cost.shape[0] - 1, int(total[-1].argmin()))


def l_cut_paths(error: np.ndarray, overlap: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """The cheapest L-shaped cut through the overlap of a block overlapped on its left and top.

    ``error`` is (b, b) (only its left ``overlap`` columns and top ``overlap`` rows are read). The
    cut is a vertical path down the left strip and a horizontal path along the top strip that meet
    at a pixel (i, j) of the corner square; the meeting pixel is counted once. Returns (i, j,
    vertical, horizontal): ``vertical[k]`` is the column of row i + k, ``horizontal[k]`` the row of
    column j + k.
    """
    error = np.asarray(error, np.float64)
    block = error.shape[0] if error.ndim == 2 else 0
    if error.ndim != 2 or error.shape[1] != block or not 1 <= overlap <= block:
        raise ValueError(f"error must be square (b, b) with 1 <= overlap <= b, got {error.shape} and {overlap}")
    # Both paths are grown from the far edge of their strip (bottom rows, right columns) towards the
    # corner, so each corner cell knows the cheapest way out in both directions.
    strips = np.stack([error[::-1, :overlap], error[:overlap, ::-1].T])
    total = _dynamic_program(strips)
    down = total[0, ::-1][:overlap, :overlap]  # down[i, j]: cheapest path from (i, j) to the bottom
    right = total[1, ::-1][:overlap, :overlap].T  # right[i, j]: from (i, j) to the right edge
    meet = down + right - error[:overlap, :overlap]
    i, j = (int(k) for k in np.unravel_index(meet.argmin(), meet.shape))
    vertical = _trace(total[0], block - 1 - i, j)[::-1].copy()
    horizontal = _trace(total[1], block - 1 - j, i)[::-1].copy()
    return i, j, vertical, horizontal


def cut_mask(error: np.ndarray, overlap: int, *, left: bool, top: bool) -> np.ndarray:
    """(b, b) bool: True where the new block's pixel is kept, False where the canvas's stays.

    A pixel is new when it lies on or beyond the cut: right of the vertical path and below the
    horizontal one (each extended straight past the meeting point), so every pixel of the overlap
    is taken whole from one side.
    """
    error = np.asarray(error, np.float64)
    block = error.shape[0]
    column_limit = np.zeros(block, np.int64)  # new where col >= column_limit[row]
    row_limit = np.zeros(block, np.int64)  # new where row >= row_limit[col]
    if left and top:
        i, j, vertical, horizontal = l_cut_paths(error, overlap)
        column_limit[:i] = j
        column_limit[i:] = vertical
        row_limit[:j] = i
        row_limit[j:] = horizontal
    elif left:
        column_limit[:] = min_cut_path(error[:, :overlap])
    elif top:
        row_limit[:] = min_cut_path(error[:overlap, :].T)
    index = np.arange(block)
    return (index[None, :] >= column_limit[:, None]) & (index[:, None] >= row_limit[None, :])


def blend_cut(old: np.ndarray, new: np.ndarray, keep_new: np.ndarray, filled: np.ndarray, feather: int) -> np.ndarray:
    """The block's pixels after the cut: old beyond it, new on it and past it, and with ``feather``
    the first ``feather`` new pixels from the cut mixed with the old ones linearly, only where old
    pixels exist."""
    if not feather or keep_new.all():
        return np.where(keep_new[..., None], new, old)
    alpha = _feather_alpha(keep_new, feather)
    alpha[~filled] = 1.0
    mixed = alpha[..., None] * new + (1.0 - alpha[..., None]) * old
    return np.where((alpha == 1.0)[..., None], new, mixed)


#: ``alpha`` of a new pixel whose nearest old pixel is a diagonal step away, feathered over 1 pixel.
_DIAGONAL_HALF = np.float32(np.sqrt(2.0) / 2.0)


def _feather_alpha(keep_new: np.ndarray, feather: int) -> np.ndarray:
    """(b, b) float32 ``min(1, d / (feather + 1))``, ``d`` each pixel's Euclidean distance to the
    nearest old pixel of the block (0 on old ones). One pixel of feather (the presets') only needs
    the old pixels among the 8 neighbours: ``d`` is 1 beside one, sqrt(2) diagonal to one, and at
    least 2 (``alpha`` 1) elsewhere: the same values as the distance transform, without it."""
    if feather != 1:
        distance = ndimage.distance_transform_edt(keep_new)  # to the nearest old pixel; 0 on old ones
        return np.minimum(1.0, distance / (feather + 1)).astype(np.float32)
    old = np.pad(~keep_new, 1)  # beyond the block counts as new, as it does for the transform
    side = old[:-2, 1:-1] | old[2:, 1:-1] | old[1:-1, :-2] | old[1:-1, 2:]
    corner = old[:-2, :-2] | old[:-2, 2:] | old[2:, :-2] | old[2:, 2:]
    alpha = np.ones(keep_new.shape, np.float32)
    alpha[corner] = _DIAGONAL_HALF
    alpha[side] = 0.5
    alpha[~keep_new] = 0.0
    return alpha
