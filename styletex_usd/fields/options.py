"""Build a field's Config dataclass from a preset's ``[field]`` table, naming unknown options."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

from ..errors import UsageError

C = TypeVar("C")


def config_from_options(cls: type[C], options: dict[str, Any], *, where: str) -> C:
    """``cls(**options)`` with TOML lists turned into tuples; an unknown key is a UsageError that
    names ``where`` (e.g. "preset [field] (type = uv_pyramid)") and lists the known options."""
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(options) - known)
    if unknown:
        raise UsageError(f"{where}: unknown option '{unknown[0]}'; known options are {', '.join(sorted(known))}.")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise UsageError(f"{where}: {exc}") from None
