"""Does each object keep its own look? Old albedo against the new texture, per object and across a
scene.

- Across objects: the Spearman rank correlation between each object's old mean lightness (what its
  material, texture or displayColor showed, area-weighted over its surface) and its new texture's
  mean lightness. 1: the objects keep their order from dark to light.
- Inside an object whose old albedo varies (two materials, a texture): the Pearson correlation, over
  points of its surface, between the old lightness and the new lightness low-passed on the surface
  (averaged over the points within ``radius`` in 3-D, an eighth of the style scale by default: the
  tone the marks make there from a step back, not the marks themselves).
- Structure, for the same objects (``structure_correlation``): the Pearson correlation over the
  same points of the old lightness with the new lightness as it is, marks and all. Points are
  uniform over the surface, so this is the area-weighted correlation: a prop whose old texture had
  planks, a checker or a label scores high when that pattern still shows under the style's marks,
  0 when the new texture ignores it.

Lightness is CIELAB L* of the sRGB values. Points are drawn uniformly over the surface (area
weighted) with a seeded generator, and the texture is read at their UVs as a renderer would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styletex_usd.bake import sample_texture
from styletex_usd.datatypes import BaseColor, MeshData

from .imageops import srgb_to_lab

SAMPLES = 4000
#: An object's old albedo varies when its lightness spreads more than this (L* standard deviation).
VARIES = 2.0


@dataclass
class ObjectLook:
    prim: str
    old: float  # mean L* of the old albedo
    new: float  # mean L* of the new texture
    old_spread: float  # standard deviation of the old L* over the surface
    inside: float | None  # correlation of the low-passed new L* with the old inside the object
    structure: float | None = None  # correlation of the new L* as it is with the old


def surface_points(mesh: MeshData, count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(triangle (N,), barycentric (N, 2), position (N, 3)) of ``count`` uniform surface points."""
    p = np.asarray(mesh.points, np.float64)
    t = np.asarray(mesh.triangles)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    rng = np.random.default_rng(seed)
    tri = rng.choice(len(t), size=count, p=areas / areas.sum())
    s, r = np.sqrt(rng.random(count)), rng.random(count)
    bary = np.stack([s * (1 - r), s * r], axis=1)
    position = a[tri] + bary[:, :1] * (b[tri] - a[tri]) + bary[:, 1:] * (c[tri] - a[tri])
    return tri, bary, position


def object_look(
    mesh: MeshData, base_color: BaseColor | None, texture: np.ndarray, *, radius: float, seed: int = 0
) -> ObjectLook:
    """One object's old and new lightness (``mesh`` with the UVs ``texture`` is read through)."""
    from scipy.spatial import cKDTree

    old, new, position = _lightness_at_points(mesh, base_color, texture, SAMPLES, seed)
    inside = structure = None
    if old.std() > VARIES:
        tree = cKDTree(position)
        neighbours = tree.query_ball_point(position, radius)
        smooth = np.array([new[n].mean() for n in neighbours])
        inside = _correlation(old, smooth)
        structure = _correlation(old, new)
    return ObjectLook(mesh.prim_path, float(old.mean()), float(new.mean()), float(old.std()), inside, structure)


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1]) if a.std() > 1e-09 and b.std() > 1e-09 else 0.0


def structure_correlation(
    mesh: MeshData, base_color: BaseColor | None, texture: np.ndarray, *, samples: int = SAMPLES, seed: int = 0
) -> float:
    """The area-weighted Pearson correlation, over ``samples`` uniform points of the surface, of
    the old lightness (``base_color``: what the prim showed, its texture read through its own UVs)
    with the new texture's lightness as it is (read through ``mesh``'s UVs). 1: the new texture is
    the old pattern, light where it was light; 0: no trace of it."""
    old, new = old_and_new(mesh, base_color, texture, samples=samples, seed=seed)
    return _correlation(old, new)


def old_and_new(
    mesh: MeshData, base_color: BaseColor | None, texture: np.ndarray, *, samples: int = SAMPLES, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(old L*, new L*) at ``samples`` uniform surface points."""
    old, new, _ = _lightness_at_points(mesh, base_color, texture, samples, seed)
    return old, new


def _lightness_at_points(
    mesh: MeshData, base_color: BaseColor | None, texture: np.ndarray, samples: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(old L*, new L*, world position) at ``samples`` uniform surface points: the old look as the
    prim showed it, the new texture read through ``mesh``'s UVs."""
    tri, bary, position = surface_points(mesh, samples, seed)
    old_rgb = np.full((len(tri), 3), BaseColor.NONE_GREY) if base_color is None else base_color.color_at(tri, bary)
    corners = np.asarray(mesh.uv.corners, np.float64)[tri]
    w = np.stack([1.0 - bary[:, 0] - bary[:, 1], bary[:, 0], bary[:, 1]], axis=1)
    st = np.einsum("nk,nkc->nc", w, corners).astype(np.float32)
    new_rgb = sample_texture(np.asarray(texture, np.float32), st)
    old = srgb_to_lab(old_rgb)[:, 0].astype(np.float64)
    return old, srgb_to_lab(new_rgb)[:, 0].astype(np.float64), position


def rank_correlation(a, b) -> float:
    """Spearman's rank correlation (average ranks for ties)."""
    from scipy.stats import spearmanr

    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if len(a) < 3 or a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(spearmanr(a, b).statistic)
