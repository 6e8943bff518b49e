"""Safe, unique, stable file names for prims.

Prim paths can be long, non-ASCII, or hold characters that shells or Windows reject; texture and
folder names must not. A slug keeps a readable, sanitised tail of the path and adds a short hash of
the full path, so two prims never share a name and the same prim always gets the same one.
"""

from __future__ import annotations

import hashlib
import re
import unicodedata

_UNSAFE = re.compile(r"[^A-Za-z0-9_-]+")
_MAX_READABLE = 48


def prim_slug(prim_path: str) -> str:
    digest = hashlib.sha1(prim_path.encode("utf-8")).hexdigest()[:10]
    ascii_path = unicodedata.normalize("NFKD", prim_path).encode("ascii", "ignore").decode("ascii")
    readable = _UNSAFE.sub("_", ascii_path.strip("/").replace("/", "__")).strip("_.-")
    readable = readable[-_MAX_READABLE:].lstrip("_.-") or "prim"
    return f"{readable}-{digest}"
