"""Style images for the quality benchmark: six procedural ones and the three bundled ones.

The procedural styles are held out: nothing in the pipeline was tuned on them. Each is painted from
a seeded ``numpy.random.default_rng`` (no global state), so the same name, size and seed give the
same pixels. Every generator returns (size, size, 3) float32 sRGB in [0, 1], row 0 = top, with
one-pixel anti-aliased edges (sharp marks, not blurred ones):

- ``strokes``: long, thin, sharp-edged dark strokes in three main directions on light paper (two
  colours);
- ``tiles``: rectangular tiles in running bond, varied colours, thin dark grout;
- ``hatching``: cross-hatched pen lines, more layers where the tone is darker, broken into dashes;
- ``dots``: round dots of three inks on paper, on a jittered grid;
- ``dry_brush``: broken, bristly streaks, one dominant direction;
- ``woodcut``: bold black carved shapes with white gouges following a flow.

The bundled ones (``ink``, ``mosaic``, ``impasto``) are read from ``examples/styles`` of the source
tree (``examples/styles/styles.json`` describes them).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import ndimage

BUNDLED_DIR = Path(__file__).resolve().parents[2] / "examples" / "styles"
BUNDLED = ("ink", "mosaic", "impasto")
PROCEDURAL = ("strokes", "tiles", "hatching", "dots", "dry_brush", "woodcut")
STYLE_NAMES = BUNDLED + PROCEDURAL
DEFAULT_SIZE = 512

PAPER = np.array([0.94, 0.91, 0.84], dtype=np.float32)
INK = np.array([0.09, 0.08, 0.08], dtype=np.float32)


def style_image(name: str, *, size: int = DEFAULT_SIZE, seed: int = 0) -> np.ndarray:
    """The style called ``name`` (one of ``STYLE_NAMES``), or the image at path ``name``: (H, W, 3)
    float32 sRGB in [0, 1]. ``size`` and ``seed`` apply to the procedural styles only."""
    if name in GENERATORS:
        if not 64 <= size <= 2048:
            raise ValueError(f"style size {size}: use 64 to 2048 px")
        image = GENERATORS[name](size, np.random.default_rng(seed))
        return np.ascontiguousarray(np.clip(image, 0.0, 1.0), dtype=np.float32)
    from styletex_usd.io.images import read_image_rgb

    path = BUNDLED_DIR / f"{name}.png" if name in BUNDLED else Path(name)
    if name in BUNDLED and not path.is_file():
        raise ValueError(f"style {name!r} is read from examples/styles of a source checkout, not found at {path}")
    if not path.is_file():
        raise ValueError(f"unknown style {name!r}: give one of {', '.join(STYLE_NAMES)} or an image file")
    return read_image_rgb(path)


def style_content(name: str) -> str:
    """The content prompt (y_ref) of a style: what the image shows."""
    return CONTENT.get(name, "")


# ------------------------------------------------------------------------------------ building blocks


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    return xx + 0.5, yy + 0.5


def _smooth_noise(rng: np.random.Generator, size: int, sigma: float) -> np.ndarray:
    """Gaussian-filtered white noise rescaled to [-1, 1], blotches about ``sigma`` pixels wide."""
    noise = ndimage.gaussian_filter(rng.standard_normal((size, size)), sigma=sigma, mode="wrap")
    return (noise / (np.abs(noise).max() + 1e-12)).astype(np.float32)


def _coverage(distance: np.ndarray, half_width: float | np.ndarray) -> np.ndarray:
    """Anti-aliased coverage of a shape whose border lies ``half_width`` from its axis: 1 inside,
    0 outside, a one-pixel ramp across the edge."""
    return np.clip(half_width - distance + 0.5, 0.0, 1.0)


def _paint(image: np.ndarray, alpha: np.ndarray, colour, box: tuple[slice, slice] | None = None) -> None:
    target = image if box is None else image[box]
    target *= 1.0 - alpha[..., None]
    target += alpha[..., None] * np.asarray(colour, dtype=np.float32)


def _paper(rng: np.random.Generator, size: int, colour=PAPER, grain: float = 0.015) -> np.ndarray:
    image = np.broadcast_to(np.asarray(colour, np.float32), (size, size, 3)).copy()
    image += grain * _smooth_noise(rng, size, 1.0)[..., None]
    return image


def _segment_distance(x: np.ndarray, y: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of the points to the segment p0-p1 and their position along it in [0, 1]."""
    d = p1 - p0
    length2 = float(d @ d) or 1e-12
    t = np.clip(((x - p0[0]) * d[0] + (y - p0[1]) * d[1]) / length2, 0.0, 1.0)
    return np.hypot(x - (p0[0] + t * d[0]), y - (p0[1] + t * d[1])), t


def _box_around(points: np.ndarray, margin: float, size: int) -> tuple[slice, slice] | None:
    lo = np.floor(points.min(axis=0) - margin).astype(int)
    hi = np.ceil(points.max(axis=0) + margin).astype(int)
    lo, hi = np.clip(lo, 0, size), np.clip(hi, 0, size)
    if (hi <= lo).any():
        return None
    return slice(lo[1], hi[1]), slice(lo[0], hi[0])


# ------------------------------------------------------------------------------------ styles


def strokes(size: int, rng: np.random.Generator) -> np.ndarray:
    """Long thin straight strokes, ink on paper, in three main directions (a few degrees of jitter)."""
    image = _paper(rng, size, grain=0.0)
    xx, yy = _grid(size)
    directions = np.radians([18.0, 78.0, 131.0])
    for _ in range(int(70 * (size / 512) ** 2)):
        angle = directions[rng.integers(len(directions))] + np.radians(rng.normal(0.0, 3.0))
        length = rng.uniform(0.15, 0.45) * size
        half = rng.uniform(0.8, 2.2)
        centre = rng.uniform(0, size, 2)
        offset = 0.5 * length * np.array([np.cos(angle), np.sin(angle)])
        p0, p1 = centre - offset, centre + offset
        box = _box_around(np.stack([p0, p1]), half + 2, size)
        if box is None:
            continue
        distance, _ = _segment_distance(xx[box], yy[box], p0, p1)
        _paint(image, _coverage(distance, half), INK, box)
    return image


def tiles(size: int, rng: np.random.Generator) -> np.ndarray:
    """Running-bond tiles of varied widths and colours with thin dark grout."""
    palette = np.array(
        [[0.80, 0.33, 0.22], [0.86, 0.70, 0.38], [0.30, 0.47, 0.62], [0.42, 0.58, 0.40], [0.85, 0.82, 0.74]],
        dtype=np.float32,
    )
    grout_colour = np.array([0.16, 0.15, 0.14], dtype=np.float32)
    row_height = max(8, size // 14)
    grout = 1.0  # half width in pixels: two-pixel joints
    image = np.empty((size, size, 3), dtype=np.float32)
    xx, yy = _grid(size)
    for top in range(0, size, row_height):
        rows = slice(top, min(size, top + row_height))
        x = -rng.uniform(0, 2 * row_height)
        edges = [x]
        while x < size:
            x += rng.uniform(1.4, 2.6) * row_height
            edges.append(x)
        edges = np.array(edges)
        cols = xx[rows]
        index = np.searchsorted(edges, cols, side="right") - 1
        colours = palette[rng.integers(len(palette), size=len(edges))]
        colours = colours * rng.uniform(0.85, 1.1, size=(len(edges), 1)).astype(np.float32)
        image[rows] = colours[index]
        to_vertical = np.minimum(cols - edges[index], edges[np.minimum(index + 1, len(edges) - 1)] - cols)
        to_horizontal = np.minimum(yy[rows] - top, top + row_height - yy[rows])
        joint = _coverage(np.minimum(to_vertical, to_horizontal), grout)
        _paint(image[rows], joint, grout_colour)
    image += 0.02 * _smooth_noise(rng, size, 1.5)[..., None]
    return image


def hatching(size: int, rng: np.random.Generator) -> np.ndarray:
    """Cross-hatched pen lines: one family of parallel lines where the tone is light, two or three
    crossing families where it is darker, each line broken into dashes."""
    image = _paper(rng, size, colour=[0.96, 0.95, 0.92])
    xx, yy = _grid(size)
    tone = 0.5 + 0.5 * _smooth_noise(rng, size, size / 10)
    spacing = 7.0
    for level, angle_deg in enumerate((40.0, 130.0, 85.0)):
        angle = np.radians(angle_deg)
        u = xx * np.cos(angle) + yy * np.sin(angle)
        v = -xx * np.sin(angle) + yy * np.cos(angle)
        line = np.round(u / spacing)
        wobble = 0.6 * np.sin(v / rng.uniform(20, 40) + line * 1.7)
        distance = np.abs(u - line * spacing - wobble)
        # Dashes: each line is cut into runs of 20-60 px, a few of them left out.
        dash_length = 40.0
        dash = np.floor(v / dash_length + 0.37 * line)
        keep = _hash01(line, dash, level) > 0.18
        visible = (tone > 0.12 + 0.28 * level) & keep
        _paint(image, _coverage(distance, 0.7) * visible, [0.12, 0.12, 0.16])
    return image


def _hash01(a: np.ndarray, b: np.ndarray, salt: int) -> np.ndarray:
    """A deterministic pseudo-random value in [0, 1) per integer pair (a, b)."""
    h = (a.astype(np.int64) * 73856093) ^ (b.astype(np.int64) * 19349663) ^ (salt * 83492791)
    h = (h ^ (h >> 13)) * 1274126177
    return ((h ^ (h >> 16)) & 0xFFFF).astype(np.float32) / 65536.0


def dots(size: int, rng: np.random.Generator) -> np.ndarray:
    """Round dots of three inks and varied sizes on paper, on a jittered grid (no overlaps)."""
    image = _paper(rng, size)
    inks = np.array([[0.12, 0.20, 0.45], [0.72, 0.16, 0.14], [0.10, 0.10, 0.10]], dtype=np.float32)
    xx, yy = _grid(size)
    cell = 20.0
    for cy in np.arange(cell / 2, size, cell):
        for cx in np.arange(cell / 2, size, cell):
            if rng.uniform() < 0.12:
                continue
            radius = rng.uniform(2.5, 6.5)
            centre = np.array([cx, cy]) + rng.uniform(-1, 1, 2) * (cell / 2 - radius - 1)
            box = _box_around(centre[None], radius + 2, size)
            if box is None:
                continue
            distance = np.hypot(xx[box] - centre[0], yy[box] - centre[1])
            _paint(image, _coverage(distance, radius), inks[rng.integers(len(inks))], box)
    return image


def dry_brush(size: int, rng: np.random.Generator) -> np.ndarray:
    """Dry-brush streaks: wide bands made of bristle lines about 1.5 px apart, each bristle inked in
    broken runs, fading towards the stroke's end; one dominant direction (about 12 degrees)."""
    image = _paper(rng, size)
    xx, yy = _grid(size)
    for _ in range(int(26 * (size / 512) ** 2)):
        angle = np.radians(12.0 + rng.normal(0.0, 4.0))
        u = xx * np.cos(angle) + yy * np.sin(angle)
        v = -xx * np.sin(angle) + yy * np.cos(angle)
        v0 = rng.uniform(v.min(), v.max())
        u0 = rng.uniform(u.min() - size * 0.2, u.max() - size * 0.2)
        length = rng.uniform(0.35, 0.8) * size
        half_width = rng.uniform(8.0, 20.0)
        across = v - v0 - 6.0 * np.sin((u - u0) / length * np.pi)  # a slight bow
        along = (u - u0) / length
        band = (np.abs(across) < half_width) & (along > 0) & (along < 1)
        if not band.any():
            continue
        bristle = np.floor(across[band] / 1.6)
        amount = _hash01(bristle, np.zeros_like(bristle), int(rng.integers(1 << 20)))
        # Each bristle runs dry in patches: a 1-D hash along it, in runs of 12-40 px that start at
        # a different place on every bristle (no cut lines across the stroke).
        salt = int(rng.integers(1 << 20))
        run_length = 12.0 + 28.0 * _hash01(bristle, np.ones_like(bristle), salt)
        run = np.floor((u[band] - u0) / run_length + 7.3 * _hash01(bristle, np.full_like(bristle, 2), salt))
        dry = _hash01(bristle, run, salt + 1)
        pressure = 1.0 - along[band] ** 2
        inked = (dry < 0.75 * pressure * (0.4 + 0.6 * amount)).astype(np.float32)
        alpha = np.zeros((size, size), dtype=np.float32)
        alpha[band] = 0.92 * inked
        _paint(image, alpha, [0.10, 0.07, 0.06])
    return image


def woodcut(size: int, rng: np.random.Generator) -> np.ndarray:
    """A woodcut print: bold black shapes (thresholded smooth noise, sharp-edged) on white, and in
    the black, white gouges: tapered lens-shaped cuts along the shapes' contours."""
    white = np.array([0.95, 0.93, 0.88], dtype=np.float32)
    field = _smooth_noise(rng, size, size / 9)
    image = np.broadcast_to(white, (size, size, 3)).copy()
    # Signed distance to the shapes' border, approximated by the field over its gradient's length.
    gy, gx = np.gradient(field)
    gradient = np.hypot(gx, gy) + 1e-6
    _paint(image, _coverage(-field / gradient, 0.0), [0.05, 0.05, 0.05])
    xx, yy = _grid(size)
    black = field > 0.08
    ys, xs = np.nonzero(black)
    for _ in range(int(260 * (size / 512) ** 2)):
        k = rng.integers(len(xs))
        y, x = ys[k], xs[k]
        tangent = np.array([-gy[y, x], gx[y, x]]) / gradient[y, x]  # along the contour
        length = rng.uniform(12.0, 40.0)
        half = rng.uniform(1.2, 3.0)
        p0 = np.array([x + 0.5, y + 0.5]) - 0.5 * length * tangent
        p1 = p0 + length * tangent
        box = _box_around(np.stack([p0, p1]), half + 2, size)
        if box is None:
            continue
        distance, t = _segment_distance(xx[box], yy[box], p0, p1)
        taper = half * np.sqrt(np.clip(4.0 * t * (1.0 - t), 0.0, 1.0))  # a lens: thick middle, sharp ends
        _paint(image, _coverage(distance, taper) * (taper > 0.3), white, box)
    return image


GENERATORS: dict[str, Callable[[int, np.random.Generator], np.ndarray]] = {
    "strokes": strokes,
    "tiles": tiles,
    "hatching": hatching,
    "dots": dots,
    "dry_brush": dry_brush,
    "woodcut": woodcut,
}

CONTENT = {
    "ink": "abstract black ink brush strokes on paper",
    "mosaic": "a tiled mosaic pattern",
    "impasto": "abstract thick paint dabs on canvas",
    "strokes": "straight black pen strokes on paper",
    "tiles": "a wall of coloured tiles with dark grout",
    "hatching": "cross-hatched pen lines on paper",
    "dots": "coloured dots on paper",
    "dry_brush": "dry brush streaks on paper",
    "woodcut": "a black and white woodcut print",
}
