"""Generate the bundled style reference images, procedurally and deterministically.

    python examples/make_styles.py [OUTDIR]     (default: examples/styles)

Each image is painted from a seeded ``numpy.random.default_rng`` (no global RNG state), so rerunning
writes the same pixels; they are the project's own and free of any licence. ``styles.json`` beside
them gives each image's content description (the paper's y_ref: what the reference depicts, which
ODCR removes from the style embedding).

- ``ink.png``: ink wash: dark, elongated, tapering brush strokes with dry-brush streaks and a few
  diluted grey washes, on warm off-white paper;
- ``mosaic.png``: colorful irregular (Voronoi) tiles with light grout lines;
- ``impasto.png``: short dabs of saturated color following a flow field, with a relief highlight
  (impressionist impasto).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from styletex_usd.io.atomic import atomic_path, write_text_atomic

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "styles"
SIZE = 512

CONTENT = {
    "ink.png": "abstract black ink brush strokes on paper",
    "mosaic.png": "a tiled mosaic pattern",
    "impasto.png": "abstract thick paint dabs on canvas",
}


def smooth_noise(rng: np.random.Generator, size: int, sigma: float, channels: int = 1) -> np.ndarray:
    """Gaussian-filtered white noise rescaled to [-1, 1]: blotches about ``sigma`` pixels wide."""
    # Wide blotches are filtered on a coarse grid and upsampled: the same look, a fraction of the cost.
    factor = max(1, int(sigma // 4))
    coarse = -(-size // factor)
    noise = rng.standard_normal((coarse, coarse, channels))
    noise = ndimage.gaussian_filter(noise, sigma=(sigma / factor, sigma / factor, 0), mode="wrap")
    if factor > 1:
        noise = ndimage.zoom(noise, (factor, factor, 1), order=3, mode="grid-wrap")[:size, :size]
    noise /= np.abs(noise).max() + 1e-12
    return noise if channels > 1 else noise[..., 0]


def smoothstep(edge0: float, edge1, x):
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


# ------------------------------------------------------------------------------------ ink wash


def paper(rng: np.random.Generator, size: int) -> np.ndarray:
    base = np.array([0.945, 0.91, 0.83])
    blotch = 0.025 * smooth_noise(rng, size, 40.0)
    grain = 0.018 * smooth_noise(rng, size, 0.8)
    fibres = 0.012 * ndimage.gaussian_filter(rng.standard_normal((size, size)), sigma=(0.6, 5.0))
    return np.clip(base[None, None, :] + (blotch + grain + fibres)[..., None], 0.0, 1.0)


def brush_path(rng: np.random.Generator, size: int, length: float) -> np.ndarray:
    """A gently curving stroke: integrate a slowly turning heading."""
    steps = 160
    start = rng.uniform(0.05 * size, 0.95 * size, 2)
    heading = rng.uniform(0, 2 * np.pi)
    turn = rng.normal(0.0, 1.6) / steps + rng.normal(0, 0.004, steps).cumsum() / 4
    angles = heading + np.cumsum(turn)
    step = length / steps
    offsets = np.cumsum(np.stack([np.cos(angles), np.sin(angles)], 1) * step, axis=0)
    return start + offsets


def ink_stroke(
    canvas_ink: np.ndarray, rng: np.random.Generator, path: np.ndarray, width: float, density: float, dryness: float
) -> None:
    """Add one stroke's ink density to ``canvas_ink`` (H, W), bristle streaks included."""
    size = canvas_ink.shape[0]
    lo = np.floor(path.min(0) - width - 3).astype(int).clip(0, size - 1)
    hi = np.ceil(path.max(0) + width + 3).astype(int).clip(0, size - 1)
    if np.any(hi <= lo):
        return
    ys, xs = np.mgrid[lo[1] : hi[1] + 1, lo[0] : hi[0] + 1]
    pix = np.stack([xs.ravel(), ys.ravel()], 1).astype(np.float64)
    dist, nearest = cKDTree(path).query(pix)
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True) + 1e-12
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], 1)
    t = nearest / (len(path) - 1)
    across = np.einsum("ij,ij->i", pix - path[nearest], normal[nearest])
    # Pressure: the brush lands, swells, and lifts off to a point.
    profile = width * np.clip(np.sin(np.pi * np.clip(t * 1.05, 0, 1)) ** 0.6, 0.05, 1.0)
    coverage = smoothstep(1.0, 0.75, np.abs(across) / profile)
    # Ends of the path: round off where the nearest sample is the first or last one.
    coverage *= smoothstep(1.0, 0.6, dist / profile)
    # Dry brush: bristle streaks across the stroke, more gaps towards its tail.
    bristles = rng.uniform(0.0, 1.0, 48)
    bristles = ndimage.gaussian_filter1d(bristles, 0.7)
    bristles = (bristles - bristles.min()) / (np.ptp(bristles) + 1e-12)
    lane = np.clip(((across / profile) + 1.0) / 2.0 * 47, 0, 47).astype(int)
    gap = smoothstep(0.25, 1.0, t) * dryness
    coverage *= smoothstep(gap - 0.08, gap + 0.08, bristles[lane])
    local = canvas_ink[lo[1] : hi[1] + 1, lo[0] : hi[0] + 1]
    local += (density * coverage).reshape(local.shape)


def make_ink(seed: int = 11, size: int = SIZE) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = paper(rng, size)
    wash = np.zeros((size, size))
    for _ in range(7):  # diluted grey washes first, wide and soft
        ink_stroke(
            wash,
            rng,
            brush_path(rng, size, rng.uniform(180, 420)),
            rng.uniform(14, 30),
            rng.uniform(0.18, 0.32),
            dryness=0.3,
        )
    wash = ndimage.gaussian_filter(wash, 2.5)
    ink = np.zeros((size, size))
    for _ in range(26):  # then the dark strokes, thin to bold
        width = float(rng.choice([rng.uniform(2.0, 5.0), rng.uniform(6.0, 16.0)], p=[0.45, 0.55]))
        ink_stroke(
            ink,
            rng,
            brush_path(rng, size, rng.uniform(120, 460)),
            width,
            rng.uniform(0.75, 1.0),
            dryness=rng.uniform(0.2, 0.85),
        )
    ink = ndimage.gaussian_filter(ink, 0.7)  # a little bleed into the paper fibres
    ink_color = np.array([0.07, 0.065, 0.07])
    for layer, color in ((wash, np.array([0.35, 0.34, 0.36])), (ink, ink_color)):
        alpha = 1.0 - np.exp(-2.2 * layer)  # overlapping ink darkens, never past the ink's tone
        img = img * (1.0 - alpha[..., None]) + color * alpha[..., None]
    return np.clip(img, 0.0, 1.0)


# ------------------------------------------------------------------------------------- mosaic


PALETTE = np.array(
    [
        [0.78, 0.30, 0.18],  # terracotta
        [0.12, 0.30, 0.66],  # cobalt
        [0.15, 0.62, 0.62],  # turquoise
        [0.88, 0.66, 0.18],  # ochre
        [0.92, 0.89, 0.80],  # bone white
        [0.62, 0.10, 0.14],  # deep red
        [0.25, 0.52, 0.24],  # green
        [0.95, 0.82, 0.45],  # straw
    ]
)


def make_mosaic(seed: int = 23, size: int = SIZE, cells: int = 26) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pitch = size / cells
    gx, gy = np.meshgrid(np.arange(cells), np.arange(cells))
    centres = (np.stack([gx.ravel(), gy.ravel()], 1) + 0.5 + rng.uniform(-0.38, 0.38, (cells * cells, 2))) * pitch
    ys, xs = np.mgrid[0:size, 0:size]
    pix = np.stack([xs.ravel(), ys.ravel()], 1) + 0.5
    dist, index = cKDTree(centres).query(pix, k=2)
    d1, d2, i1 = dist[:, 0], dist[:, 1], index[:, 0]
    # Colors come in drifting zones (a mosaic is laid out by hand, not at random).
    zone = smooth_noise(rng, size, 50.0, channels=2)
    cx = np.clip(centres[:, 0].astype(int), 0, size - 1)
    cy = np.clip(centres[:, 1].astype(int), 0, size - 1)
    zone_at = zone[cy, cx]
    pick = (np.floor((zone_at[:, 0] + 1.0) * 2.0) * 2 + (zone_at[:, 1] > 0)).astype(int)
    pick = np.where(rng.uniform(size=len(centres)) < 0.35, rng.integers(0, len(PALETTE), len(centres)), pick)
    tile_color = PALETTE[pick % len(PALETTE)] * rng.uniform(0.85, 1.1, (len(centres), 1))
    color = tile_color[i1]
    # Glaze: each tile is a little lighter towards one corner, with a fine crackle.
    tilt = rng.normal(0, 1, (len(centres), 2))
    tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
    shade = 1.0 + 0.08 * np.einsum("ij,ij->i", (pix - centres[i1]) / pitch, tilt[i1])
    color = color * shade[:, None]
    grout_width = 2.2 + 0.8 * smooth_noise(rng, size, 6.0).ravel()
    tile_mask = smoothstep(grout_width - 0.6, grout_width + 0.6, d2 - d1)
    grout = np.array([0.74, 0.72, 0.68]) + 0.05 * smooth_noise(rng, size, 1.0).ravel()[:, None]
    img = color * tile_mask[:, None] + grout * (1.0 - tile_mask[:, None])
    img = img.reshape(size, size, 3) + 0.015 * smooth_noise(rng, size, 0.7)[..., None]
    return np.clip(img, 0.0, 1.0)


# ------------------------------------------------------------------------------------ impasto


def hsv_to_rgb(h, s, v):
    h = np.mod(h, 1.0) * 6.0
    i = np.floor(h).astype(int) % 6
    f = h - np.floor(h)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    table = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)]
    out = np.zeros((*np.shape(h), 3))
    for k, (r, g, b) in enumerate(table):
        sel = i == k
        out[sel] = np.stack(
            [
                np.broadcast_to(r, np.shape(h))[sel],
                np.broadcast_to(g, np.shape(h))[sel],
                np.broadcast_to(b, np.shape(h))[sel],
            ],
            -1,
        )
    return out


def make_impasto(seed: int = 37, size: int = SIZE, dabs: int = 4200) -> np.ndarray:
    import colorsys

    rng = np.random.default_rng(seed)
    half = 22  # a dab's window; the canvas is padded by it so dabs can overhang the picture's edge
    full = size + 2 * half
    # A loose color field (cool water/sky zones, warm light zones) and a flow field to follow.
    hue_field = 0.56 + 0.14 * smooth_noise(rng, full, 55.0)
    warm = smooth_noise(rng, full, 40.0) > 0.25
    hue_field = np.where(warm, 0.12 + 0.06 * smooth_noise(rng, full, 30.0), hue_field)
    flow = np.pi * smooth_noise(rng, full, 70.0)
    img = hsv_to_rgb(hue_field, np.full_like(hue_field, 0.5), np.full_like(hue_field, 0.62))
    height = np.zeros((full, full))
    grids = {r: np.mgrid[-r : r + 1, -r : r + 1].astype(np.float64) for r in range(8, half + 1)}
    for _ in range(dabs):
        iy, ix = (int(v) for v in rng.uniform(half, size + half, 2))
        angle = flow[iy, ix] + rng.normal(0, 0.3)
        length, width = rng.uniform(9.0, 20.0), rng.uniform(3.5, 7.0)
        reach = min(half, int(np.ceil(length * 1.1)) + 1)  # the dab, wobble included, fits in here
        yy, xx = grids[reach]
        cos, sin = np.cos(angle), np.sin(angle)
        u = (xx * cos + yy * sin) / length
        v = (yy * cos - xx * sin) / width
        wobble = 1.0 + 0.15 * np.sin(u * 5.0 + rng.uniform(0, 6.3))
        mask = smoothstep(1.0, 0.8, u * u + (v * wobble) ** 2)
        hue = hue_field[iy, ix] + rng.normal(0, 0.035)
        if rng.uniform() < 0.12:  # complementary accents: impressionists break color
            hue += 0.5
        rgb = np.array(colorsys.hsv_to_rgb(hue % 1.0, rng.uniform(0.55, 0.88), rng.uniform(0.68, 0.98)))
        # Bristle streaks along the dab carry a little lighter and darker paint.
        streak = 1.0 + 0.12 * np.sin(v * 9.0 + rng.uniform(0, 6.3))
        window = (slice(iy - reach, iy + reach + 1), slice(ix - reach, ix + reach + 1))
        m3 = mask[..., None]
        img[window] = img[window] * (1.0 - m3) + (rgb * streak[..., None]) * m3
        # Paint piles up in ridges along the dab and thickest where the brush lifted off.
        ridge = mask * (0.7 + 0.3 * np.cos(v * 9.0)) * (0.6 + 0.4 * np.clip(u + 0.5, 0, 1))
        height[window] = height[window] * (1.0 - mask) + 3.0 * ridge
    gy, gx = np.gradient(ndimage.gaussian_filter(height, 0.7))
    light = gy * 0.7 - gx * 0.7  # relief lit from the top-left
    img = img * np.clip(1.0 + 0.55 * light, 0.55, 1.6)[..., None] + 0.12 * np.clip(light, 0, None)[..., None]
    return np.clip(img[half : half + size, half : half + size], 0.0, 1.0)


# -------------------------------------------------------------------------------------- output


def write_png(path: Path, rgb: np.ndarray) -> None:
    import OpenImageIO as oiio

    pixels = np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)
    with atomic_path(path) as tmp:
        spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, oiio.UINT8)
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OSError(f"cannot write @{path}@: {oiio.geterror()}")
        out.write_image(pixels)
        out.close()


MAKERS = {"ink.png": make_ink, "mosaic.png": make_mosaic, "impasto.png": make_impasto}


def generate(out_dir: Path = DEFAULT_OUT) -> list[Path]:
    out_dir = Path(out_dir)
    written = []
    for name, make in MAKERS.items():
        write_png(out_dir / name, make())
        written.append(out_dir / name)
    catalogue = {name: {"content": CONTENT[name]} for name in MAKERS}
    write_text_atomic(out_dir / "styles.json", json.dumps(catalogue, indent=2, sort_keys=True) + "\n")
    written.append(out_dir / "styles.json")
    return written


def main(argv: list[str]) -> int:
    for path in generate(Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
