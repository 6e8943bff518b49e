"""Whose colours a restyled object wears (``colors`` of the painter, ``--colors``).

Style-transfer tools offer two choices of colour (Gatys et al. 2016, "Preserving color in neural
artistic style transfer"): the painting's palette, or the content's own colours under the painting's
marks and lightness (luminance-only transfer). Here:

- ``painting``: the object's old look is mapped, scene-wide, onto the painting's tones *and hues*
  (``looks.LookMap``) and every texel becomes the painting's own colour nearest to what was painted:
  no colour appears that the painting does not have, and a blue bowl painted with an orange street
  scene comes out orange;
- ``objects`` (the default): the object's old look is mapped onto the painting's tones in lightness
  only; its hue and chroma stay its own (the brushwork's own changes of colour laid over them), and a
  texel takes the painting's nearest colour only where that colour is of the texel's own family (the
  same lightness within ``FAMILY_LIGHTNESS``, the same hue within ``FAMILY_HUE`` and a like chroma, or
  both nearly grey). Where the painting has no colour of that family the texel keeps the mixed colour:
  the painting's brushwork in the object's hue, as a painter would mix it. The set stays
  recognisable: green grass stays green, a cyan diamond cyan, purple glass purple.
"""

from __future__ import annotations

import numpy as np

from ..colour import lab_to_srgb, srgb_to_lab
from .config import COLOR_MODES as MODES

__all__ = ["MODES", "OwnColours", "same_family"]
#: A painting's colour serves a texel of this many CIELAB lightness units from it at most ...
FAMILY_LIGHTNESS = 10.0
#: ... of a hue this many degrees from it at most ...
FAMILY_HUE = 25.0
#: ... and of a chroma within this share of the larger of the two; colours both below
#: ``GREY_CHROMA`` are one family (greys, near-whites, near-blacks) whatever their hue.
FAMILY_CHROMA = 0.5
GREY_CHROMA = 8.0
#: Texels snapped per chunk: bounds the memory of a 4096^2 texture's snap.
CHUNK = 1 << 20


class OwnColours:
    """A palette for ``objects``: ``nearest`` gives the painting's colour where it is of the texel's
    own family, else the texel's own colour (see the module)."""

    def __init__(self, palette) -> None:
        self.palette = palette

    def nearest(self, lab: np.ndarray) -> np.ndarray:
        """(N, 3) float32 sRGB for (N, 3) CIELAB colours."""
        lab = np.asarray(lab, np.float64).reshape(-1, 3)
        out = np.empty(lab.shape, np.float32)
        for start in range(0, len(lab), CHUNK):
            part = lab[start : start + CHUNK]
            snapped = self.palette.nearest(part)
            keep = same_family(part, srgb_to_lab(snapped))
            own = np.clip(lab_to_srgb(part), 0.0, 1.0)
            out[start : start + CHUNK] = np.where(keep[:, None], snapped, own)
        return out


def same_family(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) bool: whether CIELAB colours ``a`` and ``b`` are of one colour family (see the module)."""
    a = np.asarray(a, np.float64).reshape(-1, 3)
    b = np.asarray(b, np.float64).reshape(-1, 3)
    chroma_a = np.hypot(a[:, 1], a[:, 2])
    chroma_b = np.hypot(b[:, 1], b[:, 2])
    hue = np.degrees(np.abs(np.angle(np.exp(1j * (np.arctan2(a[:, 2], a[:, 1]) - np.arctan2(b[:, 2], b[:, 1]))))))
    close_lightness = np.abs(a[:, 0] - b[:, 0]) <= FAMILY_LIGHTNESS
    greys = (chroma_a < GREY_CHROMA) & (chroma_b < GREY_CHROMA)
    like_chroma = np.abs(chroma_a - chroma_b) <= FAMILY_CHROMA * np.maximum(chroma_a, chroma_b)
    return close_lightness & (greys | ((hue <= FAMILY_HUE) & like_chroma))
