"""What a style image shows once: the regions a painter must not copy whole (its subject).

A style image's style is what it repeats (strokes, dabs, hatching, tiles and grout, dots, paper
grain); its content is what it shows once (a figure, a face, a house, a signature). Copying whole
patches carries both, so before anything is copied the painter asks, for windows of the style at
several sizes, whether each has a near twin elsewhere in the image.

**Uniqueness.** For windows of side ``P`` (a fraction of the image width) on a grid of step
``P / 4``, a window's twin distance is the RMS difference (per value) to its ``neighbours`` nearest
windows of the same size that do not overlap it; its uniqueness is that distance over the median
twin distance of the image at that size. Windows are compared averaged down to ``samples`` x
``samples`` pixels: in a field of marks no two windows agree pixel for pixel, but from a step back
they look alike, while a figure is a layout of colour and shape that nothing else in the image looks
like from any distance.

**Flagged windows** (``StyleUniqueness.windows``), at each size:

- a window whose uniqueness is above the image's 99th percentile at that size (and above ``floor``,
  so an image whose windows are all alike, such as a mosaic, flags nothing): the image's most
  unusual arrangements, a figure's among them;
- at the small sizes, a window that is also above the 95th percentile and mostly painted in colours
  the image rarely has (``rare_colours``): a small figure in colours of its own. This cue is off for
  an image with many rare colours (a colourful painting), where it would say nothing.

A textural style flags about one window in a hundred at each size: a few arrangements the painter
forgoes, which costs it little. The painter then never copies a block that holds a flagged window
(``guard.SubjectGuard``), and never continues a copy across blocks into a region that holds one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..colour import srgb_to_lab
from .resample import shrink

#: Window sides, as fractions of the style image's width, judged by their uniqueness alone.
SCALES = (1 / 16, 1 / 10, 1 / 8, 1 / 6, 1 / 4)
#: Rarity (``StyleUniqueness.rarity``): window sizes it reads, and the uniqueness (a window's twin
#: distance over the image's median) at which a pixel starts to count as rare and is wholly so.
RARITY_SCALES = (1 / 10, 1 / 8, 1 / 6)
RARITY_FROM = 1.2
RARITY_TO = 1.8
#: A twin this close (RMS per value, colours in [0, 1]) is an exact one.
EXACT = 0.01
#: Smaller sides where a window also needs colours of its own to be flagged.
COLOUR_SCALES = (1 / 16, 1 / 10)


@dataclass(frozen=True)
class UniquenessConfig:
    width: int = 256  # the style is analysed at this width (at most its own)
    samples: int = 4  # each window is compared averaged down to samples x samples pixels
    neighbours: int = 3  # a window's twin distance: the mean over its k nearest non-overlapping windows
    quantile: float = 0.99  # flagged above this quantile of uniqueness at its size ...
    small_quantile: float = 0.997  # (at the smallest size, where marks alone stand out more often,
    small_floor: float = 2.0  # these two)
    floor: float = 1.5  # ... and above this multiple of the median
    rare_quantile: float = 0.95  # at the colour sizes: above this quantile ...
    rare_share: float = 0.35  # ... with at least this share of the window in rare colours
    rare_density: float = 0.03  # a colour is rare when fewer pixels than this share lie near it (Lab)
    rare_limit: float = 0.1  # the colour cue is off when more than this share of the image is rare


@dataclass(frozen=True)
class StyleUniqueness:
    """The flagged windows of a style image: ``windows`` (K, 3) = (top, left, side) in pixels of an
    image ``width`` pixels wide; ``scores`` per size (uniqueness on the window grid), for pictures
    and tests."""

    width: int
    windows: np.ndarray
    scores: dict[float, np.ndarray] = field(default_factory=dict, compare=False)

    def windows_at(self, width: int) -> np.ndarray:
        """The flagged windows in pixels of the same image ``width`` pixels wide."""
        return self.windows * (width / self.width)

    def mask(self, height: int, width: int) -> np.ndarray:
        """(height, width) bool: every pixel of a flagged window (for pictures)."""
        out = np.zeros((height, width), bool)
        for top, left, side in self.windows_at(width):
            out[int(top) : int(np.ceil(top + side)), int(left) : int(np.ceil(left + side))] = True
        return out

    def rarity(self, height: int, width: int) -> np.ndarray:
        """(height, width) float32 in [0, 1]: how far each pixel of the image (at that size) lies in
        windows without near twins, 0 for a pixel whose every window is ordinary (uniqueness up to
        ``RARITY_FROM``), 1 from ``RARITY_TO``: the mean uniqueness of the windows covering it, at
        the most unusual of the sizes of ``RARITY_SCALES``. Flagged windows are the few above the
        image's own 99th percentile; this also marks what is merely unusual, which an even use of
        the style should not seek out."""
        out = np.zeros((height, width), np.float32)
        factor = self.width / width  # analysis pixels per pixel
        for scale, z in self.scores.items():
            if not any(abs(scale - s) < 1e-9 for s in RARITY_SCALES):
                continue
            step = scale * self.width / 4  # the window grid's step; a window spans 4 steps
            # The mean uniqueness of the (up to) 4 x 4 windows that cover each grid cell.
            padded = np.pad(z, ((3, 0), (3, 0)))
            counts = np.pad(np.ones_like(z), ((3, 0), (3, 0)))
            total, number = np.zeros_like(z), np.zeros_like(z)
            for dy in range(4):
                for dx in range(4):
                    total += padded[3 - dy : 3 - dy + z.shape[0], 3 - dx : 3 - dx + z.shape[1]]
                    number += counts[3 - dy : 3 - dy + z.shape[0], 3 - dx : 3 - dx + z.shape[1]]
            covering = total / number
            rows = np.minimum((np.arange(height) * factor / step).astype(np.int64), z.shape[0] - 1)
            cols = np.minimum((np.arange(width) * factor / step).astype(np.int64), z.shape[1] - 1)
            level = np.clip((covering[np.ix_(rows, cols)] - RARITY_FROM) / (RARITY_TO - RARITY_FROM), 0.0, 1.0)
            np.maximum(out, level.astype(np.float32), out=out)
        return out


def analyse_style(style: np.ndarray, config: UniquenessConfig | None = None) -> StyleUniqueness:
    """The flagged windows of ``style`` ((H, W, 3) float sRGB)."""
    config = config or UniquenessConfig()
    factor = min(1.0, config.width / style.shape[1])
    image = shrink(style, factor) if factor < 1 else np.asarray(style, np.float32)
    height, width = image.shape[:2]
    rare = rare_colours(image, config.rare_density)
    colour_cue = rare.mean() <= config.rare_limit
    scores: dict[float, np.ndarray] = {}
    flagged: list[np.ndarray] = []
    for scale in sorted(set(SCALES) | set(COLOUR_SCALES)):
        side = scale * width
        if side < config.samples or side > min(height, width) / 2:
            continue
        z, tops, lefts = window_uniqueness(image, side, config.samples, config.neighbours)
        scores[scale] = z
        hit = np.zeros(z.shape, bool)
        if scale in SCALES:
            small = scale < min(COLOUR_SCALES[1:])
            quantile, floor = (config.small_quantile, config.small_floor) if small else (config.quantile, config.floor)
            hit |= z > max(floor, float(np.quantile(z, quantile)))
        if scale in COLOUR_SCALES and colour_cue:
            share = window_means(rare.astype(np.float32), side, tops, lefts)
            cut = max(config.floor, float(np.quantile(z, config.rare_quantile)))
            hit |= (z > cut) & (share >= config.rare_share)
        rows, cols = np.nonzero(hit)
        flagged.append(np.stack([tops[rows], lefts[cols], np.full(len(rows), side)], axis=1))
    windows = np.concatenate(flagged) if flagged else np.zeros((0, 3))
    return StyleUniqueness(width=width, windows=windows.astype(np.float64), scores=scores)


_CACHE: dict[tuple, StyleUniqueness] = {}


def analyse_style_cached(style: np.ndarray, config: UniquenessConfig | None = None) -> StyleUniqueness:
    """``analyse_style``, computed once per process for the same pixels and configuration."""
    import hashlib

    config = config or UniquenessConfig()
    array = np.ascontiguousarray(style, np.float32)
    key = (array.shape, hashlib.sha256(array.tobytes()).hexdigest(), config)
    if key not in _CACHE:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = analyse_style(array, config)
    return _CACHE[key]


def window_uniqueness(
    image: np.ndarray, side: float, samples: int, neighbours: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(uniqueness (rows, cols): twin distance over its median; window tops; window lefts, in image
    pixels) of the windows of ``side`` pixels on a grid of step ``side / 4``."""
    factor = samples / side
    small = shrink(image, factor)
    step = samples / 4.0
    h, w = small.shape[:2]
    rows = np.round(np.arange(0.0, h - samples + 1e-9, step)).astype(np.int64)
    cols = np.round(np.arange(0.0, w - samples + 1e-9, step)).astype(np.int64)
    windows = np.lib.stride_tricks.sliding_window_view(small, (samples, samples), axis=(0, 1))
    descriptors = windows[rows][:, cols].reshape(len(rows) * len(cols), -1).astype(np.float64)
    grid_y, grid_x = np.divmod(np.arange(len(descriptors)), len(cols))
    apart = 4  # grid steps per window side: windows this many steps apart do not overlap
    squared = (descriptors * descriptors).sum(axis=1)
    twin = np.empty(len(descriptors))
    for start in range(0, len(descriptors), 512):
        part = slice(start, start + 512)
        d2 = squared[part, None] + squared[None, :] - 2.0 * descriptors[part] @ descriptors.T
        overlapping = (np.abs(grid_y[part, None] - grid_y[None, :]) < apart) & (
            np.abs(grid_x[part, None] - grid_x[None, :]) < apart
        )
        d2[overlapping] = np.inf
        k = max(1, min(neighbours, int((~overlapping).sum(axis=1).min())))
        nearest = np.partition(d2, k - 1, axis=1)[:, :k]
        twin[part] = np.sqrt(np.maximum(nearest, 0.0).mean(axis=1) / descriptors.shape[1])
    twin = twin.reshape(len(rows), len(cols))
    # Differences below EXACT (RMS) are no difference: a periodic style has exact twins everywhere.
    z = np.maximum(twin, EXACT) / max(float(np.median(twin)), EXACT)
    return z, rows / factor, cols / factor


def rare_colours(image: np.ndarray, density: float) -> np.ndarray:
    """(H, W) bool: pixels whose colour few others share (fewer than ``density`` of the image's
    pixels within about 12 CIELAB units), in blobs: one-pixel lines (the mixed colours along
    anti-aliased edges) are opened away."""
    from scipy.ndimage import binary_opening, uniform_filter

    lab = srgb_to_lab(image).reshape(-1, 3)
    step = 8.0
    shape = np.array([14, 33, 33])
    index = np.clip(np.floor((lab - np.array([0.0, -128.0, -128.0])) / step).astype(np.int64), 0, shape - 1)
    counts = np.zeros(tuple(shape))
    np.add.at(counts, (index[:, 0], index[:, 1], index[:, 2]), 1.0)
    near = uniform_filter(counts, size=3, mode="constant") * 27.0  # pixels in the 3x3x3 bins around
    share = near[index[:, 0], index[:, 1], index[:, 2]] / len(lab)
    rare = (share < density).reshape(image.shape[:2])
    return binary_opening(rare, structure=np.ones((3, 3), bool))


def window_means(values: np.ndarray, side: float, tops: np.ndarray, lefts: np.ndarray) -> np.ndarray:
    """Mean of ``values`` (H, W) over the windows of ``side`` pixels at (tops x lefts)."""
    n = max(1, round(side))
    integral = np.zeros((values.shape[0] + 1, values.shape[1] + 1))
    integral[1:, 1:] = values.cumsum(0).cumsum(1)
    t = np.clip(np.round(tops).astype(np.int64), 0, values.shape[0] - 1)
    left = np.clip(np.round(lefts).astype(np.int64), 0, values.shape[1] - 1)
    b = np.clip(t + n, 0, values.shape[0])
    r = np.clip(left + n, 0, values.shape[1])
    total = integral[b][:, r] - integral[t][:, r] - integral[b][:, left] + integral[t][:, left]
    area = (b - t)[:, None] * (r - left)[None, :]
    return total / np.maximum(area, 1)
