"""The output folder: created and proved writable, never the scene, never clobbering files the tool
did not write (unless --force), never a layer outside it, and swept of an interrupted run's
temporaries (only its own, for a farm task sharing the folder)."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from styletex_usd import __version__
from styletex_usd.errors import OutputError
from styletex_usd.io import outdir as outdir_module
from styletex_usd.io.outdir import MARKER_FILE, prepare_output_dir, read_marker


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "set" / "shot.usda"
    path.parent.mkdir()
    path.write_text("#usda 1.0\n")
    return path


def layer_in(out: Path) -> Path:
    return out / "shot.styletex.usda"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_creates_nested_folder_and_marks_it(scene, tmp_path):
    out = tmp_path / "a" / "b" / "out"
    prepare_output_dir(out, scene, layer_in(out), force=False)
    marker = json.loads((out / MARKER_FILE).read_text())
    assert marker == {"tool": "styletex-usd", "version": __version__, "scene": str(scene.resolve())}
    assert read_marker(out) == marker
    # Nothing but the marker: the write probe is gone.
    assert [p.name for p in out.iterdir()] == [MARKER_FILE]


def test_refuses_the_scene_itself_even_with_force(scene):
    for force in (False, True):
        with pytest.raises(OutputError, match="is the input scene"):
            prepare_output_dir(scene, scene, scene / "x.usda", force=force)
        with pytest.raises(OutputError, match=r"input scene|not inside"):
            prepare_output_dir(scene.parent, scene, scene, force=force)
    assert scene.read_text() == "#usda 1.0\n"


def test_refuses_a_file_as_outdir(scene, tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    with pytest.raises(OutputError, match=r"notes.txt@ is a file, not a folder"):
        prepare_output_dir(a_file, scene, a_file / "x.usda", force=True)
    assert a_file.read_text() == "mine"


def test_refuses_a_layer_outside_outdir(scene, tmp_path):
    out = tmp_path / "out"
    for layer in (tmp_path / "elsewhere.usda", out / ".." / "escape.usda", out):
        with pytest.raises(OutputError, match="not inside the output folder"):
            prepare_output_dir(out, scene, layer, force=True)
    assert not out.exists()  # refused before anything was created


def test_uncreatable_outdir_is_one_line_naming_it(scene, tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    out = blocker / "sub" / "out"  # a parent is a file: mkdir fails with ENOTDIR, even for root
    with pytest.raises(OutputError) as info:
        prepare_output_dir(out, scene, layer_in(out), force=False)
    message = str(info.value)
    assert "\n" not in message and f"@{out}@" in message and "writable -o OUTDIR" in message


def test_unwritable_outdir_is_detected_with_a_real_write(scene, tmp_path, monkeypatch):
    """Permission bits do not stop root (tests may run as root), so the probe's failure is simulated
    at the only place a write is attempted."""
    out = tmp_path / "ro"
    out.mkdir()

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(outdir_module.tempfile, "mkstemp", refuse)
    with pytest.raises(OutputError, match=r"@.*ro@ is not writable \(Permission denied\)"):
        prepare_output_dir(out, scene, layer_in(out), force=False)
    assert list(out.iterdir()) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_outdir_on_a_pseudo_filesystem_is_refused(scene):
    out = Path("/proc/styletex-usd-test-out")
    with pytest.raises(OutputError, match="cannot create the output folder"):
        prepare_output_dir(out, scene, layer_in(out), force=False)


@pytest.mark.parametrize("existing", ["layer", "objects", "tasks", "manifest.json"])
def test_unmarked_folder_with_existing_outputs_is_refused_then_force_takes_it(scene, existing):
    out = scene.parent  # -o . next to the scene: the user's own folder
    target = {
        "layer": layer_in(out),
        "objects": out / "objects" / "mine.png",
        "tasks": out / "tasks" / "t.usda",
        "manifest.json": out / "manifest.json",
    }[existing]
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(b"user data")
    before = snapshot(out)
    with pytest.raises(OutputError) as info:
        prepare_output_dir(out, scene, layer_in(out), force=False)
    message = str(info.value)
    assert "did not write" in message and "--force" in message and "\n" not in message
    assert snapshot(out) == before  # refused: nothing written, not even the marker
    prepare_output_dir(out, scene, layer_in(out), force=True)
    assert read_marker(out) is not None
    assert target.read_bytes() == b"user data"  # --force lets the run overwrite; preparing deletes nothing


def test_unmarked_folder_with_unrelated_files_is_used_and_they_stay(scene):
    out = scene.parent
    (out / "wood.png").write_bytes(b"texture of the user")
    (out / "objects").mkdir()  # empty: nothing to clobber
    before = snapshot(out)
    prepare_output_dir(out, scene, layer_in(out), force=False)
    after = snapshot(out)
    assert {k: v for k, v in after.items() if k != MARKER_FILE} == before


def test_marked_folder_is_reused_without_force(scene, tmp_path):
    out = tmp_path / "out"
    prepare_output_dir(out, scene, layer_in(out), force=False)
    layer_in(out).write_text("#usda 1.0\n")
    (out / "objects" / "a").mkdir(parents=True)
    (out / "objects" / "a" / "basecolor.png").write_bytes(b"png")
    prepare_output_dir(out, scene, layer_in(out), force=False)  # ours: no refusal


def test_a_forged_marker_is_not_taken_for_ours(scene):
    out = scene.parent
    (out / MARKER_FILE).write_text(json.dumps({"tool": "something-else"}))
    layer_in(out).write_text("theirs")
    with pytest.raises(OutputError, match="did not write"):
        prepare_output_dir(out, scene, layer_in(out), force=False)


def test_symlinked_objects_folder_pointing_outside_is_refused(scene, tmp_path):
    out = tmp_path / "out"
    prepare_output_dir(out, scene, layer_in(out), force=False)
    outside = tmp_path / "precious"
    outside.mkdir()
    os.symlink(outside, out / "objects")
    with pytest.raises(OutputError, match="outside the output folder"):
        prepare_output_dir(out, scene, layer_in(out), force=True)


def test_sweeps_temporaries_of_an_interrupted_run(scene, tmp_path):
    out = tmp_path / "out"
    prepare_output_dir(out, scene, layer_in(out), force=False)
    leftovers = [out / "objects" / "a" / ".tmp-basecolor-x1.png", out / ".tmp-shot.styletex-y.usda"]
    keep = out / "objects" / "a" / "basecolor.png"
    for path in [*leftovers, keep]:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"half")
    prepare_output_dir(out, scene, layer_in(out), force=False)
    assert not any(p.exists() for p in leftovers) and keep.exists()


def test_a_farm_task_sweeps_only_its_own_layer_temporaries(scene, tmp_path):
    """Tasks share OUTDIR and run at the same time: another task's in-flight temporaries stay."""
    out = tmp_path / "out"
    prepare_output_dir(out, scene, layer_in(out), force=False)
    mine = out / "tasks" / ".tmp-task-0001-abc.usda"
    theirs = [out / "tasks" / ".tmp-task-0002-abc.usda", out / "objects" / "b" / ".tmp-basecolor-q.png"]
    for path in [mine, *theirs]:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"in flight")
    prepare_output_dir(out, scene, out / "tasks" / "task-0001.usda", force=False)
    assert not mine.exists() and all(p.exists() for p in theirs)


def test_written_files_are_readable_by_other_users_as_the_umask_allows(tmp_path):
    """Farm nodes and review tools often run as other users: no 0600 files from mkstemp."""
    from styletex_usd.io.atomic import write_text_atomic

    mask = os.umask(0o022)
    os.umask(mask)
    target = tmp_path / "result.json"
    write_text_atomic(target, "{}")
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
