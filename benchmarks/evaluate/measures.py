"""Quality measures of textured objects against their style image. LOWER IS BETTER for every one.

Most measures compare held-out views (a list of (H, W, 3) sRGB images and their (H, W) bool masks;
several views pool into one number) with the style image. Only ``seam_score`` reads the mesh and its
texture instead. A texture carries the style at the scale its method chose (a world scale, a UV
scale), so the views show the style's marks at some unknown size: ``match_style_scale`` finds the
downscale of the style whose patches are nearest the views' (the minimum of ``patch_distance`` over
``STYLE_SCALES``), and the other view measures compare with the style at that scale. A view pixel is
judged only inside its mask, away from the silhouette (masks are eroded by what each measure's
filters reach), so the background and the object's outline never count as marks.

Everything random (patch subsets, k-means) is drawn from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Sequence

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from styletex_usd.colour import luminance_float32 as luminance
from styletex_usd.parallel import one_thread

from .imageops import rescale, srgb_to_lab
from .seam_measure import seam_score  # noqa: F401 (the table's seam column, kept importable from here)

#: Downscales of the style tried by ``match_style_scale``: a texture can show the style's marks at
#: their size in the image or smaller (an object seen whole in a view of a few hundred pixels).
STYLE_SCALES = (1.0, 0.7071, 0.5, 0.3536, 0.25)

PATCH = 7  # patch side of the bidirectional similarity (Simakov et al. 2008)
PCA_DIMS = 12  # 0.5% above the exact nearest distances on ink, at a third of the time of 16
TREE_PATCHES = 60_000  # patches a nearest-neighbour tree holds at most
QUERY_PATCHES = 3_000  # patches looked up on each side
NEIGHBOURS = 4  # candidates found in the reduced space, of which the nearest in full is kept
# Approximate search (a found neighbour within 1 + eps of the true one in the reduced space): 10x
# faster, and each candidate is then measured exactly.
SEARCH_EPS = 1.0

TENSOR_SIGMA = 2.0  # pixels: the window of the structure tensor
EDGE_PERCENTILE = 80.0  # edge pixels: gradient magnitude in the top fifth of the image's
GHOST_SIGMA = 3.0  # pixels: the window in which two crossing marks are seen together
TWO_ORIENTATIONS = 0.5  # coherence below this at an edge pixel: lambda2 > lambda1 / 3
PALETTE_COLOURS = 16
REPEAT_PATCH = 15  # patch side of the repetition measure: a whole mark, not a piece of a stroke
REPEAT_RELATIVE = 0.25  # a duplicate: distance below this fraction of the patch's own contrast

Images = Sequence[np.ndarray]
Masks = Sequence[np.ndarray] | None


# ------------------------------------------------------------------------------------ building blocks


def _one_thread(measure):
    """Compute ``measure`` with one BLAS/OpenMP/torch thread: its small eigendecompositions and
    products measured two to four times slower with two threads on a busy 2-core machine, and one
    thread gives the same bits on any machine."""

    @functools.wraps(measure)
    def wrapped(*args, **kwargs):
        with one_thread():
            return measure(*args, **kwargs)

    return wrapped


_STYLE_CACHE: dict[tuple, object] = {}
_STYLE_CACHE_SIZE = 64


def _of_style(kind: str, style: np.ndarray, key, compute):
    """What a measure computes of the style alone (its patches, palette, edge statistics), computed
    once per style image and parameters: a benchmark measures many objects and methods against one
    style. Keyed by the image's bytes, so a changed image is never served a stale value."""
    style = np.ascontiguousarray(style)
    digest = hashlib.sha1(style.tobytes()).hexdigest()
    entry = (kind, digest, style.shape, style.dtype.str, key)
    if entry not in _STYLE_CACHE:
        if len(_STYLE_CACHE) >= _STYLE_CACHE_SIZE:
            _STYLE_CACHE.pop(next(iter(_STYLE_CACHE)))
        _STYLE_CACHE[entry] = compute()
    return _STYLE_CACHE[entry]


def _masks(images: Images, masks: Masks) -> list[np.ndarray]:
    if masks is None:
        return [np.ones(im.shape[:2], dtype=bool) for im in images]
    if len(masks) != len(images):
        raise ValueError(f"{len(images)} views but {len(masks)} masks")
    return [np.asarray(m, dtype=bool) for m in masks]


def _erode(mask: np.ndarray, radius: int) -> np.ndarray:
    """The pixels whose (2 radius + 1)^2 square lies inside the mask and the image."""
    if radius <= 0:
        return mask.copy()
    structure = np.ones((2 * radius + 1, 2 * radius + 1), dtype=bool)
    return ndimage.binary_erosion(mask, structure=structure, border_value=0)


def _patch_positions(masks: list[np.ndarray], side: int) -> list[np.ndarray]:
    """Per image, the (row, col) of every patch's top-left corner whose patch lies in the mask."""
    r = side // 2
    out = []
    for mask in masks:
        centres = _erode(mask, r)
        rows, cols = np.nonzero(centres)
        out.append(np.stack([rows - r, cols - r], axis=1))
    return out


def _gather(images: Images, positions: list[np.ndarray], side: int, channels_last: bool = True) -> np.ndarray:
    """(N, side * side * C) float32 vectors of the patches at ``positions`` (per image)."""
    from numpy.lib.stride_tricks import sliding_window_view

    chunks = []
    for image, pos in zip(images, positions, strict=True):
        if not len(pos):
            continue
        image = np.asarray(image, dtype=np.float32)
        if image.ndim == 2:
            image = image[..., None]
        windows = sliding_window_view(image, (side, side), axis=(0, 1))  # (H', W', C, side, side)
        chunks.append(windows[pos[:, 0], pos[:, 1]].reshape(len(pos), -1))
    if not chunks:
        return np.zeros((0, side * side * (images[0].shape[2] if images[0].ndim == 3 else 1)), np.float32)
    return np.concatenate(chunks)


def _subset(positions: list[np.ndarray], limit: int, rng: np.random.Generator) -> list[np.ndarray]:
    """At most ``limit`` positions over all images, chosen uniformly (sorted, per image)."""
    counts = [len(p) for p in positions]
    total = sum(counts)
    if total <= limit:
        return positions
    keep = np.zeros(total, dtype=bool)
    keep[rng.choice(total, limit, replace=False)] = True
    out, start = [], 0
    for p, n in zip(positions, counts, strict=True):
        out.append(p[keep[start : start + n]])
        start += n
    return out


class _PatchSet:
    """Patches of some images: all of them (up to ``TREE_PATCHES``) to be searched, and a subset of
    those (``QUERY_PATCHES``) to search with. Identical inputs give identical sets.

    The searched set holds each distinct patch once: flat paper gives thousands of identical
    patches, which a k-d tree cannot split (one huge leaf every query then scans); a duplicate
    changes no nearest distance. The queries keep them, so paper counts as often as it occurs."""

    def __init__(self, images: Images, masks: list[np.ndarray], side: int, seed: int) -> None:
        positions = _patch_positions(masks, side)
        patches = _gather(images, _subset(positions, TREE_PATCHES, np.random.default_rng(seed)), side)
        rng = np.random.default_rng(seed + 1)
        count = min(QUERY_PATCHES, len(patches))
        self.queries = patches[np.sort(rng.choice(len(patches), count, replace=False))] if count else patches
        self.all = _distinct_rows(patches)


def _distinct_rows(rows: np.ndarray) -> np.ndarray:
    """The rows of ``rows`` without exact repeats, in their first order."""
    if not len(rows):
        return rows
    rows = np.ascontiguousarray(rows)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first = np.unique(keys, return_index=True)
    return rows[np.sort(first)]


def _nearest_distance(
    queries: np.ndarray, targets: np.ndarray, tree: cKDTree, basis: np.ndarray, mean: np.ndarray
) -> np.ndarray:
    """Per query, the full-space distance to its nearest target, searched among the ``NEIGHBOURS``
    nearest in the PCA-reduced space (``tree`` holds the targets reduced by ``basis``)."""
    k = min(NEIGHBOURS, len(targets))
    _, index = tree.query((queries - mean) @ basis, k=k, eps=SEARCH_EPS)
    index = index.reshape(len(queries), k)
    exact = np.linalg.norm(targets[index] - queries[:, None, :], axis=2)
    return exact.min(axis=1)


def _pca_basis(a: np.ndarray, b: np.ndarray, dims: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``dims`` principal axes (D, dims) of the rows of a and b together, and their mean; from
    the D x D covariance (an eigendecomposition far cheaper than an SVD of the samples)."""
    sample = np.concatenate([a, b]).astype(np.float64)
    mean = sample.mean(axis=0)
    centred = sample - mean
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return np.ascontiguousarray(vectors[:, ::-1][:, :dims]).astype(np.float32), mean.astype(np.float32)


# ------------------------------------------------------------------------------------ patches


@_one_thread
def patch_distances(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> tuple[float, float]:
    """(coherence, completeness) of the bidirectional similarity (Simakov et al. 2008) between the
    views and ``style`` as given (no rescaling), on 7x7 RGB patches:

        coherence    = mean over view patches p  of min over style patches q ||p - q|| / sqrt(D)
        completeness = mean over style patches q of min over view patches p  ||p - q|| / sqrt(D)

    D = 7 * 7 * 3: a per-value RMS distance in sRGB [0, 1]. Coherence is low when every part of the
    views looks like some part of the style (nothing foreign); completeness when every part of the
    style shows up somewhere in the views (nothing missing: a texture of paper alone has fine
    coherence and poor completeness). Each side is searched whole (up to 60,000 patches, a seeded
    uniform subset beyond), with 3,000 seeded queries from the other; nearest neighbours are found
    on the 12 principal components of the style's patches (scipy cKDTree, approximate search, 4
    candidates) and measured in full.
    """
    return _bidirectional(images, masks, style, (1.0,), seed)[0]


class _StylePatches:
    """The style's patches at each scale, reduced to the principal components of all of them
    together and put in search trees: built once per style, searched by every object's views."""

    def __init__(self, style: np.ndarray, scales: tuple[float, ...], seed: int) -> None:
        self.sets = []
        for scale in scales:
            scaled = rescale(style, scale)
            self.sets.append(_PatchSet([scaled], [np.ones(scaled.shape[:2], bool)], PATCH, seed))
        queries = np.concatenate([ps.queries for ps in self.sets])
        self.basis, self.mean = _pca_basis(queries, queries[:0], PCA_DIMS)
        self.trees = [cKDTree((ps.all - self.mean) @ self.basis) for ps in self.sets]


def _bidirectional(
    images: Images, masks: Masks, style: np.ndarray, scales: tuple[float, ...], seed: int
) -> list[tuple[float, float]]:
    """(coherence, completeness) of the views against the style at each of ``scales``."""
    ref = _of_style("patches", style, (scales, seed), lambda: _StylePatches(style, scales, seed))
    views = _PatchSet(images, _masks(images, masks), PATCH, seed)
    if not len(views.all):
        return [(float("nan"), float("nan"))] * len(scales)
    view_tree = cKDTree((views.all - ref.mean) @ ref.basis)
    norm = np.sqrt(views.all.shape[1])
    out = []
    for patches, tree in zip(ref.sets, ref.trees, strict=True):
        coherence = _nearest_distance(views.queries, patches.all, tree, ref.basis, ref.mean).mean() / norm
        completeness = _nearest_distance(patches.queries, views.all, view_tree, ref.basis, ref.mean).mean() / norm
        out.append((float(coherence), float(completeness)))
    return out


@_one_thread
def match_style_scale(
    images: Images, masks: Masks, style: np.ndarray, *, scales: Sequence[float] = STYLE_SCALES, seed: int = 0
) -> tuple[float, float]:
    """(scale, patch distance): the downscale of ``style`` whose patches are nearest the views', and
    the distance there (``patch_distance``'s value)."""
    scales = tuple(float(s) for s in scales)
    values = [0.5 * (c + k) for c, k in _bidirectional(images, masks, style, scales, seed)]
    best = int(np.nanargmin(values)) if not np.all(np.isnan(values)) else 0
    return scales[best], float(values[best])


def patch_distance(
    images: Images, masks: Masks, style: np.ndarray, *, scales: Sequence[float] = STYLE_SCALES, seed: int = 0
) -> float:
    """Bidirectional patch distance, (coherence + completeness) / 2 (``patch_distances``), at the
    style scale where it is lowest among ``scales`` (the style's marks compared at the size the
    views show them). 0: every view patch is a style patch and the other way round."""
    return match_style_scale(images, masks, style, scales=scales, seed=seed)[1]


# ------------------------------------------------------------------------------------ gradients


def _gradients(image: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Luminance gradients (Sobel / 8: per-pixel steps) and the pixels where they are true, i.e.
    whose 3x3 neighbourhood lies in the mask; gradients are 0 elsewhere."""
    lum = luminance(image)
    gx = ndimage.sobel(lum, axis=1, mode="nearest") / 8.0
    gy = ndimage.sobel(lum, axis=0, mode="nearest") / 8.0
    valid = _erode(mask, 1)
    gx[~valid] = 0.0
    gy[~valid] = 0.0
    return gx, gy, valid


def _tensor_stats(image: np.ndarray, mask: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gradient magnitude, tensor energy l1 + l2, coherence (l1 - l2) / (l1 + l2)) of the structure
    tensor smoothed with a Gaussian window of ``sigma`` px, at the pixels where the window sees only
    the object (the mask eroded by its reach). Gradients outside the mask are 0, so the silhouette
    never enters a window."""
    gx, gy, _ = _gradients(image, mask)
    jxx = ndimage.gaussian_filter(gx * gx, sigma)
    jyy = ndimage.gaussian_filter(gy * gy, sigma)
    jxy = ndimage.gaussian_filter(gx * gy, sigma)
    energy = jxx + jyy
    coherence = np.sqrt((jxx - jyy) ** 2 + 4.0 * jxy**2) / np.maximum(energy, 1e-12)
    inner = _erode(mask, 1 + int(np.ceil(2 * sigma)))
    return np.hypot(gx, gy)[inner], energy[inner], coherence[inner]


def _edge_coherence(images: Images, masks: list[np.ndarray], *, sigma: float, by_energy: bool) -> np.ndarray:
    """Coherence at the edge pixels of the images, pooled: those at or above the
    ``EDGE_PERCENTILE`` of all their pixels' gradient magnitude (or, ``by_energy``, tensor energy)."""
    stats = [_tensor_stats(im, m, sigma) for im, m in zip(images, masks, strict=True)]
    strength = np.concatenate([s[1 if by_energy else 0] for s in stats])
    coherence = np.concatenate([s[2] for s in stats])
    if not strength.size:
        return strength
    threshold = np.percentile(strength, EDGE_PERCENTILE)
    return coherence[(strength >= threshold) & (strength > 1e-9)]


@_one_thread
def _style_edge_coherence(style: np.ndarray, *, sigma: float, by_energy: bool) -> np.ndarray:
    full = [np.ones(style.shape[:2], bool)]
    return _of_style(
        "edges", style, (sigma, by_energy), lambda: _edge_coherence([style], full, sigma=sigma, by_energy=by_energy)
    )


def orientation_gap(images: Images, masks: Masks, style: np.ndarray) -> float:
    """How much more or less oriented the views' marks are than the style's:

        | mean_{edge px of views} c  -  mean_{edge px of style} c |,   c = (l1 - l2) / (l1 + l2)

    with l1 >= l2 the eigenvalues of the structure tensor (luminance Sobel gradients, Gaussian
    window sigma = 2 px) and edge pixels those whose gradient magnitude is in the top fifth of their
    image(s). Strokes and hatching have c near 1 along their edges, dabs and blotches much less:
    blurring or averaging marks away changes c, a rotated copy of the same marks does not.
    """
    view_c = _edge_coherence(images, _masks(images, masks), sigma=TENSOR_SIGMA, by_energy=False)
    style_c = _style_edge_coherence(style, sigma=TENSOR_SIGMA, by_energy=False)
    if not view_c.size or not style_c.size:
        return float("nan")
    return float(abs(view_c.mean() - style_c.mean()))


@_one_thread
def ghosting(images: Images, masks: Masks, style: np.ndarray) -> float:
    """Marks superimposed on marks (a triplanar blend zone shows two projections at once):

        max(0, f(views) - f(style)),   f = fraction of edge pixels with coherence < 0.5

    with the structure tensor of ``orientation_gap`` in a wider window (sigma = 3 px, room for two
    crossing marks) and edge pixels those whose tensor energy l1 + l2 is in the top fifth (where two
    marks overlap the energies add, so crossings are among them). Coherence < 0.5 means the smaller
    eigenvalue is more than a third of the larger: two strong orientations in one window. Blur does
    not raise f (it spreads one orientation), superposition does. Measured against the style's own
    crossings, so a style that crosses its strokes is not charged for them; 0: no more crossings
    than the style.
    """
    view_c = _edge_coherence(images, _masks(images, masks), sigma=GHOST_SIGMA, by_energy=True)
    style_c = _style_edge_coherence(style, sigma=GHOST_SIGMA, by_energy=True)
    if not view_c.size or not style_c.size:
        return float("nan")
    return float(max(0.0, (view_c < TWO_ORIENTATIONS).mean() - (style_c < TWO_ORIENTATIONS).mean()))


@_one_thread
def gradient_distance(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> float:
    """The 1-D Wasserstein distance between the gradient-magnitude distributions of the views (inside
    the masks eroded by 2 px: no silhouette edge) and of the style, over the style's mean gradient
    magnitude:

        W1(|grad L|_views, |grad L|_style) / mean |grad L|_style

    (luminance L, Sobel / 8). Blur lowers the views' gradients, noise and aliasing raise them; 0:
    the same proportions of flat paper, soft washes and sharp edges as the style. At most 200,000
    seeded samples per side.
    """
    from scipy.stats import wasserstein_distance

    rng = np.random.default_rng(seed)
    masks = _masks(images, masks)
    view = np.concatenate([_gradient_samples(im, _erode(m, 1)) for im, m in zip(images, masks, strict=True)])
    ref = _gradient_samples(style, _erode(np.ones(style.shape[:2], bool), 1))
    if not view.size or not ref.size:
        return float("nan")
    view, ref = _at_most(view, 200_000, rng), _at_most(ref, 200_000, rng)
    return float(wasserstein_distance(view, ref) / max(float(ref.mean()), 1e-6))


def _gradient_samples(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    gx, gy, valid = _gradients(image, mask)
    return np.hypot(gx, gy)[valid]


def _at_most(values: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    return values if len(values) <= count else values[rng.choice(len(values), count, replace=False)]


# ------------------------------------------------------------------------------------ colour


@_one_thread
def style_palette(style: np.ndarray, *, colours: int = PALETTE_COLOURS, seed: int = 0) -> np.ndarray:
    """(colours, 3) CIELAB centres of k-means on the style's pixels (up to 20,000 seeded samples)."""
    from scipy.cluster.vq import kmeans2

    rng = np.random.default_rng(seed)
    lab = srgb_to_lab(style.reshape(-1, 3)).astype(np.float64)
    lab = _at_most(lab, 20_000, rng)
    centres, _ = kmeans2(lab, min(colours, len(np.unique(lab, axis=0))), minit="++", seed=rng)
    return centres.astype(np.float32)


@_one_thread
def palette_distance(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> float:
    """Mean CIELAB distance (Delta E 1976) from each view pixel (in the masks) to the nearest of the
    style's 16 k-means colours:

        mean_{view px x} min_k || Lab(x) - c_k ||

    Colours that appear in no part of the style (a hue shift, a grey from averaging ink into paper)
    cost their distance; the style itself scores its own quantisation error (about 1-4 Delta E), the
    floor of this measure for that style. At most 200,000 seeded view pixels.
    """
    rng = np.random.default_rng(seed)
    palette = _of_style("palette", style, seed, lambda: style_palette(style, seed=seed))
    masks = _masks(images, masks)
    pixels = np.concatenate([im[m] for im, m in zip(images, masks, strict=True)])
    if not len(pixels):
        return float("nan")
    lab = srgb_to_lab(_at_most(pixels, 200_000, rng))
    distance, _ = cKDTree(palette).query(lab)
    return float(distance.mean())


# ------------------------------------------------------------------------------------ palette check

#: Clusters of the style's colours the palette check counts (k-means in sRGB).
CHECK_COLOURS = 8
#: A texture passes the palette check when both measures are at most these.
CHECK_P80 = 0.15
CHECK_OCCUPANCY = 0.35


@_one_thread
def palette_clusters(
    style: np.ndarray, *, colours: int = CHECK_COLOURS, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """((k, 3) sRGB centres of k-means on the style's pixels, (k,) the share of the style's pixels
    nearest each): the style's palette and how much of it each colour takes. Up to 200,000 seeded
    samples; k is at most the number of distinct colours."""
    from scipy.cluster.vq import kmeans2

    rng = np.random.default_rng(seed)
    pixels = _at_most(np.asarray(style, np.float64).reshape(-1, 3), 200_000, rng)
    k = min(colours, len(np.unique(pixels, axis=0)))
    centres, _ = kmeans2(pixels, k, minit="++", seed=rng)
    _, nearest = cKDTree(centres).query(pixels)
    share = np.bincount(nearest, minlength=k) / len(pixels)
    return centres, share


def _check_pixels(images: Images, masks: Masks, seed: int) -> np.ndarray:
    masks = _masks(images, masks)
    pixels = np.concatenate(
        [np.asarray(im, np.float64)[m].reshape(-1, 3) for im, m in zip(images, masks, strict=True)]
    )
    return _at_most(pixels, 200_000, np.random.default_rng(seed))


@_one_thread
def palette_p80(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> float:
    """The 80th percentile, over the pixels (texels) in the masks, of the sRGB distance to the nearest
    of the style's ``CHECK_COLOURS`` colours (``palette_clusters``):

        p80_x min_k || rgb(x) - c_k ||        (sRGB in [0, 1]; at most sqrt(3))

    Low when nearly every pixel is a colour the style has; a hue shift, or colours mixed into ones
    the style never shows, raise it. A texture made of the style's own pixels scores its
    quantisation error (a few hundredths)."""
    centres, _ = _of_style("check-palette", style, seed, lambda: palette_clusters(style, seed=seed))
    pixels = _check_pixels(images, masks, seed)
    if not len(pixels):
        return float("nan")
    distance, _ = cKDTree(centres).query(pixels)
    return float(np.percentile(distance, 80.0))


@_one_thread
def palette_occupancy(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> float:
    """How differently the pixels in the masks use the style's colours than the style does: every
    pixel counts for its nearest of the ``CHECK_COLOURS`` clusters (``palette_clusters``), and

        occupancy = 1/2 sum_k | share_k(texture) - share_k(style) |

    the total-variation distance of the two histograms, in [0, 1]: 0 when each colour covers as much
    of the texture as of the style, 1 when the texture uses none of the colours the style is made of.
    A mush of averaged marks sits in one or two middle clusters and scores high even where its
    colours are the style's; bare paper alone scores the share of everything but paper."""
    centres, share = _of_style("check-palette", style, seed, lambda: palette_clusters(style, seed=seed))
    pixels = _check_pixels(images, masks, seed)
    if not len(pixels):
        return float("nan")
    _, nearest = cKDTree(centres).query(pixels)
    used = np.bincount(nearest, minlength=len(centres)) / len(pixels)
    return float(0.5 * np.abs(used - share).sum())


def palette_check(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> dict[str, float | bool]:
    """Both palette measures and whether they pass (p80 <= 0.15 and occupancy <= 0.35)."""
    p80 = palette_p80(images, masks, style, seed=seed)
    occupancy = palette_occupancy(images, masks, style, seed=seed)
    return {"p80": p80, "occupancy": occupancy, "passes": bool(p80 <= CHECK_P80 and occupancy <= CHECK_OCCUPANCY)}


# ------------------------------------------------------------------------------------ repetition


@_one_thread
def duplicate_fraction(images: Images, masks: Masks, *, seed: int = 0) -> float:
    """Among the textured 15x15 luminance patches of each image (on a 2-px grid, patch standard
    deviation at least 0.03 and at least the image's median), the fraction that have a near-exact
    duplicate elsewhere in the same image: a patch at least one patch side away whose distance is
    below 0.25 times the patch's own contrast ||p - mean(p)||."""
    masks = _masks(images, masks)
    duplicated = total = 0
    side = REPEAT_PATCH
    for image, mask in zip(images, masks, strict=True):
        lum = luminance(image)
        (pos,) = _patch_positions([mask], side)
        pos = pos[(pos[:, 0] % 2 == 0) & (pos[:, 1] % 2 == 0)]
        if len(pos) < 2:
            continue
        vectors = _gather([lum], [pos], side)
        centred = vectors - vectors.mean(axis=1, keepdims=True)
        contrast = np.linalg.norm(centred, axis=1)
        std = contrast / side
        textured = (std >= 0.03) & (std >= np.median(std))
        pos, vectors, contrast = pos[textured], vectors[textured], contrast[textured]
        if len(pos) < 2:
            continue
        rng = np.random.default_rng(seed)
        queries = np.sort(rng.choice(len(pos), min(len(pos), QUERY_PATCHES), replace=False))
        basis, mean = _pca_basis(vectors[queries], vectors[:0], PCA_DIMS)
        tree = cKDTree((vectors - mean) @ basis)
        bound = REPEAT_RELATIVE * contrast[queries]
        # Neighbours along a straight mark come first (a one-pixel shift barely changes the patch):
        # ask for enough to get past them. A reduced-space distance is at most the full one, so
        # candidates beyond the bound there are no duplicates and are not measured in full.
        k = min(48, len(pos))
        reduced, index = tree.query(
            (vectors[queries] - mean) @ basis, k=k, eps=SEARCH_EPS, distance_upper_bound=float(bound.max())
        )
        reduced, index = reduced.reshape(len(queries), k), index.reshape(len(queries), k)
        q, c = np.nonzero(reduced < bound[:, None])
        candidate = index[q, c]
        far = np.abs(pos[candidate] - pos[queries[q]]).max(axis=1) >= side
        q, candidate = q[far], candidate[far]
        exact = np.linalg.norm(vectors[candidate] - vectors[queries[q]], axis=1)
        found = np.zeros(len(queries), dtype=bool)
        found[q[exact < bound[q]]] = True
        duplicated += int(found.sum())
        total += len(queries)
    return duplicated / total if total else 0.0


@_one_thread
def repetition(images: Images, masks: Masks, style: np.ndarray, *, seed: int = 0) -> float:
    """Visible repetition, relative to the style's own:

        max(0, dup(views) - dup(style crops))

    with ``dup`` the ``duplicate_fraction``; the style is cut into crops of the views' size, so both
    sides have the same room for a duplicate to appear. A texture that tiles the style (or a piece
    of it) repeats every mark, a synthesis of it does not; a style made of straight strokes repeats
    pieces of itself, and is charged nothing for that. 0: no more repetition than the style.
    """
    masks = _masks(images, masks)
    side = int(np.median([im.shape[0] for im in images])) if images else style.shape[0]
    crops = _crops(style, side)
    view = duplicate_fraction(images, masks, seed=seed)
    ref = _of_style("duplicates", style, (side, seed), lambda: duplicate_fraction(crops, None, seed=seed))
    return float(max(0.0, view - ref))


def _crops(image: np.ndarray, side: int) -> list[np.ndarray]:
    h, w = image.shape[:2]
    if side >= min(h, w):
        return [image]
    corners = [(y, x) for y in range(0, h - side + 1, side) for x in range(0, w - side + 1, side)]
    return [image[y : y + side, x : x + side] for y, x in corners]
