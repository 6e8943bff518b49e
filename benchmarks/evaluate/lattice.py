"""Does a texture repeat at a regular period? The strongest off-centre peak of the normalised
autocorrelation of its luminance, beyond one mark's size.

A painting's marks correlate with themselves over their own extent, so every autocorrelation (ACF)
is high near zero shift; what a lattice adds is a second peak, at the period, as high as the
centre when one motif is copied row after row. Per crop (``side`` x ``side`` pixels of a view,
at least half on the object):

    r(d) = [sum_p m(p) m(p+d) x(p) x(p+d) / sum_p m(p) m(p+d)] / var(x)

x the luminance minus its mean over the crop's mask m, for shifts d with |d_row|, |d_col| <= side /
2 (at least a quarter of the crop overlaps itself). The crop's peak is the highest local maximum of r
(at least its 8 neighbours) outside the central disc |d| <= ``radius`` and off the shift window's
rim; 0 when there is none. An object's value is the median over its crops.

``radius`` is the style's own mark size: where the radial mean of its ACF (the median over crops of
the style as painted) first falls below ``MARK_LEVEL`` (0.5). Inside it the ACF is the centre's own
slope, not a repeat: a shift within one mark still overlaps that mark. The painting's own crops
measured the same way (``style_peak``) are the reference a texture is read beside.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import fft as sfft
from scipy.ndimage import maximum_filter

from styletex_usd.colour import luminance_float32 as luminance

MARK_LEVEL = 0.5
COVERED = 0.5  # a crop counts when this share of it is on the object (the ACF is masked)
MIN_RADIUS = 2.0


def autocorrelation(lum: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """(side + 1, side + 1) normalised masked ACF of a square crop, shifts -side/2..side/2 on both
    axes, zero shift at the centre; NaN where fewer than a quarter of the pixels overlap."""
    lum = np.asarray(lum, np.float64)
    n = lum.shape[0]
    m = np.ones_like(lum) if mask is None else np.asarray(mask, np.float64)
    count = m.sum()
    if count < 4:
        return np.full((n // 2 * 2 + 1,) * 2, np.nan)
    x = m * (lum - (m * lum).sum() / count)
    var = (x * x).sum() / count
    shape = (2 * n, 2 * n)
    fx, fm = sfft.rfft2(x, shape), sfft.rfft2(m, shape)
    num = sfft.fftshift(sfft.irfft2(fx * np.conj(fx), shape))
    overlap = sfft.fftshift(sfft.irfft2(fm * np.conj(fm), shape))
    h = n // 2
    c = n  # zero shift after fftshift
    num, overlap = num[c - h : c + h + 1, c - h : c + h + 1], overlap[c - h : c + h + 1, c - h : c + h + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = num / overlap / max(var, 1e-12)
    r[overlap < 0.25 * count] = np.nan
    return r


def radial_profile(acf: np.ndarray) -> np.ndarray:
    """Mean of the ACF over rings of integer radius (index = radius)."""
    h = acf.shape[0] // 2
    yy, xx = np.mgrid[-h : h + 1, -h : h + 1]
    ring = np.round(np.hypot(yy, xx)).astype(int)
    ok = np.isfinite(acf)
    total = np.bincount(ring[ok], acf[ok], minlength=h + 1)
    count = np.bincount(ring[ok], minlength=h + 1)
    return (total / np.maximum(count, 1))[: h + 1]


def off_centre_peak(acf: np.ndarray, radius: float) -> float:
    """The highest local maximum of the ACF outside the disc of ``radius`` and off the window's rim
    (0 when there is none, or when the highest is negative)."""
    h = acf.shape[0] // 2
    filled = np.where(np.isfinite(acf), acf, -np.inf)
    top = maximum_filter(filled, size=3, mode="constant", cval=-np.inf)
    yy, xx = np.mgrid[-h : h + 1, -h : h + 1]
    inner = (np.abs(yy) < h) & (np.abs(xx) < h)
    candidate = (filled >= top) & np.isfinite(acf) & (np.hypot(yy, xx) > radius) & inner
    if not candidate.any():
        return 0.0
    return float(max(0.0, acf[candidate].max()))


def crops(image: np.ndarray, mask: np.ndarray, side: int, *, stride: int | None = None):
    """(luminance, mask) crops of ``side`` pixels on a ``stride`` grid (half a crop by default),
    at least ``COVERED`` on the mask."""
    stride = stride or max(1, side // 2)
    lum = luminance(image)
    h, w = mask.shape
    out = []
    for top in range(0, h - side + 1, stride):
        for left in range(0, w - side + 1, stride):
            m = mask[top : top + side, left : left + side]
            if m.mean() >= COVERED:
                out.append((lum[top : top + side, left : left + side], m))
    return out


def mark_radius(style: np.ndarray, side: int) -> float:
    """The style's own mark size, pixels: where the radial mean of the median ACF of its crops
    first falls below ``MARK_LEVEL`` (at least ``MIN_RADIUS``; half a crop when it never does)."""
    pieces = crops(style, np.ones(style.shape[:2], bool), side)
    if not pieces:
        return MIN_RADIUS
    acfs = np.stack([autocorrelation(lum, m) for lum, m in pieces])
    with warnings.catch_warnings():  # shifts no crop overlaps enough stay NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        median = np.nanmedian(acfs, axis=0)
    profile = radial_profile(median)
    below = np.nonzero(profile < MARK_LEVEL)[0]
    return float(max(MIN_RADIUS, below[0] if len(below) else side / 2))


def lattice_peak(images, masks, side: int, radius: float) -> tuple[float, int]:
    """(median over crops of the off-centre ACF peak, number of crops) of the views."""
    peaks = []
    for image, mask in zip(images, masks, strict=True):
        for lum, m in crops(image, mask, side):
            peaks.append(off_centre_peak(autocorrelation(lum, m), radius))
    return (float(np.median(peaks)) if peaks else math.nan), len(peaks)


def style_peak(style: np.ndarray, side: int, radius: float) -> float:
    """The painting's own value: ``lattice_peak`` of the crops of the style as painted."""
    return lattice_peak([style], [np.ones(style.shape[:2], bool)], side, radius)[0]
