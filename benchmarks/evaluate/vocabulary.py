"""Which parts of the style a texture draws on: every painted patch mapped to its nearest patch of
the style as painted, and where in the style that patch lies.

Views are orthographic albedo views of an object (``leakage.ortho_views``, one view per chart
direction, each surface point in one view at most) at the world size of one pixel of the style as
the method paints it, so a view shows the style's marks at the size they have in the painted style
(``painted_scale.py``). Each view is cut into ``PATCH`` x ``PATCH`` RGB patches on a ``VIEW_STRIDE``
grid, wholly on the object; each is matched to its nearest patch of the painted style, in any of its
8 orientations (4 quarter turns, each mirrored or not: a projection may show the style mirrored or
turned), and the centre of that style patch is kept. Nearest neighbours are searched on the
``PCA_DIMS`` principal components of the style's patches (scipy cKDTree, ``NEIGHBOURS`` candidates
re-measured in full), as ``measures.py`` does.

From the matched positions:

- **vocabulary** (``vocabulary_summary``): the style is cut into a ``GRID`` x ``GRID`` grid; cells
  more than half inside the style's subject boxes (``painting_subjects.py``) are left out, and the
  share of the matches in each kept cell gives evenness = exp(entropy) / kept cells (1: every cell
  drawn on equally, 1 / kept cells: one cell only), the share of the busiest eighth of the cells,
  of the lower half and of the top three rows;
- **reuse** (``reuse``): the most times one source patch (a matched position quantised to a cell of
  ``PATCH`` pixels) is placed, in copies (its matches times the area one match stands for, over the
  patch's own area), over the number of times the style would tile the same area (at least 1). A
  projection that tiles the style scores about 1 at any area; a painting that copies one block
  everywhere scores about the style's area over the block's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from styletex_usd.colour import luminance_float32

PATCH = 8  # patch side, painted-style pixels: about one mark of a painting at 256-384 px across
VIEW_STRIDE = 4  # view patches on this grid
STYLE_STRIDE = 2  # style patches on this grid (the matched position is known to a cell of 8 anyway)
GRID = 8
SUBJECT_CELL = 0.5  # a cell more than this share inside subject boxes is left out
PCA_DIMS = 16
NEIGHBOURS = 4
SEARCH_EPS = 1.0
TOP_ROWS = 3
ORIENTATIONS = tuple((k, f) for f in (False, True) for k in range(4))


# ------------------------------------------------------------------------------------ the grid


@dataclass(frozen=True)
class StyleCells:
    """The style's ``grid`` x ``grid`` cells and which are kept (not mostly subject)."""

    height: int
    width: int
    grid: int
    kept: np.ndarray  # (grid, grid) bool

    def bounds(self, row: int, col: int) -> tuple[int, int, int, int]:
        """(top, bottom, left, right) pixels of a cell (bottom, right exclusive)."""
        g = self.grid
        return (
            round(row * self.height / g),
            round((row + 1) * self.height / g),
            round(col * self.width / g),
            round((col + 1) * self.width / g),
        )

    def cell_of(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Flat cell index (row * grid + col) of style pixel positions (centres, float)."""
        g = self.grid
        r = np.clip(np.floor(np.asarray(rows) * g / self.height), 0, g - 1).astype(np.int64)
        c = np.clip(np.floor(np.asarray(cols) * g / self.width), 0, g - 1).astype(np.int64)
        return r * g + c


def style_cells(height: int, width: int, subjects=(), *, grid: int = GRID) -> StyleCells:
    """The grid of a style of this size, cells more than ``SUBJECT_CELL`` inside ``subjects``
    (``painting_subjects.Subject``) left out."""
    from .painting_subjects import subject_mask

    inside = subject_mask(subjects, height, width)
    kept = np.ones((grid, grid), dtype=bool)
    cells = StyleCells(height, width, grid, kept)
    for r in range(grid):
        for c in range(grid):
            top, bottom, left, right = cells.bounds(r, c)
            kept[r, c] = inside[top:bottom, left:right].mean() <= SUBJECT_CELL
    return cells


# ------------------------------------------------------------------------------------ matching


def _windows(image: np.ndarray, patch: int) -> np.ndarray:
    from numpy.lib.stride_tricks import sliding_window_view

    image = np.asarray(image, np.float32)
    return sliding_window_view(image, (patch, patch), axis=(0, 1))  # (H', W', C, p, p)


class StylePatchIndex:
    """Every ``patch`` x ``patch`` patch of the style as painted (on a ``stride`` grid) in the 8
    orientations, reduced to ``PCA_DIMS`` principal components in a search tree; built once per
    style and scale, searched by every object's views."""

    def __init__(self, style: np.ndarray, *, patch: int = PATCH, stride: int = STYLE_STRIDE, seed: int = 0) -> None:
        style = np.asarray(style, np.float32)
        self.shape = style.shape[:2]
        self.patch = patch
        windows = _windows(style, patch)[::stride, ::stride]  # (h, w, C, p, p)
        h, w = windows.shape[:2]
        rows, cols = np.mgrid[0:h, 0:w]
        centre = np.stack([rows.ravel() * stride, cols.ravel() * stride], axis=1) + (patch - 1) / 2.0
        flat = windows.reshape(h * w, *windows.shape[2:])
        vectors = []
        for k, mirrored in ORIENTATIONS:
            oriented = np.rot90(flat, k, axes=(2, 3))
            if mirrored:
                oriented = oriented[..., ::-1]
            vectors.append(oriented.reshape(len(flat), -1))
        self.vectors = np.ascontiguousarray(np.concatenate(vectors))
        self.centres = np.tile(centre, (len(ORIENTATIONS), 1))
        rng = np.random.default_rng(seed)
        sample = self.vectors[rng.choice(len(self.vectors), min(20_000, len(self.vectors)), replace=False)]
        sample = sample.astype(np.float64)
        self.mean = sample.mean(axis=0)
        _, axes = np.linalg.eigh((sample - self.mean).T @ (sample - self.mean))
        self.basis = np.ascontiguousarray(axes[:, ::-1][:, :PCA_DIMS]).astype(np.float32)
        self.tree = cKDTree((self.vectors - self.mean.astype(np.float32)) @ self.basis)
        #: A patch is textured (counts for ``reuse``) when its luminance varies at least as much as
        #: the median patch of the style's: a flat patch's nearest match is any flat place.
        self.textured_std = float(np.median(patch_contrast(self.vectors[: len(flat)])))

    def match(self, patches: np.ndarray) -> np.ndarray:
        """(N, 2) centre (row, col, painted-style pixels) of the nearest style patch of each row of
        ``patches`` (N, patch * patch * 3, laid out as the style's)."""
        if not len(patches):
            return np.zeros((0, 2))
        k = min(NEIGHBOURS, len(self.vectors))
        _, index = self.tree.query((patches - self.mean.astype(np.float32)) @ self.basis, k=k, eps=SEARCH_EPS)
        index = index.reshape(len(patches), k)
        best = np.empty(len(patches), dtype=np.int64)
        for start in range(0, len(patches), 4096):  # exact distances, in chunks
            part = index[start : start + 4096]
            d = np.linalg.norm(self.vectors[part] - patches[start : start + 4096, None, :], axis=2)
            best[start : start + 4096] = part[np.arange(len(part)), d.argmin(axis=1)]
        return self.centres[best]


def patch_contrast(patches: np.ndarray) -> np.ndarray:
    """Standard deviation of each patch's luminance (rows laid out as (3, p, p))."""
    if not len(patches):
        return np.zeros(0, np.float32)
    p = patches.reshape(len(patches), 3, -1)
    lum = luminance_float32(np.moveaxis(p, 1, -1))
    return lum.std(axis=1)


def view_patches(images, masks, *, patch: int = PATCH, stride: int = VIEW_STRIDE) -> np.ndarray:
    """(N, patch * patch * 3) patches of the views on a ``stride`` grid, each wholly in its mask."""
    from scipy.ndimage import minimum_filter

    chunks = []
    for image, mask in zip(images, masks, strict=True):
        if image.shape[0] < patch or image.shape[1] < patch:
            continue
        whole = minimum_filter(mask.astype(np.uint8), size=patch, origin=-(patch // 2), mode="constant")
        whole = whole[: image.shape[0] - patch + 1, : image.shape[1] - patch + 1].astype(bool)
        grid = np.zeros_like(whole)
        grid[::stride, ::stride] = True
        rows, cols = np.nonzero(whole & grid)
        if len(rows):
            chunks.append(_windows(image, patch)[rows, cols].reshape(len(rows), -1))
    return np.concatenate(chunks) if chunks else np.zeros((0, patch * patch * 3), np.float32)


# ------------------------------------------------------------------------------------ measures


@dataclass
class Usage:
    """Where one object's (or the style's own) painted patches come from in the style."""

    centres: np.ndarray  # (N, 2) matched positions, painted-style pixels
    area: float  # world area the views show (the weight of this object in the scene)
    style_shape: tuple[int, int]
    patch: int = PATCH
    stride: int = VIEW_STRIDE
    textured: np.ndarray | None = None  # (N,) bool: the patch varies (``StylePatchIndex.textured_std``)

    def counts(self, cells: StyleCells) -> np.ndarray:
        return np.bincount(cells.cell_of(self.centres[:, 0], self.centres[:, 1]), minlength=cells.grid**2).astype(
            np.float64
        )


def usage(index: StylePatchIndex, images, masks, area: float, *, stride: int = VIEW_STRIDE) -> Usage:
    """The matched positions of every patch of the views (``view_patches``)."""
    patches = view_patches(images, masks, patch=index.patch, stride=stride)
    textured = patch_contrast(patches) >= index.textured_std
    return Usage(index.match(patches), float(area), index.shape, index.patch, stride, textured)


def vocabulary_summary(counts: np.ndarray, cells: StyleCells) -> dict[str, float]:
    """The vocabulary measures of matches per cell (``counts``, flat, over the whole grid):

    - ``evenness``: exp(-sum_c s_c log s_c) / n over the n kept cells, s_c the share of cell c among
      the matches in kept cells;
    - ``busiest``: the summed share of the ceil(n / 8) cells with most matches;
    - ``lower_half``, ``top_rows``: the share of the kept cells of the lower half, of the top three
      rows;
    - ``subject``: the share of all matches that fell in left-out cells.
    """
    counts = np.asarray(counts, np.float64).reshape(cells.grid, cells.grid)
    total = counts.sum()
    kept = counts[cells.kept]
    n = int(cells.kept.sum())
    out = {"evenness": math.nan, "busiest": math.nan, "lower_half": math.nan, "top_rows": math.nan}
    out["subject"] = float(1.0 - kept.sum() / total) if total > 0 else math.nan
    out["cells"] = float(n)
    if kept.sum() <= 0 or n == 0:
        return out
    share = counts / kept.sum()
    s = share[cells.kept]
    nz = s[s > 0]
    out["evenness"] = float(np.exp(-(nz * np.log(nz)).sum()) / n)
    out["busiest"] = float(np.sort(s)[::-1][: math.ceil(n / 8)].sum())
    rows = np.repeat(np.arange(cells.grid)[:, None], cells.grid, axis=1)
    out["lower_half"] = float(share[cells.kept & (rows >= cells.grid // 2)].sum())
    out["top_rows"] = float(share[cells.kept & (rows < TOP_ROWS)].sum())
    return out


def pooled_shares(usages: list[Usage], cells: StyleCells) -> np.ndarray:
    """The scene's matches per cell: each object's shares (over all its matches) weighted by the
    area its views show, so an object counts by its visible area whatever the patch count."""
    total = np.zeros(cells.grid**2)
    weight = 0.0
    for u in usages:
        c = u.counts(cells)
        if c.sum() > 0 and u.area > 0:
            total += u.area * c / c.sum()
            weight += u.area
    return total / weight if weight > 0 else total


def reuse(u: Usage) -> dict[str, float]:
    """The most-used source patch of one object's views:

        copies_q = n_q * stride^2 / patch^2      (textured matches in cell q of patch x patch style
                                                  pixels, each standing for stride^2 view pixels)
        tilings  = N * stride^2 / (H * W)        (N matches: the views' area in style images)
        reuse    = max_q copies_q / max(1, tilings)

    Only textured patches count in n_q (a flat patch's nearest match is any flat place of the
    style, so flat patches pile onto one). ``max_copies`` (a projection at the same scale gives
    about max(1, tilings), the times the style tiles the area) and ``reuse`` (about 1 for a tiling
    at any area)."""
    textured = u.textured if u.textured is not None else np.ones(len(u.centres), bool)
    if not textured.any():
        return {"max_copies": math.nan, "tilings": 0.0, "reuse": math.nan}
    h, w = u.style_shape
    q = np.floor(u.centres[textured] / u.patch).astype(np.int64)
    key = q[:, 0] * (w // u.patch + 2) + q[:, 1]
    n_q = np.bincount(key - key.min()).max()
    copies = n_q * u.stride**2 / u.patch**2
    tilings = len(u.centres) * u.stride**2 / (h * w)
    return {"max_copies": float(copies), "tilings": float(tilings), "reuse": float(copies / max(1.0, tilings))}


def style_usage(index: StylePatchIndex, style: np.ndarray, *, stride: int = VIEW_STRIDE) -> Usage:
    """The painted style matched against itself: the reference every method's usage is read
    beside (its evenness is near 1 and its reuse near 1 but for the style's own near-repeats)."""
    h, w = style.shape[:2]
    return usage(index, [style], [np.ones((h, w), bool)], float(h * w), stride=stride)
