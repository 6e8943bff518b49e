"""Labelled picture grids: a row per method, a labelled column per subject (style, scene, objects)."""

from __future__ import annotations

import numpy as np

from .imageops import resize

BACKGROUND = 0.82  # sRGB grey behind the objects and between the tiles
LABEL_HEIGHT = 18
GAP = 4


def on_background(image: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """The view with its background (outside ``mask``) filled in the grid's grey."""
    if mask is None:
        return image
    return np.where(mask[..., None], image, BACKGROUND).astype(np.float32)


def fit(image: np.ndarray, size: int) -> np.ndarray:
    """``image`` scaled to fit a ``size`` x ``size`` tile (aspect kept), centred on the grey."""
    h, w = image.shape[:2]
    scale = size / max(h, w)
    small = resize(image, max(1, round(h * scale)), max(1, round(w * scale)))
    tile = np.full((size, size, 3), BACKGROUND, dtype=np.float32)
    y, x = (size - small.shape[0]) // 2, (size - small.shape[1]) // 2
    tile[y : y + small.shape[0], x : x + small.shape[1]] = small
    return tile


def grid(rows: list[tuple[str, list[np.ndarray]]], columns: list[str], size: int, title: str = "") -> np.ndarray:
    """(H, W, 3) sRGB picture: a header of column names, then per row its label above its tiles."""
    width = GAP + len(columns) * (size + GAP)
    bands = [_label_band(title, width, bold=True)] if title else []
    header = _label_band("", width)
    for index, name in enumerate(columns):
        _text(header, GAP + index * (size + GAP), name)
    bands.append(header)
    for label, tiles in rows:
        bands.append(_label_band(label, width))
        band = np.full((size + GAP, width, 3), BACKGROUND, dtype=np.float32)
        for index, tile in enumerate(tiles):
            x = GAP + index * (size + GAP)
            band[:size, x : x + size] = fit(tile, size)
        bands.append(band)
    return np.concatenate(bands, axis=0)


def _label_band(text: str, width: int, *, bold: bool = False) -> np.ndarray:
    band = np.full((LABEL_HEIGHT, width, 3), 1.0, dtype=np.float32)
    if text:
        _text(band, GAP, text, size=14 if bold else 12)
    return band


def _text(band: np.ndarray, x: int, text: str, size: int = 12) -> None:
    """Dark text drawn into ``band`` in place (OpenImageIO's bundled font), baseline near its bottom."""
    import OpenImageIO as oiio

    h, w = band.shape[:2]
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 3, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(band, dtype=np.float32))
    if oiio.ImageBufAlgo.render_text(buf, int(x), h - 5, text, size, "", [0.05, 0.05, 0.05]):
        band[:] = buf.get_pixels(oiio.FLOAT).reshape(h, w, 3)
