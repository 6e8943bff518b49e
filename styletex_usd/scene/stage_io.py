"""Opening a USD stage read-only, with USD's own diagnostics turned into one-line messages.

USD prints warnings (unresolved sublayers, references) straight to the process's stderr and raises
``Tf.ErrorException`` with multi-line C++ locations. Neither should reach a user: errors become an
:class:`InputError` naming the file and the fix, warnings are collected and handed to the scan. The
stage is never saved, nor any of its layers.

References to ``.mtlx`` files are said once, in one line, not one warning each: a USD build without
the MaterialX file format plug-in (PyPI's usd-core) cannot compose them, and ``scene.mtlx_files``
reads their materials instead. The run's own output stage (previews) is opened by
:func:`open_output_stage`, which repeats nothing the input's opening said. ``--debug``
(:func:`echo_usd_diagnostics`) also shows USD's own text wherever it is captured.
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
_echo = {"usd": False}  # --debug: captured USD text goes to stderr as well
_MTLX_ASSET = re.compile(r"Could not open asset @([^@]+?\.mtlx)@", re.IGNORECASE)
_SHOWN_FILES = 3  # .mtlx files the note names before "..."

register_schema()


def open_stage(path: Path, variants=()) -> Usd.Stage:  # noqa: F821 - pxr is imported lazily
    """Open ``path`` (.usd/.usda/.usdc/.usdz) with every payload loaded; InputError if unreadable.

    Unresolved sublayers and references are not fatal: they are kept as warnings that
    :func:`stage_warnings` (and so ``scan_stage``) reports. ``variants``: ``--variant`` values,
    composed in the stage's session layer (``scene.variants``; the input is not touched), before
    the warnings are gathered, so what the selected variants bring in is said too.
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
        if stage is not None and variants:
            from .variants import apply_variants

            apply_variants(stage, variants, str(path))
    if stage is None:
        raise InputError(
            f"scene @{path}@ cannot be read as USD ({reason}); check that the file is a "
            "complete, uncorrupted USD layer."
        )
    _open_warnings[stage.GetRootLayer().identifier] = _warnings_of(stage, captured.lines(), path.resolve().parent)
    return stage


def _warnings_of(stage, printed: list[str], scene_dir: Path) -> list[str]:
    """Composition errors, then anything else USD printed (not already covered), one line each; the
    .mtlx references it could not compose as one note, first."""
    mtlx_files: dict[str, None] = {}
    warnings = [f"composition: {error}" for error in _composition_errors(stage) if not _is_mtlx(error, mtlx_files)]
    for line in printed:
        if not _is_mtlx(line, mtlx_files):
            add_usd_warning(warnings, usd_error_summary(line))
    if mtlx_files:
        warnings.insert(0, _mtlx_note(list(mtlx_files), scene_dir))
    return warnings


def open_output_stage(layer_path: Path):
    """The run's own output layer composed over its input, for reading (previews): whatever USD says
    while opening it was said when the input was opened, so it is not repeated (--debug shows it)."""
    from pxr import Usd

    with captured_usd_diagnostics():
        return Usd.Stage.Open(str(layer_path))


def echo_usd_diagnostics(on: bool = True) -> None:
    """``--debug``: USD's own text, captured around every stage opening, is written to stderr too."""
    _echo["usd"] = on


def _is_mtlx(text: str, files: dict[str, None]) -> bool:
    """Whether a diagnostic is a .mtlx reference USD could not compose (noting the file)."""
    found = _MTLX_ASSET.findall(str(text))
    for file in found:
        files[file] = None
    return bool(found)


def _mtlx_note(files: list[str], scene_dir: Path) -> str:
    shown = []
    for file in files[:_SHOWN_FILES]:
        try:
            shown.append(os.path.relpath(file, scene_dir))
        except ValueError:  # another drive
            shown.append(file)
    more = ", ..." if len(files) > _SHOWN_FILES else ""
    one = len(files) == 1
    count = f"{len(files)} MaterialX file{' is' if one else 's are'} referenced"
    return (
        f"{count} ({', '.join(shown)}{more}); this USD build cannot compose {'it' if one else 'them'}, "
        f"so {'its' if one else 'their'} materials are read with MaterialX"
    )


def stage_warnings(stage) -> list[str]:
    """Warnings found when the stage was opened by :func:`open_stage` (unresolved assets...)."""
    known = _open_warnings.get(stage.GetRootLayer().identifier)
    if known is not None:
        return list(known)
    root = stage.GetRootLayer().realPath
    return _warnings_of(stage, [], Path(root).parent if root else Path.cwd())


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
            if _echo["usd"] and captured.text and sys.__stderr__ is not None:
                sys.__stderr__.write(captured.text)
                sys.__stderr__.flush()
