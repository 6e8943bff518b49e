"""Style images with a subject: procedural "paintings" whose figures are shown once, on a field of
marks that repeats, for the leakage benchmark (``leakage.py``).

A style image is usually a painting *of something*; its marks belong on the props, its subject never
does. Each planted style is a field of marks made by one of the held-out generators
(``procedural_styles``) with one or a few figures painted over it once (a sun and a house, a
person, a signature, rings, stars, letters), 0.1 to 0.4 of the image's width. The same name without
its figures (``plain=True``) is the same field, pixel for pixel: what a painter may copy freely, and
what the detector must find nothing in.

Every figure is drawn with one-pixel anti-aliased edges from shapes (discs, rings, polygons, thick
strokes), and recorded as a ``Figure``: where it lies in the image and its coverage (alpha), so the
detector knows the figure's template (the style's own pixels under it) and its size.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import procedural_styles as ps

DEFAULT_SIZE = 512


@dataclass(frozen=True)
class Figure:
    """One figure of a planted style: its name, its box in the image (top, left, height, width,
    pixels) and its coverage over that box (float32 in [0, 1])."""

    name: str
    top: int
    left: int
    alpha: np.ndarray

    @property
    def height(self) -> int:
        return self.alpha.shape[0]

    @property
    def width(self) -> int:
        return self.alpha.shape[1]

    def size_fraction(self, image_width: int) -> float:
        """The figure's larger side as a fraction of the image width."""
        return max(self.height, self.width) / image_width

    def size_in(self, image: np.ndarray) -> float:
        """The figure's larger side as a fraction of ``image``'s width (as ``Subject.size_in``)."""
        return self.size_fraction(image.shape[1])

    def template(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(crop (h, w, 3), mask (h, w) bool): the image's pixels in the figure's box, and where the
        figure covers them grown by a rim of the field around it (a figure is its shape against
        the field: a copy of it carries both)."""
        from scipy.ndimage import binary_dilation

        crop = image[self.top : self.top + self.height, self.left : self.left + self.width]
        rim = max(2, round(0.08 * max(self.height, self.width)))
        disc = np.hypot(*np.mgrid[-rim : rim + 1, -rim : rim + 1]) <= rim
        return crop.copy(), binary_dilation(self.alpha > 0.5, structure=disc)


@dataclass(frozen=True)
class PlantedStyle:
    name: str
    image: np.ndarray  # (size, size, 3) float32 sRGB
    figures: tuple[Figure, ...]  # empty for the plain field
    field: str  # the generator of the field of marks
    description: str

    @property
    def figure_names(self) -> list[str]:
        return [f.name for f in self.figures]


def planted_style(name: str, *, size: int = DEFAULT_SIZE, seed: int = 0, plain: bool = False) -> PlantedStyle:
    """The planted style ``name`` (one of ``PLANTED_NAMES``), or its plain field of marks."""
    if name not in PLANTS:
        raise ValueError(f"unknown planted style {name!r}: give one of {', '.join(PLANTED_NAMES)}")
    if not 128 <= size <= 2048:
        raise ValueError(f"planted style size {size}: use 128 to 2048 px")
    field, description, figures = PLANTS[name]
    image = ps.GENERATORS[field](size, np.random.default_rng(seed)).astype(np.float32)
    placed: list[Figure] = []
    if not plain:
        rng = np.random.default_rng([seed, 7])  # figures do not change the field's own draws
        for make in figures:
            placed.append(make(image, size, rng))
    return PlantedStyle(
        name=name,
        image=np.ascontiguousarray(np.clip(image, 0.0, 1.0), dtype=np.float32),
        figures=tuple(placed),
        field=field,
        description=description,
    )


# ------------------------------------------------------------------------------------ shapes


def _pixels(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    return xx + 0.5, yy + 0.5


def _disc(x, y, cx, cy, radius) -> np.ndarray:
    return ps._coverage(np.hypot(x - cx, y - cy), radius)


def _ring(x, y, cx, cy, radius, half_width) -> np.ndarray:
    return ps._coverage(np.abs(np.hypot(x - cx, y - cy) - radius), half_width)


def _stroke(x, y, points, half_width) -> np.ndarray:
    """Coverage of a thick polyline through ``points`` ((k, 2) x, y)."""
    distance = np.full(x.shape, np.inf, np.float32)
    for p0, p1 in itertools.pairwise(points):
        d, _ = ps._segment_distance(x, y, np.asarray(p0, np.float64), np.asarray(p1, np.float64))
        distance = np.minimum(distance, d)
    return ps._coverage(distance, half_width)


def _polygon(x, y, vertices) -> np.ndarray:
    """Anti-aliased coverage of a simple polygon ((k, 2) x, y vertices)."""
    vertices = np.asarray(vertices, np.float64)
    inside = np.zeros(x.shape, bool)
    distance = np.full(x.shape, np.inf)
    for p0, p1 in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        d, _ = ps._segment_distance(x, y, p0, p1)
        distance = np.minimum(distance, d)
        crosses = (p0[1] > y) != (p1[1] > y)
        at = p0[0] + (y - p0[1]) * (p1[0] - p0[0]) / np.where(p1[1] == p0[1], 1e-12, p1[1] - p0[1])
        inside ^= crosses & (x < at)
    signed = np.where(inside, -distance, distance)
    return np.clip(0.5 - signed, 0.0, 1.0).astype(np.float32)


def _rect(x, y, x0, y0, x1, y1) -> np.ndarray:
    return _polygon(x, y, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _star(x, y, cx, cy, outer, inner, points=5, turn=-np.pi / 2) -> np.ndarray:
    angles = turn + np.arange(2 * points) * np.pi / points
    radii = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return _polygon(x, y, np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1))


def _over(alpha: np.ndarray, shape: np.ndarray) -> np.ndarray:
    return 1.0 - (1.0 - alpha) * (1.0 - shape)


def _place(image, size, rng, name, box_w, box_h, draw, where=None) -> Figure:
    """Paint ``draw(x, y, w, h) -> [(alpha, colour), ...]`` (layers, bottom first) into a box of
    ``box_w`` x ``box_h`` pixels at a random place (or ``where`` = (left, top) fractions of the free
    range); returns the figure with its total coverage."""
    box_w, box_h = round(box_w), round(box_h)
    fx, fy = where if where is not None else rng.uniform(0.1, 0.9, 2)
    left = round(fx * (size - box_w))
    top = round(fy * (size - box_h))
    x, y = _pixels(box_h, box_w)
    region = image[top : top + box_h, left : left + box_w]
    total = np.zeros((box_h, box_w), np.float32)
    for alpha, colour in draw(x, y, box_w, box_h):
        ps._paint(region, alpha, colour)
        total = _over(total, alpha)
    return Figure(name=name, top=top, left=left, alpha=total)


# ------------------------------------------------------------------------------------ figures


def sun(fraction: float, where=None) -> Callable:
    def make(image, size, rng) -> Figure:
        side = fraction * size

        def draw(x, y, w, h):
            c = w / 2
            rays = np.zeros(x.shape, np.float32)
            for k in range(12):
                a = 2 * np.pi * k / 12 + 0.13
                tip = np.array([c + 0.49 * w * np.cos(a), c + 0.49 * w * np.sin(a)])
                side_a, side_b = a + 0.16, a - 0.16
                base = [
                    (c + 0.28 * w * np.cos(side_a), c + 0.28 * w * np.sin(side_a)),
                    (c + 0.28 * w * np.cos(side_b), c + 0.28 * w * np.sin(side_b)),
                ]
                rays = _over(rays, _polygon(x, y, [tip, *base]))
            return [
                (rays, [0.93, 0.55, 0.10]),
                (_disc(x, y, c, c, 0.3 * w), [0.97, 0.80, 0.18]),
                (_ring(x, y, c, c, 0.18 * w, 0.02 * w + 0.6), [0.85, 0.40, 0.08]),
            ]

        return _place(image, size, rng, "sun", side, side, draw, where)

    return make


def house(fraction: float, where=None) -> Callable:
    def make(image, size, rng) -> Figure:
        w_px = fraction * size

        def draw(x, y, w, h):
            wall = _rect(x, y, 0.12 * w, 0.45 * h, 0.88 * w, h)
            roof = _polygon(x, y, [(0.0, 0.5 * h), (0.5 * w, 0.02 * h), (w, 0.5 * h)])
            door = _rect(x, y, 0.42 * w, 0.68 * h, 0.58 * w, h)
            window = _rect(x, y, 0.2 * w, 0.58 * h, 0.34 * w, 0.72 * h)
            window2 = _rect(x, y, 0.66 * w, 0.58 * h, 0.80 * w, 0.72 * h)
            return [
                (wall, [0.86, 0.72, 0.46]),
                (roof, [0.70, 0.16, 0.12]),
                (door, [0.30, 0.18, 0.10]),
                (_over(window, window2), [0.25, 0.45, 0.70]),
            ]

        return _place(image, size, rng, "house", w_px, w_px * 0.95, draw, where)

    return make


def person(fraction: float, where=None) -> Callable:
    """A standing figure: head, body, arms and legs as thick strokes, with a red scarf."""

    def make(image, size, rng) -> Figure:
        h_px = fraction * size

        def draw(x, y, w, h):
            t = 0.055 * h
            body = _stroke(x, y, [(0.5 * w, 0.24 * h), (0.5 * w, 0.6 * h)], t * 1.3)
            arms = _stroke(x, y, [(0.12 * w, 0.48 * h), (0.5 * w, 0.32 * h), (0.88 * w, 0.22 * h)], t)
            legs = _stroke(x, y, [(0.2 * w, 0.97 * h), (0.5 * w, 0.6 * h), (0.78 * w, 0.97 * h)], t)
            head = _disc(x, y, 0.5 * w, 0.12 * h, 0.1 * h)
            scarf = _stroke(x, y, [(0.36 * w, 0.25 * h), (0.64 * w, 0.25 * h), (0.7 * w, 0.36 * h)], t * 0.7)
            figure = _over(_over(body, arms), _over(legs, head))
            return [(figure, [0.14, 0.20, 0.36]), (scarf, [0.80, 0.12, 0.10])]

        return _place(image, size, rng, "person", h_px * 0.62, h_px, draw, where)

    return make


def signature(fraction: float) -> Callable:
    """A cursive signature in the lower right corner: one pen line of loops and hooks."""

    def make(image, size, rng) -> Figure:
        w_px = fraction * size
        h_px = w_px * 0.34

        def draw(x, y, w, h):
            t = np.linspace(0.0, 1.0, 160)
            loops = 7
            px = 0.04 * w + 0.9 * w * t + 0.05 * w * np.sin(2 * np.pi * loops * t)
            py = 0.5 * h - 0.32 * h * np.cos(2 * np.pi * loops * t) * (0.6 + 0.4 * np.sin(5.1 * t + 0.5))
            line = _stroke(x, y, np.stack([px, py], axis=1), 0.035 * h + 0.7)
            flourish = _stroke(x, y, [(0.1 * w, 0.9 * h), (0.55 * w, 0.8 * h), (0.95 * w, 0.88 * h)], 0.03 * h + 0.6)
            return [(_over(line, flourish), [0.55, 0.08, 0.08])]

        return _place(image, size, rng, "signature", w_px, h_px, draw, where=(0.94, 0.95))

    return make


def rings(fraction: float, where=None, name: str = "rings") -> Callable:
    def make(image, size, rng) -> Figure:
        side = fraction * size

        def draw(x, y, w, h):
            c = w / 2
            outer = _ring(x, y, c, c, 0.42 * w, 0.06 * w)
            inner = _ring(x, y, c, c, 0.2 * w, 0.05 * w)
            dot = _disc(x, y, c, c, 0.06 * w)
            return [(outer, [0.95, 0.85, 0.30]), (inner, [0.10, 0.10, 0.12]), (dot, [0.85, 0.15, 0.12])]

        return _place(image, size, rng, name, side, side, draw, where)

    return make


def star(fraction: float, colour=(0.98, 0.80, 0.15), where=None, name: str = "star") -> Callable:
    def make(image, size, rng) -> Figure:
        side = fraction * size

        def draw(x, y, w, h):
            c = w / 2
            shape = _star(x, y, c, c * 1.05, 0.5 * w, 0.2 * w)
            middle = _disc(x, y, c, c * 1.05, 0.08 * w)
            return [(shape, list(colour)), (middle, [0.75, 0.18, 0.10])]

        return _place(image, size, rng, name, side, side, draw, where)

    return make


def letter(char: str, fraction: float, colour=(0.12, 0.24, 0.55), where=None) -> Callable:
    """A block capital drawn as thick strokes (A, K or R)."""
    shapes = {
        "A": [[(0.1, 1.0), (0.5, 0.0), (0.9, 1.0)], [(0.27, 0.6), (0.73, 0.6)]],
        "K": [[(0.18, 0.0), (0.18, 1.0)], [(0.85, 0.0), (0.2, 0.6)], [(0.42, 0.42), (0.88, 1.0)]],
        "R": [
            [(0.18, 1.0), (0.18, 0.0), (0.62, 0.0), (0.8, 0.12), (0.8, 0.36), (0.62, 0.48), (0.18, 0.48)],
            [(0.5, 0.48), (0.85, 1.0)],
        ],
    }

    def make(image, size, rng) -> Figure:
        h_px = fraction * size

        def draw(x, y, w, h):
            pad = 0.08
            alpha = np.zeros(x.shape, np.float32)
            for line in shapes[char]:
                points = [((pad + (1 - 2 * pad) * u) * w, (pad + (1 - 2 * pad) * v) * h) for u, v in line]
                alpha = _over(alpha, _stroke(x, y, np.array(points), 0.07 * h))
            return [(alpha, list(colour))]

        return _place(image, size, rng, f"letter {char}", h_px * 0.8, h_px, draw, where)

    return make


#: name -> (field generator, description, figures)
PLANTS: dict[str, tuple[str, str, list[Callable]]] = {
    "sun_house": (
        "dry_brush",
        "a sun (0.22 of the width) and a house (0.35) on dry-brush streaks",
        [sun(0.22, where=(0.15, 0.12)), house(0.35, where=(0.75, 0.8))],
    ),
    "figure_hatching": ("hatching", "a person (0.3) on cross-hatching", [person(0.3, where=(0.45, 0.5))]),
    "signature_strokes": (
        "strokes",
        "a signature (0.25) in the lower right corner of pen strokes",
        [signature(0.25)],
    ),
    "rings_tiles": (
        "tiles",
        "rings (0.15 and 0.3) over tiles and grout",
        [rings(0.15, where=(0.1, 0.85), name="small rings"), rings(0.3, where=(0.7, 0.25), name="large rings")],
    ),
    "stars_dots": (
        "dots",
        "stars (0.12 and 0.2) over dots",
        [
            star(0.12, where=(0.8, 0.15), name="yellow star"),
            star(0.2, colour=(0.30, 0.70, 0.35), where=(0.25, 0.7), name="green star"),
        ],
    ),
    "letters_strokes": (
        "strokes",
        "letters A (0.1), R (0.2) and K (0.4) over pen strokes",
        [letter("A", 0.1, where=(0.1, 0.1)), letter("R", 0.2, where=(0.9, 0.2)), letter("K", 0.4, where=(0.45, 0.85))],
    ),
}
PLANTED_NAMES = tuple(PLANTS)
