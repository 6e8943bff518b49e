"""The colour measures (evaluate/colours.py) against hand computations: a hue turned by 90 degrees,
a known permutation of pairwise distances, a cut-out's hidden colour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import spearmanr
from test_evaluate_features import SIDE, square, textured

from benchmarks.evaluate import colours as C
from benchmarks.evaluate.imageops import srgb_to_lab


def flat(rgb) -> np.ndarray:
    return np.broadcast_to(np.asarray(rgb, np.float32), (SIDE, SIDE, 3)).copy()


def lab_object(prim: str, old, new) -> C.ObjectColour:
    return C.ObjectColour(prim, tuple(map(float, old)), tuple(map(float, new)))


def turned(lab, degrees: float) -> tuple[float, float, float]:
    """``lab`` with its hue turned by ``degrees`` (lightness and chroma kept)."""
    angle = math.radians(degrees)
    a, b = lab[1], lab[2]
    return (lab[0], a * math.cos(angle) - b * math.sin(angle), a * math.sin(angle) + b * math.cos(angle))


def test_the_mean_colour_is_the_mean_cielab_of_the_surface():
    mesh = square()
    red = (0.8, 0.2, 0.1)
    colour = C.object_colour(mesh, textured(flat(red), mesh), flat(red), samples=500)
    expected = srgb_to_lab(np.array([red], np.float32))[0]
    assert colour.old == pytest.approx(tuple(expected), abs=1e-3)
    assert colour.new == pytest.approx(tuple(expected), abs=1e-3)
    assert colour.hue_shift == pytest.approx(0.0, abs=1e-3)
    assert colour.old_chroma == pytest.approx(math.hypot(expected[1], expected[2]), abs=1e-3)


def test_a_hue_turned_by_90_degrees_fails_and_by_20_passes():
    base = (50.0, 40.0, 20.0)
    objects = [lab_object("/a", base, turned(base, 90)), lab_object("/b", base, turned(base, 20))]
    assert objects[0].hue_shift == pytest.approx(90.0)
    share, kept, saturated = C.hue_kept(objects)
    assert (kept, saturated) == (1, 2) and share == pytest.approx(0.5)
    # Across the +-180 degree cut: -170 and +170 are 20 degrees apart.
    assert C.hue_difference(-170.0, 170.0) == pytest.approx(20.0)


def test_grey_objects_are_not_counted_for_hue():
    grey = (60.0, 3.0, -4.0)  # chroma 5 < 15
    objects = [lab_object("/grey", grey, turned(grey, 120))]
    assert C.hue_kept(objects) == (None, 0, 0)


def test_colour_rank_of_a_known_permutation():
    rng = np.random.default_rng(3)
    old = rng.uniform(-40, 60, (5, 3))
    # The new colours: the old ones, scaled (distances scaled: same order) -> rank 1.
    same = [lab_object(f"/o{i}", o, 2.0 * o) for i, o in enumerate(old)]
    assert C.colour_rank(same) == pytest.approx(1.0)
    # New colours with objects 0 and 1 swapped: the rank is Spearman's of the two distance lists,
    # computed here by hand from the pairs.
    swapped = old[[1, 0, 2, 3, 4]]
    objects = [lab_object(f"/o{i}", o, n) for i, (o, n) in enumerate(zip(old, swapped, strict=True))]
    pairs = [(i, j) for i in range(5) for j in range(i + 1, 5)]
    d_old = [np.linalg.norm(old[i] - old[j]) for i, j in pairs]
    d_new = [np.linalg.norm(swapped[i] - swapped[j]) for i, j in pairs]
    assert C.colour_rank(objects) == pytest.approx(spearmanr(d_old, d_new).statistic)
    assert C.colour_rank(objects) < 1.0
    assert math.isnan(C.colour_rank(objects[:2]))  # one pair: no rank


def test_a_cut_outs_hidden_texels_are_no_part_of_its_colour():
    mesh = square()
    texture = flat((0.1, 0.6, 0.1))
    texture[:, 32:] = (1.0, 0.0, 1.0)  # magenta where transparent
    alpha = np.zeros((SIDE, SIDE), np.float32)
    alpha[:, 2:30] = 1.0
    base = textured(texture, mesh, alpha=alpha, threshold=0.5)
    colour = C.object_colour(mesh, base, texture, samples=2000)
    green = srgb_to_lab(np.array([[0.1, 0.6, 0.1]], np.float32))[0]
    assert colour.old == pytest.approx(tuple(green), abs=0.5)
