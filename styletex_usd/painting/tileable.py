"""A tileable painting for a surface too large for one texture at the scene's density (a ground
plane): one periodic piece of quilted style, repeated through UVs in tile units
(``geometry/tiled_uv.py``, wrap "repeat"), so the marks keep the scene's world scale and the style's
palette on the whole surface for the texels of one prop.

The piece is made in two steps, without changing quilting itself:

1. quilt a canvas of n x n blocks (``quilting.quilt``), where n blocks of the quilting grid span the
   repeat's width at the painting density;
2. wrap it around: the last row of blocks, then the last column, is placed again, each block chosen
   (``quilting.block_errors``) to agree with what lies on every side of it *modulo the period*, the
   first row and column included, and kept only inside the minimum-error cuts through those
   overlaps (``quilting.cut_mask``), so the piece's right edge runs on into its left edge and its
   bottom into its top along cuts where the pixels already agree.

The texture is the piece read at its texel centres with wrap-around (bilinear). n is rounded, so one
repeat holds the piece stretched by at most half a block's step over its width (a few per cent).

The subject guard applies as on every other object (``guard.fitted_guard``): quilting's blocks keep
it whole, and the re-placed blocks of step 2 never come from a source position it forbids, so a
ground plane shows the style's marks and never its subject.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..geometry.texture_layout import TextureLayout
from .guard import SubjectGuard, fitted_guard
from .quilting import QuiltConfig, block_errors, cut_mask, quilt
from .resample import shrink
from .result import MIN_BLOCK, Painting
from .uniqueness import analyse_style_cached

#: Blocks across one repeat at least: fewer and the wrapped last blocks would overlap the first ones.
MIN_BLOCKS = 3


def paint_tileable(
    style: np.ndarray, *, style_scale: float, layout: TextureLayout, config, seed: int, uniqueness=None
):
    """The one texture of a "tiled" layout (``config`` is the painter's ``PainterConfig``;
    ``uniqueness`` the style's ``analyse_style``, computed here when the guard is on and it is not
    given)."""
    tile = layout.tiles[0]
    side, repeat = tile.side, layout.tile_world
    rng = np.random.default_rng(seed)
    style_density = style.shape[1] / style_scale
    density = min(style_density, config.style_pixels / style_scale, config.texel_fraction * side / repeat)
    painted = shrink(style, density / style_density) if density < style_density else style
    block = min(max(MIN_BLOCK, round(config.block * painted.shape[1])), *painted.shape[:2])
    guard = None
    if config.subject_guard:
        uniqueness = uniqueness if uniqueness is not None else analyse_style_cached(style)
        guard, block = fitted_guard(uniqueness, painted.shape[:2], block, min_block=MIN_BLOCK)
    quilt_config = QuiltConfig(
        block=block, overlap=config.overlap, tolerance=config.tolerance, feather=config.feather, balance=config.balance
    )
    step = block - quilt_config.overlap_px
    blocks = max(MIN_BLOCKS, round(repeat * density / step))
    piece = periodic_quilt(painted, blocks, quilt_config, rng, guard=guard)
    rgb = sample_periodic(piece, side)
    stats = {
        "charts": 0.0,
        "density": float(density),
        "style_density": float(style_density),
        "block": float(block),
        "period_px": float(piece.shape[0]),
        "repeat": float(repeat),
    }
    if guard is not None:
        stats["guarded_windows"] = float(len(guard.windows))
    return Painting(rgb, stats)


def periodic_quilt(
    style: np.ndarray, blocks: int, config: QuiltConfig, rng: np.random.Generator, *, guard: SubjectGuard | None = None
) -> np.ndarray:
    """(P, P, 3) float32, P = ``blocks`` quilting steps, whose right edge continues into its left
    and its bottom into its top (see the module docstring); no block from a position ``guard``
    forbids."""
    if blocks < 2:
        raise ValueError(f"blocks = {blocks}: a periodic piece needs 2 or more blocks across")
    block, overlap = config.block, config.overlap_px
    step = block - overlap
    period = blocks * step
    piece = quilt(style, period + overlap, period + overlap, config, rng, guard=guard)[:period, :period].copy()
    valid = (style.shape[0] - block + 1, style.shape[1] - block + 1)
    forbidden = guard.forbidden(block, valid) if guard is not None else None
    last = blocks - 1
    # The last row (its blocks left to right, the corner excepted), then the last column, top to bottom.
    sites = [(last, bx) for bx in range(last)] + [(by, last) for by in range(blocks)]
    for by, bx in sites:
        rows = (by * step + np.arange(block)) % period
        cols = (bx * step + np.arange(block)) % period
        sides = {
            "left": bx > 0 or by == last,
            "top": by > 0,
            "right": bx == last,
            "bottom": by == last,
        }
        if by == last and bx == 0:
            sides["left"] = False  # its left neighbour (the corner) is placed after it
        _place(piece, style, rows, cols, sides, config, rng, forbidden)
    return piece


def _place(piece, style, rows, cols, sides, config: QuiltConfig, rng, forbidden=None) -> None:
    """Choose and paste one block at ``rows`` x ``cols`` of ``piece`` (indices taken modulo the
    period) agreeing with the pixels on each side in ``sides``, never from a ``forbidden`` source
    position."""
    block, overlap = config.block, config.overlap_px
    window = piece[np.ix_(rows, cols)]
    mask = np.zeros((block, block), bool)
    mask[:, :overlap] |= sides["left"]
    mask[:overlap, :] |= sides["top"]
    mask[:, block - overlap :] |= sides["right"]
    mask[block - overlap :, :] |= sides["bottom"]
    err = block_errors(style, window, mask)
    if forbidden is not None:
        err[forbidden] = np.inf
    best = float(err.min())
    choices = np.flatnonzero(err.ravel() <= best * (1.0 + config.tolerance) + 1e-12)
    sy, sx = divmod(int(choices[rng.integers(choices.size)]), err.shape[1])
    new = style[sy : sy + block, sx : sx + block].astype(np.float32)
    diff = ((window.astype(np.float64) - new) ** 2).sum(-1)
    keep = np.ones((block, block), bool)
    if sides["left"] or sides["top"]:
        keep &= cut_mask(diff, overlap, left=sides["left"], top=sides["top"])
    if sides["right"] or sides["bottom"]:
        keep &= cut_mask(diff[::-1, ::-1], overlap, left=sides["right"], top=sides["bottom"])[::-1, ::-1]
    piece[np.ix_(rows, cols)] = _feathered(window, new, keep, config.feather)


def _feathered(old: np.ndarray, new: np.ndarray, keep_new: np.ndarray, feather: int) -> np.ndarray:
    """New pixels inside the cuts, old ones outside, the first ``feather`` new pixels from a cut
    mixed linearly with the old."""
    if not feather or keep_new.all():
        return np.where(keep_new[..., None], new, old)
    alpha = np.minimum(1.0, ndimage.distance_transform_edt(keep_new) / (feather + 1)).astype(np.float32)
    return alpha[..., None] * new + (1.0 - alpha[..., None]) * old


def sample_periodic(piece: np.ndarray, side: int) -> np.ndarray:
    """(side, side, 3) float32: the periodic ``piece`` read at the texel centres of one period,
    bilinear with wrap-around (texel i of ``side`` sits at piece pixel (i + 0.5) * P / side - 0.5)."""
    period = piece.shape[0]
    at = (np.arange(side) + 0.5) * period / side - 0.5
    i0 = np.floor(at).astype(np.int64)
    f = (at - i0).astype(np.float32)
    lo, hi = i0 % period, (i0 + 1) % period
    rows = piece[lo] * (1 - f)[:, None, None] + piece[hi] * f[:, None, None]
    out = rows[:, lo] * (1 - f)[None, :, None] + rows[:, hi] * f[None, :, None]
    return np.clip(out, 0.0, 1.0).astype(np.float32)
