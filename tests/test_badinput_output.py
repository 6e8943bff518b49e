"""Output problems, end to end: an unwritable OUTDIR (exit 2, one line); OUTDIR in the input's folder
with files the tool did not write (refused, nothing touched, --force takes over); the disk filling up
during a texture write (that object fails, no partial file, the others done; a rerun finishes)."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, tree_digest, write_scene


def stylize(scene: Path, out: Path, *extra):
    return invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json", *extra])


def test_outdir_that_cannot_be_created(tmp_path):
    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate"])
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where a folder should be")
    result = stylize(scene, blocker / "out")
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and f"@{blocker / 'out'}@" in errors[0] and "writable" in errors[0]
    assert "Traceback" not in result.output and result.stdout == ""


@pytest.mark.slow
def test_outdir_in_the_input_folder_never_clobbers_what_the_tool_did_not_write(tmp_path):
    scene = write_scene(tmp_path / "set" / "shot.usda", ["Crate", "Barrel"])
    folder = scene.parent
    scene_bytes = scene.read_bytes()
    # The user's own files where the tool would write: a layer of that name and an objects/ folder.
    (folder / "shot.styletex.usda").write_text("#usda 1.0\n# the user's own layer\n")
    (folder / "objects").mkdir()
    (folder / "objects" / "notes.txt").write_text("mine")
    before = tree_digest(folder)
    refused = stylize(scene, folder)
    assert refused.exit_code == 2
    assert "did not write" in refused.stderr and "--force" in refused.stderr
    assert tree_digest(folder) == before

    forced = stylize(scene, folder, "--force")
    assert forced.exit_code == 0, forced.output
    assert (folder / "objects" / "notes.txt").read_text() == "mine"  # --force overwrites, never deletes
    assert scene.read_bytes() == scene_bytes
    # From now on the folder is marked as the tool's: a rerun needs no --force and reuses everything.
    again = stylize(scene, folder)
    assert again.exit_code == 0 and all(o["cached"] for o in json.loads(again.stdout)["objects"])
    assert scene.read_bytes() == scene_bytes


@pytest.mark.slow
def test_disk_full_during_a_texture_write(tmp_path, monkeypatch):
    from styletex_usd.io import images

    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp"])
    out = tmp_path / "out"
    real_write = images._write_oiio

    def fill_up(tmp, pixels, *args, **kwargs):
        if "Barrel" in str(tmp.parent):
            tmp.write_bytes(b"\x89PNG\r\n\x1a\n half a texture")  # what a full disk leaves behind
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(tmp, pixels, *args, **kwargs)

    monkeypatch.setattr(images, "_write_oiio", fill_up)
    full = stylize(scene, out)
    assert full.exit_code == 1, full.output
    records = {o["prim"]: o for o in json.loads(full.stdout)["objects"]}
    assert records["/World/Barrel"]["status"] == "failed"
    assert "No space left on device" in records["/World/Barrel"]["error"]
    assert "basecolor.png" in records["/World/Barrel"]["error"]
    assert records["/World/Crate"]["status"] == records["/World/Lamp"]["status"] == "ok"
    barrel = next(out.glob("objects/World__Barrel-*"))
    assert not list(barrel.glob("basecolor*")) and not list(barrel.glob(".tmp-*"))  # no partial file
    assert (out / "shot.styletex.usda").is_file()  # the others are in the layer

    monkeypatch.setattr(images, "_write_oiio", real_write)  # space freed
    rerun = stylize(scene, out)
    assert rerun.exit_code == 0, rerun.output
    cached = {o["prim"]: o["cached"] for o in json.loads(rerun.stdout)["objects"]}
    assert cached == {"/World/Crate": True, "/World/Barrel": False, "/World/Lamp": True}
