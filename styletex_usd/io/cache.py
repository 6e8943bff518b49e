"""A content-addressed store of finished object results, shared by runs that write to different
output folders (two branches, two shots sharing props, a farm and a CI runner): ``--cache DIR`` or
``$STYLETEX_CACHE``.

An entry is a folder named by the object's content key, ``DIR/v1/<key[:2]>/<key>/``, holding the
object's files (textures, UVs) and ``entry.json`` (the result record, with the sha256 of every file).
It is built in ``DIR/tmp/`` and renamed into place in one step, so a reader finds either no entry or
a whole one, never half of one. Two runs publishing the same key race harmlessly: the first rename
wins, the second finds the entry there and drops its copy (the same key means the same bytes).

Readers copy an entry's files into their own output folder (a hard link where the file system
allows, so a shared cache costs no second copy on disk). Cached files are read-only, so an editor
saving over an output in place cannot change the cache behind it, and every file is checked against
its recorded sha256 on the way out: a damaged entry is evicted and the object computed again.

``prune`` keeps the store bounded, least recently used first: each use of an entry touches its
folder's modification time. An entry is moved to ``DIR/trash/`` (one rename) before it is deleted,
so a run never finds a half-deleted entry; one that was reading it when it moved sees a miss.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import OutputError
from .atomic import _FILE_MODE, TMP_PREFIX, atomic_path, write_text_atomic

LAYOUT = "v1"
ENTRY_FILE = "entry.json"
#: Marks a folder as a cache: ``prune`` deletes only in folders that carry it.
MARKER_FILE = ".styletex-cache.json"
#: Environment variable naming the cache folder when ``--cache`` is not given.
CACHE_ENV = "STYLETEX_CACHE"
#: Temporaries older than this are an interrupted publish (no publish takes a day), safe to remove.
STALE_SECONDS = 24 * 3600
_READ_ONLY = _FILE_MODE & 0o444


@dataclass(frozen=True)
class CacheEntry:
    key: str
    folder: Path
    record: dict[str, Any]  # what was published: the result record and the files' digests
    files: dict[str, str]  # file name -> sha256


def _made_by_init(path: Path) -> bool:
    """What a cache's set-up writes before its marker is in place (its temporaries, ``tmp``)."""
    return path.name == "tmp" or path.name.startswith(TMP_PREFIX)


class ResultCache:
    """One cache folder. Cheap to make: nothing is created until the first publish."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root).absolute()

    def check_writable(self) -> None:
        """Create the folder (marked as a cache) and prove it writable, before any work: a one-line
        OutputError else. A folder that holds other things and no marker is refused."""
        try:
            if self.root.is_dir() and not self.is_cache() and any(not _made_by_init(p) for p in self.root.iterdir()):
                raise OutputError(
                    f"--cache @{self.root}@ holds files and is not a styletex-usd cache; give an empty or "
                    "new folder, or one that --cache made."
                )
            # The marker first: another run starting on the same new folder at the same moment then
            # finds a cache, or only what this one's set-up makes (which it accepts), never a foreign
            # folder.
            self.root.mkdir(parents=True, exist_ok=True)
            if not self.is_cache():
                marker = json.dumps({"tool": "styletex-usd", "layout": LAYOUT}, indent=2) + "\n"
                write_text_atomic(self.root / MARKER_FILE, marker)
            (self.root / "tmp").mkdir(exist_ok=True)
            probe = Path(tempfile.mkdtemp(prefix="probe-", dir=self.root / "tmp"))
            probe.rmdir()
        except OSError as exc:
            raise OutputError(
                f"--cache @{self.root}@ is not a writable folder ({exc.strerror or exc}); fix its permissions, "
                "choose another --cache DIR, or leave --cache out."
            ) from None

    def is_cache(self) -> bool:
        try:
            data = json.loads((self.root / MARKER_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
        return isinstance(data, dict) and data.get("tool") == "styletex-usd"

    # -- reading ----------------------------------------------------------------------------
    def entry_folder(self, key: str) -> Path:
        if len(key) < 8 or not all(c in "0123456789abcdef" for c in key):
            raise ValueError(f"not a content key: {key!r}")
        return self.root / LAYOUT / key[:2] / key

    def lookup(self, key: str) -> CacheEntry | None:
        """The whole entry of ``key``, or None. Marks it used (for ``prune``)."""
        folder = self.entry_folder(key)
        try:
            data = json.loads((folder / ENTRY_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(data, dict) or data.get("key") != key or not isinstance(data.get("files"), dict):
            return None
        with contextlib.suppress(OSError):
            os.utime(folder)
        return CacheEntry(key, folder, data.get("record", {}), dict(data["files"]))

    def contains(self, key: str) -> bool:
        """Whether ``key`` has an entry, without marking it used (for ``--check``)."""
        return (self.entry_folder(key) / ENTRY_FILE).is_file()

    def restore(self, entry: CacheEntry, folder: Path) -> bool:
        """Put the entry's files into ``folder`` (hard links where possible, else copies), each
        written atomically and checked against its digest. False, with nothing of it left in
        ``folder``, when the entry went away meanwhile or is damaged (then it is evicted)."""
        folder.mkdir(parents=True, exist_ok=True)
        placed = []
        try:
            for name, digest in sorted(entry.files.items()):
                source = entry.folder / name
                target = folder / name
                with atomic_path(target) as tmp:
                    _link_or_copy(source, tmp)
                    if _sha256(tmp) != digest:
                        raise _Damaged(name)
                placed.append(target)
        except (OSError, _Damaged) as exc:
            for path in placed:
                path.unlink(missing_ok=True)
            if isinstance(exc, _Damaged):
                self.evict(entry.key)
            return False
        return True

    # -- writing ----------------------------------------------------------------------------
    def publish(self, key: str, files: list[Path], record: dict[str, Any]) -> bool:
        """Add ``files`` (by their names) and ``record`` under ``key``, atomically. False when an
        entry for ``key`` was there already (it stays: same key, same result)."""
        final = self.entry_folder(key)
        if (final / ENTRY_FILE).is_file():
            return False
        staging_root = self.root / "tmp"
        try:
            staging_root.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=f"{key[:16]}-", dir=staging_root))
        except OSError as exc:
            raise OutputError(
                f"--cache @{self.root}@ is not writable ({exc.strerror or exc}); fix its permissions, "
                "choose another --cache DIR, or leave --cache out."
            ) from None
        try:
            digests = {}
            for path in files:
                copy = staging / path.name
                shutil.copyfile(path, copy)
                digests[path.name] = _sha256(copy)
                _fsync(copy)
                os.chmod(copy, _READ_ONLY)
            entry = {"key": key, "layout": LAYOUT, "files": digests, "record": record}
            (staging / ENTRY_FILE).write_text(json.dumps(entry, indent=2, sort_keys=True), encoding="utf-8")
            _fsync(staging / ENTRY_FILE)
            os.chmod(staging / ENTRY_FILE, _READ_ONLY)
            os.chmod(staging, 0o755 & ~_umask())
            final.parent.mkdir(parents=True, exist_ok=True)
            if final.exists() and not (final / ENTRY_FILE).is_file():
                _discard(final, self.root)  # not an entry: what a damaged store left
            try:
                os.rename(staging, final)  # one step: the entry appears whole
            except OSError:
                if (final / ENTRY_FILE).is_file():
                    return False  # another run published it first
                raise
            return True
        finally:
            if staging.exists():
                _remove_tree(staging)

    def evict(self, key: str) -> None:
        folder = self.entry_folder(key)
        if folder.exists():
            _discard(folder, self.root)

    # -- bounding ---------------------------------------------------------------------------
    def entries(self) -> list[tuple[float, int, Path]]:
        """(last used, bytes, folder) of every entry."""
        found = []
        layout = self.root / LAYOUT
        if not layout.is_dir():
            return found
        for shard in layout.iterdir():
            if not shard.is_dir():
                continue
            for folder in shard.iterdir():
                with contextlib.suppress(OSError):
                    used = folder.stat().st_mtime
                    size = sum(f.stat().st_size for f in folder.iterdir() if f.is_file())
                    found.append((used, size, folder))
        return found

    def prune(self, *, max_bytes: int | None = None, max_age_seconds: float | None = None) -> PruneReport:
        """Remove entries unused for longer than ``max_age_seconds``, then the least recently used
        until the rest fits in ``max_bytes``; also what interrupted publishes and prunes left."""
        now = time.time()
        for leftovers in ("tmp", "trash"):
            folder = self.root / leftovers
            if folder.is_dir():
                for path in folder.iterdir():
                    with contextlib.suppress(OSError):
                        if leftovers == "trash" or now - path.stat().st_mtime > STALE_SECONDS:
                            _remove_tree(path)
        entries = sorted(self.entries(), key=lambda e: (e[0], str(e[2])))
        total = sum(size for _, size, _ in entries)
        removed = freed = 0
        for used, size, folder in entries:
            too_old = max_age_seconds is not None and now - used > max_age_seconds
            too_big = max_bytes is not None and total > max_bytes
            if not (too_old or too_big):
                continue
            _discard(folder, self.root)
            total -= size
            removed += 1
            freed += size
        return PruneReport(removed=removed, freed_bytes=freed, kept=len(entries) - removed, kept_bytes=total)


@dataclass(frozen=True)
class PruneReport:
    removed: int
    freed_bytes: int
    kept: int
    kept_bytes: int


class _Damaged(Exception):
    pass


def _link_or_copy(source: Path, target: Path) -> None:
    """Hard-link ``source`` as ``target`` (replacing it), or copy it where links are not allowed
    (another file system, a file system without them)."""
    target.unlink(missing_ok=True)
    try:
        os.link(source, target)
    except OSError:
        shutil.copyfile(source, target)
        os.chmod(target, _FILE_MODE)


def _discard(folder: Path, root: Path) -> None:
    """Move ``folder`` out of the store in one rename, then delete it."""
    trash = root / "trash"
    trash.mkdir(parents=True, exist_ok=True)
    moved = Path(tempfile.mkdtemp(prefix=f"{folder.name[:16]}-", dir=trash))
    try:
        os.replace(folder, moved / folder.name)
    except OSError:
        _remove_tree(moved)
        return
    _remove_tree(moved)


def _remove_tree(path: Path) -> None:
    # Entries' files are read-only, but deleting a file needs only its folder to be writable.
    shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _fsync(path: Path) -> None:
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def parse_size(text: str) -> int:
    """``20GB``, ``500MiB``, ``1.5T``, ``1024`` (bytes) -> bytes. Decimal units are powers of 1000,
    binary ones (KiB, MiB, ...) of 1024."""
    units = {"": 1, "B": 1, "K": 10**3, "M": 10**6, "G": 10**9, "T": 10**12}
    value = text.strip().upper().replace(" ", "")
    binary = value.endswith("IB")
    if binary:
        value = value[:-2]
    elif value.endswith("B"):
        value = value[:-1]
    number, unit = value, ""
    if value and value[-1] in "KMGT":
        number, unit = value[:-1], value[-1]
    scale = 1024 ** ("KMGT".index(unit) + 1) if binary and unit else units[unit]
    try:
        amount = float(number)
    except ValueError:
        raise ValueError(f"{text!r} is not a size") from None
    if not amount >= 0 or amount == float("inf"):
        raise ValueError(f"{text!r} is not a size")
    return int(amount * scale)


def parse_age(text: str) -> float:
    """``30d``, ``12h``, ``90m``, ``45s``, ``2w`` -> seconds."""
    units = {"s": 1, "m": 60, "h": 3600, "d": 86400, "w": 7 * 86400}
    value = text.strip().lower()
    if not value or value[-1] not in units:
        raise ValueError(f"{text!r} is not an age")
    try:
        amount = float(value[:-1])
    except ValueError:
        raise ValueError(f"{text!r} is not an age") from None
    if not amount >= 0 or amount == float("inf"):
        raise ValueError(f"{text!r} is not an age")
    return amount * units[value[-1]]
