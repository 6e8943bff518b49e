"""Does a restyled object keep its features at their own scale? Its old look's eyes, frames, planks,
bolts, checker squares and labels, wherever they are larger than a mark of the style, measured on
the surface; and does a cut-out keep its silhouette?

A mark is ``MARK_FRACTION`` (a 32nd) of the style scale, the world width the style image covers
(``--style-scale``; a run's ``--json`` records it as ``style_scale``). A look's **feature** at a
surface point is its CIELAB lightness averaged over the surface within a mark's radius minus its
lightness averaged within four marks' radius: positive where the point is lighter than what is
around it (a white ring, a bolt's highlight), negative where darker (a pupil, a plank's gap), 0 on a
flat colour and on a linear ramp across a flat face. Averages are box averages over points drawn
uniformly (area weighted, seeded) on the surface, neighbours found in 3-D (``scipy.spatial.cKDTree``):
enough points that a mark's disc holds ``PER_DISC`` of them on average.

Both looks are read at the same points, each through its own UV set: the old look as the prim showed
it (``scene.base_color.read_base_color``, ``BaseColor.color_at``), the new through the new
texture's UVs (``mesh.uv.corners``, as a USD client reads the output layer). Points a cut-out hides
in the old look (``BaseColor.visibility_at`` below 0.5) are no part of it and are left out.

- **agreement**: over the old look's feature points (``abs(feature) >= FEATURE_LSTAR``, 8 L*), the
  share where the new feature has the same sign (a tie, a new feature of exactly 0, counts a half).
  1: every eye still darker than its ring; 0.5: chance; 0: a negative.
- **structure**: the Pearson correlation of old and new features over all the object's points
  (uniform points: area weighted). 1: the same pattern of light and dark at the feature scale.

An object whose old look has no feature point (a flat colour) has no agreement, and no structure
when its old features are all 0.

``cutout_iou``: per cut-out (an old material whose opacity reads its texture's alpha), the
intersection over union, over uniform surface points, of the points the old look shows and those the
new one shows (the new texture's alpha, through the new UVs, against the old threshold; a new
texture with no alpha shows every point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from styletex_usd.bake import sample_texture
from styletex_usd.datatypes import BaseColor, MeshData

from .imageops import srgb_to_lab
from .looks import surface_points

MARK_FRACTION = 1.0 / 32.0
WIDE = 4.0  # the surround: this many marks' radius
FEATURE_LSTAR = 8.0
QUERIES = 4000  # points where features are compared
PER_DISC = 16.0  # points expected inside a mark's disc
MAX_SAMPLES = 120_000
CUTOUT_SAMPLES = 20_000


@dataclass
class ObjectFeatures:
    prim: str
    points: int  # points compared (visible in the old look)
    feature_points: int  # of them, the old look's feature points
    agreement: float | None
    structure: float | None


def mark_radius(style_scale: float) -> float:
    return float(style_scale) * MARK_FRACTION


def sample_count(mesh: MeshData, mark: float, *, per_disc: float = PER_DISC, queries: int = QUERIES) -> int:
    """Points to draw on ``mesh`` so a disc of radius ``mark`` holds ``per_disc`` of them on average."""
    p = np.asarray(mesh.points, np.float64)
    t = np.asarray(mesh.triangles)
    area = 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1).sum()
    return int(min(max(per_disc * area / (math.pi * mark**2), queries), MAX_SAMPLES))


def new_colour_at(mesh: MeshData, texture: np.ndarray, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N, C) of ``texture`` at surface points, read through ``mesh``'s UVs (bilinear, repeat)."""
    corners = np.asarray(mesh.uv.corners, np.float64)[tri]
    w = np.stack([1.0 - bary[:, 0] - bary[:, 1], bary[:, 0], bary[:, 1]], axis=1)
    st = np.einsum("nk,nkc->nc", w, corners).astype(np.float32)
    texture = np.asarray(texture, np.float32)
    return sample_texture(texture if texture.ndim == 3 else texture[..., None], st)


def old_colour_at(base_color: BaseColor | None, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    if base_color is None:
        return np.full((len(tri), 3), BaseColor.NONE_GREY, np.float32)
    return base_color.color_at(tri, bary)


def visible(base_color: BaseColor | None, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N,) bool: the points the old look shows (a cut-out's transparent texels are no part of it)."""
    if base_color is None:
        return np.ones(len(tri), bool)
    return base_color.visibility_at(tri, bary) >= 0.5


def box_means(positions: np.ndarray, values: np.ndarray, queries: np.ndarray, radius: float) -> np.ndarray:
    """(Q,) the mean of ``values`` over the ``positions`` within ``radius`` of each of ``queries``
    (3-D distance); a query with no neighbour gets NaN."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(queries).sparse_distance_matrix(cKDTree(positions), radius, output_type="ndarray")
    counts = np.bincount(pairs["i"], minlength=len(queries))
    sums = np.bincount(pairs["i"], weights=np.asarray(values, np.float64)[pairs["j"]], minlength=len(queries))
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts


def features(positions: np.ndarray, lightness: np.ndarray, queries: np.ndarray, mark: float) -> np.ndarray:
    """(Q,) L* within a mark's radius minus L* within ``WIDE`` marks' radius, at each query point."""
    return box_means(positions, lightness, queries, mark) - box_means(positions, lightness, queries, WIDE * mark)


def agreement_and_structure(
    old: np.ndarray, new: np.ndarray, *, threshold: float = FEATURE_LSTAR
) -> tuple[float | None, float | None, int]:
    """(agreement, structure, feature points) of old and new features at the same points."""
    old, new = np.asarray(old, np.float64), np.asarray(new, np.float64)
    keep = np.isfinite(old) & np.isfinite(new)
    old, new = old[keep], new[keep]
    strong = np.abs(old) >= threshold
    agreement = None
    if strong.any():
        same = np.sign(new[strong]) == np.sign(old[strong])
        tie = new[strong] == 0.0
        agreement = float(np.mean(same + 0.5 * tie))
    structure = None
    if old.size > 2 and old.std() > 1e-6:
        structure = float(np.corrcoef(old, new)[0, 1]) if new.std() > 1e-9 else 0.0
    return agreement, structure, int(strong.sum())


def object_features(
    mesh: MeshData,
    base_color: BaseColor | None,
    texture: np.ndarray,
    *,
    style_scale: float,
    seed: int = 0,
    queries: int = QUERIES,
    per_disc: float = PER_DISC,
) -> ObjectFeatures:
    """One object's agreement and structure (``texture`` read through ``mesh``'s UVs)."""
    mark = mark_radius(style_scale)
    tri, bary, position = surface_points(mesh, sample_count(mesh, mark, per_disc=per_disc, queries=queries), seed)
    shown = visible(base_color, tri, bary)
    tri, bary, position = tri[shown], bary[shown], position[shown]
    if len(tri) == 0:
        return ObjectFeatures(mesh.prim_path, 0, 0, None, None)
    old = srgb_to_lab(old_colour_at(base_color, tri, bary))[:, 0].astype(np.float64)
    new = srgb_to_lab(new_colour_at(mesh, texture, tri, bary)[:, :3])[:, 0].astype(np.float64)
    at = position[: min(queries, len(position))]  # the points are in random order: any prefix is uniform
    old_f, new_f = features(position, old, at, mark), features(position, new, at, mark)
    agreement, structure, strong = agreement_and_structure(old_f, new_f)
    return ObjectFeatures(mesh.prim_path, len(at), strong, agreement, structure)


def cutout_iou(
    mesh: MeshData,
    base_color: BaseColor | None,
    new_alpha: np.ndarray | None,
    *,
    samples: int = CUTOUT_SAMPLES,
    seed: int = 0,
) -> float | None:
    """The silhouette IoU of a cut-out (None when the old material cuts nothing out): old shown
    points against new shown points, ``new_alpha`` (H, W) read through ``mesh``'s UVs and held
    against the old material's threshold (0.5 for a blended one); no ``new_alpha``: all shown."""
    if base_color is None or base_color.alpha is None:
        return None
    tri, bary, _ = surface_points(mesh, samples, seed)
    old = visible(base_color, tri, bary)
    if new_alpha is None:
        new = np.ones(len(tri), bool)
    else:
        threshold = base_color.opacity_threshold if base_color.opacity_threshold > 0 else 0.5
        new = new_colour_at(mesh, new_alpha, tri, bary)[:, 0] >= threshold
    union = int((old | new).sum())
    return float((old & new).sum() / union) if union else 1.0
