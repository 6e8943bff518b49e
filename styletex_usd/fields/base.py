"""The texture field interface.

A field maps surface samples to color. Each sample carries both its object-normalised 3-D position
and its UV, so a field may be defined over the surface (the paper's hash grid, queried by position)
or directly in texture space (a UV pyramid, queried by st); the renderer and the baker do not care.

Colors are display-referred (sRGB-encoded) in [0, 1]: that is what style images and diffusion models
see. Conversion to linear happens only when an EXR is written.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import torch
from torch import nn

from ..config import config_from_options


class TextureField(nn.Module, ABC):
    """A texture representation. Registered with ``@FIELDS.register(type)`` (``fields/registry.py``)
    and built from the preset's ``[field]`` table by :meth:`from_options`; the optimiser and the
    baker use nothing but what is declared here, so every optional behaviour has a default."""

    #: Registry name, the preset's ``[field] type`` (set by the registry).
    name: ClassVar[str]

    #: The frozen dataclass the ``[field]`` options fill.
    config_class: ClassVar[type]

    #: Whether the field needs UVs at render time (a UV-space field) or only positions.
    needs_uv: bool = False

    @classmethod
    def from_options(cls, options: dict[str, Any], *, seed: int) -> TextureField:
        """Build from the preset's ``[field]`` options (minus ``type``), initialised from ``seed``."""
        config = config_from_options(cls.config_class, options, where=f'preset [field] (type = "{cls.name}")')
        return cls(config, seed=seed)

    @abstractmethod
    def forward(self, positions: torch.Tensor, uv: torch.Tensor | None) -> torch.Tensor:
        """positions: (N, 3) in [-1, 1] (object bounding sphere); uv: (N, 2) USD st or None.

        Returns (N, 3) colors in [0, 1].
        """

    def texture(self, resolution: int) -> torch.Tensor | None:
        """A UV-space field returns its (resolution, resolution, 3) image directly (row 0 = top,
        i.e. t = 1); a surface field returns None and is baked by sampling positions."""
        return None

    def set_base_color(self, rgb: torch.Tensor) -> None:
        """Start from the (3,) sRGB color ``rgb`` where the field can (see ``Guidance.base_color``)."""

    def param_groups(self, lr: float) -> list[dict[str, Any]]:
        """Adam parameter groups; one group at ``lr`` unless the field wants per-part rates."""
        return [{"params": [p for p in self.parameters() if p.requires_grad], "lr": lr}]

    @property
    def runs_on_cpu(self) -> bool:
        """Whether the field can be moved to the CPU after training (the baker samples there); a
        field whose implementation only runs on its GPU stays on it."""
        return True
