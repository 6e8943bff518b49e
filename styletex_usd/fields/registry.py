"""The texture field registry: the preset's ``[field] type`` -> a TextureField.

A field registers itself with ``@FIELDS.register("type")`` on its class and reads its options
through its ``config_class``. Its module is listed here so that the first lookup imports it.
"""

from __future__ import annotations

from typing import Any

from ..plugins import Registry
from .base import TextureField

FIELDS: Registry[type[TextureField]] = Registry(
    "field",
    option='preset [field] type "{name}"',
    modules={"uv_pyramid": "styletex_usd.fields.uv_pyramid", "hash_grid": "styletex_usd.fields.hash_grid"},
)


def build_field(type: str, options: dict[str, Any], *, seed: int) -> TextureField:
    return FIELDS.find(type).from_options(options, seed=seed)
