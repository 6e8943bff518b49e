"""A real ``styletex-usd stylize`` killed with SIGKILL while an object is in flight, then run again:
no half-written file anywhere, the objects finished before the kill are reused (``cached``), only the
in-flight and later ones are recomputed, and the textures equal an uninterrupted run's bytes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from _farm_scene import (
    FAST,
    STYLE_IMAGE,
    assert_every_final_file_is_whole,
    invoke,
    run_cli,
    styletex_exe,
    textures,
    write_scene,
)

pytestmark = pytest.mark.slow

NAMES = ["Crate", "Barrel", "Lamp", "Stool"]
# A few more iterations than the other tests, so that an object takes a moment and the kill lands
# inside one; both formats, so a kill can also fall between an object's two texture writes.
ARGS = [*FAST, "--iterations", "8", "--format", "both", "--seed", "5"]


def live_children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (the run's workers), read from /proc where it exists."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] not in ("Z", "X"):
            found.add(int(stat.parent.name))
    return found


def wait_until_gone(pids: set[int], timeout: float = 30) -> None:
    """A worker outlives its killed parent for up to a second (it then exits by itself) and may finish
    its object meanwhile: what the kill left is read once the workers are gone."""
    deadline = time.monotonic() + timeout
    while pids and time.monotonic() < deadline:
        pids = {pid for pid in pids if Path(f"/proc/{pid}/stat").exists() and not _zombie(pid)}
        time.sleep(0.05)
    assert not pids, f"workers {sorted(pids)} outlived their killed parent by {timeout} s"


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except OSError:
        return True


def test_sigkill_mid_object_then_rerun_recomputes_only_the_unfinished(tmp_path):
    scene = write_scene(tmp_path / "scene" / "shot.usda", NAMES)
    out = tmp_path / "killed"
    command = [*styletex_exe(), "stylize", str(scene), "--style", str(STYLE_IMAGE), *ARGS, "-o", str(out)]
    process = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ, PYTHONUNBUFFERED="1")
    )
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("objects/*/result.json")):
            assert process.poll() is None, "the run ended before any object finished"
            assert time.monotonic() < deadline, "no object finished within 120 s"
            time.sleep(0.02)
        workers = live_children(process.pid)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=30)
    assert process.returncode == -signal.SIGKILL
    wait_until_gone(workers)

    finished = {json.loads(p.read_text())["prim"] for p in out.glob("objects/*/result.json")}
    assert 1 <= len(finished) < len(NAMES), "the kill must land with work left to do"
    assert not (out / "shot.styletex.usda").exists()  # the layer is written last
    assert_every_final_file_is_whole(out)

    rerun = run_cli(["stylize", scene, "--style", STYLE_IMAGE, *ARGS, "-o", out, "--json"])
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads(rerun.stdout)
    cached = {o["prim"] for o in summary["objects"] if o["cached"]}
    assert cached == finished
    assert {o["prim"] for o in summary["objects"]} == {f"/World/{n}" for n in NAMES}
    assert all(o["status"] == "ok" for o in summary["objects"])
    assert not list(out.rglob(".tmp-*"))  # leftovers of the killed run were swept
    assert_every_final_file_is_whole(out)

    # The uninterrupted run needs no process of its own (no signal is sent to it): in this process,
    # one object after another, it also checks the killed run's workers against one process.
    reference = tmp_path / "uninterrupted"
    whole = invoke(["stylize", scene, "--style", STYLE_IMAGE, *ARGS, "-o", reference])
    assert whole.exit_code == 0, whole.output
    assert textures(out) == textures(reference)
    assert len(textures(out)) == 2 * len(NAMES)  # png and exr for every object
    assert (out / "shot.styletex.usda").read_bytes() == (reference / "shot.styletex.usda").read_bytes()
