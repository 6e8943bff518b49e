"""The structure measure (looks.structure_correlation) on the textured-props scene: a prop's old
texture read back as its new one correlates fully, the same pattern inverted fully negatively,
noise not at all, the pattern under marks in between; one-colour props have no structure to keep."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.evaluate.looks import object_look, old_and_new, structure_correlation
from benchmarks.evaluate.methods import scene_meshes
from benchmarks.evaluate.textured_scene import TEXTURES, write_scene


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    from styletex_usd.scene.base_color import read_base_color
    from styletex_usd.scene.stage_io import open_stage

    path = write_scene(tmp_path_factory.mktemp("textured_props"))
    stage = open_stage(path)
    return {m.name: (m, read_base_color(stage, m)) for m in scene_meshes(path)}


def test_the_scene_has_structured_and_plain_props(scene):
    assert set(scene) == {"PlankCrate", "CheckerDrum", "LabelTin", "CheckerCube", "DarkBox", "LightDrum"}
    for name in ("PlankCrate", "CheckerDrum", "LabelTin", "CheckerCube"):
        old, _ = old_and_new(*scene[name], np.zeros((4, 4, 3), np.float32))
        assert old.std() > 10, name  # the texture is read through the prop's UVs: it varies
    dark, _ = old_and_new(*scene["DarkBox"], np.zeros((4, 4, 3), np.float32))
    light, _ = old_and_new(*scene["LightDrum"], np.zeros((4, 4, 3), np.float32))
    assert dark.std() < 0.5 and light.std() < 0.5 and dark.mean() < 25 < 80 < light.mean()


@pytest.mark.parametrize("name,texture", [("CheckerDrum", "checker"), ("PlankCrate", "planks"), ("LabelTin", "label")])
def test_the_old_texture_as_the_new_one_correlates_and_its_negative_anticorrelates(scene, name, texture):
    mesh, base = scene[name]
    old = TEXTURES[texture]()
    assert structure_correlation(mesh, base, old) > 0.97
    assert structure_correlation(mesh, base, 1.0 - old) < -0.9


def test_noise_does_not_correlate_and_marks_over_the_pattern_are_in_between(scene):
    mesh, base = scene["CheckerDrum"]
    rng = np.random.default_rng(0)
    noise = rng.random((256, 256, 1)).repeat(3, axis=2).astype(np.float32)
    assert abs(structure_correlation(mesh, base, noise)) < 0.1
    marked = 0.5 * TEXTURES["checker"]() + 0.5 * noise
    assert 0.5 < structure_correlation(mesh, base, marked) < 0.97
    # An independent computation of the same correlation from the sampled lightness.
    old, new = old_and_new(mesh, base, marked)
    expected = ((old - old.mean()) * (new - new.mean())).mean() / (old.std() * new.std())
    assert np.isclose(structure_correlation(mesh, base, marked), expected)


def test_object_look_reports_structure_only_where_the_old_look_varies(scene):
    texture = TEXTURES["checker"]()
    assert object_look(*scene["CheckerDrum"], texture, radius=0.05).structure > 0.97
    assert object_look(*scene["DarkBox"], texture, radius=0.05).structure is None
