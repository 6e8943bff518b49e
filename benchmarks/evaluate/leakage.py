"""Content leakage: how many whole copies of a style image's figures a texture shows.

A planted style (``planted_styles``) is a field of marks with figures painted once. A method leaks
when a figure comes back whole on an object. The detector is template matching: the figure's own
pixels (its template, with the mask of where it covers the field) are compared with every place of
an albedo view by normalised cross-correlation (NCC), at the size the figure has in that view (the
view's pixel size is known, and so is the world size a method gives the style image) and at a few
sizes and quarter turns around it; a copy is a local maximum of the NCC above ``THRESHOLD``.

Views (``ortho_views``) are orthographic albedo renders of one object along the 14 chart
directions of the painter (the 6 axes and the 8 cube diagonals), each with the painter's own
upright plane basis, at a known world size per pixel; only surface that faces the view within 45
degrees is kept (elsewhere the texture is seen foreshortened). A copy seen in two views (on a
surface between two directions) counts once: detections are merged by their 3-D position.

The detector is proven in the same run: the style pasted through the UVs and the triplanar
projection must show the figures, and the plain field without figures must give no detection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from styletex_usd.datatypes import MeshData

from .imageops import resize

#: NCC above which a match counts as a whole copy of a figure.
THRESHOLD = 0.7
#: Sizes tried around the expected one, and how much of a window must be on the object.
SIZE_FACTORS = (0.84, 0.92, 1.0, 1.09, 1.19)
COVERED = 0.9
FACING = np.cos(np.radians(45.0))


@dataclass
class Match:
    score: float
    row: float  # centre, view pixels
    col: float
    size: float  # the template's larger side, view pixels


class ViewSpectra:
    """The spectra of one view's channels, computed once for every template matched against it."""

    def __init__(self, image: np.ndarray, valid: np.ndarray, largest: int) -> None:
        self.shape = tuple(sfft.next_fast_len(n + largest, real=True) for n in image.shape[:2])
        self.size = image.shape[:2]
        img = np.where(valid[..., None], image, 0.0).astype(np.float64)
        self.valid = sfft.rfft2(valid.astype(np.float64), self.shape)
        self.channels = [sfft.rfft2(img[..., c], self.shape) for c in range(3)]
        self.squares = sfft.rfft2((img * img).sum(axis=-1), self.shape)

    def _corr(self, spectrum: np.ndarray, kernel_spectrum: np.ndarray, h: int, w: int) -> np.ndarray:
        H, W = self.size
        return sfft.irfft2(spectrum * kernel_spectrum, self.shape)[h - 1 : H, w - 1 : W]

    def ncc(self, template: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """NCC (H - h + 1, W - w + 1) of ``template`` (h, w, 3) under ``mask`` (h, w) bool at every
        position, one mean per channel, pooled over the channels; 0 where the window is not
        mostly on valid pixels."""
        h, w = mask.shape
        H, W = self.size
        if h > H or w > W:
            return np.zeros((0, 0))
        m = mask.astype(np.float64)
        n = float(m.sum())
        flip = m[::-1, ::-1]
        mask_spec = sfft.rfft2(flip, self.shape)
        coverage = self._corr(self.valid, mask_spec, h, w) / n
        numerator_spec = 0.0
        t_energy = 0.0
        s1_squared = 0.0
        for c in range(3):
            t = template[..., c].astype(np.float64)
            centred = m * (t - (m * t).sum() / n)
            t_energy += float((centred * centred).sum())
            numerator_spec = numerator_spec + self.channels[c] * sfft.rfft2(centred[::-1, ::-1], self.shape)
            s1 = self._corr(self.channels[c], mask_spec, h, w)
            s1_squared = s1_squared + s1 * s1
        numerator = sfft.irfft2(numerator_spec, self.shape)[h - 1 : H, w - 1 : W]
        variance = np.maximum(self._corr(self.squares, mask_spec, h, w) - s1_squared / n, 0.0)
        score = numerator / np.sqrt(np.maximum(variance * t_energy, 1e-12))
        score[coverage < COVERED] = 0.0
        return score


def ncc_map(image: np.ndarray, valid: np.ndarray, template: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """NCC of ``template`` under ``mask`` at every position of ``image`` (see ``ViewSpectra.ncc``)."""
    return ViewSpectra(image, valid, max(mask.shape)).ncc(template, mask)


def orientations(turns: bool, mirror: bool) -> list[tuple[int, bool]]:
    """(quarter turns, mirrored) of the template to try."""
    return [(k, f) for f in ((False, True) if mirror else (False,)) for k in (range(4) if turns else (0,))]


def find_matches(
    image: np.ndarray,
    valid: np.ndarray,
    template: np.ndarray,
    mask: np.ndarray,
    size: float,
    *,
    turns: bool = False,
    mirror: bool = False,
    factors=SIZE_FACTORS,
    aspects=(1.0,),
    spectra: ViewSpectra | None = None,
) -> list[Match]:
    """Copies of the template at about ``size`` view pixels (its larger side), at most one per place;
    with ``turns`` also turned by quarters, with ``mirror`` also mirrored, and stretched to each of
    ``aspects`` (width over height, for a surface that shows the style unevenly)."""
    found: list[Match] = []
    h0, w0 = mask.shape
    largest = int(np.ceil(max(factors) * size * np.sqrt(max(max(aspects), 1 / min(aspects))))) + 2
    spectra = spectra or ViewSpectra(image, valid, largest)
    for factor, aspect in ((f, a) for f in factors for a in aspects):
        scale = factor * size / max(h0, w0)
        h = max(4, round(h0 * scale / np.sqrt(aspect)))
        w = max(4, round(w0 * scale * np.sqrt(aspect)))
        t = resize(template, h, w)
        m = resize(mask.astype(np.float32)[..., None].repeat(3, 2), h, w)[..., 0] > 0.5
        if m.sum() < 12:
            continue
        for k, flipped in orientations(turns, mirror):
            tk, mk = np.rot90(t, k), np.rot90(m, k)
            if flipped:
                tk, mk = tk[:, ::-1], mk[:, ::-1]
            score = spectra.ncc(tk, mk)
            if score.size == 0:
                continue
            for r, c in peaks(score, THRESHOLD, radius=max(2, min(mk.shape) // 2)):
                found.append(Match(float(score[r, c]), r + mk.shape[0] / 2, c + mk.shape[1] / 2, max(h, w)))
    return merge_matches(found, radius=0.5)


def peaks(score: np.ndarray, threshold: float, *, radius: int) -> list[tuple[int, int]]:
    """Local maxima of ``score`` above ``threshold`` (within ``radius``)."""
    from scipy.ndimage import maximum_filter

    if not (score >= threshold).any():
        return []
    top = maximum_filter(score, size=2 * radius + 1, mode="constant", cval=-np.inf)
    rows, cols = np.nonzero((score >= threshold) & (score >= top))
    return list(zip(rows.tolist(), cols.tolist(), strict=True))


def merge_matches(matches: list[Match], *, radius: float) -> list[Match]:
    """Best first, drop any match whose centre lies within ``radius`` of its size from a kept one."""
    kept: list[Match] = []
    for match in sorted(matches, key=lambda m: -m.score):
        if all(np.hypot(match.row - k.row, match.col - k.col) > radius * max(match.size, k.size) for k in kept):
            kept.append(match)
    return kept


# ------------------------------------------------------------------------------------ views


@dataclass
class OrthoView:
    image: np.ndarray  # (H, W, 3) albedo
    valid: np.ndarray  # (H, W) bool: on the object and facing the view
    points: np.ndarray  # (H, W, 3) world position of each valid pixel (0 elsewhere)
    pixel: float  # world units per pixel
    normals: np.ndarray | None = None  # (H, W, 3) shading normal of each valid pixel, when asked for


def ortho_views(
    mesh: MeshData,
    texture: np.ndarray,
    pixel: float,
    *,
    max_side: int = 1400,
    nearest_only: bool = False,
    normals: bool = False,
) -> list[OrthoView]:
    """Orthographic albedo views of ``mesh`` (with its UVs and ``texture``) along the painter's 14
    chart directions, ``pixel`` world units per pixel (larger for an object that would need more
    than ``max_side`` pixels). With ``nearest_only`` a view keeps only the faces whose normal is
    nearest its direction among the 14 (the painter's chart of a face, before its clean-ups): every
    surface point is then in one view at most, seen along the direction its chart was painted. With
    ``normals`` each view also holds the shading normals (``methods.corner_normals``) of its pixels."""
    from styletex_usd.bake import sample_texture
    from styletex_usd.geometry.cameras import up_vector
    from styletex_usd.geometry.raycast import RayCaster
    from styletex_usd.painting.charts import chart_basis, chart_directions

    caster = RayCaster(mesh)
    points = np.asarray(mesh.points, np.float64)[np.unique(mesh.triangles)]
    up = up_vector(mesh.up_axis)
    views = []
    uv = np.asarray(mesh.uv.corners, np.float32)
    directions = chart_directions(14)
    nearest = np.argmax(caster.face_normals @ directions.T, axis=1)
    if normals:
        from .methods import corner_normals

        corner = corner_normals(mesh)
    for index, direction in enumerate(directions):
        u, v = chart_basis(direction, up)
        s, t, depth = points @ u, points @ v, points @ direction
        size = max(np.ptp(s), np.ptp(t))
        px = max(pixel, size / max_side)
        cols = int(np.ceil(np.ptp(s) / px)) + 2
        rows = int(np.ceil(np.ptp(t) / px)) + 2
        cs = s.min() - px + (np.arange(cols) + 0.5) * px
        rt = t.max() + px - (np.arange(rows) + 0.5) * px
        grid_s, grid_t = np.meshgrid(cs, rt)
        origins = grid_s.reshape(-1, 1) * u + grid_t.reshape(-1, 1) * v + (depth.max() + 1.0 * size + px) * direction
        dirs = np.broadcast_to(-direction, origins.shape)
        tri, bary = caster.intersect(origins, dirs)
        hit = tri >= 0
        facing = np.zeros_like(hit)
        facing[hit] = caster.face_normals[tri[hit]] @ direction >= FACING
        if nearest_only:
            facing[hit] &= nearest[tri[hit]] == index
        image = np.zeros((rows * cols, 3), np.float32)
        world = np.zeros((rows * cols, 3))
        shading = np.zeros((rows * cols, 3)) if normals else None
        if facing.any():
            idx = tri[facing]
            b = bary[facing].astype(np.float64)
            c = uv[idx]
            st = c[:, 0] + b[:, 0:1] * (c[:, 1] - c[:, 0]) + b[:, 1:2] * (c[:, 2] - c[:, 0])
            image[facing] = sample_texture(np.asarray(texture, np.float32), st.astype(np.float32))
            world[facing] = caster.corner0[idx] + b[:, :1] * caster.edge1[idx] + b[:, 1:] * caster.edge2[idx]
            world[facing] += caster.centre
            if normals:
                w = np.concatenate([1.0 - b.sum(axis=1, keepdims=True), b], axis=1)
                n = np.einsum("nk,nkd->nd", w, corner[idx])
                shading[facing] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        views.append(
            OrthoView(
                image.reshape(rows, cols, 3),
                facing.reshape(rows, cols),
                world.reshape(rows, cols, 3),
                px,
                None if shading is None else shading.reshape(rows, cols, 3),
            )
        )
    return views


def count_copies(
    views: list[OrthoView],
    template: np.ndarray,
    mask: np.ndarray,
    world_size: float,
    **search,
) -> list[tuple[float, np.ndarray]]:
    """Whole copies of a figure (its template and mask, ``world_size`` world units across its larger
    side on the object) in an object's views: (NCC, 3-D position) each, merged across views.
    ``search`` is ``find_matches``' (turns, mirror, factors, aspects)."""
    found: list[tuple[float, np.ndarray]] = []
    for view in views:
        if not view.valid.any():
            continue
        size = world_size / view.pixel
        if size < 8:
            continue
        matches = find_matches(view.image, view.valid, template, mask, size, **search)
        for match in matches:
            r = min(view.points.shape[0] - 1, max(0, round(match.row)))
            c = min(view.points.shape[1] - 1, max(0, round(match.col)))
            found.append((match.score, view.points[r, c]))
    kept: list[tuple[float, np.ndarray]] = []
    for score, where in sorted(found, key=lambda f: -f[0]):
        if all(np.linalg.norm(where - k[1]) > 0.5 * world_size for k in kept):
            kept.append((score, where))
    return kept
