"""Property test of the one gutter fill every baked plane goes through (``uv_raster.pad_gutters``):
colours, a cut-out's alpha plane, or both together, with islands small enough that the push-pull
beyond the padding is reached. Whatever the channel count, the plane comes back with its own
shape, its covered texels untouched, and each channel filled as it would be on its own."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from styletex_usd.uv_raster import pad_gutters

# One to four islands (rectangles) somewhere on a small texture: the rest is gutter.
island = st.tuples(st.floats(0.0, 0.9), st.floats(0.0, 0.9), st.floats(0.02, 0.3), st.floats(0.02, 0.3))


def _covered(side: int, islands) -> np.ndarray:
    covered = np.zeros((side, side), bool)
    for x, y, w, h in islands:
        x0, y0 = int(x * side), int(y * side)
        covered[y0 : y0 + max(1, int(w * side)), x0 : x0 + max(1, int(h * side))] = True
    return covered


@settings(max_examples=60, deadline=None)
@given(
    side=st.integers(8, 48),
    islands=st.lists(island, min_size=1, max_size=4),
    channels=st.sampled_from([None, 1, 2, 3, 4]),  # None: a (H, W) plane
    padding=st.integers(0, 4),
    seed=st.integers(0, 2**31 - 1),
)
def test_the_gutter_fill_keeps_each_planes_shape_and_fills_channels_alike(side, islands, channels, padding, seed):
    rng = np.random.default_rng(seed)
    covered = _covered(side, islands)
    shape = (side, side) if channels is None else (side, side, channels)
    image = rng.random(shape).astype(np.float32)
    image[~covered] = 0.0  # what a bake leaves outside the islands

    out = pad_gutters(image, covered, padding)

    assert out.shape == image.shape and out.dtype == np.float32
    assert np.array_equal(out[covered], image[covered])
    assert np.isfinite(out).all()
    values = image[covered].reshape(int(covered.sum()), -1)
    low, high = values.min(axis=0), values.max(axis=0)
    filled = out[~covered].reshape(int((~covered).sum()), -1)
    assert (filled >= low - 1e-5).all() and (filled <= high + 1e-5).all()  # nothing from outside

    # Each channel is filled as it would be alone: colour and alpha through one fill agree with the
    # same planes filled one at a time (and a (H, W) plane with its (H, W, 1) form).
    planes = image[..., None] if channels is None else image
    alone = np.stack([pad_gutters(planes[..., c], covered, padding) for c in range(planes.shape[2])], axis=2)
    np.testing.assert_allclose(out.reshape(alone.shape), alone, atol=1e-6)


def test_a_one_channel_alpha_beyond_the_padding_stays_one_channel():
    """A card that uses a small corner of its square: the alpha plane's gutter is mostly push-pull."""
    covered = np.zeros((256, 256), bool)
    covered[10:40, 20:60] = True
    alpha = np.zeros((256, 256, 1), np.float32)
    alpha[covered, 0] = 1.0
    alpha[15:20, 25:30, 0] = 0.0

    out = pad_gutters(alpha, covered, 4)

    assert out.shape == (256, 256, 1)
    assert np.array_equal(out[covered], alpha[covered])
    far = out[200:, 200:, 0]  # far from the island: push-pull's value, from the island's own alphas
    assert far.min() >= 0.0 and far.max() <= 1.0 and far.std() < 0.05


def test_three_channels_are_filled_as_before_with_their_alpha_beside_them():
    """Colours (3) and colours with alpha (4) through one fill: the colours come out the same."""
    rng = np.random.default_rng(3)
    covered = np.zeros((64, 64), bool)
    covered[5:12, 40:50] = True
    rgba = rng.random((64, 64, 4)).astype(np.float32)
    rgba[~covered] = 0.0
    np.testing.assert_allclose(
        pad_gutters(rgba, covered, 2)[..., :3], pad_gutters(rgba[..., :3], covered, 2), atol=1e-6
    )
