"""The bundled style images: regenerated pixel-identical, catalogued, and with the gross statistics
of the style each is named after (so a change that breaks the look fails here, not in a demo)."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
from _paths import EXAMPLES_DIR
from scipy import ndimage

STYLES_DIR = EXAMPLES_DIR / "styles"
NAMES = ["ink.png", "mosaic.png", "impasto.png"]


def read_rgb(path) -> np.ndarray:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.FLOAT)[..., :3]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("make_styles", EXAMPLES_DIR / "make_styles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path_factory.mktemp("styles")
    module.generate(out)
    return out


def saturation(rgb: np.ndarray) -> np.ndarray:
    hi, lo = rgb.max(axis=-1), rgb.min(axis=-1)
    return np.where(hi > 0, (hi - lo) / np.maximum(hi, 1e-6), 0.0)


@pytest.mark.slow  # painting the three images takes ~5-15 s on 2 busy cores
def test_regenerated_images_match_the_committed_ones(fresh):
    for name in NAMES:
        # Pixels, not bytes: PNG compression may differ between zlib builds.
        np.testing.assert_array_equal(read_rgb(fresh / name), read_rgb(STYLES_DIR / name), err_msg=name)
    assert (fresh / "styles.json").read_bytes() == (STYLES_DIR / "styles.json").read_bytes()


def test_catalogue_describes_every_image():
    catalogue = json.loads((STYLES_DIR / "styles.json").read_text())
    assert sorted(catalogue) == sorted(NAMES)
    for name, entry in catalogue.items():
        assert entry["content"].strip(), name
        assert read_rgb(STYLES_DIR / name).shape == (512, 512, 3)


def test_ink_is_dark_elongated_strokes_on_warm_paper():
    rgb = read_rgb(STYLES_DIR / "ink.png")
    luma = rgb.mean(axis=-1)
    paper = rgb[luma > 0.8]
    assert 0.5 < len(paper) / luma.size < 0.95
    r, g, b = paper.mean(axis=0)
    assert r > g > b and r - b > 0.05  # warm, off-white
    dark = luma < 0.3
    assert 0.03 < dark.mean() < 0.4
    assert saturation(rgb[dark]).mean() < 0.2  # ink is neutral, not colored
    labels, count = ndimage.label(dark)
    assert count >= 5
    # Strokes, not blobs: each dark shape is long compared with its thickness (twice the largest
    # distance from its inside to its edge), even where strokes cross and merge.
    thickness = ndimage.distance_transform_edt(dark)
    ratios = []
    for index, region in enumerate(ndimage.find_objects(labels), start=1):
        inside = labels[region] == index
        if inside.sum() < 150:
            continue
        extent = np.hypot(*inside.shape)
        ratios.append(extent / (2.0 * thickness[region][inside].max()))
    assert np.median(ratios) > 4.0


def test_mosaic_is_many_colorful_tiles_with_light_grout():
    rgb = read_rgb(STYLES_DIR / "mosaic.png")
    grout = (saturation(rgb) < 0.12) & (rgb.mean(axis=-1) > 0.6) & (rgb.mean(axis=-1) < 0.85)
    assert 0.08 < grout.mean() < 0.45
    tiles, _count = ndimage.label(~ndimage.binary_dilation(grout))
    sizes = np.bincount(tiles.ravel())[1:]
    assert (sizes > 40).sum() > 250  # hundreds of small tiles
    hues = np.round(
        np.arctan2(np.sqrt(3) * (rgb[..., 1] - rgb[..., 2]), 2 * rgb[..., 0] - rgb[..., 1] - rgb[..., 2]) / (np.pi / 3)
    )
    colorful = saturation(rgb) > 0.4
    assert len(np.unique(hues[colorful])) >= 4  # several distinct hues


def test_impasto_is_saturated_short_dabs_with_relief():
    rgb = read_rgb(STYLES_DIR / "impasto.png")
    assert saturation(rgb).mean() > 0.45
    # Relief and dab edges: strong local contrast at a short scale, everywhere.
    luma = rgb.mean(axis=-1)
    detail = np.abs(luma - ndimage.uniform_filter(luma, 5))
    assert detail.mean() > 0.02
    blocks = detail.reshape(16, 32, 16, 32).mean(axis=(1, 3))
    assert blocks.min() > 0.3 * detail.mean()  # no flat, unpainted zones
