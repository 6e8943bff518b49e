"""The scene-wide look guide: what the scene showed before, mapped onto the style's tones and hues,
keeps dark props darker than light ones, a red prop on the style's warm marks, two materials of one
prop apart, and asks for nothing in a flat blockout."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import shifted_quad as quad

from styletex_usd.colour import srgb_to_lab
from styletex_usd.datatypes import BaseColor
from styletex_usd.painting.config import PainterConfig
from styletex_usd.painting.looks import LookGuide, LookMap, SceneLook, rank_function, scene_look
from styletex_usd.painting.painter import paint_texture


def flat(rgb, mesh) -> BaseColor:
    corners = np.broadcast_to(np.asarray(rgb, np.float32), (mesh.triangle_count, 3, 3)).copy()
    return BaseColor(source="test", identity=str(rgb), corner_colors=corners)


def red_green_blobs(size=128, seed=0):
    """Light and dark, red and green blobs on one another: a style with tones and two hues."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    hue = gaussian_filter(rng.normal(size=(size, size)), 6, mode="wrap") > 0
    tone = gaussian_filter(rng.normal(size=(size, size)), 6, mode="wrap")
    tone = 0.25 + 0.6 * (tone - tone.min()) / np.ptp(tone)
    red, green = np.array([0.9, 0.2, 0.15]), np.array([0.2, 0.8, 0.25])
    return (np.where(hue[..., None], red, green) * tone[..., None]).astype(np.float32)


def test_mid_ranks_share_ties_and_weigh_by_area():
    values, ranks = rank_function(np.array([2.0, 1.0, 2.0, 3.0]), np.array([1.0, 2.0, 1.0, 4.0]))
    assert values.tolist() == [1.0, 2.0, 3.0]
    assert ranks.tolist() == pytest.approx([1 / 8, 3 / 8, 5 / 8 + 1 / 8])


def test_the_scene_look_is_area_weighted_deterministic_and_knows_a_blockout():
    small, big = quad(0.0, 1.0), quad(5.0, 3.0)
    look = scene_look([(small, flat((0.1, 0.1, 0.1), small)), (big, flat((0.9, 0.9, 0.9), big))])
    again = scene_look([(small, flat((0.1, 0.1, 0.1), small)), (big, flat((0.9, 0.9, 0.9), big))])
    assert look.identity == again.identity and look.objects == 2
    light = look.weights[look.colours[:, 0] > 50].sum()
    assert light == pytest.approx(9 / 10)  # the big quad has nine times the area
    assert not look.flat
    grey = scene_look([(small, None), (big, flat((0.5, 0.5, 0.5), big))])
    assert grey.flat and "flat" in grey.describe()
    other = scene_look([(small, flat((0.2, 0.1, 0.1), small)), (big, flat((0.9, 0.9, 0.9), big))])
    assert other.identity != look.identity


def test_the_map_keeps_lightness_in_order_and_sends_hue_along_the_styles_axes():
    style = red_green_blobs()
    colours = srgb_to_lab(np.array([[0.05, 0.05, 0.05], [0.5, 0.5, 0.5], [0.95, 0.95, 0.95], [0.7, 0.1, 0.1]]))
    look = SceneLook.from_samples(colours, np.ones(4), 4)
    mapped = LookMap.build(look, style)(colours)
    assert mapped[0, 0] < mapped[1, 0] < mapped[2, 0]  # dark stays darker than light
    style_lab = srgb_to_lab(style).reshape(-1, 3)
    lo, hi = np.quantile(style_lab[:, 0], [0.0, 1.0])
    assert (mapped[:, 0] >= lo - 1).all() and (mapped[:, 0] <= hi + 1).all()  # the style's own range
    assert mapped[3, 1] > np.median(style_lab[:, 1])  # the red prop asks for the style's red (a* > 0) side


def test_painted_objects_keep_their_order_from_dark_to_light():
    style = red_green_blobs(seed=1)
    meshes = [quad(3.0 * k) for k in range(3)]
    colours = [(0.05, 0.05, 0.05), (0.45, 0.45, 0.45), (0.9, 0.9, 0.9)]
    bases = [flat(c, m) for c, m in zip(colours, meshes, strict=True)]
    look = scene_look(list(zip(meshes, bases, strict=True)))
    look_map = LookMap.build(look, style)
    means = []
    for mesh, base in zip(meshes, bases, strict=True):
        config = PainterConfig(block=0.2, content_guide="albedo", subject_guard=False)
        painting = paint_texture(
            mesh,
            style,
            style_scale=0.5,
            resolution=96,
            padding=2,
            config=config,
            seed=0,
            guide=LookGuide(look_map, base),
        )
        means.append(float(srgb_to_lab(painting.rgb)[..., 0].mean()))
    assert means[0] < means[1] < means[2]


def test_two_materials_of_one_object_stay_apart():
    style = red_green_blobs(seed=2)
    mesh = quad(0.0, 2.0)
    corners = np.zeros((mesh.triangle_count, 3, 3), np.float32)
    centre_x = mesh.points[mesh.triangles].mean(axis=1)[:, 0]
    corners[centre_x < 0] = 0.08  # left half dark
    corners[centre_x >= 0] = 0.9  # right half pale
    base = BaseColor(source="test", identity="two", corner_colors=corners)
    look = scene_look([(mesh, base)])
    config = PainterConfig(block=0.2, content_guide="albedo", subject_guard=False)
    painting = paint_texture(
        mesh,
        style,
        style_scale=0.5,
        resolution=96,
        padding=2,
        config=config,
        seed=0,
        guide=LookGuide(LookMap.build(look, style), base),
    )
    assert painting.stats["guide_correlation"] > 0.5
