"""The chart-border graph cut, checked against a brute-force minimum cut."""

from __future__ import annotations

import itertools

import numpy as np

from styletex_usd.painting.seams import SCALE, cut_between


def cut_cost(take_a, pairs, difference):
    cost = 0.0
    for i, j in pairs:
        if take_a[i] != take_a[j]:
            cost += int(SCALE * (difference[i] + difference[j])) + 1
    return cost


def test_cut_is_the_minimum_over_all_labelings():
    rng = np.random.default_rng(3)
    from scipy.spatial import cKDTree

    for trial in range(5):
        positions = np.c_[rng.uniform(0, 4, 12), rng.uniform(0, 1, 12), np.zeros(12)]
        color_a = rng.uniform(size=(12, 3))
        color_b = rng.uniform(size=(12, 3))
        tied_a = positions[:, 0] < 0.8
        tied_b = positions[:, 0] > 3.2
        if not tied_a.any() or not tied_b.any():
            continue
        radius = 1.3
        take_a = cut_between(positions, color_a, color_b, tied_a, tied_b, radius, own_a=positions[:, 0] < 2)
        assert take_a[tied_a].all() and not take_a[tied_b].any()
        pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
        difference = np.linalg.norm(color_a - color_b, axis=1)
        free = np.flatnonzero(~tied_a & ~tied_b)
        best = np.inf
        for bits in itertools.product([False, True], repeat=len(free)):
            labels = tied_a.copy()
            labels[free] = bits
            best = min(best, cut_cost(labels, pairs, difference))
        assert cut_cost(take_a, pairs, difference) == best, trial


def test_cut_follows_where_the_two_paintings_agree():
    # A strip of texels from a (x = 0) to b (x = 1); the paintings agree only around x = 0.7.
    x = np.linspace(0, 1, 41)
    positions = np.c_[np.repeat(x, 5), np.tile(np.linspace(0, 0.1, 5), 41), np.zeros(205)]
    color_a = np.zeros((205, 3))
    color_b = np.ones((205, 3))
    agree = np.abs(positions[:, 0] - 0.7) < 0.02
    color_b[agree] = 0.0
    take_a = cut_between(
        positions, color_a, color_b, positions[:, 0] < 0.1, positions[:, 0] > 0.9, 0.03, own_a=positions[:, 0] < 0.5
    )
    boundary = positions[take_a, 0].max()
    assert 0.66 < boundary < 0.74


def test_without_ties_on_both_sides_each_texel_keeps_its_own_chart():
    positions = np.c_[np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)]
    own = np.arange(10) < 5
    out = cut_between(positions, np.zeros((10, 3)), np.ones((10, 3)), own & False, ~own, 0.2, own_a=own)
    assert np.array_equal(out, own)
