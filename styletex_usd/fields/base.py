"""The texture field interface.

A field maps surface samples to color. Each sample carries both its object-normalised 3-D position
and its UV, so a field may be defined over the surface (the paper's hash grid, queried by position)
or directly in texture space (a UV pyramid, queried by st); the renderer and the baker do not care.

Colors are display-referred (sRGB-encoded) in [0, 1]: that is what style images and diffusion models
see. Conversion to linear happens only when an EXR is written.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import nn


class TextureField(nn.Module, ABC):
    #: Whether the field needs UVs at render time (a UV-space field) or only positions.
    needs_uv: bool = False

    @abstractmethod
    def forward(self, positions: torch.Tensor, uv: torch.Tensor | None) -> torch.Tensor:
        """positions: (N, 3) in [-1, 1] (object bounding sphere); uv: (N, 2) USD st or None.

        Returns (N, 3) colors in [0, 1].
        """

    def texture(self, resolution: int) -> torch.Tensor | None:
        """A UV-space field returns its (resolution, resolution, 3) image directly (row 0 = top,
        i.e. t = 1); a surface field returns None and is baked by sampling positions."""
        return None
