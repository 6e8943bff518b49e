"""``build_field``: the preset's ``[field]`` table -> a TextureField."""

from __future__ import annotations

from typing import Any

from ..config import config_from_options
from ..errors import UsageError
from .base import TextureField

FIELD_TYPES = ("uv_pyramid", "hash_grid")


def build_field(type: str, options: dict[str, Any], *, seed: int) -> TextureField:
    where = f'preset [field] (type = "{type}")'
    if type == "uv_pyramid":
        from .uv_pyramid import UVPyramidConfig, UVPyramidField

        return UVPyramidField(config_from_options(UVPyramidConfig, options, where=where), seed=seed)
    if type == "hash_grid":
        from .hash_grid import HashGridConfig, HashGridField

        return HashGridField(config_from_options(HashGridConfig, options, where=where), seed=seed)
    raise UsageError(f'preset [field] type "{type}" is unknown; choose one of {", ".join(FIELD_TYPES)}.')
