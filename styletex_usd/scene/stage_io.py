"""Opening a USD stage read-only, with USD's own diagnostics turned into one-line messages.

USD prints warnings (unresolved sublayers, references) straight to the process's stderr and raises
``Tf.ErrorException`` with multi-line C++ locations. Neither should reach a user: errors become an
:class:`InputError` naming the file and the fix, warnings are collected and handed to the scan. The
stage is never saved, nor any of its layers.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import InputError
from .schema import register_schema

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")

# Warnings gathered while opening, keyed by the stage's root layer identifier, read by scan_stage.
# Kept beside the stage rather than on it: Usd.Stage objects take no new Python attributes.
_open_warnings: dict[str, list[str]] = {}

register_schema()


def open_stage(path: Path) -> Usd.Stage:  # noqa: F821 - pxr is imported lazily
    """Open ``path`` (.usd/.usda/.usdc/.usdz) with every payload loaded; InputError if unreadable.

    Unresolved sublayers and references are not fatal: they are kept as warnings that
    :func:`stage_warnings` (and so ``scan_stage``) reports.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"scene @{path}@ does not exist; check the path.")
    if path.is_dir():
        raise InputError(f"scene @{path}@ is a directory; give a .usd/.usda/.usdc/.usdz file in it.")
    if path.suffix.lower() not in USD_SUFFIXES:
        raise InputError(f"scene @{path}@ is not a USD file (expected .usd, .usda, .usdc or .usdz).")
    if not os.access(path, os.R_OK):
        raise InputError(f"scene @{path}@ is not readable; check its permissions.")

    from pxr import Tf, Usd

    with captured_usd_diagnostics() as captured:
        try:
            stage = Usd.Stage.Open(str(path.resolve()), Usd.Stage.LoadAll)
        except Tf.ErrorException as exc:
            stage = None
            reason = usd_error_summary(str(exc))
    if stage is None:
        raise InputError(
            f"scene @{path}@ cannot be read as USD ({reason}); check that the file is a "
            "complete, uncorrupted USD layer."
        )
    warnings = [f"composition: {error}" for error in _composition_errors(stage)]
    # Anything else USD printed while opening (and not already covered) is kept too, one line each.
    for line in captured.lines():
        add_usd_warning(warnings, usd_error_summary(line))
    _open_warnings[stage.GetRootLayer().identifier] = warnings
    return stage


def stage_warnings(stage) -> list[str]:
    """Warnings found when the stage was opened by :func:`open_stage` (unresolved assets...)."""
    known = _open_warnings.get(stage.GetRootLayer().identifier)
    if known is not None:
        return list(known)
    return [f"composition: {error}" for error in _composition_errors(stage)]


def _composition_errors(stage) -> list[str]:
    getter = getattr(stage, "GetCompositionErrors", None)
    if getter is None:
        return []
    return sorted({str(error).strip() for error in getter()})


def add_usd_warning(warnings: list[str], message: str) -> None:
    """Append a USD diagnostic as "USD: ..." unless it is empty or already said in another form
    (USD prints composition errors with a "In </prim>: " prefix that GetCompositionErrors lacks)."""
    if not message:
        return
    core = message.split(": ", 1)[1] if message.startswith("In <") and ": " in message else message
    if any(core in w or w.endswith(core) for w in warnings):
        return
    warnings.append(f"USD: {message}")


_QUOTED = re.compile(r" : '(.*)'\s*$", re.S)
_WARNING = re.compile(r"^Warning: in \S+ at line \d+ of \S+ -- (.*?)(?: \(instantiating stage.*\))?$")


def usd_error_summary(text: str) -> str:
    """The human part of a USD diagnostic: the first error's quoted message, without C++ locations."""
    for line in text.strip().splitlines():
        line = line.strip()
        if not line:
            continue
        match = _WARNING.match(line)
        if match:
            return match.group(1).strip()
        match = _QUOTED.search(line)
        if match:
            return match.group(1).strip()
        return line
    return ""


class _Captured:
    def __init__(self) -> None:
        self.text = ""

    def lines(self) -> list[str]:
        return [line for line in self.text.splitlines() if line.strip()]


@contextlib.contextmanager
def captured_usd_diagnostics() -> Iterator[_Captured]:
    """Route what USD writes to the process's stderr (fd 2) into a buffer for the duration.

    USD's diagnostic manager writes warnings with C stdio, below Python's ``sys.stderr``, so the
    file descriptor itself is redirected. Python-level output in between is flushed first.
    """
    captured = _Captured()
    try:
        stderr_fd = sys.__stderr__.fileno() if sys.__stderr__ is not None else 2
    except (AttributeError, ValueError, OSError):
        stderr_fd = 2
    try:
        saved = os.dup(stderr_fd)
    except OSError:
        yield captured  # no usable fd 2 (embedded interpreter): nothing to capture
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            if sys.__stderr__ is not None:
                sys.__stderr__.flush()
            os.dup2(sink.fileno(), stderr_fd)
            yield captured
        finally:
            try:
                if sys.__stderr__ is not None:
                    sys.__stderr__.flush()
            except (ValueError, OSError):
                pass
            os.dup2(saved, stderr_fd)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")
