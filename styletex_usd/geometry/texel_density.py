"""One texel density for the whole scene: texels per scene unit, the same on the counter as on the
apple, and each object's texture sized to reach it.

The density a texture gives a surface, through the UV set the material reads, is

    density = side * sqrt(uv_area / world_area)

(texel area over surface area; ``uv_area`` in units of the texture's square). An object's texture is
the smallest power of two that reaches the scene's density, between ``min_resolution`` and
``max_resolution`` (a bound that decides it is reported as capping it).

The scene's density defaults to the one at which its textures hold as many texels in all as a
preset's fixed size gave (``resolution``^2 per object), shared out by surface area: every object's
cost is its sized texture's texels, and the density is chosen among the values where some texture
just reaches it (the only places the total changes) as the one whose total is nearest the budget.
It is computed from the scan alone (no UV is unwrapped for it): layouts a run makes (xatlas,
repacked) are taken to fill ``PACKED_FILL`` of their square, what xatlas packs on the example scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..datatypes import MeshData
from .udim import FIRST_TILE, udim_tiles
from .vectors import cross3

#: The fraction of its square a layout packed by xatlas fills (0.52-0.60 on the example scene's
#: unwrapped and repacked objects).
PACKED_FILL = 0.55
#: Significant digits the default density is rounded down to, so the printed value, given back as
#: ``--texel-density``, sizes every texture the same.
DIGITS = 4
_REACH = 1e-9  # relative slack: a texture that reaches the density up to round-off reaches it


def triangle_world_areas(mesh: MeshData) -> np.ndarray:
    p = np.asarray(mesh.points, np.float64)[np.asarray(mesh.triangles, np.int64)]
    return 0.5 * np.linalg.norm(cross3(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def triangle_uv_areas(corners: np.ndarray) -> np.ndarray:
    uv = np.asarray(corners, np.float64)
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def layout_density(side: int, uv_area: float, world_area: float) -> float:
    """Texels per scene unit that a ``side``^2 texture gives a surface through its UVs."""
    if world_area <= 0 or uv_area <= 0:
        return 0.0
    return float(side) * math.sqrt(uv_area / world_area)


def needed_side(density: float, uv_area: float, world_area: float) -> float:
    """The (continuous) texture side that gives ``density`` through a layout."""
    if uv_area <= 0:
        return math.inf
    return float(density) * math.sqrt(world_area / uv_area)


def power_of_two_at_least(value: float) -> int:
    """The smallest power of two >= ``value`` (1 for anything up to 1)."""
    if not value > 1.0:
        return 1
    return 1 << max(0, math.ceil(math.log2(value * (1.0 - _REACH))))


@dataclass(frozen=True)
class Sized:
    side: int
    density: float  # achieved texels per scene unit
    capped: str | None  # "min" (the density is exceeded), "max" (not reached), None


def size_texture(density: float, uv_area: float, world_area: float, lo: int, hi: int) -> Sized:
    """The power-of-two side in [lo, hi] that reaches ``density`` through a layout."""
    side = power_of_two_at_least(needed_side(density, uv_area, world_area))
    capped = None
    if side < lo:
        side, capped = lo, "min"
    elif side > hi:
        side, capped = hi, "max"
    return Sized(side, layout_density(side, uv_area, world_area), capped)


# ------------------------------------------------------------------------------------ the scene's density


@dataclass(frozen=True)
class TexelEstimate:
    """What sizing one object's texture will do, known from the scan alone.

    ``parts`` are (world area, uv area) per texture: one, or one per UDIM tile. ``repack_fill``:
    the fill its layout gets when it is repacked for being too large (None: it is not). ``tileable``:
    when it needs more than ``max_resolution`` it repeats one painting instead (``tile_world``
    scene units wide)."""

    parts: tuple[tuple[float, float], ...]
    repack_fill: float | None = None
    tileable: bool = False
    udim: bool = False  # one texture per part, each sized alone: never repacked nor repeated

    def texels(self, density: float, lo: int, hi: int, tile_world: float) -> int:
        total = 0
        for world, uv in self.parts:
            need = needed_side(density, uv, world)
            if need > hi and not self.udim:
                if self.repack_fill is not None and self.repack_fill > uv:
                    need = needed_side(density, self.repack_fill, world)
                if need > hi and self.tileable:
                    need = density * tile_world
            side = min(max(power_of_two_at_least(need), lo), hi)
            total += side * side
        return total

    def breakpoints(self, lo: int, hi: int, tile_world: float) -> list[float]:
        """Densities at which one of this object's textures just reaches its size."""
        sides = [float(1 << k) for k in range(lo.bit_length() - 1, hi.bit_length())]
        scales = [math.sqrt(world / uv) for world, uv in self.parts if uv > 0 and world > 0]
        if not self.udim and self.repack_fill is not None and scales:
            scales.append(math.sqrt(self.parts[0][0] / self.repack_fill))
        if self.tileable and not self.udim and tile_world > 0:
            scales.append(tile_world)
        return [side / scale for scale in scales for side in sides]


def estimate_texels(mesh: MeshData, *, repack: str, repack_below: float, tileable: bool) -> TexelEstimate:
    """The sizing of ``mesh``'s texture as far as the scan tells (see ``TexelEstimate``): its
    authored UVs where they look usable, a layout at ``PACKED_FILL`` where they are missing,
    repeating or (``repack``) packed anew."""
    world = triangle_world_areas(mesh)
    total = float(world.sum())
    corners = None if mesh.uv is None else np.asarray(mesh.uv.corners, np.float64)
    if corners is None or not np.isfinite(corners).all():
        return TexelEstimate(((total, PACKED_FILL),), tileable=tileable)
    uv = triangle_uv_areas(corners)
    tiles = udim_tiles(corners)
    if tiles is not None:
        parts = tuple((float(world[tiles == t].sum()), float(uv[tiles == t].sum())) for t in np.unique(tiles).tolist())
        return TexelEstimate(parts, udim=True)
    span = corners.reshape(-1, 2).max(axis=0) - corners.reshape(-1, 2).min(axis=0)
    fill = float(min(uv.sum(), 1.0))
    if (span > 1.5).any() or fill <= 1e-10:  # repeating or degenerate: new xatlas UVs
        return TexelEstimate(((total, PACKED_FILL),), tileable=tileable)
    if repack == "always" or (repack == "auto" and fill < repack_below):
        return TexelEstimate(((total, PACKED_FILL),), tileable=tileable)
    return TexelEstimate(((total, fill),), PACKED_FILL if repack == "auto" else None, tileable)


def scene_density(estimates: list[TexelEstimate], budget: float, lo: int, hi: int, tile_world: float) -> float:
    """The density whose sized textures hold nearest ``budget`` texels in all (ties: the finer),
    rounded down to ``DIGITS`` significant digits."""
    found = {d for e in estimates for d in e.breakpoints(lo, hi, tile_world)}
    candidates = sorted(d for d in found if d > 0 and math.isfinite(d))
    if not candidates:
        return 1.0
    best, best_gap = candidates[0], math.inf
    for density, total in zip(candidates, scene_texels(estimates, candidates, lo, hi, tile_world), strict=True):
        gap = abs(math.log(total / budget))
        if gap <= best_gap + 1e-12:
            best, best_gap = density, gap
    return round_down(best, DIGITS)


#: Candidate densities x texture parts evaluated at once by ``_part_sides`` (bounds its memory).
_CHUNK = 1 << 21
#: How near (relative) a candidate density must be to one where a part's texture may change size
#: for ``scene_texels`` to size that part at it; elsewhere the size is known to be its neighbour's.
#: Far above the round-off of the sizing (1e-15) and of ``_REACH`` (1e-9).
_NEAR = 1e-6


def scene_texels(estimates: list[TexelEstimate], densities: list[float], lo: int, hi: int, tile_world: float):
    """``sum(e.texels(d, lo, hi, tile_world) for e in estimates)`` for every ``d`` of ``densities``, as
    Python ints equal to that sum's. Every object contributes a breakpoint or so per power of two, so
    sizing every object at every candidate would cost (objects)^2: instead each texture part is
    sized only at the candidates near a density where its size can change (its need crosses a power
    of two or ``hi`` on one of its three ways of being sized: ``d * sqrt(world / uv)``, repacked,
    repeated), and at the first candidate of each stretch between them, whose size the whole stretch
    shares: a part's size is a step function of the density that steps only there. Each sizing is
    ``TexelEstimate.texels``' own arithmetic (the same float operations; ``log2`` alone may differ in
    its last bit, so sides whose ``log2`` is that close to a whole number are computed again by
    ``power_of_two_at_least`` itself)."""
    counted: dict[tuple, int] = {}  # copies of one prop are one part, counted
    for e in estimates:
        for w, u in e.parts:
            key = (w, u, e.repack_fill, e.tileable, e.udim)
            counted[key] = counted.get(key, 0) + 1
    if not counted or not densities:
        return [0] * len(densities)
    parts = _Parts(list(counted), np.array(list(counted.values()), np.int64), tile_world)
    d = np.asarray(densities, np.float64)
    if not (np.isfinite(d).all() and (d > 0).all()):
        return _scene_texels_everywhere(parts, d, lo, hi)
    order = np.argsort(d, kind="stable")
    totals = _scene_texels_by_steps(parts, d[order], lo, hi)
    if totals is None:
        return _scene_texels_everywhere(parts, d, lo, hi)
    out = np.empty(len(d), object)
    out[order] = totals
    return [int(t) for t in out]


class _Parts:
    """The distinct texture parts of ``scene_texels`` as arrays: per part its copies, the three
    factors its need is the density times (``scale``; ``rescale`` where ``refill``, it is repacked
    when too large; ``tile_world`` where ``tileable``, it repeats), and whether it is a UDIM tile."""

    def __init__(self, parts: list[tuple], copies: np.ndarray, tile_world: float) -> None:
        self.copies = copies
        world = np.array([p[0] for p in parts], np.float64)
        uv = np.array([p[1] for p in parts], np.float64)
        fill = np.array([math.nan if p[2] is None else p[2] for p in parts], np.float64)
        self.tileable = np.array([p[3] for p in parts], bool)
        self.udim = np.array([p[4] for p in parts], bool)
        self.tile_world = tile_world
        with np.errstate(divide="ignore", invalid="ignore"):
            self.scale = np.where(uv > 0, np.sqrt(world / uv), np.inf)  # needed_side's sqrt(world / uv)
            self.refill = fill > uv  # False where fill is nan (no repack)
            self.rescale = np.sqrt(world / np.where(self.refill, fill, 1.0))
        self._merge_alike()

    def __len__(self) -> int:
        return len(self.copies)

    def _merge_alike(self) -> None:
        """One part for all parts alike in what sizing reads of them (the same factor bits, the same
        flags), their copies added: props of one shape at other sizes share a ``scale``."""
        rows = np.stack(
            [
                self.scale,
                np.where(self.refill, self.rescale, 0.0),
                self.refill.astype(np.float64),
                self.tileable.astype(np.float64),
                self.udim.astype(np.float64),
            ],
            axis=1,
        )
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        if len(first) == len(rows):
            return
        copies = np.zeros(len(first), np.int64)
        np.add.at(copies, inverse.reshape(-1), self.copies)
        self.copies = copies
        for name in ("scale", "refill", "rescale", "tileable", "udim"):
            setattr(self, name, getattr(self, name)[first])


def _part_sides(parts: _Parts, index: np.ndarray, d: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """The side of part ``index[i]``'s texture at density ``d[i]``: ``TexelEstimate.texels``' sizing
    of one part, elementwise."""
    with np.errstate(invalid="ignore", over="ignore"):
        need = d * parts.scale[index]
        big = (need > hi) & ~parts.udim[index]
        need = np.where(big & parts.refill[index], d * parts.rescale[index], need)
        need = np.where(big & (need > hi) & parts.tileable[index], d * parts.tile_world, need)
        sides = _powers_of_two_at_least(need)
    return np.minimum(np.maximum(sides, lo), hi)


def _scene_texels_everywhere(parts: _Parts, d: np.ndarray, lo: int, hi: int) -> list[int]:
    """``scene_texels`` by sizing every part at every density (any densities), a chunk of
    densities at a time, all parts at once."""
    totals: list[int] = []
    step = max(1, _CHUNK // len(parts))
    for start in range(0, len(d), step):
        chunk = d[start : start + step][:, None]
        with np.errstate(invalid="ignore", over="ignore"):
            need = chunk * parts.scale
            big = (need > hi) & ~parts.udim
            need = np.where(big & parts.refill, chunk * parts.rescale, need)
            need = np.where(big & (need > hi) & parts.tileable, chunk * parts.tile_world, need)
            sides = _powers_of_two_at_least(need)
        sides = np.minimum(np.maximum(sides, lo), hi)
        totals.extend(int(t) for t in (sides * sides) @ parts.copies)
    return totals


def _scene_texels_by_steps(parts: _Parts, d: np.ndarray, lo: int, hi: int) -> np.ndarray | None:
    """``scene_texels`` at ascending, positive, finite densities ``d``, each part sized only where
    its size may change and once per stretch between (see ``scene_texels``); None where that would
    size at least a quarter as many (part, density) pairs as sizing every part at every density."""
    n, count = len(parts), len(d)
    # Every density at which some part's need, on one of its ways of being sized, crosses a power
    # of two (up to past hi) or hi itself: the only places its clipped power-of-two side can step.
    levels = np.array(sorted({float(1 << k) for k in range(0, int(hi).bit_length() + 2)} | {float(hi)}))
    factors = np.stack(
        [
            parts.scale,
            np.where(parts.refill & ~parts.udim, parts.rescale, 0.0),
            np.where(parts.tileable & ~parts.udim, parts.tile_world, 0.0),
        ],
        axis=1,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        steps = levels[None, None, :] / factors[:, :, None]
    steps = np.where(np.isfinite(steps) & (steps > 0), steps, np.inf).reshape(n, -1)
    steps.sort(axis=1)
    # Per part, the candidates near each step (a window; windows in order, made disjoint) ...
    first = np.searchsorted(d, steps * (1.0 - _NEAR), side="left")
    last = np.searchsorted(d, steps * (1.0 + _NEAR), side="right")
    ends = np.maximum.accumulate(last, axis=1)
    starts = np.maximum(first, np.concatenate([np.zeros((n, 1), np.int64), ends[:, :-1]], axis=1))
    # ... and the stretches between windows, each sized at its first candidate.
    gap_lo = np.concatenate([np.zeros((n, 1), np.int64), ends], axis=1)
    gap_hi = np.concatenate([starts, np.full((n, 1), count, np.int64)], axis=1)
    gap_lo = np.minimum(gap_lo, gap_hi)
    width = np.maximum(ends - starts, 0).reshape(-1)
    if 4 * (int(width.sum()) + gap_lo.size) > n * count:
        return None  # densities in clusters (props alike in shape): every part at every one is as cheap
    totals = np.zeros(count + 1, np.int64)
    if width.sum():
        owner = np.repeat(np.repeat(np.arange(n), steps.shape[1]), width)
        at = np.repeat(starts.reshape(-1), width) + (
            np.arange(int(width.sum())) - np.repeat(np.cumsum(width) - width, width)
        )
        sides = _part_sides(parts, owner, d[at], lo, hi)
        np.add.at(totals, at, sides * sides * parts.copies[owner])
    has = (gap_hi > gap_lo).reshape(-1)
    if has.any():
        owner = np.repeat(np.arange(n), gap_lo.shape[1])[has]
        begin, stop = gap_lo.reshape(-1)[has], gap_hi.reshape(-1)[has]
        sides = _part_sides(parts, owner, d[begin], lo, hi)
        weight = sides * sides * parts.copies[owner]
        change = np.zeros(count + 1, np.int64)
        np.add.at(change, begin, weight)
        np.add.at(change, stop, -weight)
        totals += np.cumsum(change)
    return totals[:count]


def _powers_of_two_at_least(need: np.ndarray) -> np.ndarray:
    """``power_of_two_at_least`` of every element (int64; a side beyond any bound for inf)."""
    reach = need * (1.0 - _REACH)
    with np.errstate(divide="ignore", invalid="ignore"):
        exponent = np.log2(reach)
    finite = np.isfinite(exponent)
    exponent = np.where(finite, exponent, 62.0)
    close = finite & (np.abs(exponent - np.round(exponent)) < 1e-9) & (need > 1.0)
    sides = np.left_shift(1, np.clip(np.ceil(exponent), 0, 62).astype(np.int64))
    sides = np.where(need > 1.0, sides, 1)
    for index in zip(*np.nonzero(close), strict=True):  # log2 within round-off of a whole number
        sides[index] = power_of_two_at_least(float(need[index]))
    return sides


def round_down(value: float, digits: int) -> float:
    if value <= 0 or not math.isfinite(value):
        return value
    scale = 10.0 ** (digits - 1 - math.floor(math.log10(value)))
    return math.floor(value * scale * (1.0 + 1e-12)) / scale


@dataclass(frozen=True)
class TexelDensity:
    """The scene's density and where it came from, as the run reports it."""

    value: float  # texels per scene unit
    source: str
    meters_per_unit: float = 0.01

    @property
    def per_metre(self) -> float:
        return self.value / self.meters_per_unit if self.meters_per_unit > 0 else self.value

    def describe(self) -> str:
        return (
            f"texel density: {self.value:.4g} texels per scene unit = {self.per_metre:.4g} per metre ({self.source})"
        )

    def to_json(self) -> dict:
        return {"value": self.value, "per_metre": self.per_metre, "source": self.source}


def choose_texel_density(
    objects: list[MeshData],
    *,
    given: float | None,
    resolution: int,
    min_resolution: int,
    max_resolution: int,
    repack: str,
    repack_below: float,
    tileable: bool,
    tile_world: float,
) -> TexelDensity:
    """``--texel-density`` when given, else the density at which the objects' textures hold as many
    texels as ``resolution``^2 each (``scene_density``)."""
    meters = float(objects[0].meters_per_unit) if objects else 0.01
    if given is not None:
        return TexelDensity(float(given), "--texel-density", meters)
    estimated: dict[int, TexelEstimate] = {}  # one mesh listed for many copies (a forecast) is estimated once
    estimates = []
    for m in objects:
        if m.triangles.size:
            if id(m) not in estimated:
                estimated[id(m)] = estimate_texels(m, repack=repack, repack_below=repack_below, tileable=tileable)
            estimates.append(estimated[id(m)])
    estimates = [e for e in estimates if sum(w for w, _ in e.parts) > 0]
    if not estimates:
        return TexelDensity(1.0, "no object has an area: one texel per scene unit", meters)
    budget = float(len(estimates)) * resolution * resolution
    value = scene_density(estimates, budget, min_resolution, max_resolution, tile_world)
    source = f"as many texels as {resolution}^2 per object over the {len(estimates)} objects, shared out by area"
    return TexelDensity(value, source, meters)


__all__ = [
    "FIRST_TILE",
    "PACKED_FILL",
    "Sized",
    "TexelDensity",
    "TexelEstimate",
    "choose_texel_density",
    "estimate_texels",
    "layout_density",
    "needed_side",
    "power_of_two_at_least",
    "scene_density",
    "size_texture",
    "triangle_uv_areas",
    "triangle_world_areas",
]
