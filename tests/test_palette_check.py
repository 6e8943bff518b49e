"""The palette check (``measures.palette_p80`` and ``measures.palette_occupancy``) says what it claims:
the style and a re-arrangement of its own pixels pass, and it fails what it exists to catch: foreign
colours (p80), and marks averaged into a mush or a texture of one of the style's colours (occupancy)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from benchmarks.evaluate import measures as ms
from benchmarks.evaluate.procedural_styles import style_image
from styletex_usd.painting.quilting import QuiltConfig, quilt


@pytest.fixture(scope="module")
def hatching() -> np.ndarray:
    return style_image("hatching", size=256)


def one(image: np.ndarray, mask: np.ndarray | None = None):
    return [image], [np.ones(image.shape[:2], bool) if mask is None else mask]


def test_the_style_and_its_own_pixels_rearranged_pass(hatching):
    itself = ms.palette_check(*one(hatching), hatching)
    assert itself["passes"] and itself["occupancy"] == pytest.approx(0.0, abs=1e-9)
    assert itself["p80"] < 0.1  # what is left is the 8-colour quantisation of the style
    quilted = quilt(hatching, 300, 300, QuiltConfig(block=48, balance=2.0), np.random.default_rng(0))
    check = ms.palette_check(*one(quilted), hatching)
    assert check["passes"], check


def test_foreign_colours_fail_p80(hatching):
    turned = np.clip(hatching[..., ::-1] * np.array([1.0, 0.6, 0.3]), 0, 1).astype(np.float32)
    assert ms.palette_p80(*one(turned), hatching) > ms.CHECK_P80
    assert not ms.palette_check(*one(turned), hatching)["passes"]


def test_marks_averaged_into_a_mush_fail_occupancy(hatching):
    mush = ndimage.gaussian_filter(hatching, (6, 6, 0))  # strokes finer than the texels blend
    occupancy = ms.palette_occupancy(*one(mush), hatching)
    assert occupancy > ms.CHECK_OCCUPANCY
    assert occupancy > 5 * ms.palette_occupancy(*one(hatching), hatching) + 0.3


def test_one_colour_of_the_style_alone_fails_occupancy_though_its_colour_is_right(hatching):
    centres, share = ms.palette_clusters(hatching)
    darkest = centres[np.argmin(centres.sum(axis=1))]
    flat = np.tile(darkest.astype(np.float32), (64, 64, 1))
    assert ms.palette_p80(*one(flat), hatching) < 0.01  # every texel is a style colour ...
    occupancy = ms.palette_occupancy(*one(flat), hatching)
    assert occupancy == pytest.approx(1.0 - share[np.argmin(centres.sum(axis=1))], abs=1e-6)  # ... in the wrong share
    assert occupancy > ms.CHECK_OCCUPANCY


def test_only_the_masked_texels_count(hatching):
    image = hatching.copy()
    mask = np.zeros(image.shape[:2], bool)
    mask[:, :128] = True
    image[:, 128:] = (1.0, 0.0, 1.0)  # a gutter in a colour the style never has
    assert ms.palette_p80([image], [mask], hatching) < ms.CHECK_P80
    assert ms.palette_p80(*one(image), hatching) > ms.CHECK_P80


def test_the_clusters_are_deterministic_and_cover_the_style(hatching):
    centres, share = ms.palette_clusters(hatching, seed=3)
    again, share_again = ms.palette_clusters(hatching, seed=3)
    np.testing.assert_array_equal(centres, again)
    np.testing.assert_array_equal(share, share_again)
    assert centres.shape == (ms.CHECK_COLOURS, 3) and share.sum() == pytest.approx(1.0)
