"""The subject guard: what a style image shows once is found (self-similarity), and quilting never
copies it, whole or joined again from pieces; what it repeats is copied as before."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.evaluate.leakage import find_matches
from benchmarks.evaluate.planted_styles import planted_style
from styletex_usd.painting.guard import SubjectGuard, fitted_guard
from styletex_usd.painting.quilting import QuiltConfig, quilt
from styletex_usd.painting.resample import shrink
from styletex_usd.painting.uniqueness import analyse_style, window_uniqueness

SIZE = 256  # planted styles at the painter's preview size


@pytest.fixture(scope="module")
def hatching_person():
    return planted_style("figure_hatching", size=SIZE)


def figure_box(style, k=0):
    f = style.figures[k]
    return f.top, f.left, f.height, f.width


def test_a_figure_is_more_unique_than_any_window_of_its_field(hatching_person):
    # Independent check of the uniqueness score: the window centred on the figure is the image's
    # most unique window of that size, and a window of the plain field is never near it.
    plain = planted_style("figure_hatching", size=SIZE, plain=True).image
    top, left, h, w = figure_box(hatching_person)
    side = max(h, w)
    z, tops, lefts = window_uniqueness(hatching_person.image, side, 4, 3)
    i, j = np.unravel_index(np.argmax(z), z.shape)
    centre = (tops[i] + side / 2, lefts[j] + side / 2)
    assert abs(centre[0] - (top + h / 2)) < side / 2 and abs(centre[1] - (left + w / 2)) < side / 2
    z_plain, _, _ = window_uniqueness(plain, side, 4, 3)
    assert z.max() > 1.1 * z_plain.max()


def test_every_block_that_holds_the_figure_is_forbidden(hatching_person):
    uniqueness = analyse_style(hatching_person.image)
    guard = SubjectGuard.for_style(uniqueness, SIZE, share=1.0)
    top, left, h, w = figure_box(hatching_person)
    for block in (round(0.33 * SIZE), round(0.4 * SIZE)):
        n = SIZE - block + 1
        forbidden = guard.forbidden(block, (n, n))
        ys = np.arange(n)
        holds = np.outer((ys <= top) & (ys + block >= top + h), (ys <= left) & (ys + block >= left + w))
        assert holds.any() and forbidden[holds].all()
        assert forbidden.mean() < 0.95  # some of the field is still there to copy


def test_forbidden_positions_agree_with_a_brute_force_count():
    uniqueness = analyse_style(planted_style("stars_dots", size=SIZE).image)
    guard = SubjectGuard.for_style(uniqueness, SIZE, share=0.6)
    block = 60
    n = SIZE - block + 1
    forbidden = guard.forbidden(block, (n, n))
    rng = np.random.default_rng(0)
    for y, x in rng.integers(0, n, size=(200, 2)):
        expected = any(
            max(0.0, min(y + block, t + s) - max(y, t)) * max(0.0, min(x + block, lft + s) - max(x, lft))
            >= 0.6 * s * s
            for t, lft, s in guard.windows
        )
        assert forbidden[y, x] == expected
        assert guard.holds(y, x, y + block, x + block) == expected


def test_a_periodic_or_uniform_style_flags_nothing():
    yy, xx = np.mgrid[0:128, 0:128]
    stripes = np.repeat((((xx + yy) % 16) < 5)[..., None], 3, axis=2).astype(np.float32)
    flat = np.full((128, 128, 3), 0.4, np.float32)
    for image in (stripes, flat):
        assert len(analyse_style(image).windows) == 0


@pytest.mark.parametrize("name", ["figure_hatching", "stars_dots", "letters_strokes"])
def test_guarded_quilting_copies_no_figure_whole_where_unguarded_quilting_does(name):
    planted = planted_style(name, size=512)
    style = shrink(planted.image, SIZE / 512)
    block = round(0.3333 * SIZE)
    guard, block = fitted_guard(analyse_style(planted.image), style.shape[:2], block, min_block=6)
    config = QuiltConfig(block=block, balance=2.0)

    def copies(canvas):
        found = 0
        for figure in planted.figures:
            template, mask = figure.template(planted.image)
            template = shrink(template, SIZE / 512)
            mask = shrink(mask.astype(np.float32)[..., None].repeat(3, 2), SIZE / 512)[..., 0] > 0.5
            valid = np.ones(canvas.shape[:2], bool)
            found += len(find_matches(canvas, valid, template, mask, max(mask.shape)))
        return found

    free = sum(copies(quilt(style, 2 * SIZE, 2 * SIZE, config, np.random.default_rng(s))) for s in (1, 2))
    guarded = sum(
        copies(quilt(style, 2 * SIZE, 2 * SIZE, config, np.random.default_rng(s), guard=guard)) for s in (1, 2)
    )
    assert free > 0  # the figure is there to be copied: the detector sees it
    assert guarded == 0


def test_a_guard_keeps_quilting_deterministic(hatching_person):
    guard, block = fitted_guard(analyse_style(hatching_person.image), (SIZE, SIZE), 80, min_block=6)
    config = QuiltConfig(block=block)
    a = quilt(hatching_person.image, 200, 200, config, np.random.default_rng(5), guard=guard)
    b = quilt(hatching_person.image, 200, 200, config, np.random.default_rng(5), guard=guard)
    assert a.tobytes() == b.tobytes()


def test_the_repeating_painting_of_a_huge_surface_is_guarded_too():
    """A ground plane's tileable painting (``tileable.periodic_quilt``, wrap-around blocks included)
    copies no figure whole with the guard; without it the same seeds do."""
    from styletex_usd.painting.tileable import periodic_quilt

    planted = planted_style("letters_strokes", size=512)
    style = shrink(planted.image, SIZE / 512)
    guard, block = fitted_guard(analyse_style(planted.image), style.shape[:2], round(0.3333 * SIZE), min_block=6)
    config = QuiltConfig(block=block, balance=2.0)

    def copies(piece):
        wrapped = np.tile(piece, (2, 2, 1))  # the repeat as it shows on the surface, seams included
        found = 0
        for figure in planted.figures:
            template, mask = figure.template(planted.image)
            template = shrink(template, SIZE / 512)
            mask = shrink(mask.astype(np.float32)[..., None].repeat(3, 2), SIZE / 512)[..., 0] > 0.5
            found += len(find_matches(wrapped, np.ones(wrapped.shape[:2], bool), template, mask, max(mask.shape)))
        return found

    blocks = 6
    free = sum(copies(periodic_quilt(style, blocks, config, np.random.default_rng(s))) for s in (1, 2))
    guarded = sum(copies(periodic_quilt(style, blocks, config, np.random.default_rng(s), guard=guard)) for s in (1, 2))
    assert free > 0
    assert guarded == 0
