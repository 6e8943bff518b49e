"""The quality measures say what they claim: 0 for the style against itself, and worse for what they
exist to catch (blur, foreign colours, superimposed copies, tiling, texture seams)."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import uv_sphere
from scipy import ndimage

from benchmarks.evaluate import measures as ms
from benchmarks.evaluate.imageops import rescale
from benchmarks.evaluate.methods import bake_world_function, write_pasted
from benchmarks.evaluate.procedural_styles import STYLE_NAMES, style_image

SIZE = 256


@pytest.fixture(scope="module")
def strokes() -> np.ndarray:
    return style_image("strokes", size=SIZE)


@pytest.fixture(scope="module")
def dry_brush() -> np.ndarray:
    return style_image("dry_brush", size=SIZE)


def one(image: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [image], [np.ones(image.shape[:2], dtype=bool)]


def blurred(image: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    return ndimage.gaussian_filter(image, (sigma, sigma, 0))


def test_every_style_is_a_deterministic_float_image():
    for name in STYLE_NAMES:
        image = style_image(name, size=128)
        assert image.dtype == np.float32 and image.ndim == 3 and image.shape[2] == 3, name
        assert image.min() >= 0.0 and image.max() <= 1.0, name
        assert image.std() > 0.05, f"{name} is nearly flat"
        assert np.array_equal(image, style_image(name, size=128)), name
    assert not np.array_equal(style_image("dots", size=128, seed=0), style_image("dots", size=128, seed=1))


def test_the_style_against_itself_scores_zero(strokes):
    views, masks = one(strokes)
    assert ms.patch_distance(views, masks, strokes) == pytest.approx(0.0, abs=1e-6)
    assert ms.orientation_gap(views, masks, strokes) == pytest.approx(0.0, abs=1e-9)
    assert ms.gradient_distance(views, masks, strokes) == pytest.approx(0.0, abs=1e-6)
    assert ms.ghosting(views, masks, strokes) == 0.0
    assert ms.repetition(views, masks, strokes) == 0.0
    # Only the 16-colour quantisation error of the style is left.
    assert ms.palette_distance(views, masks, strokes) < 2.0


def test_blur_scores_worse_on_the_structure_measures(strokes):
    soft, itself = one(blurred(strokes)), one(strokes)
    assert ms.patch_distance(*soft, strokes) > ms.patch_distance(*itself, strokes) + 0.02
    assert ms.gradient_distance(*soft, strokes) > ms.gradient_distance(*itself, strokes) + 0.3
    assert ms.orientation_gap(*soft, strokes) > ms.orientation_gap(*itself, strokes)


def test_orientation_gap_keeps_rotated_marks_and_flags_blotches(strokes):
    """Turning the strokes keeps them oriented; isotropic blotches of the same colours are not."""
    rotated = np.ascontiguousarray(np.rot90(strokes))
    rng = np.random.default_rng(0)
    blotches = ndimage.gaussian_filter(rng.uniform(size=strokes.shape[:2]), 3.0)
    blotches = (blotches > np.percentile(blotches, 80)).astype(np.float32)
    blotchy = strokes[0, 0] * (1 - blotches[..., None]) + 0.09 * blotches[..., None]
    turned = ms.orientation_gap(*one(rotated), strokes)
    assert turned < 0.03
    assert ms.orientation_gap(*one(blotchy), strokes) > turned + 0.1


def test_colours_in_no_style_cost_their_distance(strokes):
    foreign = strokes.copy()
    foreign[:, : SIZE // 2] = foreign[:, : SIZE // 2] * [0.3, 1.0, 0.3]  # half the image turned green
    assert ms.palette_distance(*one(foreign), strokes) > ms.palette_distance(*one(strokes), strokes) + 10.0


@pytest.mark.parametrize("name, size", [("strokes", 512), ("dry_brush", SIZE)])
def test_two_superimposed_copies_ghost(name, size):
    """A 50/50 blend of the style and a turned copy (what a triplanar blend zone shows) scores
    clearly worse than one copy alone (the thin strokes need room to cross: 512 px)."""
    style = style_image(name, size=size)
    turned = np.ascontiguousarray(np.rot90(style))
    blend = 0.5 * style + 0.5 * turned
    single = ms.ghosting(*one(turned), style)
    assert single < 0.03
    assert ms.ghosting(*one(blend), style) > single + 0.1


def test_a_tiled_style_repeats(dry_brush):
    """The style tiled from a quarter of it repeats every mark; the style itself does not."""
    quarter = dry_brush[: SIZE // 2, : SIZE // 2]
    tiled = np.tile(quarter, (2, 2, 1))
    assert ms.duplicate_fraction(*one(tiled)) > 0.8
    assert ms.repetition(*one(dry_brush), dry_brush) == 0.0
    assert ms.repetition(*one(tiled), dry_brush) > 0.5


def test_the_style_scale_the_views_show_is_found(strokes):
    """Views that show the marks at half their size match the style at scale 0.5."""
    half = rescale(strokes, 0.5)
    scale, distance = ms.match_style_scale(*one(half), strokes)
    assert scale == 0.5
    assert distance == pytest.approx(ms.patch_distance(*one(half), rescale(strokes, 0.5), scales=(1.0,)), abs=1e-9)


def test_masks_keep_the_background_out(strokes):
    """What lies outside the mask (here a black border) is never measured."""
    framed = np.zeros((SIZE + 40, SIZE + 40, 3), dtype=np.float32)
    framed[20:-20, 20:-20] = strokes
    mask = np.zeros(framed.shape[:2], dtype=bool)
    mask[20:-20, 20:-20] = True
    views, masks = [framed], [mask]
    assert ms.patch_distance(views, masks, strokes, scales=(1.0,)) < 0.005
    assert ms.gradient_distance(views, masks, strokes) < 0.05
    assert ms.palette_distance(views, masks, strokes) < 2.0


def test_seams_are_invisible_for_a_surface_function_and_visible_for_a_pasted_image(tmp_path, dry_brush):
    sphere = uv_sphere(rings=16, segments=32, with_uv=True)
    assert sphere.uv.source == "xatlas"

    def colour(points, normals):
        return 0.5 + 0.45 * np.sin(3.0 * points + np.array([0.0, 2.0, 4.0]))

    surface = bake_world_function(sphere, 256, 4, colour)
    (pasted,) = write_pasted([sphere], dry_brush, tmp_path, 256)
    from styletex_usd.io.images import read_image_rgb

    image = read_image_rgb(pasted.texture[0])
    assert ms.seam_score(sphere, surface) < 0.6
    assert ms.seam_score(sphere, image) > 2.0


def test_a_mesh_without_uv_borders_has_no_seams():
    from _meshes import unit_quad

    quad = unit_quad()
    texture = style_image("dots", size=64)
    assert ms.seam_score(quad, texture) == 0.0
