"""The subject guard of quilting: which copies of the style would carry what it shows once.

``uniqueness.analyse_style`` flags the windows of a style image that have no near twin (its
subject). Quilting copies blocks; a block whose source holds most of a flagged window would paste
that part of the subject whole, and blocks copied side by side from neighbouring places of the style
(a block continuing its neighbour's copy, which matches the overlap perfectly and so is what quilting
likes best) would join a subject together again from pieces. The guard forbids both:

- ``forbidden(block)``: source positions whose block holds at least ``share`` of a flagged window;
- ``holds(region)``: whether a region of the style (the extent of a copy continued over several
  blocks) holds at least ``share`` of a flagged window; quilting then refuses the continuation.

A flagged window larger than the block cannot fall inside one block; it is still refused to a copy
continued over several.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .uniqueness import StyleUniqueness


@dataclass
class SubjectGuard:
    windows: np.ndarray  # (K, 3) flagged windows (top, left, side) in pixels of the style as painted
    share: float = 0.6  # a copy holding this share of a flagged window's area carries it
    tolerance: float = 4.0  # pixels: a candidate this close to a neighbour's continuation continues it

    @classmethod
    def for_style(cls, uniqueness: StyleUniqueness, width: int, **kwargs) -> SubjectGuard:
        """The guard of a style painted ``width`` pixels wide."""
        return cls(windows=uniqueness.windows_at(width), **kwargs)

    def forbidden(self, block: int, valid: tuple[int, int]) -> np.ndarray:
        """(valid rows, valid cols) bool: source positions whose block x block copy holds at least
        ``share`` of a flagged window."""
        out = np.zeros(valid, bool)
        ys = np.arange(valid[0], dtype=np.float64)
        xs = np.arange(valid[1], dtype=np.float64)
        for top, left, side in self.windows:
            need = self.share * side * side
            if block * block < need:
                continue  # no block is large enough to hold that much of it
            over_y = np.clip(np.minimum(ys + block, top + side) - np.maximum(ys, top), 0.0, None)
            over_x = np.clip(np.minimum(xs + block, left + side) - np.maximum(xs, left), 0.0, None)
            rows = np.flatnonzero(over_y > 0)
            cols = np.flatnonzero(over_x > 0)
            if len(rows) and len(cols):
                out[np.ix_(rows, cols)] |= np.outer(over_y[rows], over_x[cols]) >= need
        return out

    def holds(self, top: float, left: float, bottom: float, right: float) -> bool:
        """Whether the style region [top, bottom) x [left, right) holds at least ``share`` of a
        flagged window."""
        if not len(self.windows):
            return False
        t, lft, s = self.windows[:, 0], self.windows[:, 1], self.windows[:, 2]
        over_y = np.clip(np.minimum(bottom, t + s) - np.maximum(top, t), 0.0, None)
        over_x = np.clip(np.minimum(right, lft + s) - np.maximum(left, lft), 0.0, None)
        return bool((over_y * over_x >= self.share * s * s).any())


#: A block is kept at its configured size while the guard leaves at least this share of positions.
MIN_ALLOWED = 0.25


def fitted_guard(
    uniqueness: StyleUniqueness, shape: tuple[int, int], block: int, *, min_block: int
) -> tuple[SubjectGuard | None, int]:
    """(guard, block) for a style painted at ``shape`` (height, width): the configured ``block``,
    made smaller while the guard forbids more than ``1 - MIN_ALLOWED`` of its positions (a style
    whose subject fills most of it then gives smaller blocks, its brushwork). Flagged windows of
    less than half the smallest block are left out: painted that small (a tiny texture), a subject
    is a few pixels and shows nothing. None when even the smallest block has nowhere to go."""
    height, width = shape
    guard = SubjectGuard.for_style(uniqueness, width, tolerance=max(2.0, round(width / 64)))
    guard.windows = guard.windows[guard.windows[:, 2] >= min_block / 2]
    while True:
        valid = (height - block + 1, width - block + 1)
        allowed = 1.0 - float(guard.forbidden(block, valid).mean())
        if allowed >= MIN_ALLOWED or block <= min_block:
            return (guard if allowed > 0 else None), block
        block = max(min_block, int(block * 0.85))
