"""Small image operations the painter needs: bilinear reads, an area-filtered shrink (colour conversions:
``styletex_usd.colour``)."""

from __future__ import annotations

import numpy as np

from ..io.images import area_weights


def sample_bilinear(image: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """(N, C) bilinear reads of (H, W, C) at continuous pixel centres (row, col); clamped at the
    borders."""
    h, w = image.shape[:2]
    row = np.clip(np.asarray(row, np.float64), 0, h - 1)
    col = np.clip(np.asarray(col, np.float64), 0, w - 1)
    r0 = np.minimum(np.floor(row).astype(np.int64), max(h - 2, 0))
    c0 = np.minimum(np.floor(col).astype(np.int64), max(w - 2, 0))
    r1, c1 = np.minimum(r0 + 1, h - 1), np.minimum(c0 + 1, w - 1)
    fr, fc = (row - r0)[:, None], (col - c0)[:, None]
    top = image[r0, c0] * (1 - fc) + image[r0, c1] * fc
    bottom = image[r1, c0] * (1 - fc) + image[r1, c1] * fc
    return (top * (1 - fr) + bottom * fr).astype(np.float32)


def shrink(image: np.ndarray, factor: float) -> np.ndarray:
    """``image`` scaled by ``factor`` < 1 with an exact area (box) filter, at least 8 px a side."""
    h, w = image.shape[:2]
    nh, nw = max(8, round(h * factor)), max(8, round(w * factor))
    if (nh, nw) == (h, w):
        return image
    rows, cols = area_weights(h, nh, sparse=True), area_weights(w, nw, sparse=True)
    channels = [rows @ (cols @ image[..., k].T).T for k in range(image.shape[2])]
    return np.clip(np.stack(channels, axis=-1), 0.0, 1.0).astype(np.float32)
