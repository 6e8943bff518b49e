"""Does a restyled scene keep its colours? Each object's hue, and objects of different colours apart.

Per object, the mean CIELAB (D65) of its old look and of its new texture over ``SAMPLES`` uniform
surface points (area weighted, seeded), each read through its own UV set; points a cut-out hides in
the old look are left out (``features.visible``).

- **hue kept**: over the scene's saturated objects (old chroma ``hypot(a*, b*) >= SATURATED``, 15),
  the share whose new mean hue (``atan2(b*, a*)``) is within ``HUE_DEGREES`` (35) of the old one.
- **colour rank**: Spearman's rank correlation, over every pair of objects, of the old CIELAB
  distance between their mean colours (Delta E 1976) with the new one. 1: objects far apart in
  colour stay the farthest apart; needs three objects (three pairs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from styletex_usd.datatypes import BaseColor, MeshData

from .features import new_colour_at, old_colour_at, visible
from .imageops import srgb_to_lab
from .looks import rank_correlation, surface_points

SAMPLES = 4000
SATURATED = 15.0
HUE_DEGREES = 35.0


@dataclass
class ObjectColour:
    prim: str
    old: tuple[float, float, float]  # mean L*, a*, b* of the old look
    new: tuple[float, float, float]  # of the new texture

    @property
    def old_chroma(self) -> float:
        return chroma(self.old)

    @property
    def hue_shift(self) -> float:
        """Degrees between the old and the new mean hue, in [0, 180]."""
        return hue_difference(hue_degrees(self.old), hue_degrees(self.new))


def chroma(lab) -> float:
    return float(math.hypot(lab[1], lab[2]))


def hue_degrees(lab) -> float:
    return float(math.degrees(math.atan2(lab[2], lab[1])))


def hue_difference(a: float, b: float) -> float:
    """The angle between two hues in degrees, in [0, 180]."""
    d = abs(a - b) % 360.0
    return float(min(d, 360.0 - d))


def mean_lab(rgb: np.ndarray) -> tuple[float, float, float]:
    lab = srgb_to_lab(np.asarray(rgb, np.float32)[:, :3]).astype(np.float64)
    return tuple(float(v) for v in lab.mean(axis=0))


def object_colour(
    mesh: MeshData, base_color: BaseColor | None, texture: np.ndarray, *, samples: int = SAMPLES, seed: int = 0
) -> ObjectColour:
    """One object's mean old and new CIELAB (``texture`` read through ``mesh``'s UVs)."""
    tri, bary, _ = surface_points(mesh, samples, seed)
    shown = visible(base_color, tri, bary)
    if shown.any():
        tri, bary = tri[shown], bary[shown]
    old = mean_lab(old_colour_at(base_color, tri, bary))
    new = mean_lab(new_colour_at(mesh, texture, tri, bary))
    return ObjectColour(mesh.prim_path, old, new)


def hue_kept(
    colours: list[ObjectColour], *, saturated: float = SATURATED, degrees: float = HUE_DEGREES
) -> tuple[float | None, int, int]:
    """(share, kept, saturated objects): the saturated objects' share whose hue moved at most
    ``degrees``; share None without a saturated object."""
    chosen = [c for c in colours if c.old_chroma >= saturated]
    kept = sum(c.hue_shift <= degrees for c in chosen)
    return (kept / len(chosen) if chosen else None), kept, len(chosen)


def pairwise_distances(labs) -> np.ndarray:
    """(n (n - 1) / 2,) CIELAB distances of every pair, in ``np.triu_indices`` order."""
    labs = np.asarray(labs, np.float64)
    i, j = np.triu_indices(len(labs), k=1)
    return np.linalg.norm(labs[i] - labs[j], axis=1)


def colour_rank(colours: list[ObjectColour]) -> float:
    """Spearman's rank correlation of old with new pairwise colour distances (NaN under 3 objects)."""
    if len(colours) < 3:
        return float("nan")
    return rank_correlation(pairwise_distances([c.old for c in colours]), pairwise_distances([c.new for c in colours]))
