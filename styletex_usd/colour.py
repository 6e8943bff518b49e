"""Colour conversions, one home for all of them: the sRGB transfer function both ways, the luma of
sRGB values, CIELAB (D65) and back. numpy only, float64 (and the benchmark's float32 luma).

Textures' bytes depend on these exact formulas (the painter matches in luma and CIELAB, the images
are written through the transfer function), so a change here is a change of every output.
"""

from __future__ import annotations

import numpy as np

#: Rec. 709 luma weights (on sRGB values: a perceptual lightness, which is what a guide matches).
LUMA = np.array([0.2126, 0.7152, 0.0722])

# linear Rec. 709 / sRGB primaries <-> CIE XYZ (D65), and the D65 white point in XYZ
_RGB_TO_XYZ = np.array(
    [[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750], [0.0193339, 0.1191920, 0.9503041]]
)
_XYZ_TO_RGB = np.array(
    [[3.2404542, -1.5371385, -0.4985314], [-0.9692660, 1.8760108, 0.0415560], [0.0556434, -0.2040259, 1.0572252]]
)
_WHITE = np.array([0.95047, 1.0, 1.08883])
_DELTA = 6.0 / 29.0  # where CIELAB's cube root meets its linear toe


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """The exact piecewise sRGB EOTF (IEC 61966-2-1)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """Inverse of ``srgb_to_linear`` (negative inputs clamp to 0)."""
    c = np.maximum(np.asarray(c, dtype=np.float64), 0.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(...,) luma of (..., 3) sRGB colours, float64 (one product with ``LUMA``)."""
    return np.asarray(rgb, np.float64) @ LUMA


def luminance_float32(rgb: np.ndarray) -> np.ndarray:
    """(...,) luma of (..., 3) sRGB colours in float32, channel by channel: the benchmark's measures
    were calibrated on this rounding, and their knife-edge steps (orientation histograms, lattice
    peaks) move with the last bit, so it stays beside the float64 one rather than replaced by it."""
    rgb = np.asarray(rgb, dtype=np.float32)
    return rgb[..., 0] * 0.2126 + rgb[..., 1] * 0.7152 + rgb[..., 2] * 0.0722


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] -> CIELAB (D65 white, float64), L in [0, 100]; Euclidean distance is Delta E 1976."""
    linear = srgb_to_linear(np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0))
    xyz = linear @ _RGB_TO_XYZ.T / _WHITE
    f = np.where(xyz > _DELTA**3, np.cbrt(xyz), xyz / (3 * _DELTA**2) + 4.0 / 29.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]), 200.0 * (f[..., 1] - f[..., 2])], -1)


def lab_to_srgb(lab: np.ndarray) -> np.ndarray:
    """(..., 3) sRGB of CIELAB colours (D65), the inverse of ``srgb_to_lab``; out-of-gamut colours
    are not clipped above 1 (negative linear values clamp to 0)."""
    lab = np.asarray(lab, np.float64)
    fy = (lab[..., 0] + 16.0) / 116.0
    fx = fy + lab[..., 1] / 500.0
    fz = fy - lab[..., 2] / 200.0

    xyz = np.stack([_WHITE[0] * _finv(fx), _finv(fy), _WHITE[2] * _finv(fz)], axis=-1)
    return linear_to_srgb(xyz @ _XYZ_TO_RGB.T)


def lightness_to_luma(lightness: np.ndarray) -> np.ndarray:
    """(...,) float32: the sRGB-encoded value of a grey of CIELAB lightness L* (its luma)."""
    y = _finv((np.asarray(lightness, np.float64) + 16.0) / 116.0)
    return linear_to_srgb(np.clip(y, 0.0, 1.0)).astype(np.float32)


def _finv(f: np.ndarray) -> np.ndarray:
    """The inverse of CIELAB's companding: f(t) -> t (t relative to the white)."""
    return np.where(f > _DELTA, f**3, 3 * _DELTA**2 * (f - 4.0 / 29.0))
