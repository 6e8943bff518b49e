"""Colours "objects": a texel takes the painting's nearest colour only when it is of its own family."""

from __future__ import annotations

import numpy as np
import pytest

from styletex_usd.colour import lab_to_srgb, srgb_to_lab
from styletex_usd.painting.brushwork import Palette
from styletex_usd.painting.colours import FAMILY_HUE, OwnColours, same_family


def lab_of(rgb) -> np.ndarray:
    return srgb_to_lab(np.asarray(rgb, np.float64).reshape(-1, 3))


def hue(lab: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(lab[:, 2], lab[:, 1])) % 360


def test_lab_to_srgb_inverts_srgb_to_lab():
    rgb = np.random.default_rng(3).random((2000, 3))
    np.testing.assert_allclose(lab_to_srgb(srgb_to_lab(rgb)), rgb, atol=1e-5)


def test_same_family_by_lightness_hue_and_chroma():
    base = np.array([[50.0, 40.0, 0.0]])  # a red of chroma 40, hue 0
    turn = np.radians(FAMILY_HUE - 5)
    near_hue = np.array([[52.0, 40 * np.cos(turn), 40 * np.sin(turn)]])
    far_hue = np.array([[50.0, 0.0, 40.0]])  # 90 degrees away: a yellow
    too_light = np.array([[70.0, 40.0, 0.0]])
    washed_out = np.array([[50.0, 10.0, 0.0]])
    assert same_family(base, near_hue)[0]
    assert not same_family(base, far_hue)[0]
    assert not same_family(base, too_light)[0]
    assert not same_family(base, washed_out)[0]
    # Two near-greys are one family whatever their hues.
    assert same_family(np.array([[60.0, 3.0, 0.0]]), np.array([[62.0, -3.0, 2.0]]))[0]


def test_own_colours_keep_a_hue_the_painting_lacks_and_take_one_it_has():
    # A painting of oranges and blues only.
    painting = np.concatenate([np.tile([0.9, 0.5, 0.1], (64, 1)), np.tile([0.15, 0.3, 0.8], (64, 1))])
    palette = Palette(painting.reshape(16, 8, 3), srgb_to_lab(painting).reshape(16, 8, 3))
    green = lab_of([0.2, 0.7, 0.2])
    blue = lab_of([0.17, 0.32, 0.78])
    out = OwnColours(palette).nearest(np.concatenate([green, blue]))
    # The plain palette snap turns the green into one of the painting's colours, far from green ...
    snapped = srgb_to_lab(palette.nearest(green))
    assert abs((hue(snapped)[0] - hue(green)[0] + 180) % 360 - 180) > 60
    # ... the objects' colours keep it (the mixed colour itself) ...
    np.testing.assert_allclose(out[0], lab_to_srgb(green)[0], atol=2e-3)
    # ... and a blue the painting has is drawn from the painting's own blue.
    np.testing.assert_allclose(out[1], [0.15, 0.3, 0.8], atol=2e-3)


@pytest.mark.parametrize("count", [1, 5, 3000])
def test_own_colours_are_one_per_texel_in_order(count):
    painting = np.random.default_rng(1).random((32, 32, 3))
    palette = Palette(painting, srgb_to_lab(painting))
    lab = srgb_to_lab(np.random.default_rng(2).random((count, 3)))
    out = OwnColours(palette).nearest(lab)
    assert out.shape == (count, 3) and out.dtype == np.float32
    assert np.all((out >= 0) & (out <= 1))
    again = np.concatenate([OwnColours(palette).nearest(lab[i : i + 1]) for i in range(min(count, 5))])
    np.testing.assert_array_equal(out[: len(again)], again)


def _mean_visible_lab(png: str) -> np.ndarray:
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(png)
    pixels = image.read_image(oiio.FLOAT)
    image.close()
    visible = pixels[..., 3] >= 0.5 if pixels.shape[2] == 4 else np.ones(pixels.shape[:2], bool)
    return srgb_to_lab(pixels[..., :3][visible]).mean(axis=0)


@pytest.mark.slow
def test_colors_objects_keeps_a_green_leaf_green_where_the_painting_has_no_green(tmp_path):
    """--colors objects (the leaf's own hue under an ink painting's marks) against --colors painting
    (the ink's greys): through the CLI, on a cut-out card."""
    import json

    from _farm_scene import STYLE_IMAGE, invoke

    from benchmarks.evaluate.material_scene import write_material_scene

    scene = write_material_scene(tmp_path / "scene", mtlx=False)
    leaf = np.array([0.2, 0.6, 0.15])
    old = lab_of(leaf)[0]
    means = {}
    for mode in ("objects", "painting"):
        args = ["stylize", scene, "--style", STYLE_IMAGE, "--preset", "preview", "--resolution", "64"]
        args += ["--prim", "/World/Fern", "--colors", mode, "-o", tmp_path / mode, "--json"]
        result = invoke(args)
        assert result.exit_code == 0, result.output
        (fern,) = json.loads(result.stdout)["objects"]
        means[mode] = _mean_visible_lab(next(t for t in fern["texture"] if t.endswith(".png")))
    objects, painting = means["objects"], means["painting"]
    hue_gap = abs((np.degrees(np.arctan2(objects[2], objects[1]) - np.arctan2(old[2], old[1])) + 180) % 360 - 180)
    assert np.hypot(objects[1], objects[2]) >= 15 and hue_gap <= 35, (objects, old)
    assert np.hypot(painting[1], painting[2]) < 10, painting  # the ink has no green: greys
