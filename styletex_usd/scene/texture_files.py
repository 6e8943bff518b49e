"""Whether a texture file an old look reads can be read, without decoding it: for ``inspect``, which
says so per object (numpy-free, a header read at most, once per file)."""

from __future__ import annotations

import os
from functools import lru_cache

from pxr import Ar

NOT_FOUND = "not found"


def texture_status(asset: str, resolved: str) -> tuple[str, str | None]:
    """Whether the texture ``asset`` (as authored; ``resolved`` by the stage's resolver, "" when it
    found nothing) can be read: ("missing", "not found" or "cannot be opened: <why>"), ("found",
    None) when its header opens, or ("not checked", None) for a UDIM set or a file in a package."""
    if "<UDIM>" in asset.upper() or (resolved and Ar.IsPackageRelativePath(resolved)):
        return "not checked", None
    if not resolved or not os.path.isfile(resolved):
        return "missing", NOT_FOUND
    problem = _header_problem(resolved, os.path.getmtime(resolved))
    return ("missing", problem) if problem else ("found", None)


@lru_cache(maxsize=4096)
def _header_problem(path: str, mtime: float) -> str | None:
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(path)
    if image is None:
        lines = oiio.geterror().strip().splitlines()
        return f"cannot be opened: {lines[0] if lines else 'not an image'}"
    image.close()
    return None
