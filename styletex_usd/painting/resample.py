"""Small image operations the painter needs: luminance, CIELAB, bilinear reads, an area-filtered shrink."""

from __future__ import annotations

import numpy as np

from ..io.images import area_weights, srgb_to_linear

#: Rec. 709 luma weights (on sRGB values: a perceptual lightness, which is what a guide matches).
LUMA = np.array([0.2126, 0.7152, 0.0722])


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(...,) luma of (..., 3) sRGB colours."""
    return np.asarray(rgb, np.float64) @ LUMA


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] -> CIELAB (D65 white, float64), L in [0, 100]; Euclidean distance is Delta E 1976."""
    linear = srgb_to_linear(np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0))
    m = np.array(
        [[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750], [0.0193339, 0.1191920, 0.9503041]]
    )
    xyz = linear @ m.T / np.array([0.95047, 1.0, 1.08883])
    delta = 6.0 / 29.0
    f = np.where(xyz > delta**3, np.cbrt(xyz), xyz / (3 * delta**2) + 4.0 / 29.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]), 200.0 * (f[..., 1] - f[..., 2])], -1)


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
