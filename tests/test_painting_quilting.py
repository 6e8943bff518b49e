"""Image quilting: the FFT errors and the cuts against brute force, and what the synthesis must keep
of a style (its pixels, its straight stripes and grout lines), with and without a luminance guide.

Every reference here is computed independently of the module: loops over positions, enumeration
of every path.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import ndimage

from styletex_usd.painting import quilting
from styletex_usd.painting.quilting import (
    QuiltConfig,
    block_errors,
    cut_mask,
    l_cut_paths,
    min_cut_path,
    overlap_errors,
    quilt,
)

LUMA = np.array([0.2126, 0.7152, 0.0722])


def smooth_noise(size: int, seed: int, sigma: float = 3.0) -> np.ndarray:
    """Blobs of colour: a texture with no exact repeats, so every candidate position differs."""
    rng = np.random.default_rng(seed)
    image = ndimage.gaussian_filter(rng.random((size, size, 3)), (sigma, sigma, 0))
    image = (image - image.min()) / (image.max() - image.min())
    return image.astype(np.float32)


def stripes(height: int, width: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """2-px dark vertical stripes on a light ground at irregular spacing; also the dark columns."""
    rng = np.random.default_rng(seed)
    dark = np.zeros(width, bool)
    x = int(rng.integers(0, 6))
    while x < width:
        dark[x : x + 2] = True
        x += 2 + int(rng.integers(5, 13))
    image = np.where(dark[None, :, None], 0.1, 0.9) * np.ones((height, 1, 3))
    return image.astype(np.float32), dark


GROUT = 0.12


def tiles(size: int, tile: int, seed: int) -> np.ndarray:
    """Square tiles of random colours (never the grout's) separated by 2-px grout lines."""
    rng = np.random.default_rng(seed)
    cells = rng.uniform(0.4, 1.0, (size // tile + 1, size // tile + 1, 3))
    image = np.repeat(np.repeat(cells, tile, 0), tile, 1)[:size, :size].copy()
    grout = (np.arange(size) % tile) < 2
    image[grout] = GROUT
    image[:, grout] = GROUT
    return image.astype(np.float32)


def is_grout(image: np.ndarray) -> np.ndarray:
    return (np.abs(image - GROUT) < 0.02).all(-1)


def correlation(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


# --- the candidate errors -------------------------------------------------------------------------


def brute_ssd(style, template, mask):
    b = template.shape[0]
    out = np.zeros((style.shape[0] - b + 1, style.shape[1] - b + 1))
    for y in range(out.shape[0]):
        for x in range(out.shape[1]):
            diff = style[y : y + b, x : x + b].astype(np.float64) - template
            out[y, x] = (diff**2 * mask[..., None]).sum()
    return out


@pytest.mark.parametrize("seed", range(4))
def test_the_fft_masked_ssd_equals_a_loop_over_every_position(seed):
    rng = np.random.default_rng(seed)
    style = rng.random((13, 11, 3)).astype(np.float32)
    b = 5
    template = rng.random((b, b, 3))
    mask = rng.random((b, b)) < 0.5  # any mask, not only the strips quilting uses
    got = overlap_errors(style, template, mask)
    want = brute_ssd(style, template, mask)
    assert got.shape == (9, 7)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # A template cut from the style matches itself exactly there (and the error is never negative).
    exact = overlap_errors(style, style[3 : 3 + b, 4 : 4 + b].astype(np.float64), mask)
    assert exact[3, 4] == pytest.approx(0.0, abs=1e-9) and exact.min() >= 0.0


def test_the_combined_error_weighs_per_pixel_means_of_overlap_and_guide():
    rng = np.random.default_rng(7)
    style = rng.random((12, 14, 3)).astype(np.float32)
    style_guide = rng.random((12, 14))
    b = 6
    template, guide_template = rng.random((b, b, 3)), rng.random((b, b))
    mask = np.zeros((b, b), bool)
    mask[:, :2] = mask[:2, :] = True
    weight = 2.0
    got = block_errors(
        style, template, mask, guide_weight=weight, style_guide=style_guide, guide_template=guide_template
    )
    guide = np.zeros_like(got)
    for y in range(guide.shape[0]):
        for x in range(guide.shape[1]):
            guide[y, x] = ((style_guide[y : y + b, x : x + b] - guide_template) ** 2).mean()
    overlap = brute_ssd(style, template, mask) / (3 * mask.sum())
    a = weight / (1 + weight)
    np.testing.assert_allclose(got, (1 - a) * overlap + a * guide, rtol=1e-9, atol=1e-12)
    # No weight: the overlap term alone; an empty mask with a guide: the guide term alone.
    np.testing.assert_allclose(block_errors(style, template, mask), overlap, rtol=1e-9, atol=1e-12)
    empty = np.zeros_like(mask)
    only_guide = block_errors(
        style, template, empty, guide_weight=weight, style_guide=style_guide, guide_template=guide_template
    )
    np.testing.assert_allclose(only_guide, guide, rtol=1e-9, atol=1e-12)


# --- the cuts ------------------------------------------------------------------------------------


def monotone_paths(rows: int, cols: int, start_col: int | None = None):
    """Every 8-connected top-to-bottom path (one column per row, steps of at most one column)."""
    starts = range(cols) if start_col is None else [start_col]
    for start in starts:
        for steps in itertools.product((-1, 0, 1), repeat=rows - 1):
            path = [start]
            for step in steps:
                path.append(path[-1] + step)
            if all(0 <= c < cols for c in path):
                yield path


def path_cost(cost, path):
    return sum(cost[r, c] for r, c in enumerate(path))


@pytest.mark.parametrize("shape", [(5, 3), (6, 4), (4, 1), (1, 5), (7, 2), (3, 6)])
def test_the_dp_cut_is_the_cheapest_monotone_path(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(5):
        cost = rng.random(shape)
        path = min_cut_path(cost)
        assert path.shape == (shape[0],) and path.dtype == np.int64
        assert np.all((path >= 0) & (path < shape[1])) and np.all(np.abs(np.diff(path)) <= 1)
        best = min(path_cost(cost, p) for p in monotone_paths(*shape))
        assert path_cost(cost, path) == pytest.approx(best, rel=1e-12)


def test_the_l_cut_is_the_cheapest_pair_of_paths_meeting_in_the_corner():
    rng = np.random.default_rng(3)
    b, overlap = 5, 2
    for _ in range(5):
        error = rng.random((b, b))
        i, j, vertical, horizontal = l_cut_paths(error, overlap)
        assert len(vertical) == b - i and len(horizontal) == b - j
        assert vertical[0] == j and horizontal[0] == i
        got = sum(error[i + k, c] for k, c in enumerate(vertical))
        got += sum(error[r, j + k] for k, r in enumerate(horizontal)) - error[i, j]
        best = np.inf
        for mi, mj in itertools.product(range(overlap), repeat=2):
            down = min(path_cost(error[mi:, :overlap], p) for p in monotone_paths(b - mi, overlap, mj))
            right = min(path_cost(error[:overlap, mj:].T, p) for p in monotone_paths(b - mj, overlap, mi))
            best = min(best, down + right - error[mi, mj])
        assert got == pytest.approx(best, rel=1e-12)


def test_the_cut_keeps_the_new_block_outside_the_overlap_and_follows_the_paths():
    rng = np.random.default_rng(5)
    b, overlap = 8, 3
    error = rng.random((b, b))
    for left, top in [(True, False), (False, True), (True, True)]:
        region = np.zeros((b, b), bool)
        region[:, :overlap] |= left
        region[:overlap, :] |= top
        assert cut_mask(error, overlap, left=left, top=top)[~region].all()
    keep = cut_mask(error, overlap, left=True, top=False)
    np.testing.assert_array_equal(keep, np.arange(b)[None, :] >= min_cut_path(error[:, :overlap])[:, None])
    keep = cut_mask(error, overlap, left=False, top=True)
    np.testing.assert_array_equal(keep, np.arange(b)[:, None] >= min_cut_path(error[:overlap, :].T)[None, :])
    # The L: the new side starts on each path, beside the corner square where only one path runs.
    keep = cut_mask(error, overlap, left=True, top=True)
    i, j, vertical, horizontal = l_cut_paths(error, overlap)
    assert keep[i, j]
    for r in range(overlap, b):
        c = vertical[r - i]
        assert keep[r, c:].all() and not keep[r, :c].any()
    for c in range(overlap, b):
        r = horizontal[c - j]
        assert keep[r:, c].all() and not keep[:r, c].any()
    # A wall of zero error: the vertical cut runs along it.
    walled = np.ones((b, b))
    walled[:, 1] = 0.0
    np.testing.assert_array_equal(min_cut_path(walled[:, :overlap]), np.ones(b))


# --- the synthesis ---------------------------------------------------------------------------------


def test_without_feathering_every_output_pixel_is_a_style_pixel():
    rng = np.random.default_rng(11)
    palette = rng.random((300, 3)).astype(np.float32)
    style = palette[np.repeat(np.repeat(rng.integers(0, 300, (32, 32)), 2, 0), 2, 1)]
    colours = {tuple(c) for c in style.reshape(-1, 3).tolist()}
    assert len(colours) > 200
    hard = quilt(style, 96, 112, QuiltConfig(block=12, feather=0), np.random.default_rng(0))
    assert hard.shape == (96, 112, 3) and hard.dtype == np.float32
    assert all(tuple(c) in colours for c in hard.reshape(-1, 3).tolist())
    # The check can fail: feathered seams mix colours (and stay within the style's range).
    soft = quilt(style, 96, 112, QuiltConfig(block=12, feather=2), np.random.default_rng(0))
    assert sum(tuple(c) not in colours for c in soft.reshape(-1, 3).tolist()) > 50
    assert np.isfinite(soft).all() and style.min() <= soft.min() and soft.max() <= style.max()


def choose_anywhere(monkeypatch):
    """Blocks picked uniformly at random, ignoring the error: what the criterion is measured against."""

    def anywhere(err, magnitude, tolerance, rng):
        return int(rng.integers(err.shape[0])), int(rng.integers(err.shape[1]))

    monkeypatch.setattr(quilting, "_choose", anywhere)


def stripe_scores(image: np.ndarray) -> tuple[float, float]:
    grey = image.mean(-1)
    profile = grey.mean(0)
    pure = float(np.mean((profile < 0.2) | (profile > 0.8)))
    dx = np.abs(np.diff(grey, axis=1)).mean()
    dy = np.abs(np.diff(grey, axis=0)).mean()
    return pure, float(dx / max(dy, 1e-12))


def test_straight_stripes_stay_straight(monkeypatch):
    style, dark = stripes(64, 96, seed=2)
    config = QuiltConfig(block=20)
    out = quilt(style, 128, 160, config, np.random.default_rng(0))
    pure, ratio = stripe_scores(out)
    assert pure > 0.9, f"only {pure:.0%} of the columns are pure dark or pure light"
    assert ratio > 50, f"horizontal / vertical gradient ratio {ratio:.1f}"
    assert 0.5 * dark.mean() < np.mean(out.mean((0, 2)) < 0.5) < 1.5 * dark.mean()
    # The criterion is what keeps them straight: blocks chosen at random break them.
    choose_anywhere(monkeypatch)
    random_pure, random_ratio = stripe_scores(quilt(style, 128, 160, config, np.random.default_rng(0)))
    assert random_pure < 0.6 and random_ratio < 50


def grout_scores(image: np.ndarray) -> tuple[float, float]:
    """Fraction of grout pixels, and the fraction of those on a line of grout across the image."""
    grout = is_grout(image)
    rows = grout.mean(1) > 0.85
    cols = grout.mean(0) > 0.85
    on_line = grout & (rows[:, None] | cols[None, :])
    return float(grout.mean()), float(on_line.sum() / max(grout.sum(), 1))


def test_tiles_keep_their_grout_lines(monkeypatch):
    style = tiles(96, 16, seed=4)
    style_fraction, style_lines = grout_scores(style)
    assert style_lines == 1.0
    out = quilt(style, 160, 176, QuiltConfig(block=24), np.random.default_rng(1))
    fraction, lines = grout_scores(out)
    assert abs(fraction - style_fraction) < 0.04, (fraction, style_fraction)
    assert lines > 0.9, f"only {lines:.0%} of the grout lies on straight lines"
    choose_anywhere(monkeypatch)
    _, random_lines = grout_scores(quilt(style, 160, 176, QuiltConfig(block=24), np.random.default_rng(1)))
    assert random_lines < 0.6


def test_the_same_seed_gives_the_same_bytes_and_another_seed_another_texture():
    style = smooth_noise(48, seed=0)
    config = QuiltConfig(block=12)
    first = quilt(style, 70, 90, config, np.random.default_rng(42))
    again = quilt(style, 70, 90, config, np.random.default_rng(42))
    other = quilt(style, 70, 90, config, np.random.default_rng(43))
    assert first.tobytes() == again.tobytes()
    assert np.abs(first - other).mean() > 0.01


def test_a_large_output_draws_on_many_places_of_the_style():
    style = smooth_noise(64, seed=1)
    config = QuiltConfig(block=16, feather=1)
    positions: list[tuple[int, int]] = []
    out = quilt(style, 256, 256, config, np.random.default_rng(0), positions=positions)
    overlap, step = config.overlap_px, config.block - config.overlap_px
    per_side = -(-(256 - overlap) // step)
    assert len(positions) == per_side**2
    counts = np.unique(np.array(positions), axis=0, return_counts=True)[1]
    assert len(counts) > 0.4 * len(positions), f"{len(counts)} distinct places for {len(positions)} blocks"
    assert counts.max() < 0.05 * len(positions)
    ys, xs = np.array(positions).T
    assert np.ptp(ys) > 32 and np.ptp(xs) > 32
    # The positions are the true sources: the part of each block no seam touches is a verbatim copy.
    for k, (sy, sx) in enumerate(positions):
        y, x = (k // per_side) * step, (k % per_side) * step
        if y + step <= 256 and x + step <= 256:
            got = out[y + overlap : y + step, x + overlap : x + step]
            np.testing.assert_array_equal(got, style[sy + overlap : sy + step, sx + overlap : sx + step])


def test_a_luminance_guide_pulls_the_texture_towards_the_target():
    style = smooth_noise(64, seed=3, sigma=4.0)
    style_guide = style @ LUMA
    height, width = 96, 128
    target = np.broadcast_to(np.linspace(0.0, 1.0, width), (height, width)).copy()
    scores = {}
    for weight in (0.0, 2.0):
        config = QuiltConfig(block=12, guide_weight=weight)
        out = quilt(
            style, height, width, config, np.random.default_rng(0), style_guide=style_guide, target_guide=target
        )
        scores[weight] = correlation(out @ LUMA, target)
    assert scores[2.0] > 0.6 and scores[2.0] > scores[0.0] + 0.4, scores


def test_tiny_outputs_and_a_block_as_large_as_the_style_work():
    style = smooth_noise(16, seed=5)
    out = quilt(style, 5, 7, QuiltConfig(block=8), np.random.default_rng(0))
    assert out.shape == (5, 7, 3) and out.dtype == np.float32
    out = quilt(style, 40, 30, QuiltConfig(block=16, feather=0), np.random.default_rng(0))
    assert out.shape == (40, 30, 3) and np.isfinite(out).all()


# --- bad arguments ---------------------------------------------------------------------------------

STYLE = smooth_noise(32, seed=9)
RNG = np.random.default_rng


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: QuiltConfig(block=3), "block"),
        (lambda: QuiltConfig(block=8.0), "block"),
        (lambda: QuiltConfig(block=8, overlap=0.5), "overlap"),
        (lambda: QuiltConfig(block=8, overlap=0.0), "overlap"),
        (lambda: QuiltConfig(block=8, tolerance=-0.1), "tolerance"),
        (lambda: QuiltConfig(block=8, feather=-1), "feather"),
        (lambda: QuiltConfig(block=8, feather=1.5), "feather"),
        (lambda: QuiltConfig(block=8, guide_weight=-1.0), "guide_weight"),
        (lambda: QuiltConfig(block=8, guide_weight=float("nan")), "guide_weight"),
        (lambda: quilt(STYLE, 64, 64, QuiltConfig(block=40), RNG(0)), "block"),
        (lambda: quilt(STYLE[..., 0], 64, 64, QuiltConfig(block=8), RNG(0)), "style"),
        (lambda: quilt(np.dstack([STYLE, STYLE, STYLE]), 64, 64, QuiltConfig(block=8), RNG(0)), "style"),
        (lambda: QuiltConfig(block=8, coverage=-1.0), "coverage"),
        (lambda: quilt(np.where(STYLE > 0.5, np.nan, STYLE), 64, 64, QuiltConfig(block=8), RNG(0)), "style"),
        (lambda: quilt(STYLE, 0, 64, QuiltConfig(block=8), RNG(0)), "height"),
        (lambda: quilt(STYLE, 64, 2.5, QuiltConfig(block=8), RNG(0)), "width"),
        (lambda: quilt(STYLE, 64, 64, QuiltConfig(block=8), 0), "rng"),
        (lambda: quilt(STYLE, 64, 64, QuiltConfig(block=8, guide_weight=1.0), RNG(0)), "guide_weight"),
        (lambda: quilt(STYLE, 64, 64, QuiltConfig(block=8), RNG(0), style_guide=STYLE[..., 0]), "target_guide"),
        (
            lambda: quilt(
                STYLE,
                64,
                64,
                QuiltConfig(block=8),
                RNG(0),
                style_guide=STYLE[:8, :, 0],
                target_guide=np.zeros((64, 64)),
            ),
            "style_guide",
        ),
        (
            lambda: quilt(
                STYLE, 64, 64, QuiltConfig(block=8), RNG(0), style_guide=STYLE[..., 0], target_guide=np.zeros((64, 63))
            ),
            "target_guide",
        ),
        (lambda: min_cut_path(np.zeros(5)), "cost"),
        (lambda: overlap_errors(STYLE, np.zeros((4, 5, 3)), np.ones((4, 5), bool)), "template"),
        (lambda: overlap_errors(STYLE, np.zeros((4, 4, 3)), np.ones((4, 3), bool)), "mask"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def sparse_marks(size: int, seed: int) -> np.ndarray:
    """Short dark dashes over the left half of a plain light ground (the right half is bare, as
    much of an ink drawing is)."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size, 3), 0.92)
    for _ in range(size * size // 500):
        y, x = rng.integers(0, size - 3), rng.integers(0, size // 2 - 14)
        img[y : y + 3, x : x + 14] = 0.08
    return img


def dark_fraction(image: np.ndarray) -> float:
    return float((image.mean(axis=-1) < 0.5).mean())


def test_tone_balance_keeps_the_mix_of_marks_and_ground():
    # Without balance, plain blocks match plain overlaps best and the output drifts to bare ground;
    # with it, the output keeps about the style's share of marks.
    style = sparse_marks(128, 0)
    target = dark_fraction(style)
    fractions = {}
    for balance in (0.0, 2.0):
        config = QuiltConfig(block=24, overlap=0.25, tolerance=0.1, feather=0, balance=balance)
        fractions[balance] = np.mean(
            [dark_fraction(quilt(style, 192, 192, config, np.random.default_rng(s))) for s in range(3)]
        )
    assert fractions[0.0] < 0.6 * target
    assert abs(fractions[2.0] - target) < 0.35 * target


def test_balance_must_be_a_number_at_least_zero():
    with pytest.raises(ValueError, match="balance"):
        QuiltConfig(block=8, balance=-1.0)
