"""A style image as brushwork over tones: what quilting copies, and what the scene's looks decide.

A painting's marks (strokes, dabs, swirls) are its style; where its dark and light, warm and cool
places lie across the canvas is its composition, which belongs to its subject (a night sky above, a
village below). Copied as painted, a block brings both: a dark barrel can then only take the
painting's dark places, so a few of them are copied over and over and the rest of the brushwork never
appears (Image Analogies, Hertzmann et al. 2001, meets the same problem and remaps the source's
luminance before matching, so any part of the source can serve any tone).

Here the style, in CIELAB, is split into

- ``tone``: the style seen from a block's distance (a Gaussian of ``TONE_SIGMA`` blocks), and
- ``brushwork``: the style minus its tone, the marks themselves with their local contrast and colour;

quilting matches and copies the brushwork (so every place of the painting outside its subject can
serve every object) with its own tone carried along, the object's look moves that tone
(``looks.LookMap``: its old colour mapped onto the style's tones scene-wide, less the scene's median
look), and every pixel of the sum is then replaced by the painting's own colour nearest to it
(``Palette``): no colour appears that the painting does not have.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..colour import srgb_to_lab

#: The tone layer: the style low-passed by a Gaussian of this many blocks. Marks smaller than a block
#: (strokes, dabs, a fauvist patch) stay in the brushwork; only the composition's slow change of
#: tone goes.
TONE_SIGMA = 0.5
#: Brushwork is quilted in CIELAB units divided by this (values of about a unit, like colours).
LAB_UNIT = 100.0
#: Lightness added to both sides of the ratio (CIELAB units), so black places give finite ratios.
DARK = 5.0
#: Palette colours are the painting's pixels rounded to this many CIELAB units (a few thousand).
PALETTE_STEP = 1.0
#: Scales of L*, a*, b* in the distance to the palette: a lightness step costs twice a hue step, so
#: snapping keeps each object's tone (its look) before its exact hue.
LIGHTNESS_WEIGHT = np.array([2.0, 1.0, 1.0])
#: Colours are snapped to the palette per cube of this many CIELAB units (well under a visible step).
QUERY_STEP = 0.5


@dataclass
class StyleLayers:
    """One painted style (the style at the painting density) split into tone and brushwork."""

    lab: np.ndarray  # (H, W, 3) float32 CIELAB of the style as painted
    tone: np.ndarray  # (H, W, 3) float32 CIELAB, the style from a block's distance
    # (H, W, 3) float32, what quilting matches and copies: lightness as (L + DARK) / (tone + DARK) - 1,
    # a* and b* as (lab - tone) / LAB_UNIT
    brushwork: np.ndarray
    energy: np.ndarray  # (H, W) float32 squared brushwork: how busy the marks are at each pixel
    palette: Palette

    @classmethod
    def split(cls, style_rgb: np.ndarray, block: int) -> StyleLayers:
        rgb = np.asarray(style_rgb, np.float32)
        lab = srgb_to_lab(rgb).astype(np.float32)
        sigma = max(1.0, TONE_SIGMA * block)
        tone = np.stack([ndimage.gaussian_filter(lab[..., c], sigma, mode="reflect") for c in range(3)], -1)
        brushwork = (lab - tone) / LAB_UNIT
        # Lightness as a ratio to the tone: a painting's marks are as contrasty as the light they are
        # painted in, so a pale place's marks laid over a dark tone are scaled down with it.
        brushwork[..., 0] = (lab[..., 0] + DARK) / (tone[..., 0] + DARK) - 1.0
        energy = (brushwork * brushwork).sum(-1)
        return cls(lab, tone.astype(np.float32), brushwork.astype(np.float32), energy, Palette(rgb, lab))

    @classmethod
    def split_cached(cls, style_rgb: np.ndarray, block: int) -> StyleLayers:
        """``split``, kept for the last few (painted style, block) pairs of the process: the objects
        of a scene that reach the style's pixel cap share one painted style. The layers are shared:
        nothing may write to them."""
        rgb = np.ascontiguousarray(style_rgb, np.float32)
        key = (rgb.shape, int(block), hashlib.sha1(rgb.tobytes()).hexdigest())
        found = _SPLITS.pop(key, None)
        if found is None:
            found = cls.split(rgb, block)
        _SPLITS[key] = found  # the most recent last
        while len(_SPLITS) > _SPLITS_KEPT:
            _SPLITS.pop(next(iter(_SPLITS)))
        return found


#: The layers of the last few painted styles (``StyleLayers.split_cached``): a few MB each.
_SPLITS: dict[tuple, StyleLayers] = {}
_SPLITS_KEPT = 4


def compose(brushwork: np.ndarray, tone: np.ndarray) -> np.ndarray:
    """(..., 3) CIELAB of brushwork (as ``StyleLayers.brushwork`` holds it) laid over a tone."""
    out = np.empty(np.broadcast_shapes(brushwork.shape, tone.shape), np.float64)
    out[..., 0] = (tone[..., 0] + DARK) * (1.0 + brushwork[..., 0]) - DARK
    out[..., 1:] = tone[..., 1:] + brushwork[..., 1:] * LAB_UNIT
    return out


class Palette:
    """The colours a painting has, and the nearest of them to any CIELAB colour."""

    def __init__(self, rgb: np.ndarray, lab: np.ndarray) -> None:
        flat_lab = np.asarray(lab, np.float64).reshape(-1, 3)
        flat_rgb = np.asarray(rgb, np.float32).reshape(-1, 3)
        # One representative pixel per rounded colour: the first in raster order, so the result never
        # depends on anything but the image.
        # One integer per rounded colour, ordered as the rows are (a 1-D unique sorts many times
        # faster than rows of three; the first of each is the same pixel either way).
        codes = np.round(flat_lab / PALETTE_STEP).astype(np.int64)
        codes -= codes.min(axis=0)
        span = codes.max(axis=0) + 1
        keys = (codes[:, 0] * span[1] + codes[:, 1]) * span[2] + codes[:, 2]
        _, first = np.unique(keys, return_index=True)
        first.sort()
        self.lab = flat_lab[first]
        self.rgb = flat_rgb[first]
        self._tree = cKDTree(self.lab * LIGHTNESS_WEIGHT)

    def nearest(self, lab: np.ndarray) -> np.ndarray:
        """(..., 3) float32 sRGB: for each CIELAB colour, the painting's own colour nearest to it.

        Colours are looked up once per ``QUERY_STEP`` cube (a texture of millions of texels holds a
        few hundred thousand such cubes): the answer is the nearest to the cube's centre."""
        lab = np.asarray(lab, np.float64)
        codes = np.round(lab.reshape(-1, 3) / QUERY_STEP).astype(np.int64)
        # One integer per cube (a 1-D unique sorts several times faster than rows of three).
        low = codes.min(axis=0)
        span = codes.max(axis=0) - low + 1
        keys = ((codes[:, 0] - low[0]) * span[1] + (codes[:, 1] - low[1])) * span[2] + (codes[:, 2] - low[2])
        del codes
        unique, inverse = np.unique(keys, return_inverse=True)
        del keys
        # Each cube's code back from its key (every texel of a cube has the same code).
        cubes = np.empty((len(unique), 3), np.int64)
        unique, cubes[:, 2] = np.divmod(unique, span[2])
        cubes[:, 0], cubes[:, 1] = np.divmod(unique, span[1])
        cubes += low
        _, index = self._tree.query(cubes * (QUERY_STEP * LIGHTNESS_WEIGHT), k=1)
        return self.rgb[index[inverse.reshape(-1)]].reshape(lab.shape)
