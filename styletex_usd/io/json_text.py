"""``json.dumps(value, indent=2)``, the same text, written without the standard encoder's nested
generators: with an indent, Python's ``json`` encodes in pure Python one chunk per yield, which
for ``inspect --json`` of a thousand meshes (some 200,000 values) is a tenth of the command.

Only JSON's own types are written here (dict, list, tuple, str, int, float, bool, None; the keys
``json`` accepts); anything else falls back to ``json.dumps``, which then says what it cannot
encode, so the text is always exactly what ``json.dumps`` gives.
"""

from __future__ import annotations

import json
from json.encoder import encode_basestring_ascii

INDENT = 2


class _Unusual(Exception):
    """A value or key the fast path does not write: ``json.dumps`` takes over."""


def dumps(value) -> str:
    """``json.dumps(value, indent=2)``."""
    out: list[str] = []
    try:
        _write(value, out, "\n")
    except (_Unusual, RecursionError):
        return json.dumps(value, indent=INDENT)
    return "".join(out)


def _float(value: float) -> str:
    if value != value:
        return "NaN"
    if value == float("inf"):
        return "Infinity"
    if value == -float("inf"):
        return "-Infinity"
    return float.__repr__(value)


def _scalar(value) -> str | None:
    """The text of a str, number, bool or None (``json``'s own checks, in its order); None else."""
    if isinstance(value, str):
        return encode_basestring_ascii(value)
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return int.__repr__(value)
    if isinstance(value, float):
        return _float(value)
    return None


def _key(key) -> str:
    if isinstance(key, str):
        return encode_basestring_ascii(key)
    if isinstance(key, float):
        return encode_basestring_ascii(_float(key))
    if key is True or key is False or key is None:
        return {True: '"true"', False: '"false"', None: '"null"'}[key]
    if isinstance(key, int):
        return encode_basestring_ascii(int.__repr__(key))
    raise _Unusual


def _write(value, out: list[str], newline: str) -> None:
    """Append ``value``'s text; ``newline``: a line break and the indent of the line it is on. The
    usual leaves (str, exactly) are written inline, the rest through ``_scalar``."""
    text = _scalar(value)
    if text is not None:
        out.append(text)
        return
    if isinstance(value, (list, tuple)):
        if not value:
            out.append("[]")
            return
        inner = newline + " " * INDENT
        separator = "[" + inner
        for item in value:
            if type(item) is str:
                out.append(separator + encode_basestring_ascii(item))
            else:
                text = _scalar(item)
                if text is not None:
                    out.append(separator + text)
                else:
                    out.append(separator)
                    _write(item, out, inner)
            separator = "," + inner
        out.append(newline + "]")
    elif isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        inner = newline + " " * INDENT
        separator = "{" + inner
        for key, item in value.items():
            head = separator + (encode_basestring_ascii(key) if type(key) is str else _key(key)) + ": "
            if type(item) is str:
                out.append(head + encode_basestring_ascii(item))
            elif item is None:
                out.append(head + "null")
            else:
                text = _scalar(item)
                if text is not None:
                    out.append(head + text)
                else:
                    out.append(head)
                    _write(item, out, inner)
            separator = "," + inner
        out.append(newline + "}")
    else:
        raise _Unusual
