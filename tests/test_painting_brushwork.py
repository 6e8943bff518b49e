"""Brushwork over tones (painting/brushwork.py), the coverage term of quilting and the style's rarity.

Reference computations are independent of the code under test: a brute-force nearest colour, the
direct box sums of a usage count, the painted style's own pixels.
"""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import shifted_quad as quad

from styletex_usd.colour import srgb_to_lab
from styletex_usd.datatypes import BaseColor
from styletex_usd.painting.brushwork import Palette, StyleLayers, compose
from styletex_usd.painting.config import PainterConfig
from styletex_usd.painting.looks import LookGuide, LookMap, scene_look
from styletex_usd.painting.painter import paint_texture
from styletex_usd.painting.quilt_terms import Coverage, box_sums
from styletex_usd.painting.quilting import QuiltConfig, quilt
from styletex_usd.painting.uniqueness import analyse_style


def two_region_style(size: int = 96, seed: int = 0) -> np.ndarray:
    """A style whose upper half is pale dabs and lower half dark vertical streaks: two kinds of
    brushwork, each in its own tone, as in a painting of leaves above reflections."""
    rng = np.random.default_rng(seed)
    style = np.zeros((size, size, 3), np.float32)
    half = size // 2
    style[:half] = (0.85, 0.7, 0.35)
    for _ in range(60):  # dabs
        y, x = rng.integers(0, half - 4), rng.integers(0, size - 4)
        style[y : y + 4, x : x + 4] = rng.choice([(0.95, 0.85, 0.5), (0.7, 0.45, 0.2)])
    style[half:] = (0.15, 0.12, 0.2)
    for x in range(0, size, 5):  # streaks
        style[half:, x : x + 2] = (0.3, 0.25, 0.35)
    return style


def test_compose_inverts_the_split():
    style = two_region_style()
    layers = StyleLayers.split(style, 24)
    np.testing.assert_allclose(compose(layers.brushwork, layers.tone), layers.lab, atol=1e-3)
    # Lightness is a ratio to the tone: the same marks over a darker tone have less contrast.
    dark = compose(layers.brushwork, layers.tone - np.array([30.0, 0.0, 0.0]))
    assert dark[..., 0].std() < layers.lab[..., 0].std()


def test_palette_gives_the_painting_colour_nearest_by_weighted_cielab():
    rng = np.random.default_rng(3)
    style = rng.random((20, 30, 3)).astype(np.float32)
    lab = srgb_to_lab(style)
    palette = Palette(style, lab)
    queries = np.concatenate([lab.reshape(-1, 3)[:50], rng.random((200, 3)) * [100, 120, 120] - [0, 60, 60]])
    got = palette.nearest(queries)
    # Brute force over every painting pixel, lightness counted twice (LIGHTNESS_WEIGHT), each query
    # rounded to its lookup cube first.
    cube = np.round(queries / 0.5) * 0.5
    weight = np.array([2.0, 1.0, 1.0])
    distance = (((cube[:, None, :] - lab.reshape(1, -1, 3)) * weight) ** 2).sum(-1)
    want = style.reshape(-1, 3)[distance.argmin(axis=1)]
    # Equal colours up to ties between pixels that round to one palette entry.
    assert np.abs(got - want).max() < 0.02
    # Every answer is one of the painting's own colours.
    pixels = {tuple(p) for p in np.round(style.reshape(-1, 3), 6)}
    assert all(tuple(p) in pixels for p in np.round(got, 6))


def test_coverage_keeps_the_count_under_every_block_position():
    rng = np.random.default_rng(1)
    coverage = Coverage((40, 60), 9)
    counts = np.zeros((40, 60))
    for _ in range(40):
        sy, sx = int(rng.integers(32)), int(rng.integers(52))
        coverage.placed(sy, sx)
        counts[sy : sy + 9, sx : sx + 9] += 1
    np.testing.assert_allclose(coverage.under, box_sums(counts, 9))
    penalty = coverage.penalty()
    assert penalty.min() == 0.0
    assert np.unravel_index(penalty.argmax(), penalty.shape) == np.unravel_index(
        box_sums(counts, 9).argmax(), penalty.shape
    )


def source_cells(positions, block, shape, cells=4) -> np.ndarray:
    """Shares of a cells x cells grid of the style covered by the copied blocks."""
    counts = np.zeros((cells, cells))
    for sy, sx in positions:
        ys = np.minimum(((sy + np.arange(block) + 0.5) / shape[0] * cells).astype(int), cells - 1)
        xs = np.minimum(((sx + np.arange(block) + 0.5) / shape[1] * cells).astype(int), cells - 1)
        counts += np.outer(np.bincount(ys, minlength=cells), np.bincount(xs, minlength=cells))
    return counts / counts.sum()


def evenness(shares: np.ndarray) -> float:
    p = shares[shares > 0]
    return float(np.exp(-(p * np.log(p)).sum()) / shares.size)


def test_coverage_spreads_copies_over_the_whole_style():
    style = two_region_style()
    layers = StyleLayers.split(style, 16)
    found = {}
    for weight in (0.0, 2.0):
        positions: list = []
        config = QuiltConfig(block=16, tolerance=0.1, coverage=weight)
        quilt(layers.brushwork, 160, 160, config, np.random.default_rng(0), positions=positions)
        found[weight] = evenness(source_cells(positions, 16, style.shape))
    assert found[2.0] > found[0.0] + 0.05
    assert found[2.0] > 0.85


def test_rare_places_are_avoided_by_the_coverage_term():
    style = two_region_style()
    rare = np.zeros(style.shape[:2], np.float32)
    rare[:, :32] = 1.0  # the left third "shows something once"
    positions: list = []
    config = QuiltConfig(block=16, coverage=2.0)
    quilt(style, 160, 160, config, np.random.default_rng(0), positions=positions, rare=rare)
    left = np.mean([sx + 8 < 32 for _, sx in positions])
    assert left < 0.1  # a third of the positions would be there without it


def test_a_dark_object_draws_on_the_pale_half_of_the_style_too():
    """A dark prop in a scene with a pale one: painted as painted, only the style's dark streaks can
    serve its tone; as brushwork over its tone, the pale half's dabs serve it too, in its tone."""
    style = two_region_style(seed=1)
    mesh = quad(0.0, 2.0)
    corners = np.zeros((mesh.triangle_count, 3, 3), np.float32)
    dark = BaseColor(source="test", identity="dark", corner_colors=corners + 0.05)
    pale = BaseColor(source="test", identity="pale", corner_colors=corners + 0.9)
    look = scene_look([(mesh, dark), (quad(3.0, 2.0), pale)])
    look_map = LookMap.build(look, style)
    painted_lab = {}
    for brushwork in (False, True):
        config = PainterConfig(block=0.2, subject_guard=False, brushwork=brushwork, coverage=2.0 if brushwork else 0.0)
        painted = paint_texture(
            mesh,
            style,
            style_scale=0.5,
            resolution=96,
            padding=2,
            config=config,
            seed=0,
            guide=LookGuide(look_map, dark),
        )
        painted_lab[brushwork] = srgb_to_lab(painted.rgb)

    # Painted as painted, the dark prop is the style's dark half; as brushwork it stays dark too
    # (its look) but shows horizontal-and-vertical dabs, not only vertical streaks: its lightness
    # varies along columns as well as along rows.
    def row_variation(lab):
        lightness = lab[..., 0]
        return float(np.abs(np.diff(lightness, axis=0)).mean())

    assert painted_lab[True][..., 0].mean() < 45
    assert row_variation(painted_lab[True]) > 1.5 * row_variation(painted_lab[False])


def test_every_texel_of_a_brushwork_painting_is_a_colour_of_the_painted_style():
    style = two_region_style(seed=2)
    mesh = quad(0.0, 2.0)
    corners = np.zeros((mesh.triangle_count, 3, 3), np.float32)
    centre_x = mesh.points[mesh.triangles].mean(axis=1)[:, 0]
    corners[centre_x < 0] = 0.1
    corners[centre_x >= 0] = 0.8
    base = BaseColor(source="test", identity="two", corner_colors=corners)
    config = PainterConfig(
        block=0.2, subject_guard=False, texel_fraction=1.0, style_pixels=96, coverage=2.0, colors="painting"
    )
    painted = paint_texture(
        mesh,
        style,
        style_scale=2.0,
        resolution=96,
        padding=0,
        config=config,
        seed=0,
        guide=LookGuide(LookMap.build(scene_look([(mesh, base)]), style), base),
    )
    # The style is painted at its own size here (96 px over 2 units, 48 texels per unit), so the
    # painting's colours are the style's pixels.
    colours = {tuple(p) for p in np.round(style.reshape(-1, 3), 5)}
    texels = np.round(painted.rgb.reshape(-1, 3), 5)
    covered = texels[np.abs(painted.rgb.reshape(-1, 3)).sum(1) > 0]
    assert np.mean([tuple(p) in colours for p in covered]) > 0.99
    # And the two looks stay apart: the texels of the dark half are darker on average.
    assert painted.stats["guide_correlation"] > 0.3


@pytest.mark.parametrize("seed", [0, 1])
def test_rarity_marks_a_motif_painted_once(seed):
    """A field of small marks with one large disc painted once: the disc is rarer than the field."""
    rng = np.random.default_rng(seed)
    size = 256
    field = np.full((size, size, 3), 0.5, np.float32) + rng.normal(0, 0.08, (size, size, 1)).astype(np.float32)
    yy, xx = np.mgrid[:size, :size]
    disc = (yy - 80) ** 2 + (xx - 170) ** 2 < 28**2
    field[disc] = (0.95, 0.85, 0.2)
    rarity = analyse_style(np.clip(field, 0, 1)).rarity(size, size)
    far = (yy - 80) ** 2 + (xx - 170) ** 2 > (28 + 48) ** 2  # beyond the largest window touching it
    assert rarity[disc].mean() > 0.3
    assert rarity[far].mean() < 0.1
