"""The vocabulary and reuse measures (evaluate/vocabulary.py) against independent computations:
a style matched against itself draws on every cell once, a texture tiled from one small piece of
it draws on one cell, and turned or mirrored copies are found where they came from."""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import gaussian_filter

from benchmarks.evaluate import vocabulary as V
from benchmarks.evaluate.painting_subjects import Subject


def field(size: int = 128, seed: int = 0) -> np.ndarray:
    """A colourful smooth random field: every patch distinct."""
    rng = np.random.default_rng(seed)
    image = np.stack([gaussian_filter(rng.random((size, size)), 1.5) for _ in range(3)], axis=-1)
    image -= image.min(axis=(0, 1))
    return (image / image.max(axis=(0, 1))).astype(np.float32)


def test_cells_mostly_inside_a_subject_are_left_out():
    cells = V.style_cells(80, 80, [Subject("s", (0.0, 0.0, 0.3, 0.3))], grid=8)
    # The box covers cells (0..1, 0..1) whole and row/col 2 by 40 %: those stay.
    assert not cells.kept[:2, :2].any()
    assert cells.kept[2, :].all() and cells.kept[:, 2].all()
    assert int(cells.kept.sum()) == 60


def test_summary_of_even_and_of_single_cell_counts():
    cells = V.style_cells(64, 64, grid=8)
    even = V.vocabulary_summary(np.full(64, 10.0), cells)
    assert math.isclose(even["evenness"], 1.0)
    assert math.isclose(even["busiest"], 8 / 64)
    assert math.isclose(even["lower_half"], 0.5) and math.isclose(even["top_rows"], 3 / 8)
    one = np.zeros(64)
    one[9] = 5
    single = V.vocabulary_summary(one, cells)
    assert math.isclose(single["evenness"], 1 / 64) and math.isclose(single["busiest"], 1.0)
    assert single["top_rows"] == 1.0 and single["lower_half"] == 0.0
    # An independent entropy: two cells at 3:1.
    two = np.zeros(64)
    two[[0, 63]] = [3, 1]
    p = np.array([0.75, 0.25])
    assert math.isclose(V.vocabulary_summary(two, cells)["evenness"], math.exp(-(p * np.log(p)).sum()) / 64)


def test_the_style_against_itself_draws_on_every_cell_and_reuses_nothing():
    style = field()
    index = V.StylePatchIndex(style)
    own = V.style_usage(index, style)
    cells = V.style_cells(*style.shape[:2])
    summary = V.vocabulary_summary(own.counts(cells), cells)
    assert summary["evenness"] > 0.97
    assert summary["busiest"] < 0.2
    assert V.reuse(own)["reuse"] < 1.5


def test_a_texture_tiled_from_one_piece_draws_on_its_cells_only():
    style = field()
    index = V.StylePatchIndex(style)
    piece = style[32:64, 64:96]  # exactly cells (2..3, 4..5) of the 8x8 grid
    tiled = np.tile(piece, (8, 8, 1))
    used = V.usage(index, [tiled], [np.ones(tiled.shape[:2], bool)], 1.0)
    cells = V.style_cells(*style.shape[:2])
    counts = used.counts(cells).reshape(8, 8)
    summary = V.vocabulary_summary(counts.ravel(), cells)
    # Patches across the piece's edges match anywhere; the rest come from its four cells.
    assert counts[2:4, 4:6].sum() / counts.sum() > 0.5
    assert summary["evenness"] < 0.3
    # The tiled texture covers 4 style images: a tiling would use each patch 4 times, the piece
    # 16 times as often (the style's area over the piece's).
    r = V.reuse(used)
    assert abs(r["tilings"] - 4.0) < 0.5
    assert r["reuse"] > 6


def test_turned_and_mirrored_copies_are_found_where_they_came_from():
    style = field()
    index = V.StylePatchIndex(style)
    rng = np.random.default_rng(3)
    for k, mirrored in V.ORIENTATIONS:
        top, left = (int(v) for v in rng.integers(0, 128 - 8, 2) // 2 * 2)
        patch = style[top : top + 8, left : left + 8]
        shown = np.rot90(patch, k)
        if mirrored:
            shown = shown[:, ::-1]
        vector = np.ascontiguousarray(shown.transpose(2, 0, 1)).reshape(1, -1)
        centre = index.match(vector)[0]
        assert np.allclose(centre, (top + 3.5, left + 3.5)), (k, mirrored)
