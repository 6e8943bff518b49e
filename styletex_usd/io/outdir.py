"""The output folder: create it, prove it writable, and never clobber what the tool did not write.

The tool marks every output folder it writes with a small marker file (``OUTDIR/.styletex-usd.json``,
holding the tool version and the scene). An unmarked folder may be the user's own (for instance the
scene's folder, ``-o .``): there, any existing output name the tool would write (the layer,
``objects/``, ``tasks/``, ...) is refused unless ``--force``. The scene file itself is never a target,
not even with ``--force``, and nothing is ever written outside OUTDIR.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import OutputError
from .atomic import TMP_PREFIX, sweep_temporaries, write_text_atomic

MARKER_FILE = ".styletex-usd.json"
MARKER_TOOL = "styletex-usd"
#: Names under OUTDIR that the tool writes (besides the layer): refused in an unmarked folder.
TOOL_OUTPUTS = ("objects", "tasks", "preview", "manifest.json", ".styletex")
#: Task layers live here; a task run (one of many sharing OUTDIR) must not sweep the others' files.
TASKS_DIR = "tasks"


def check_output_dir(outdir: Path, scene: Path, layer_path: Path, *, force: bool) -> None:
    """What ``prepare_output_dir`` refuses, found without writing anything (``--check``): the folder
    is the scene or a file, the layer lies outside it, it links outside, or it holds files the tool
    did not write. A folder that does not exist yet passes."""
    outdir = Path(outdir)
    _check_targets(outdir, Path(scene).resolve(), outdir.resolve(), layer_path)
    if outdir.resolve().is_dir():
        _refuse_escapes(outdir.resolve(), outdir)
        if read_marker(outdir) is None and not force:
            _refuse_clobbering(outdir.resolve(), outdir, Path(layer_path).resolve())


def prepare_output_dir(outdir: Path, scene: Path, layer_path: Path, *, force: bool) -> None:
    """Make ``outdir`` ready for a run that writes ``layer_path`` (checked to be inside it).

    Raises ``OutputError`` (one line naming the folder and the fix) when it cannot be created or
    written, when it is the scene, or when it would clobber files the tool did not write.
    """
    outdir = Path(outdir)
    scene_resolved = Path(scene).resolve()
    out_resolved = outdir.resolve()
    layer_resolved = Path(layer_path).resolve()
    _check_targets(outdir, scene_resolved, out_resolved, layer_path)

    try:
        out_resolved.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(
            f"cannot create the output folder @{outdir}@ ({exc.strerror or exc}); choose a writable -o OUTDIR."
        ) from None
    _probe_writable(out_resolved, outdir)
    _refuse_escapes(out_resolved, outdir)

    marked = read_marker(out_resolved) is not None
    if not marked and not force:
        _refuse_clobbering(out_resolved, outdir, layer_resolved)
    if not marked:
        write_marker(out_resolved, scene_resolved)

    # Sweep what an interrupted run left. A farm task shares OUTDIR with other tasks running at
    # the same time, so it only sweeps its own layer's temporaries; the rest is swept by the
    # single-machine run, the executor's driver, or assemble, when no other task can be writing.
    tasks_dir = out_resolved / TASKS_DIR
    if layer_resolved.parent == tasks_dir:
        for tmp in tasks_dir.glob(f"{TMP_PREFIX}{layer_resolved.stem[:40]}-*"):
            tmp.unlink(missing_ok=True)
    else:
        sweep_temporaries(out_resolved)


def _check_targets(outdir: Path, scene_resolved: Path, out_resolved: Path, layer_path: Path) -> None:
    """The folder is not the scene nor a file, and the layer lies inside it and is not the scene."""
    layer_resolved = Path(layer_path).resolve()
    if out_resolved == scene_resolved or (out_resolved.exists() and not out_resolved.is_dir()):
        what = "is the input scene" if out_resolved == scene_resolved else "is a file, not a folder"
        raise OutputError(
            f"-o @{outdir}@ {what}; give a folder for the outputs, e.g. -o "
            f"{scene_resolved.parent / (scene_resolved.stem + '_styletex')}."
        )
    if not layer_resolved.is_relative_to(out_resolved) or layer_resolved == out_resolved:
        raise OutputError(
            f"output layer @{layer_path}@ is not inside the output folder @{outdir}@; "
            "the tool only writes inside -o OUTDIR."
        )
    if layer_resolved == scene_resolved:
        raise OutputError(
            f"output layer @{layer_path}@ is the input scene; the input is never "
            "overwritten: choose another -o OUTDIR."
        )


def _refuse_clobbering(out_resolved: Path, outdir: Path, layer_resolved: Path) -> None:
    clobbered = _existing_outputs(out_resolved, layer_resolved)
    if clobbered:
        names = ", ".join(f"@{p}@" for p in clobbered)
        raise OutputError(
            f"-o @{outdir}@ holds {names}, which styletex-usd did not write; "
            "choose an empty or new -o OUTDIR, or pass --force to overwrite them."
        )


def read_marker(outdir: Path) -> dict[str, Any] | None:
    """The marker's content when ``outdir`` was written by this tool, else None."""
    path = Path(outdir) / MARKER_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("tool") != MARKER_TOOL:
        return None
    return data


def write_marker(outdir: Path, scene: Path) -> None:
    data = {"tool": MARKER_TOOL, "version": __version__, "scene": str(Path(scene).resolve())}
    write_text_atomic(Path(outdir) / MARKER_FILE, json.dumps(data, indent=2, sort_keys=True) + "\n")


def _probe_writable(out_resolved: Path, outdir: Path) -> None:
    """Write and remove a real file: permission bits and read-only mounts lie to ``os.access``."""
    try:
        fd, name = tempfile.mkstemp(prefix=TMP_PREFIX + "probe-", dir=out_resolved)
        try:
            os.write(fd, b"styletex-usd write probe\n")
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(name)
    except OSError as exc:
        raise OutputError(
            f"the output folder @{outdir}@ is not writable ({exc.strerror or exc}); "
            "fix its permissions or choose another -o OUTDIR."
        ) from None


def _refuse_escapes(out_resolved: Path, outdir: Path) -> None:
    """A symlinked ``objects/`` or ``tasks/`` pointing elsewhere would make writes leave OUTDIR."""
    for name in (*TOOL_OUTPUTS,):
        path = out_resolved / name
        if path.is_symlink() and not path.resolve().is_relative_to(out_resolved):
            raise OutputError(
                f"@{outdir / name}@ is a link to @{path.resolve()}@, outside the output "
                "folder; remove the link or choose another -o OUTDIR."
            )


def _existing_outputs(out_resolved: Path, layer_resolved: Path) -> list[Path]:
    """Paths the tool would write that already exist (non-empty) in an unmarked folder."""
    found = []
    if layer_resolved.exists() and (not layer_resolved.is_file() or layer_resolved.stat().st_size > 0):
        found.append(layer_resolved)
    for name in TOOL_OUTPUTS:
        path = out_resolved / name
        if path.is_dir():
            if any(path.iterdir()):
                found.append(path)
        elif path.exists():
            found.append(path)
    return found
