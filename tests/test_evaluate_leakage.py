"""The leakage detector: planted styles hold their figures where they say, and template matching in
orthographic albedo views finds a whole copy at its known world size, and nothing in the plain field."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import unit_quad

from benchmarks.evaluate.leakage import THRESHOLD, count_copies, ncc_map, ortho_views
from benchmarks.evaluate.planted_styles import PLANTED_NAMES, planted_style


@pytest.mark.parametrize("name", PLANTED_NAMES)
def test_planted_styles_are_their_field_plus_figures(name):
    planted = planted_style(name, size=256)
    plain = planted_style(name, size=256, plain=True)
    assert planted.figures and not plain.figures
    changed = np.abs(planted.image - plain.image).max(axis=2) > 1e-6
    inside = np.zeros_like(changed)
    for figure in planted.figures:
        inside[figure.top : figure.top + figure.height, figure.left : figure.left + figure.width] = True
        assert 0.09 <= figure.size_fraction(256) <= 0.41
    assert changed.any() and not (changed & ~inside).any()  # only the figures differ from the field


def test_a_figure_matches_itself_and_nothing_in_its_plain_field():
    planted = planted_style("stars_dots", size=256)
    plain = planted_style("stars_dots", size=256, plain=True).image
    valid = np.ones(plain.shape[:2], bool)
    for figure in planted.figures:
        template, mask = figure.template(planted.image)
        score = ncc_map(planted.image, valid, template, mask)
        assert score[figure.top, figure.left] == pytest.approx(1.0, abs=1e-6)
        assert ncc_map(plain, valid, template, mask).max() < THRESHOLD


def test_a_copy_is_found_in_orthographic_views_at_its_world_size():
    planted = planted_style("sun_house", size=256)
    sun = planted.figures[0]
    template, mask = sun.template(planted.image)
    mesh = unit_quad()  # 2 x 2 world units facing +Z, st over the whole quad
    texture = planted_style("sun_house", size=256, plain=True).image.copy()
    texture[100 : 100 + sun.height, 60 : 60 + sun.width] = template  # one whole copy
    world_size = max(sun.height, sun.width) / 256 * 2.0
    views = ortho_views(mesh, texture, world_size / 22)
    found = count_copies(views, template, mask, world_size)
    assert len(found) == 1 and found[0][0] > THRESHOLD
    centre = found[0][1]
    expected = np.array([-1 + 2 * (60 + sun.width / 2) / 256, 1 - 2 * (100 + sun.height / 2) / 256, 0.0])
    assert np.linalg.norm(centre - expected) < 0.25 * world_size
    plain_views = ortho_views(mesh, planted_style("sun_house", size=256, plain=True).image, world_size / 22)
    assert count_copies(plain_views, template, mask, world_size) == []
