"""Each object keeps its own look: what the scene showed before, mapped onto the style's tones and
colours scene-wide, as the content guide of quilting.

Restyled, a dark barrel should stay darker than a pale counter top, a red apple should take the
style's warm marks, and a counter with two materials should keep them apart, while every colour
stays one the style has. The guide of each texel is the colour its prim showed before
(``datatypes.BaseColor``: its material's diffuse colour or texture, or its displayColor), mapped into
the style:

1. ``scene_look``: what every object of the scene showed, together: CIELAB samples of each object's
   old albedo at random points of its surface, weighted by its area. It is settled once per run over
   the whole scan (like the style scale), so every object, and every farm task, maps the same way.
2. ``LookMap``: per style, a monotone map from the scene's colours onto the style's, seen from a step
   back (the style low-passed, so a block is asked for a tone its marks make on average, not for a
   flat colour, which only bare paper would match):

   - lightness by rank: the scene's area-weighted rank of a colour's lightness, spread evenly over
     the low-passed style's lightness range (its 2nd to 98th percentile), drawn towards the
     style's median by ``strength`` (1: the scene's darkest surface asks for the style's dark end;
     less keeps every object's painting nearer the style's own mix while keeping them in order);
   - hue along the principal axes of the style's colours (a*b*): the scene's colours projected on
     each axis, rank for rank onto the style's spread along it, as far as the scene spreads along
     that axis at all (a scene of greys asks for no hue).

The guide's values are CIELAB colours the style shows (from a step back); quilting matches them
against the low-passed style (``style_guide``). A scene whose old look is one flat colour everywhere
(a grey blockout) gives no guide (``SceneLook.flat``): the painter then keeps the style's own mix.
"""

from __future__ import annotations

import hashlib
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..colour import lightness_to_luma, srgb_to_lab
from ..datatypes import BaseColor, MeshData
from .resample import shrink

#: Samples of each object's old look.
SAMPLES_PER_OBJECT = 256
#: A scene is flat when its colours spread less than this (CIELAB units, weighted standard deviation).
FLAT_SPREAD = 1.5
#: Hue follows the scene along a style axis in full once the scene spreads this much along it.
HUE_SPREAD = 6.0
#: Lightness targets are spread evenly (EVEN = 1) over the low-passed style's lightness between its
#: ENDS and 1 - ENDS quantiles. Measured on the 9 styles at preview: 0.02 keeps the rank correlation
#: of the objects' lightness over 0.8 for 8 of them, 0.1 (which spares woodcut's flat black and white
#: extremes, so fewer repeated blocks) for 6.
EVEN = 1.0
ENDS = 0.02
#: Hue weighs this much of lightness in the guide.
HUE_WEIGHT = 0.5
#: The low-pass of the style that guides are compared with: a Gaussian of this fraction of its width.
LOW_PASS = 0.04


@dataclass(frozen=True)
class SceneLook:
    """What the objects of a scene showed before restyling, together."""

    colours: np.ndarray  # (N, 3) CIELAB samples
    weights: np.ndarray  # (N,) each sample's share of the scene's surface (sums to 1)
    objects: int
    identity: str = field(default="", compare=False)

    @classmethod
    def from_samples(cls, colours: np.ndarray, weights: np.ndarray, objects: int) -> SceneLook:
        colours = np.asarray(colours, np.float64).reshape(-1, 3)
        weights = np.asarray(weights, np.float64).reshape(-1)
        weights = weights / weights.sum() if weights.sum() > 0 else np.full(len(weights), 1.0 / max(1, len(weights)))
        # Samples within half a CIELAB unit are one colour (flat materials give a handful): the look
        # stays small to hand to worker processes and farm tasks, whatever the scene's size.
        colours, inverse = np.unique(np.round(colours * 2.0) / 2.0, axis=0, return_inverse=True)
        weights = np.bincount(inverse.reshape(-1), weights, minlength=len(colours))
        digest = hashlib.sha256(b"styletex-scene-look/1")
        digest.update(np.round(colours, 2).astype(np.float32).tobytes())
        digest.update(np.round(weights, 9).astype(np.float64).tobytes())
        return cls(colours, weights, objects, digest.hexdigest())

    def spread(self) -> tuple[float, float]:
        """Weighted standard deviations of lightness and of a*b* (CIELAB units)."""
        mean = self.weights @ self.colours
        var = self.weights @ (self.colours - mean) ** 2
        return float(np.sqrt(var[0])), float(np.sqrt(var[1] + var[2]))

    @property
    def flat(self) -> bool:
        """One colour everywhere (a blockout): nothing to keep apart."""
        return max(self.spread()) < FLAT_SPREAD

    def summary(self) -> dict:
        """What ``--json`` and a farm manifest record."""
        lightness = weighted_quantiles(self.colours[:, 0], self.weights, [0.1, 0.5, 0.9])
        spread_l, spread_ab = self.spread()
        return {
            "objects": self.objects,
            "lightness": [round(float(v), 2) for v in lightness],
            "spread": [round(spread_l, 2), round(spread_ab, 2)],
            "flat": self.flat,
            "identity": self.identity,
        }

    def describe(self) -> str:
        s = self.summary()
        if s["flat"]:
            return f"one flat colour on all {s['objects']} objects: no guide, the style's own mix of tones"
        lo, mid, hi = s["lightness"]
        return (
            f"{s['objects']} objects, old lightness {lo:.0f}/{mid:.0f}/{hi:.0f} (L* 10/50/90 %), "
            f"mapped onto the style's tones and hues"
        )


def scene_look(items: list[tuple[MeshData, BaseColor | None]], *, samples: int = SAMPLES_PER_OBJECT) -> SceneLook:
    """The scene's look from each object's mesh and old albedo (None: nothing shown, mid grey)."""
    colours, weights = [], []
    count = 0
    for mesh, base in items:
        p = np.asarray(mesh.points, np.float64)
        tris = np.asarray(mesh.triangles)
        if not len(tris):
            continue
        a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
        areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        total = float(areas.sum())
        if not np.isfinite(total) or total <= 0:
            continue
        rng = np.random.default_rng(zlib.crc32(mesh.prim_path.encode()))
        tri = rng.choice(len(tris), size=samples, p=areas / total)
        r1, r2 = rng.random(samples), rng.random(samples)
        s = np.sqrt(r1)
        bary = np.stack([s * (1 - r2), s * r2], axis=1)  # uniform over each triangle
        rgb = np.full((samples, 3), BaseColor.NONE_GREY) if base is None else base.color_at(tri, bary)
        # A cut-out's transparent texels (a leaf card's background) are no part of what it shows.
        seen = np.ones(samples) if base is None else base.visibility_at(tri, bary).astype(np.float64)
        if not seen.any():
            continue
        colours.append(srgb_to_lab(rgb))
        weights.append(seen * (total / samples))
        count += 1
    if not colours:
        return SceneLook.from_samples(np.zeros((1, 3)), np.ones(1), 0)
    return SceneLook.from_samples(np.concatenate(colours), np.concatenate(weights), count)


@dataclass
class LookMap:
    """The scene-to-style colour map of one style (see the module)."""

    lightness: tuple[np.ndarray, np.ndarray]  # the scene's rank function: (sorted values, mid-ranks)
    style_lightness: np.ndarray  # the low-passed style's lightness, sorted
    centre: np.ndarray  # (2,) the style's mean a*b*
    axes: np.ndarray  # (2, 2) principal axes of the style's a*b* (rows)
    hue: list[tuple[np.ndarray, np.ndarray]]  # the scene's rank function along each axis
    style_hue: list[np.ndarray]  # the style's coordinates along each axis, sorted
    follow: np.ndarray  # (2,) how far hue follows the scene along each axis, in [0, 1]
    strength: float
    unit: float  # guide planes per CIELAB unit (see ``planes``)
    # Colours "objects" (``colours.py``): only lightness is mapped onto the style; a* and b* stay the
    # object's own.
    own_hue: bool = False

    @classmethod
    def build(cls, look: SceneLook, style: np.ndarray, *, strength: float = 1.0, own_hue: bool = False) -> LookMap:
        lab = low_passed_lab(shrink(style, min(1.0, 128 / style.shape[1])) if style.shape[1] > 128 else style)
        lab = lab.reshape(-1, 3)
        centre = lab[:, 1:].mean(axis=0)
        cov = np.cov((lab[:, 1:] - centre).T)
        _values, vectors = np.linalg.eigh(cov)
        axes = vectors[:, ::-1].T  # largest first
        axes = axes * np.where(axes.sum(axis=1, keepdims=True) < 0, -1.0, 1.0)  # a fixed sign
        scene_coords = (look.colours[:, 1:] - centre) @ axes.T
        style_coords = (lab[:, 1:] - centre) @ axes.T
        mean = look.weights @ scene_coords
        spread = np.sqrt(look.weights @ (scene_coords - mean) ** 2)
        # One standard deviation of the style's tones from a step back weighs as much, in the guide,
        # as one of its pixel values: the guide then means the same for a style of faint washes as
        # for one of bold contrasts.
        tone_spread = max(float(lab[:, 0].std()), float(np.sqrt(lab[:, 1:].var(axis=0).sum())), 1.0)
        unit = float(np.asarray(style, np.float64).std()) / tone_spread
        return cls(
            lightness=rank_function(look.colours[:, 0], look.weights),
            style_lightness=np.sort(lab[:, 0]),
            centre=centre,
            axes=axes,
            hue=[rank_function(scene_coords[:, j], look.weights) for j in range(2)],
            style_hue=[np.sort(style_coords[:, j]) for j in range(2)],
            follow=np.clip(spread / HUE_SPREAD, 0.0, 1.0),
            strength=float(strength),
            unit=unit,
            own_hue=own_hue,
        )

    def neutral(self) -> np.ndarray:
        """(3,) CIELAB: where the scene's median look goes (the style's median lightness from a step
        back, its mean a*b*): a look there asks for no change of the style's own tones."""
        ranks = (np.arange(len(self.style_lightness)) + 0.5) / len(self.style_lightness)
        return np.array([float(np.interp(0.5, ranks, self.style_lightness)), *self.centre], np.float32)

    @property
    def weights(self) -> np.ndarray:
        """(3,) guide planes per CIELAB unit: lightness first, hue at ``HUE_WEIGHT`` of it."""
        return self.unit * np.array([1.0, HUE_WEIGHT, HUE_WEIGHT])

    def __call__(self, lab: np.ndarray) -> np.ndarray:
        """(N, 3) CIELAB guide colours of (N, 3) CIELAB old colours."""
        lab = np.asarray(lab, np.float64).reshape(-1, 3)
        out = np.empty_like(lab)
        out[:, 0] = self._matched(lab[:, 0], self.lightness, self.style_lightness, 1.0, even=EVEN)
        if self.own_hue:
            out[:, 1:] = lab[:, 1:]
            return out
        coords = (lab[:, 1:] - self.centre) @ self.axes.T
        mapped = np.stack(
            [self._matched(coords[:, j], self.hue[j], self.style_hue[j], self.follow[j]) for j in range(2)], axis=1
        )
        out[:, 1:] = self.centre + mapped @ self.axes
        return out

    def _matched(self, values, rank, style_sorted, follow, even: float = 0.0) -> np.ndarray:
        """Values matched rank for rank onto ``style_sorted`` (with ``even``, partly spread evenly
        over its range instead), then drawn towards the style's median by ``strength`` and
        ``follow``."""
        r = np.interp(values, *rank)
        ranks = (np.arange(len(style_sorted)) + 0.5) / len(style_sorted)
        matched = np.interp(r, ranks, style_sorted)
        if even:
            lo, hi = np.interp([ENDS, 1 - ENDS], ranks, style_sorted)
            matched = (1 - even) * matched + even * (lo + r * (hi - lo))
        centre = float(np.interp(0.5, ranks, style_sorted))
        return centre + self.strength * follow * (matched - centre)


def low_passed_lab(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) CIELAB of ``rgb`` seen from a step back: a Gaussian of ``LOW_PASS`` of its width."""
    from scipy.ndimage import gaussian_filter

    sigma = max(0.5, LOW_PASS * rgb.shape[1])
    blurred = np.stack([gaussian_filter(rgb[..., c].astype(np.float64), sigma, mode="reflect") for c in range(3)], -1)
    return srgb_to_lab(blurred)


def rank_function(values: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sorted distinct values, their weighted mid-ranks in [0, 1]): ``np.interp(x, *f)`` is the
    share of the weight below x, half of it at x (ties share one rank)."""
    order = np.argsort(values, kind="stable")
    v, w = values[order], weights[order]
    distinct, start = np.unique(v, return_index=True)
    total = np.add.reduceat(w, start)
    below = np.concatenate([[0.0], np.cumsum(total)[:-1]])
    mid = (below + 0.5 * total) / max(float(total.sum()), 1e-300)
    return distinct, mid


def weighted_quantiles(values: np.ndarray, weights: np.ndarray, q) -> np.ndarray:
    distinct, mid = rank_function(np.asarray(values, np.float64), np.asarray(weights, np.float64))
    return np.interp(q, mid, distinct)


class LookGuide:
    """The guide of one object: its old albedo at each surface point through a style's ``LookMap``,
    as guide planes ((N, 3): CIELAB times ``unit``), and the style's own planes to match them with."""

    def __init__(self, look_map: LookMap, base_color: BaseColor) -> None:
        self.look_map = look_map
        self.base_color = base_color

    def __call__(self, triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        return self.look_map(srgb_to_lab(self.base_color.color_at(triangle, barycentric))) * self.look_map.weights

    def tone(self, planes: np.ndarray) -> np.ndarray:
        """The luminance (Rec. 709 luma of sRGB, what tone balance measures) of guide planes."""
        return lightness_to_luma(planes[..., 0] / self.look_map.weights[0])

    def style_planes(self, style: np.ndarray) -> np.ndarray:
        """(H, W, 3) float32: the style as painted, low-passed, in the same planes."""
        return (low_passed_lab(style) * self.look_map.weights).astype(np.float32)
