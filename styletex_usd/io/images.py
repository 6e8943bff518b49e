"""Style images in, textures out, through OpenImageIO.

Inside the pipeline colors are sRGB-encoded floats in [0, 1] with row 0 at the top. Reading turns
anything OIIO can open (8/16-bit, float, grey, alpha, linear EXR/HDR) into that; writing makes an
8-bit sRGB PNG (rounded), a half-float *linear* EXR (exact piecewise sRGB EOTF), or a tiled,
MIP-mapped ``.tx`` (OIIO's ``make_texture``, the PNG's 8-bit sRGB pixels), atomically.
"""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import numpy as np

from ..colour import linear_to_srgb, srgb_to_linear
from ..datatypes import StyleReference
from ..errors import InputError, OutputError
from .atomic import atomic_path

log = logging.getLogger(__name__)

MAX_STYLE_SIDE = 1024  # the guidances work at <= 512 px; more only costs memory
MIN_STYLE_SIDE = 8  # smaller images are enlarged (nearest) so every consumer can resize them

SRGB_COLORSPACE = "srgb_rec709_scene"
LINEAR_COLORSPACE = "lin_rec709_scene"
_LINEAR_FORMATS = {"openexr", "hdr", "rgbe"}


# ---------------------------------------------------------------------------------------------------
# Reading


def load_style_image(path: Path, content_prompt: str, *, max_side: int = MAX_STYLE_SIDE) -> StyleReference:
    """Load a reference style image as (H, W, 3) sRGB float32 in [0, 1], row 0 = top.

    Grey becomes RGB; alpha is composited over white; 16-bit and float inputs are scaled to [0, 1];
    linear inputs (EXR/HDR, or any file tagged linear) are encoded to sRGB; an image whose longest side
    exceeds ``max_side`` is shrunk with an area (box) filter keeping its aspect; one smaller than
    8 px on a side is enlarged (nearest: a 1x1 image is a flat color). InputError names the file.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"@{path}@: style image not found; check the path given to --style.")
    if not path.is_file():
        raise InputError(f"@{path}@: is a folder, not an image; give an image file to --style.")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"@{path}@: cannot read style image ({exc.strerror}); check its permissions.") from None
    pixels = read_image_rgb(path, max_side=max_side)
    h, w = pixels.shape[:2]
    if min(h, w) < MIN_STYLE_SIDE:
        factor = int(np.ceil(MIN_STYLE_SIDE / min(h, w)))
        log.warning("@%s@: style image is only %dx%d px; enlarged %dx (nearest).", path, w, h, factor)
        pixels = np.repeat(np.repeat(pixels, factor, axis=0), factor, axis=1)
    return StyleReference(
        path=str(path),
        sha256=hashlib.sha256(data).hexdigest(),
        image=np.ascontiguousarray(pixels, dtype=np.float32),
        content_prompt=content_prompt,
    )


# Rows read at once: bounds memory for 8k x 8k inputs (a full float copy would be ~1 GB).
STRIP_ROWS = 512


def read_image_rgb(path: Path, *, max_side: int | None = None) -> np.ndarray:
    """Any OIIO-readable image -> (H, W, 3) float32 sRGB in [0, 1], alpha over white; shrunk with an
    exact area filter (aspect kept) when its longest side exceeds ``max_side``. Read in strips."""
    import OpenImageIO as oiio

    fix = "re-export it as PNG or JPEG"
    inp = _open_unassociated(path)
    try:
        spec = inp.spec()
        h, w = spec.height, spec.width
        if w < 1 or h < 1:
            raise InputError(f"@{path}@: image has no pixels; {fix}.")
        linear = _is_linear(str(spec.getattribute("oiio:ColorSpace") or ""), inp.format_name())
        unassociated = bool(spec.get_int_attribute("oiio:UnassociatedAlpha", 0))
        shrink = max_side is not None and max(h, w) > max_side
        if shrink:
            scale = max_side / max(h, w)
            new_h, new_w = max(1, round(h * scale)), max(1, round(w * scale))
            # Banded: each output pixel reads ~size/new_size inputs, so sparse products are cheap.
            rows_w = area_weights(h, new_h, sparse=True)  # (new_h, h)
            cols_w = area_weights(w, new_w, sparse=True)  # (new_w, w)
            acc = np.zeros((new_h, w * 3), dtype=np.float32)
        strips = []
        tiled = spec.tile_width > 0
        step = h if tiled else STRIP_ROWS  # tiled files are read whole
        for y0 in range(0, h, step):
            y1 = min(h, y0 + step)
            if tiled:
                raw = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
            else:
                raw = inp.read_scanlines(0, 0, spec.y + y0, spec.y + y1, 0, 0, spec.nchannels, oiio.FLOAT)
            if raw is None or inp.has_error:
                err = inp.geterror() if inp.has_error else "no pixels"
                raise InputError(f"@{path}@: image data is truncated or corrupt ({err}); {fix}.")
            rgb = _over_white_srgb(
                np.asarray(raw, dtype=np.float32).reshape(y1 - y0, w, spec.nchannels),
                spec,
                linear=linear,
                unassociated=unassociated,
            )
            if shrink:
                acc += rows_w[:, y0:y1] @ rgb.astype(np.float32).reshape(y1 - y0, w * 3)
            else:
                strips.append(rgb)
    finally:
        inp.close()
    if shrink:
        by_column = acc.reshape(new_h, w, 3).transpose(1, 0, 2).reshape(w, new_h * 3)
        out = (cols_w @ by_column).reshape(new_w, new_h, 3).transpose(1, 0, 2)
    else:
        out = np.concatenate(strips, axis=0)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def read_image_alpha(path: Path, *, max_side: int | None = None) -> np.ndarray | None:
    """The image's alpha as (H, W) float32 in [0, 1] (None when it has none), shrunk exactly as
    ``read_image_rgb`` shrinks the colours, so the two line up texel for texel."""
    import OpenImageIO as oiio

    inp = _open_unassociated(path)
    try:
        spec = inp.spec()
        n = spec.nchannels
        index = spec.alpha_channel if spec.alpha_channel >= 0 else (n - 1 if n in (2, 4) else -1)
        if index < 0:
            return None
        raw = inp.read_image(0, 0, index, index + 1, oiio.FLOAT)
        if raw is None or inp.has_error:
            raise InputError(f"@{path}@: image data is truncated or corrupt; re-export it as PNG or JPEG.")
    finally:
        inp.close()
    alpha = np.clip(np.nan_to_num(np.asarray(raw, np.float32).reshape(spec.height, spec.width), nan=1.0), 0.0, 1.0)
    h, w = alpha.shape
    if max_side is not None and max(h, w) > max_side:
        scale = max_side / max(h, w)
        new_h, new_w = max(1, round(h * scale)), max(1, round(w * scale))
        alpha = area_weights(h, new_h, sparse=True) @ alpha
        alpha = (area_weights(w, new_w, sparse=True) @ np.ascontiguousarray(alpha.T)).T
    return np.ascontiguousarray(np.clip(alpha, 0.0, 1.0), dtype=np.float32)


def _open_unassociated(path: Path):
    """An OIIO ImageInput of ``path`` that reads alpha unassociated. OIIO would otherwise premultiply
    8-bit PNGs in a gamma space, which makes "over white" and a cut-out's colours inexact; formats
    that store associated alpha (EXR) ignore the hint. InputError names the file."""
    import OpenImageIO as oiio

    hints = oiio.ImageSpec()
    hints.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), hints)
    if inp is None:
        raise InputError(f"@{path}@: not a readable image ({_oiio_error(oiio)}); re-export it as PNG or JPEG.")
    return inp


def is_linear_image(path: Path) -> bool:
    """Whether ``read_image_rgb`` takes the file's values as linear (and so encodes them to sRGB):
    for a reader told otherwise by a colour space the scene names. InputError if unreadable."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"@{path}@: not a readable image ({_oiio_error(oiio)}); re-export it as PNG or JPEG.")
    try:
        return _is_linear(str(inp.spec().getattribute("oiio:ColorSpace") or ""), inp.format_name())
    finally:
        inp.close()


def _over_white_srgb(pixels: np.ndarray, spec, *, linear: bool, unassociated: bool) -> np.ndarray:
    rgb, alpha = _split_channels(pixels, spec)
    rgb = np.nan_to_num(rgb, nan=0.0, posinf=1.0, neginf=0.0)
    if alpha is not None:
        a = np.clip(np.nan_to_num(alpha, nan=1.0), 0.0, 1.0)[..., None]
        # Straight alpha: C a + white (1 - a); premultiplied: C' + white (1 - a).
        rgb = rgb * a + (1.0 - a) if unassociated else rgb + (1.0 - a)
    if linear:
        rgb = linear_to_srgb(rgb)
    return np.clip(rgb, 0.0, 1.0)


def area_weights(size: int, new_size: int, *, sparse: bool = False):
    """(new_size, size) matrix: output pixel o averages the input pixels under
    [o, o + 1) * size / new_size, each weighted by its overlap (an exact box/area filter).
    ``sparse=True`` gives a float32 scipy CSR matrix (it is banded)."""
    from scipy.sparse import csr_matrix

    ratio = size / new_size
    span = int(np.ceil(ratio)) + 1  # input pixels one output pixel can touch
    out_idx = np.repeat(np.arange(new_size), span)
    first = np.floor(np.arange(new_size) * ratio).astype(np.int64)
    in_idx = (first[:, None] + np.arange(span)[None, :]).reshape(-1)
    valid = in_idx < size
    out_idx, in_idx = out_idx[valid], in_idx[valid]
    lo, hi = out_idx * ratio, (out_idx + 1) * ratio
    overlap = np.clip(np.minimum(hi, in_idx + 1) - np.maximum(lo, in_idx), 0.0, None) / ratio
    keep = overlap > 0
    matrix = csr_matrix((overlap[keep].astype(np.float32), (out_idx[keep], in_idx[keep])), shape=(new_size, size))
    return matrix if sparse else matrix.toarray().astype(np.float64)


def _split_channels(pixels: np.ndarray, spec) -> tuple[np.ndarray, np.ndarray | None]:
    n = pixels.shape[2]
    alpha_index = spec.alpha_channel
    if alpha_index < 0 and n in (2, 4):
        alpha_index = n - 1
    alpha = pixels[..., alpha_index] if 0 <= alpha_index < n else None
    color = [i for i in range(n) if i != alpha_index]
    # Grey (possibly with alpha) is repeated into three channels.
    rgb = pixels[..., color[:3]] if len(color) >= 3 else np.repeat(pixels[..., color[:1]], 3, axis=2)
    return rgb, alpha


def _is_linear(colorspace: str, fmt: str) -> bool:
    """Tagged linear, or untagged in a format that is linear by convention (EXR, HDR)."""
    name = colorspace.lower()
    if name:
        return name.startswith("lin") or name in {"raw", "acescg", "aces2065-1", "scene_linear"}
    return fmt.lower() in _LINEAR_FORMATS


def _oiio_error(oiio) -> str:
    message = oiio.geterror().strip().splitlines()
    return message[0] if message else "unknown format"


# ---------------------------------------------------------------------------------------------------
# Writing


def write_texture(path: Path, rgb: np.ndarray, fmt: str) -> None:
    """Write (H, W, 3) sRGB floats (row 0 = top), or (H, W, 4) with a straight alpha (a cut-out's
    mask, kept from the old texture): ``"png"`` 8-bit sRGB, ``"exr"`` half linear,
    ``"tx"`` 8-bit sRGB tiled (64x64) with every MIP level down to 1x1 and periodic wrap modes (the
    material wraps "repeat"), the texture format OpenImageIO-based renderers (Arnold...) read
    without converting. PNG and EXR bytes depend only on the pixels; a ``.tx`` also carries the
    time it was written (OpenImageIO stamps it in each MIP level).

    Atomic: a reader sees no file or the whole file. OutputError names the file on any failure."""
    path = Path(path)
    rgb = np.asarray(rgb, dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4):
        raise ValueError(f"write_texture wants (H, W, 3) colors or (H, W, 4) with alpha, got {rgb.shape}")
    alpha = np.clip(rgb[..., 3:], 0.0, 1.0)  # straight (unassociated): a cut-out's mask, colours kept whole
    rgb = np.clip(rgb[..., :3], 0.0, 1.0)
    if fmt in ("png", "tx"):
        pixels = np.round(np.concatenate([rgb, alpha], axis=2) * 255.0).astype(np.uint8)
        pixel_type, colorspace, extra = "uint8", SRGB_COLORSPACE, {}
    elif fmt == "exr":
        pixels = np.concatenate([srgb_to_linear(rgb), alpha], axis=2).astype(np.float16)
        # An empty DateTime keeps OpenEXR's writer from stamping the clock into the header, so the
        # same texture is the same bytes (determinism, resume and farm checks compare bytes).
        pixel_type, colorspace, extra = "half", LINEAR_COLORSPACE, {"compression": "zip", "DateTime": ""}
    else:
        raise ValueError(f"unknown texture format {fmt!r}; use 'png', 'exr' or 'tx'")
    try:
        with atomic_path(path) as tmp:
            if fmt == "tx":
                _make_tx(tmp, pixels, colorspace)
            else:
                _write_oiio(tmp, pixels, pixel_type, colorspace, extra)
    except OSError as exc:
        raise OutputError(
            f"@{path}@: cannot write texture ({exc.strerror or exc}); free disk space or choose a writable -o folder."
        ) from None


def _write_oiio(tmp: Path, pixels: np.ndarray, pixel_type: str, colorspace: str, extra: dict) -> None:
    """Write with OpenImageIO; any failure is raised as OSError (atomic_path then removes ``tmp``)."""
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, pixel_type)
    spec.attribute("oiio:ColorSpace", colorspace)
    for key, value in extra.items():
        spec.attribute(key, value)
    if c == 4:
        spec.alpha_channel = 3
        spec.attribute("oiio:UnassociatedAlpha", 1)  # the colours are stored whole, not premultiplied
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise OSError(f"no writer for {tmp.suffix}: {_oiio_error(oiio)}")
    try:
        if not out.open(str(tmp), spec):
            raise OSError(out.geterror() or "cannot open for writing")
        if not out.write_image(np.ascontiguousarray(pixels)):
            raise OSError(out.geterror() or "write failed")
    finally:
        if not out.close():
            raise OSError(out.geterror() or "close failed")


def _make_tx(tmp: Path, pixels: np.ndarray, colorspace: str) -> None:
    """A texture file through ``ImageBufAlgo.make_texture`` (what ``maketx`` does); any failure is
    raised as OSError."""
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, "uint8")
    spec.attribute("oiio:ColorSpace", colorspace)
    if c == 4:
        spec.alpha_channel = 3
    buf = oiio.ImageBuf(spec)
    if not buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c), np.ascontiguousarray(pixels)):
        raise OSError(buf.geterror() or "cannot set pixels")
    config = oiio.ImageSpec()
    config.attribute("wrapmodes", "periodic")
    config.attribute("maketx:filtername", "box")
    if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, buf, str(tmp), config):
        raise OSError(oiio.geterror() or "make_texture failed")
