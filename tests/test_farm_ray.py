"""``stylize --executor ray`` on a private local Ray (2 CPUs, loopback only) gives the single-process
result: the same texture bytes, the same layer text, the same summary; and no Ray process outlives it."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, run_cli, summary_without_timing, textures, write_scene
from _texel_scenes import add_udim_props

pytest.importorskip("ray")
pytestmark = pytest.mark.slow

RAY_PROCESS_WORDS = ("raylet", "gcs_server", "ray::", "default_worker.py", "ray/dashboard", "log_monitor.py")


def ray_processes() -> set[int]:
    found = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if any(word in cmdline for word in RAY_PROCESS_WORDS):
            found.add(int(proc.name))
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="checks for leftover processes through /proc")
def test_ray_executor_equals_single_process_and_leaves_no_process(tmp_path):
    # Boxes with and without UVs, a prop over 13 UDIM tiles and one whose UVs are repacked.
    scene = add_udim_props(write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp"]), scale=1.0)
    before = ray_processes()

    single = invoke(
        ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "2", "-o", tmp_path / "single", "--json"]
    )
    assert single.exit_code == 0, single.output
    distributed = run_cli(
        [
            "stylize",
            scene,
            "--style",
            STYLE_IMAGE,
            *FAST,
            "--seed",
            "2",
            "-o",
            tmp_path / "ray",
            "--json",
            "--executor",
            "ray",
            "--tasks",
            "2",
        ],
        timeout=300,
    )
    assert distributed.returncode == 0, distributed.stderr
    assert "task task-0000 finished" in distributed.stderr and "task task-0001 finished" in distributed.stderr

    assert textures(tmp_path / "ray") == textures(tmp_path / "single")
    assert len(textures(tmp_path / "single")) == 3 + 13 + 1
    layer = "shot.styletex.usda"
    assert (tmp_path / "ray" / layer).read_text() == (tmp_path / "single" / layer).read_text()
    ray_summary = json.loads(distributed.stdout.replace(str(tmp_path / "ray"), "<OUT>"))
    one_summary = json.loads(single.stdout.replace(str(tmp_path / "single"), "<OUT>"))
    assert summary_without_timing(json.dumps(ray_summary)) == summary_without_timing(json.dumps(one_summary))

    # ray.shutdown() ran: nothing Ray started is still alive (give its processes a moment to exit).
    deadline = time.monotonic() + 20
    while ray_processes() - before and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not ray_processes() - before
