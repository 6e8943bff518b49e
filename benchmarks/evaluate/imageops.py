"""Small image operations the benchmark's modules share: resizing, and CIELAB in float32 (the measures'
dtype; the conversion, and the measures' float32 luma, are ``styletex_usd.colour``'s)."""

from __future__ import annotations

import numpy as np

from styletex_usd import colour


def resize(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """(H, W, C) float image resized to (height, width): bilinear, with an area-like prefilter when
    shrinking (torch's antialiased interpolation), so fine marks average instead of aliasing."""
    import torch

    image = np.asarray(image, dtype=np.float32)
    if image.shape[:2] == (height, width):
        return image.copy()
    tensor = torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1)))[None]
    out = torch.nn.functional.interpolate(
        tensor, size=(int(height), int(width)), mode="bilinear", align_corners=False, antialias=True
    )
    return np.clip(out[0].numpy().transpose(1, 2, 0), 0.0, 1.0).astype(np.float32)


def rescale(image: np.ndarray, scale: float) -> np.ndarray:
    """``image`` scaled by ``scale`` on both sides (at least 8 px)."""
    if scale == 1.0:
        return np.asarray(image, dtype=np.float32)
    h, w = image.shape[:2]
    return resize(image, max(8, round(h * scale)), max(8, round(w * scale)))


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] -> CIELAB (D65 white, float32), L in [0, 100]; Euclidean distance is Delta E 1976."""
    return colour.srgb_to_lab(rgb).astype(np.float32)
