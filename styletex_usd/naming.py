"""Safe, unique, stable file names for prims.

Prim paths can be long, non-ASCII, or hold characters that shells or Windows reject; texture and
folder names must not. A slug keeps a readable, sanitised form of the path and adds a short hash of
the full path, so two prims never share a name and the same prim always gets the same one.

A path too long for the readable part loses its middle, never its ends: the prim's own name (the
leaf, what tells two props apart) is kept whole where it fits, then the first part of the path and
the parents nearest the leaf; ``--`` marks where parents were left out
(``World--Elefant_Monochord_Play__Body``). A leaf that alone is too long keeps its start and its end.
"""

from __future__ import annotations

import hashlib
import re
import unicodedata

_UNSAFE = re.compile(r"[^A-Za-z0-9_-]+")
_MAX_READABLE = 48
#: Where the middle of a long path (or of a long leaf name) was left out.
ELISION = "--"


def prim_slug(prim_path: str) -> str:
    digest = hashlib.sha1(prim_path.encode("utf-8")).hexdigest()[:10]
    return f"{readable_path(prim_path, _MAX_READABLE)}-{digest}"


def readable_path(prim_path: str, room: int, *, elision: str = ELISION) -> str:
    """At most ``room`` characters (``[A-Za-z0-9_-]``) that read as ``prim_path``: the whole path
    with ``/`` as ``__`` when it fits (the same text for the same path, always), else the first
    part, ``elision``, and as many of the last parts as fit, the leaf name whole where it fits."""
    ascii_path = unicodedata.normalize("NFKD", prim_path).encode("ascii", "ignore").decode("ascii")
    whole = _UNSAFE.sub("_", ascii_path.strip("/").replace("/", "__")).strip("_.-")
    if len(whole) <= room:
        return whole or "prim"
    parts = [p for p in (_UNSAFE.sub("_", part).strip("_-") for part in ascii_path.split("/")) if p]
    leaf = parts[-1]
    if len(leaf) > room:
        return _elide_middle(leaf, room, elision)
    parents = parts[:-1]
    tail = [leaf]
    # The first part of the path goes in front when the leaf leaves room for it and the marker.
    head = parents[0] if parents and len(parents[0]) + len(elision) + len(leaf) <= room else ""
    middle = parents[1:] if head else parents
    for parent in reversed(middle):  # the parents nearest the leaf first
        if _length(head, [parent, *tail], elision) > room:
            break
        tail.insert(0, parent)
    else:
        return "__".join([head, *tail] if head else tail)  # nothing left out after all
    return f"{head}{elision}{'__'.join(tail)}" if head else "__".join(tail)


def _length(head: str, tail: list[str], elision: str) -> int:
    joined = sum(len(p) for p in tail) + 2 * (len(tail) - 1)
    return joined + (len(head) + len(elision) if head else 0)


def _elide_middle(name: str, room: int, elision: str) -> str:
    """``name`` cut to ``room`` characters by leaving out its middle: its start and its end show."""
    keep = room - len(elision)
    if keep < 2:
        return name[:room]
    front = (keep + 1) // 2
    back = keep - front
    return f"{name[:front].rstrip('_-')}{elision}{name[len(name) - back :].lstrip('_-')}"
