"""Small procedural style images for tests and experiments (no external images needed)."""

from __future__ import annotations

import hashlib

import numpy as np

from styletex_usd.guidance.base import StyleReference


def ink_strokes(size: int = 256, seed: int = 0) -> np.ndarray:
    """Dark elongated diagonal brush strokes on warm paper."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    img = np.ones((size, size, 3), np.float32) * np.array([0.93, 0.87, 0.74], np.float32)
    for _ in range(int(size * size / 900)):
        cx, cy = rng.uniform(0, size, 2)
        angle = rng.normal(0.6, 0.25)
        length, width = rng.uniform(size * 0.08, size * 0.25), rng.uniform(1.5, 4.0)
        dx, dy = np.cos(angle), np.sin(angle)
        along = (xx - cx) * dx + (yy - cy) * dy
        across = -(xx - cx) * dy + (yy - cy) * dx
        stroke = np.exp(-((across / width) ** 2)) * (np.abs(along) < length / 2)
        ink = rng.uniform(0.05, 0.3)
        img = img * (1 - stroke[..., None] * 0.85) + stroke[..., None] * 0.85 * ink
    return np.clip(img, 0, 1)


def mosaic(size: int = 256, tile: int = 16, seed: int = 0) -> np.ndarray:
    """Colorful square tiles with dark grout."""
    rng = np.random.default_rng(seed)
    palette = np.array([[0.85, 0.2, 0.15], [0.1, 0.45, 0.8], [0.95, 0.75, 0.1], [0.15, 0.6, 0.3]], np.float32)
    cells = palette[rng.integers(0, len(palette), (size // tile + 1, size // tile + 1))]
    img = np.repeat(np.repeat(cells, tile, 0), tile, 1)[:size, :size].copy()
    grout = (np.arange(size) % tile) < 2
    img[grout, :] = 0.12
    img[:, grout] = 0.12
    return img


def as_reference(image: np.ndarray, name: str = "style") -> StyleReference:
    digest = hashlib.sha256(np.ascontiguousarray(image, np.float32).tobytes()).hexdigest()
    return StyleReference(path=f"{name}.png", sha256=digest, image=image.astype(np.float32), content_prompt="")
