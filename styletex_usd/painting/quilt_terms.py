"""The terms quilting adds to a candidate position's error, and the guard's bookkeeping of copies.

- ``Tone``: tone balance, the distance from the tone that brings the blocks placed so far back to
  the wanted one (the style's mean, or a target map's);
- ``Coverage``: even coverage, how often the style pixels under a position have been copied already
  (its rare places counted as copied ``RARE_COST`` times the average);
- ``Copies``: the subject guard inside quilting, positions forbidden and continued copies refused.
"""

from __future__ import annotations

import numpy as np

from ..colour import luminance
from .guard import SubjectGuard

#: A wholly rare place costs, in the coverage term, as if copied this many times the average already.
RARE_COST = 2.0


def box_sums(image: np.ndarray, block: int) -> np.ndarray:
    """Sum of ``image`` over every block x block window, for each window's top-left corner."""
    integral = np.zeros((image.shape[0] + 1, image.shape[1] + 1))
    integral[1:, 1:] = image.cumsum(0).cumsum(1)
    inner = integral[block:, block:] - integral[:-block, block:]
    return inner - integral[block:, :-block] + integral[:-block, :-block]


def good_error(err: np.ndarray) -> float:
    """The error of a good candidate: the 1st percentile of ``err`` (finite values)."""
    flat = err[np.isfinite(err)].ravel()
    if not flat.size:
        return 0.0
    k = flat.size // 100
    return float(np.partition(flat, k)[k])


def typical_error(err: np.ndarray) -> float:
    """The error of a typical candidate: the median of ``err`` (finite values). Unlike the best
    ones' error it does not vanish for a style with exact repeats (a periodic or flat region)."""
    flat = err[np.isfinite(err)].ravel()
    if not flat.size:
        return 0.0
    return float(np.partition(flat, flat.size // 2)[flat.size // 2])


class Coverage:
    """How often each style pixel has been copied, and what that makes each block position cost:
    the mean count under its block, over the mean count of a pixel, less the least such cost (so the
    term only ranks positions, it never adds to every error alike).

    The count under every position is kept up to date as blocks are placed: a block copied from
    (sy, sx) adds, at position (py, px), the area the two blocks share, ``(b - |py - sy|)+ *
    (b - |px - sx|)+``."""

    def __init__(self, shape: tuple[int, int], block: int, rare: np.ndarray | None = None) -> None:
        self.block = block
        # Rare places (``uniqueness.StyleUniqueness.rarity``) count as copied this many times the
        # average already, so an even use of the style does not seek out what it shows once.
        self.rare = None if rare is None else RARE_COST * box_sums(np.asarray(rare, np.float64), block) / block**2
        self.valid = (shape[0] - block + 1, shape[1] - block + 1)
        self.under = np.zeros(self.valid)  # pixel copies under each position's block, summed
        self.pixels = shape[0] * shape[1]
        self.count = 0

    def penalty(self) -> np.ndarray:
        mean_count = self.count * self.block * self.block / self.pixels
        under = self.under / (self.block * self.block) / max(mean_count, 1e-12)
        if self.rare is not None:
            under = under + self.rare
        return under - under.min()

    def placed(self, sy: int, sx: int) -> None:
        b = self.block
        rows = np.arange(max(0, sy - b + 1), min(self.valid[0], sy + b))
        cols = np.arange(max(0, sx - b + 1), min(self.valid[1], sx + b))
        self.under[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] += np.outer(
            b - np.abs(rows - sy), b - np.abs(cols - sx)
        )
        self.count += 1


class Copies:
    """The subject guard inside quilting: candidate positions the guard forbids, and continued
    copies. A block placed at the source position that continues a neighbour's copy (the same
    offset between canvas and style, within ``guard.tolerance``) extends that copy: each placed block
    keeps the style region its copy has covered so far, and a continuation whose region would hold
    a flagged window is refused."""

    NEIGHBOURS = ((0, -1), (-1, 0), (-1, -1), (-1, 1))  # the placed blocks a new block overlaps

    def __init__(self, guard: SubjectGuard, block: int, step: int, valid: tuple[int, int]) -> None:
        self.guard = guard
        self.block = block
        self.step = step
        self.valid = valid
        self.forbidden = guard.forbidden(block, valid)
        if self.forbidden.all():
            raise ValueError("the subject guard forbids every block position; use a smaller block")
        self.regions: dict[tuple[int, int], tuple[int, int, tuple[float, float, float, float]]] = {}

    def _continuations(self, by: int, bx: int):
        """(target position, region covered so far) of every placed neighbour the block overlaps."""
        for dy, dx in self.NEIGHBOURS:
            found = self.regions.get((by + dy, bx + dx))
            if found is not None:
                sy, sx, region = found
                yield (sy - dy * self.step, sx - dx * self.step), region

    def _near(self, target: tuple[int, int]) -> tuple[slice, slice]:
        t = round(self.guard.tolerance)
        ty, tx = target
        return slice(max(0, ty - t), max(0, ty + t + 1)), slice(max(0, tx - t), max(0, tx + t + 1))

    def refuse(self, err: np.ndarray, by: int, bx: int) -> np.ndarray:
        err = np.where(self.forbidden, np.inf, err)
        for (ty, tx), (top, left, bottom, right) in self._continuations(by, bx):
            if not (-self.block < ty < self.valid[0] + self.block and -self.block < tx < self.valid[1] + self.block):
                continue
            grown = (min(top, ty), min(left, tx), max(bottom, ty + self.block), max(right, tx + self.block))
            if self.guard.holds(*grown):
                err[self._near((ty, tx))] = np.inf
        if not np.isfinite(err).any():  # every continuation refused and nothing else left
            err = np.where(self.forbidden, np.inf, 1.0)
        return err

    def random_allowed(self, rng: np.random.Generator) -> tuple[int, int]:
        allowed = np.flatnonzero(~self.forbidden.ravel())
        y, x = divmod(int(allowed[rng.integers(allowed.size)]), self.valid[1])
        return y, x

    def placed(self, by: int, bx: int, sy: int, sx: int) -> None:
        top, left, bottom, right = float(sy), float(sx), float(sy + self.block), float(sx + self.block)
        t = self.guard.tolerance
        for (ty, tx), (rt, rl, rb, rr) in self._continuations(by, bx):
            if abs(ty - sy) <= t and abs(tx - sx) <= t:  # it continues this neighbour's copy
                top, left, bottom, right = min(top, rt), min(left, rl), max(bottom, rb), max(right, rr)
        self.regions[(by, bx)] = (sy, sx, (top, left, bottom, right))


class Tone:
    """The tone-balance term: each candidate's squared distance, in mean luminance, from the tone
    that would bring the blocks placed so far back to the wanted tone: the style's mean, or with a
    ``target`` map (canvas-sized luminance) the target's mean under each block, so an object's
    blocks keep, on average, the tone its guide asks for."""

    def __init__(
        self, style: np.ndarray, block: int, target: np.ndarray | None = None, plane: np.ndarray | None = None
    ) -> None:
        # Without a plane, the style's luma of a contiguous float64 copy, whatever the style's dtype.
        lum = np.asarray(plane, np.float64) if plane is not None else luminance(style[..., :3].astype(np.float64))
        self.block = block
        self.means = box_sums(lum, block) / (block * block)  # (valid rows, valid cols)
        self.mean = float(self.means.mean())
        self.target = target
        self.total = 0.0  # mean tones of the blocks placed so far, summed
        self.wanted_total = 0.0  # and what was wanted under them
        self.count = 0

    def wanted(self, y: int, x: int) -> float:
        if self.target is None:
            return self.mean
        return float(self.target[y : y + self.block, x : x + self.block].mean())

    def penalty(self, y: int, x: int) -> np.ndarray:
        if not self.count:
            drift = 0.0
        elif self.target is None:
            drift = self.total / self.count - self.mean
        else:
            drift = (self.total - self.wanted_total) / self.count
        return (self.means - (self.wanted(y, x) - drift)) ** 2

    def placed(self, sy: int, sx: int, y: int, x: int) -> None:
        self.total += float(self.means[sy, sx])
        if self.target is not None:
            self.wanted_total += self.wanted(y, x)
        self.count += 1
