"""Image quilting (Efros & Freeman, "Image Quilting for Texture Synthesis and Transfer", 2001).

The output is covered by square blocks on a grid whose step is ``block - overlap``, in raster order.
Each block is a copy of a block of the style image, chosen among every position where a block fits
(the style is not periodic) by how well it agrees with what is already on the canvas under its
overlap (the left strip, the top strip, or both: an L), and optionally by how well its luminance
matches a target guide (texture transfer). The new block then replaces the old pixels only beyond
a minimum-error cut through the overlap, so the seam runs where old and new already look alike.

Errors for all candidate positions come from FFT correlations: for a template T, a mask M and the
style S, ``sum_u M(u) (S(p + u) - T(u))^2 = sum M T^2 - 2 corr(S, M T)(p) + corr(S^2, M)(p)``. The
style's spectra are computed once per call, so a block costs a few FFTs of the style's size.

Units: colours are floats in [0, 1]; the overlap term is a mean over the overlap's pixels and three
channels and the guide term a mean over the block's pixels, so ``guide_weight`` means the same at
any block size. The combined error is ``(1 - a) * overlap + a * guide`` with
``a = guide_weight / (1 + guide_weight)``: 0 ignores the guide, 1 weighs both terms equally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from scipy import fft as sfft

from .guard import SubjectGuard
from .quilt_cuts import blend_cut, cut_mask, l_cut_paths, min_cut_path  # noqa: F401 (public here too)
from .quilt_terms import Copies, Coverage, Tone, box_sums, good_error, typical_error

# Candidates this close to the best (relative to the size of the terms that cancel in the FFT
# formula) count as ties: float64 FFT round-off is ~1e-15 of those terms, so exact matches, which
# periodic styles have many of, are all kept instead of whichever one the round-off favours.
_TIE = 1e-9


@dataclass(frozen=True)
class QuiltConfig:
    """How blocks are cut and chosen (all sizes in pixels of the style image as given)."""

    block: int  # block side (>= 4)
    overlap: float = 0.25  # overlap width as a fraction of block (0 < overlap < 0.5)
    tolerance: float = 0.1  # candidates within (1 + tolerance) * best error are chosen among at random
    feather: int = 1  # pixels blended across each cut (0: every output pixel is a style pixel)
    guide_weight: float = 0.0  # weight of the luminance-guide term against the overlap term (>= 0)
    # Tone balance: weight of a term that keeps the output's mix of dark and light that of the style.
    # Without it, a style of marks on a plain ground drifts to bare ground: a plain block always
    # matches a plain overlap best, so one plain block begets the next.
    balance: float = 0.0
    # Uniform usage: weight of a term that makes a source place already copied from cost more (per
    # earlier copy, this share of a good candidate's error: the 1st percentile), so no one region is
    # copied over and over.
    usage: float = 0.0
    # Even coverage: weight of a term that makes a candidate cost more the more often the style
    # pixels under it have been copied already (relative to the average pixel, times a typical
    # candidate's error), so copies spread over the whole style, its edges included (after StyLit's
    # and LazyFluids' uniform patch usage).
    coverage: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.block, Integral) or isinstance(self.block, bool) or self.block < 4:
            raise ValueError(f"QuiltConfig.block must be an integer >= 4 (pixels), got {self.block!r}")
        if not _is_real(self.overlap) or not 0.0 < self.overlap < 0.5:
            raise ValueError(f"QuiltConfig.overlap must be a fraction of the block in (0, 0.5), got {self.overlap!r}")
        if not _is_real(self.tolerance) or self.tolerance < 0:
            raise ValueError(f"QuiltConfig.tolerance must be a finite number >= 0, got {self.tolerance!r}")
        if not isinstance(self.feather, Integral) or isinstance(self.feather, bool) or self.feather < 0:
            raise ValueError(f"QuiltConfig.feather must be an integer >= 0 (pixels), got {self.feather!r}")
        if not _is_real(self.guide_weight) or self.guide_weight < 0:
            raise ValueError(f"QuiltConfig.guide_weight must be a finite number >= 0, got {self.guide_weight!r}")
        if not _is_real(self.balance) or self.balance < 0:
            raise ValueError(f"QuiltConfig.balance must be a finite number >= 0, got {self.balance!r}")
        if not _is_real(self.usage) or self.usage < 0:
            raise ValueError(f"QuiltConfig.usage must be a finite number >= 0, got {self.usage!r}")
        if not _is_real(self.coverage) or self.coverage < 0:
            raise ValueError(f"QuiltConfig.coverage must be a finite number >= 0, got {self.coverage!r}")

    @property
    def overlap_px(self) -> int:
        """Overlap width in pixels: at least 1, at most half the block (so strips never cross)."""
        return min(self.block // 2, max(1, round(self.overlap * self.block)))

    @property
    def guide_fraction(self) -> float:
        """``a`` in ``(1 - a) * overlap + a * guide``."""
        return self.guide_weight / (1.0 + self.guide_weight)


def _is_real(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


class _StyleSpectra:
    """The style's spectra, computed once, and the block errors for every position from them.

    Correlations are computed as convolutions with the flipped kernel, ``corr(S, K)(p) =
    conv(S, flip(K))(p + b - 1)``, which needs no conjugate of the kernel's spectrum. The FFT size is
    the style's own, or the next size that factors into small primes (``scipy.fft.next_fast_len``:
    a style painted at a prime width would otherwise take several times as long per block): every
    valid output reads only style pixels of its own window, so nothing wraps either way.
    """

    def __init__(self, style: np.ndarray, block: int, style_guide: np.ndarray | None = None) -> None:
        height, width = style.shape[:2]
        self.shape = (height, width)
        self.block = block
        self.valid = (height - block + 1, width - block + 1)
        self.channels = style.shape[2]
        planes = [style[..., c].astype(np.float64) for c in range(self.channels)]
        squares = sum(plane * plane for plane in planes)
        if style_guide is not None:
            guide = _guide_planes(style_guide)
            planes.extend(guide)
            self.guide_box = sum(box_sums(plane * plane, block) for plane in guide)
            self.guide_box_max = float(self.guide_box.max())
        self.fft_shape = (sfft.next_fast_len(height), sfft.next_fast_len(width, real=True))
        self.spec = sfft.rfft2(np.stack(planes), s=self.fft_shape)  # colour channels, then the guide's
        self.spec_sq = sfft.rfft2(squares, s=self.fft_shape)
        self._mask_terms: dict[bytes, tuple[np.ndarray, float]] = {}
        # Kernels padded to the style's width, then their row spectra padded to its height: the
        # padding stays zero across blocks, so only the block's own rows are written each time.
        fft_height, fft_width = self.fft_shape
        self._rows = np.zeros((len(planes), block, fft_width))
        self._columns = np.zeros((len(planes), fft_height, fft_width // 2 + 1), np.complex128)

    def _valid(self, spectrum: np.ndarray) -> np.ndarray:
        b = self.block
        height, width = self.shape
        return sfft.irfft2(spectrum, s=self.fft_shape)[b - 1 : height, b - 1 : width]

    def _spectra(self, kernels: np.ndarray) -> np.ndarray:
        """rfft2 of the flipped (k, b, b) ``kernels`` zero-padded to the style's size. Rows past b
        are zero, so the transform along rows runs on b rows only."""
        rows = self._rows[: len(kernels)]
        rows[:, :, : self.block] = kernels[:, ::-1, ::-1]
        columns = self._columns[: len(kernels)]
        columns[:, : self.block] = sfft.rfft(rows, axis=-1)
        return sfft.fft(columns, axis=-2)

    def _mask_term(self, mask: np.ndarray) -> tuple[np.ndarray, float]:
        """corr(sum_c S_c^2, M) and its maximum: the same for every block with this overlap shape."""
        key = np.packbits(mask).tobytes()
        found = self._mask_terms.get(key)
        if found is None:
            term = self._valid(self.spec_sq * self._spectra(mask[None].astype(np.float64))[0])
            found = self._mask_terms[key] = (term, float(term.max()))
        return found

    def errors(
        self,
        template: np.ndarray | None,
        mask: np.ndarray | None,
        overlap_scale: float,
        guide_scale: float = 0.0,
        guide_template: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float]:
        """``overlap_scale * SSD_overlap + guide_scale * SSD_guide`` at every valid position, and
        the size of the terms that cancel in it (what round-off is relative to)."""
        kernels = []
        constant = magnitude = 0.0
        position_terms = []
        first = 0 if overlap_scale else self.channels  # the first style spectrum the kernels pair with
        if overlap_scale:
            weights = mask.astype(np.float64)
            masked = np.moveaxis(template.astype(np.float64), -1, 0) * weights
            constant += overlap_scale * float((masked * masked).sum())  # M is 0/1: M T^2 = (M T)^2
            kernels.extend(masked * (-2.0 * overlap_scale))
            term, largest = self._mask_term(mask)
            position_terms.append((overlap_scale, term))
            magnitude += overlap_scale * largest
        if guide_scale:
            guide = _guide_planes(guide_template)
            constant += guide_scale * float((guide * guide).sum())
            kernels.extend(guide * (-2.0 * guide_scale))
            position_terms.append((guide_scale, self.guide_box))
            magnitude += guide_scale * self.guide_box_max
        spectra = self._spectra(np.stack(kernels))
        spectrum = spectra[0]
        spectrum *= self.spec[first]
        for k in range(1, len(spectra)):
            spectra[k] *= self.spec[first + k]
            spectrum += spectra[k]
        err = self._valid(spectrum)
        for scale, term in position_terms:
            err += scale * term
        err += constant
        magnitude += constant
        np.maximum(err, 0.0, out=err)  # the true value is >= 0; round-off can dip below
        return err, magnitude


def _guide_planes(guide: np.ndarray) -> np.ndarray:
    """(C, H, W) float64 planes of a guide given as (H, W) or (H, W, C)."""
    guide = np.asarray(guide, np.float64)
    return guide[None] if guide.ndim == 2 else np.moveaxis(guide, -1, 0)


def _check_style(style) -> np.ndarray:
    style = np.asarray(style)
    if style.ndim != 3 or not 1 <= style.shape[2] <= 8:
        raise ValueError(f"style must be an (H, W, C) image with 1 to 8 channels, got shape {style.shape}")
    if not np.issubdtype(style.dtype, np.floating) or not np.isfinite(style).all():
        raise ValueError("style must hold finite floats (colours in [0, 1])")
    return style


def _check_block(block, style: np.ndarray, name: str = "block") -> None:
    if block > min(style.shape[:2]):
        raise ValueError(
            f"{name} {block} does not fit in the style image {style.shape[0]}x{style.shape[1]}: "
            f"use a block of at most {min(style.shape[:2])} pixels"
        )


def _check_guide(guide, shape: tuple[int, ...], name: str, channels: int | None = None) -> np.ndarray:
    """A guide of ``shape`` (H, W) with no channel axis or ``channels`` channels on a last axis
    (None: either)."""
    guide = np.asarray(guide)
    has = guide.shape[2] if guide.ndim == 3 else None
    if guide.shape[:2] != tuple(shape[:2]) or guide.ndim not in (2, 3) or (channels is not None and has != channels):
        want = tuple(shape[:2]) + (() if channels is None else (channels,))
        raise ValueError(f"{name} must have shape {want}, got {guide.shape}")
    if not np.issubdtype(guide.dtype, np.floating) or not np.isfinite(guide).all():
        raise ValueError(f"{name} must hold finite floats (luminance)")
    return guide


def _check_template(template, mask, style: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    template = np.asarray(template)
    mask = np.asarray(mask)
    if template.ndim != 3 or template.shape[0] != template.shape[1] or template.shape[2] != style.shape[2]:
        raise ValueError(f"template must be a square (b, b, {style.shape[2]}) block, got shape {template.shape}")
    if not np.issubdtype(template.dtype, np.floating) or not np.isfinite(template).all():
        raise ValueError("template must hold finite floats")
    if mask.shape != template.shape[:2] or mask.dtype != bool:
        raise ValueError(f"mask must be a bool array of the template's shape {template.shape[:2]}, got {mask.shape}")
    _check_block(template.shape[0], style, "template side")
    return template, mask


def overlap_errors(style: np.ndarray, template: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Masked sum of squared differences between ``template`` (b, b, 3) and the style's block at
    every position: ``out[y, x] = sum over mask of (style[y:y+b, x:x+b] - template)^2``, shape
    (H - b + 1, W - b + 1), float64. ``mask`` is bool (b, b)."""
    style = _check_style(style)
    template, mask = _check_template(template, mask, style)
    return _StyleSpectra(style, template.shape[0]).errors(template, mask, 1.0)[0]


def block_errors(
    style: np.ndarray,
    template: np.ndarray,
    mask: np.ndarray,
    *,
    guide_weight: float = 0.0,
    style_guide: np.ndarray | None = None,
    guide_template: np.ndarray | None = None,
) -> np.ndarray:
    """The error ``quilt`` ranks candidates by: ``(1 - a) * overlap + a * guide`` with
    ``a = guide_weight / (1 + guide_weight)``, the overlap term the masked SSD over the mask's
    pixels and 3 channels, the guide term ``(style_guide block - guide_template)^2`` averaged over
    the block. An empty mask leaves the guide term alone (the first block)."""
    style = _check_style(style)
    template, mask = _check_template(template, mask, style)
    block = template.shape[0]
    if not _is_real(guide_weight) or guide_weight < 0:
        raise ValueError(f"guide_weight must be a finite number >= 0, got {guide_weight!r}")
    guided = guide_weight > 0
    if guided:
        if style_guide is None or guide_template is None:
            raise ValueError("guide_weight > 0 needs both style_guide and guide_template")
        style_guide = _check_guide(style_guide, style.shape[:2], "style_guide")
        channels = style_guide.shape[2] if style_guide.ndim == 3 else None
        guide_template = _check_guide(guide_template, (block, block), "guide_template", channels)
    count = int(mask.sum())
    if not count and not guided:
        raise ValueError("mask selects no pixel and there is no guide: nothing to compare")
    spectra = _StyleSpectra(style, block, style_guide if guided else None)
    fraction = guide_weight / (1.0 + guide_weight)
    return spectra.errors(template, mask, *_scales(fraction, count, block, style.shape[2]), guide_template)[0]


def _scales(fraction: float, count: int, block: int, channels: int) -> tuple[float, float]:
    """(overlap, guide) multipliers of the raw SSDs: each term becomes a per-pixel mean."""
    if not count:
        return 0.0, 1.0 / (block * block)
    return (1.0 - fraction) / (channels * count), fraction / (block * block)


def _choose(err: np.ndarray, magnitude: float, tolerance: float, rng: np.random.Generator) -> tuple[int, int]:
    best = float(err.min())
    flat = np.flatnonzero(err.ravel() <= best * (1.0 + tolerance) + _TIE * magnitude)
    y, x = divmod(int(flat[rng.integers(flat.size)]), err.shape[1])
    return y, x


def quilt(
    style: np.ndarray,
    height: int,
    width: int,
    config: QuiltConfig,
    rng: np.random.Generator,
    *,
    style_guide: np.ndarray | None = None,
    target_guide: np.ndarray | None = None,
    positions: list[tuple[int, int]] | None = None,
    guard: SubjectGuard | None = None,
    tone_target: np.ndarray | None = None,
    balance_plane: np.ndarray | None = None,
    rare: np.ndarray | None = None,
) -> np.ndarray:
    """(height, width, 3) float32 synthesised from ``style`` (H, W, 3) float32 in [0, 1].

    ``style_guide`` (H, W) or (H, W, C) and ``target_guide`` (height, width) or (height, width, C)
    are guide maps (a luminance, or C channels such as a colour), used together when
    ``config.guide_weight > 0`` (texture transfer: each block also matches the target under it, the
    first block by the guide alone); with ``guide_weight == 0`` they are checked but do not change
    the result. Beyond the output's edge (the last row and column of blocks overhang it) the target
    guide repeats its edge pixels. ``tone_target`` (height, width), a luminance, is what tone
    balance steers the blocks towards instead of the style's mean tone. ``balance_plane`` (H, W)
    replaces the style's luminance as what tone balance keeps at the style's own mean (for brushwork
    without its tones: how busy the marks are). ``rare`` (H, W) in [0, 1] marks places of the style
    the coverage term steers away from (what it shows once, in part). ``guard``
    (``guard.SubjectGuard``) forbids the source positions and the continued copies that would carry
    the style's subject. ``positions``, when given, gets
    the style position (y, x) of every block appended, in raster order. The result depends only
    on the arguments and the state of ``rng``.
    """
    style = _check_style(style)
    if not isinstance(config, QuiltConfig):
        raise ValueError(f"config must be a QuiltConfig, got {type(config).__name__}")
    for name, value in (("height", height), ("width", width)):
        if not isinstance(value, Integral) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{name} must be a positive integer (pixels), got {value!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    block = config.block
    _check_block(block, style, "config.block")
    if (style_guide is None) != (target_guide is None):
        raise ValueError("style_guide and target_guide go together: give both or neither")
    if style_guide is not None:
        style_guide = _check_guide(style_guide, style.shape[:2], "style_guide")
        channels = style_guide.shape[2] if style_guide.ndim == 3 else None
        target_guide = _check_guide(target_guide, (height, width), "target_guide", channels)
    guided = config.guide_weight > 0
    if guided and style_guide is None:
        raise ValueError("config.guide_weight > 0 needs style_guide and target_guide")

    overlap = config.overlap_px
    step = block - overlap
    rows = max(1, -(-(height - overlap) // step))
    cols = max(1, -(-(width - overlap) // step))
    canvas = np.zeros((rows * step + overlap, cols * step + overlap, style.shape[2]), np.float32)
    style32 = style.astype(np.float32, copy=False)
    spectra = _StyleSpectra(style, block, style_guide if guided else None)
    if guided:
        pad = ((0, canvas.shape[0] - height), (0, canvas.shape[1] - width)) + ((0, 0),) * (target_guide.ndim - 2)
        target = np.pad(target_guide.astype(np.float64), pad, mode="edge")
    fraction = config.guide_fraction if guided else 0.0

    tone = None
    if config.balance > 0:
        local = None
        if tone_target is not None:
            pad = ((0, canvas.shape[0] - height), (0, canvas.shape[1] - width))
            local = np.pad(
                _check_guide(tone_target, (height, width), "tone_target", None).astype(np.float64), pad, "edge"
            )
        plane = None
        if balance_plane is not None:
            plane = _check_guide(balance_plane, style.shape[:2], "balance_plane", None)
        tone = Tone(style, block, local, plane)
    copies = Copies(guard, block, step, spectra.valid) if guard is not None else None
    uses = np.zeros(spectra.valid) if config.usage > 0 else None
    if rare is not None:
        rare = _check_guide(rare, style.shape[:2], "rare", None)
    covered = Coverage(style.shape[:2], block, rare) if config.coverage > 0 else None
    near = max(1, block // 3)  # copies from within this many pixels of each other count as one place
    strips = np.zeros((2, block, block), bool)
    strips[0, :, :overlap] = True  # left
    strips[1, :overlap, :] = True  # top
    for by in range(rows):
        for bx in range(cols):
            y, x = by * step, bx * step
            window = canvas[y : y + block, x : x + block]
            left, top = bx > 0, by > 0
            mask = (strips[0] & left) | (strips[1] & top)
            count = int(mask.sum())
            guide_template = target[y : y + block, x : x + block] if guided else None
            if count or guided:
                scales = _scales(fraction, count, block, spectra.channels)
                err, magnitude = spectra.errors(window, mask, *scales, guide_template)
                if tone is not None:
                    err = err + config.balance * tone.penalty(y, x)
                if uses is not None and uses.any():
                    err = err + (config.usage * good_error(err)) * uses
                if covered is not None and covered.count:
                    err = err + (config.coverage * typical_error(err)) * covered.penalty()
                if copies is not None:
                    err = copies.refuse(err, by, bx)
                sy, sx = _choose(err, magnitude, config.tolerance, rng)
            elif copies is not None:
                sy, sx = copies.random_allowed(rng)
            else:
                sy = int(rng.integers(spectra.valid[0]))
                sx = int(rng.integers(spectra.valid[1]))
            new = style32[sy : sy + block, sx : sx + block]
            if count:
                diff = window.astype(np.float64) - new
                keep_new = cut_mask((diff * diff).sum(-1), overlap, left=left, top=top)
                window[...] = blend_cut(window, new, keep_new, mask, config.feather)
            else:
                window[...] = new
            if positions is not None:
                positions.append((sy, sx))
            if tone is not None:
                tone.placed(sy, sx, y, x)
            if copies is not None:
                copies.placed(by, bx, sy, sx)
            if covered is not None:
                covered.placed(sy, sx)
            if uses is not None:
                uses[max(0, sy - near) : sy + near + 1, max(0, sx - near) : sx + near + 1] += 1.0
    return canvas[:height, :width]  # a view: no second canvas-sized copy
