"""The shared result cache as a store (``io/cache.py``): entries appear whole, are copied out checked
against their digests, survive another run publishing the same key, and are pruned least recently
used first, only in a folder that is a cache."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from styletex_usd.errors import OutputError
from styletex_usd.io.cache import ENTRY_FILE, ResultCache, parse_age, parse_size

KEY_A = "a" * 64
KEY_B = "b" * 64
KEY_C = "c" * 64


def files(folder: Path, payload: bytes = b"texels") -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "basecolor.png").write_bytes(payload)
    (folder / "st.npy").write_bytes(payload[::-1])
    return [folder / "basecolor.png", folder / "st.npy"]


@pytest.fixture
def cache(tmp_path) -> ResultCache:
    store = ResultCache(tmp_path / "cache")
    store.check_writable()
    return store


def test_a_published_entry_comes_back_whole_and_read_only(cache, tmp_path):
    assert cache.lookup(KEY_A) is None
    assert cache.publish(KEY_A, files(tmp_path / "made"), {"prim": "/World/Crate"}) is True
    entry = cache.lookup(KEY_A)
    assert entry is not None and entry.record == {"prim": "/World/Crate"}
    assert sorted(entry.files) == ["basecolor.png", "st.npy"]
    out = tmp_path / "out"
    assert cache.restore(entry, out)
    assert (out / "basecolor.png").read_bytes() == b"texels" and (out / "st.npy").read_bytes() == b"slexet"
    # Read-only in the store: an editor saving over an output in place cannot change the cache.
    assert not os.stat(entry.folder / "basecolor.png").st_mode & 0o222
    # Nothing of the publish is left behind.
    assert list((cache.root / "tmp").iterdir()) == []


def test_publishing_a_key_twice_keeps_the_first_entry(cache, tmp_path):
    assert cache.publish(KEY_A, files(tmp_path / "one", b"first"), {"n": 1})
    assert cache.publish(KEY_A, files(tmp_path / "two", b"second"), {"n": 2}) is False
    entry = cache.lookup(KEY_A)
    assert entry.record == {"n": 1}
    assert cache.restore(entry, tmp_path / "out") and (tmp_path / "out" / "basecolor.png").read_bytes() == b"first"


def test_a_folder_without_its_entry_file_is_no_entry_and_is_replaced(cache, tmp_path):
    """What a damaged store could hold (files but no entry.json) is never taken for an entry."""
    half = cache.entry_folder(KEY_A)
    half.mkdir(parents=True)
    (half / "basecolor.png").write_bytes(b"half")
    assert cache.lookup(KEY_A) is None and not cache.contains(KEY_A)
    assert cache.publish(KEY_A, files(tmp_path / "made"), {})
    assert cache.lookup(KEY_A) is not None


def test_a_damaged_entry_is_evicted_and_leaves_nothing_in_the_output(cache, tmp_path):
    cache.publish(KEY_A, files(tmp_path / "made"), {})
    entry = cache.lookup(KEY_A)
    texture = entry.folder / "basecolor.png"
    os.chmod(texture, 0o644)
    texture.write_bytes(b"changed behind the cache's back")
    out = tmp_path / "out"
    assert cache.restore(entry, out) is False
    assert not (out / "basecolor.png").exists() and not (out / "st.npy").exists()
    assert cache.lookup(KEY_A) is None  # evicted: the next run computes and publishes it again


def test_an_entry_pruned_while_in_use_is_a_miss(cache, tmp_path):
    cache.publish(KEY_A, files(tmp_path / "made"), {})
    entry = cache.lookup(KEY_A)
    cache.prune(max_bytes=0)
    assert cache.restore(entry, tmp_path / "out") is False
    assert not any((tmp_path / "out").iterdir())


def test_prune_removes_the_least_recently_used_first(cache, tmp_path):
    for index, key in enumerate((KEY_A, KEY_B, KEY_C)):
        cache.publish(key, files(tmp_path / key[:1], bytes(100)), {})
        os.utime(cache.entry_folder(key), (1000.0 + index, 1000.0 + index))  # A oldest, C newest
    cache.lookup(KEY_A)  # A is used now: B is the least recently used
    size = sum(f.stat().st_size for f in cache.entry_folder(KEY_C).iterdir())
    report = cache.prune(max_bytes=2 * size)
    assert report.removed == 1 and report.kept == 2 and report.kept_bytes <= 2 * size
    assert cache.lookup(KEY_B) is None
    assert cache.lookup(KEY_A) is not None and cache.lookup(KEY_C) is not None


def test_prune_by_age_and_of_leftovers(cache, tmp_path):
    cache.publish(KEY_A, files(tmp_path / "a"), {})
    cache.publish(KEY_B, files(tmp_path / "b"), {})
    old = time.time() - 40 * 86400
    os.utime(cache.entry_folder(KEY_A), (old, old))
    stale = cache.root / "tmp" / "interrupted-publish"
    stale.mkdir()
    os.utime(stale, (old, old))
    fresh = cache.root / "tmp" / "publish-in-flight"
    fresh.mkdir()
    report = cache.prune(max_age_seconds=30 * 86400)
    assert report.removed == 1 and cache.lookup(KEY_A) is None and cache.lookup(KEY_B) is not None
    assert not stale.exists() and fresh.exists()  # a publish in flight is left alone


def test_a_folder_of_other_files_is_not_taken_for_a_cache(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(OutputError, match=r"--cache @.*mine@ holds files and is not a styletex-usd cache"):
        ResultCache(mine).check_writable()
    assert not ResultCache(mine).is_cache()
    assert (mine / "notes.txt").read_text() == "keep me"


def test_entries_are_recorded_with_their_digests(cache, tmp_path):
    cache.publish(KEY_A, files(tmp_path / "made"), {"prim": "/P"})
    data = json.loads((cache.entry_folder(KEY_A) / ENTRY_FILE).read_text())
    assert data["key"] == KEY_A and set(data["files"]) == {"basecolor.png", "st.npy"}
    assert all(len(d) == 64 for d in data["files"].values())


@pytest.mark.parametrize(
    ("text", "size"),
    [("20GB", 20 * 10**9), ("500MiB", 500 * 2**20), ("1.5T", int(1.5 * 10**12)), ("1024", 1024), ("3 kb", 3000)],
)
def test_sizes(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize(("text", "seconds"), [("30d", 30 * 86400), ("12h", 43200), ("90m", 5400), ("2w", 1209600)])
def test_ages(text, seconds):
    assert parse_age(text) == seconds


@pytest.mark.parametrize("text", ["", "GB", "-1GB", "twelve", "inf"])
def test_bad_sizes_and_ages_are_refused(text):
    with pytest.raises(ValueError):
        parse_size(text)
    with pytest.raises(ValueError):
        parse_age(text)
