"""The lattice measure (evaluate/lattice.py): the masked ACF against a direct sum, a tiled texture's
peak near 1, a random field's low, and the mark radius of a field of known blur."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from benchmarks.evaluate import lattice as L


def grey(image: np.ndarray) -> np.ndarray:
    image = (image - image.min()) / np.ptp(image)
    return np.repeat(image[..., None], 3, axis=-1).astype(np.float32)


def test_the_autocorrelation_is_the_direct_masked_sum():
    rng = np.random.default_rng(0)
    lum = rng.random((16, 16))
    mask = rng.random((16, 16)) > 0.2
    acf = L.autocorrelation(lum, mask)
    x = np.where(mask, lum - lum[mask].mean(), 0.0)
    var = (x[mask] ** 2).mean()
    for dy, dx in [(0, 0), (1, 0), (0, 3), (-2, 5), (8, -8)]:
        a = x[max(0, -dy) : 16 - max(0, dy), max(0, -dx) : 16 - max(0, dx)]
        b = x[max(0, dy) : 16 + min(0, dy), max(0, dx) : 16 + min(0, dx)]
        ma = mask[max(0, -dy) : 16 - max(0, dy), max(0, -dx) : 16 - max(0, dx)]
        mb = mask[max(0, dy) : 16 + min(0, dy), max(0, dx) : 16 + min(0, dx)]
        both = ma & mb
        if both.sum() < 0.25 * mask.sum():
            assert np.isnan(acf[8 + dy, 8 + dx])
            continue
        expected = (a * b)[both].sum() / both.sum() / var
        assert np.isclose(acf[8 + dy, 8 + dx], expected), (dy, dx)


def test_a_tiled_motif_peaks_near_one_and_a_random_field_does_not():
    rng = np.random.default_rng(1)
    field = grey(gaussian_filter(rng.random((256, 256)), 2.0))
    radius = L.mark_radius(field, 64)
    assert 2 <= radius <= 8  # a blur of sigma 2 px: the ACF halves within a few pixels
    tiled = np.tile(field[:20, :20], (13, 13, 1))
    assert L.style_peak(tiled, 64, radius) > 0.95
    assert L.style_peak(field, 64, radius) < 0.4
    # Half the crop off the object still gives crops (the ACF is masked).
    mask = np.ones((256, 256), bool)
    mask[:, ::2] = False
    mask[:, 1::4] = False
    assert L.lattice_peak([field], [mask], 64, radius)[1] == 0
