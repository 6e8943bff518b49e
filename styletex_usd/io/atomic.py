"""Atomic file writes: write to a temporary name in the same folder, fsync, then rename.

A reader (or a rerun after SIGKILL) therefore sees either the old file, no file, or the whole new
file, never a half-written one. Temporary names start with ``.tmp-`` so a resumed run can sweep
them away.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

TMP_PREFIX = ".tmp-"


def _file_mode() -> int:
    # mkstemp creates 0600 files; outputs must get the usual 0666 & ~umask so that other users
    # (render nodes, a review tool) can read them. Read once: os.umask is process-wide.
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success it is renamed onto ``target``.

    ``suffix`` defaults to the target's suffix so that tools choosing a format by extension
    (OpenImageIO, USD) write the right format to the temporary file.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=TMP_PREFIX + target.stem[:40] + "-",
        suffix=target.suffix if suffix is None else suffix,
        dir=target.parent,
    )
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, _FILE_MODE)
    try:
        yield tmp
        _fsync_file(tmp)
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> None:
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(target: str | os.PathLike[str], text: str) -> None:
    write_bytes_atomic(target, text.encode("utf-8"))


def sweep_temporaries(folder: str | os.PathLike[str]) -> int:
    """Remove temporaries an interrupted run left in ``folder`` (recursively). Returns the count."""
    count = 0
    for path in Path(folder).rglob(TMP_PREFIX + "*"):
        if path.is_file():
            path.unlink(missing_ok=True)
            count += 1
    return count


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every filesystem lets a folder be fsynced
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
