"""CI that regenerates set dressing, played as a CI job would: real ``styletex-usd`` processes at the
default thread count, a shared ``--cache``, ``--check`` as a pull-request gate, and the reasons every
object carries."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _farm_scene import PREVIEW, STYLE_IMAGE, invoke, run_cli, styletex_exe, textures, write_scene

pytestmark = pytest.mark.slow

PRIMS = ["/World/Crate", "/World/Barrel", "/World/Lamp"]


def stylize(scene, out, *extra, check=True):
    """A real ``styletex-usd stylize`` process, as a CI job runs it."""
    done = run_cli(["stylize", scene, "--style", STYLE_IMAGE, *PREVIEW, "-o", out, "--json", *extra])
    if check:
        assert done.returncode == 0, done.stderr
    return done


def stylize_here(scene, out, *extra, style=STYLE_IMAGE, preview=PREVIEW):
    """The same command in this process (faster), where processes are not what is tested."""
    done = invoke(["stylize", scene, "--style", style, *preview, "-o", out, "--json", *extra])
    assert done.exit_code == 0, done.output
    return done


def reasons(done) -> dict[str, str]:
    return {o["prim"]: o["reason"] for o in json.loads(done.stdout)["objects"]}


def snapshot(*folders: Path) -> dict[str, tuple[int, str]]:
    """Every file and folder under ``folders``: modification time and content digest."""
    seen = {}
    for folder in folders:
        for path in sorted(folder.rglob("*")) if folder.exists() else []:
            digest = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else "dir"
            seen[str(path)] = (path.stat().st_mtime_ns, digest)
    return seen


def move_points(scene: Path, prim: str) -> None:
    """The prop's points moved up (its size, and so the scene's median size, unchanged)."""
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.Open(str(scene))
    points = UsdGeom.Mesh(stage.GetPrimAtPath(prim)).GetPointsAttr()
    points.Set([Gf.Vec3f(p[0], p[1] + 0.5, p[2]) for p in points.Get()])
    stage.GetRootLayer().Save()


@pytest.fixture
def scene(tmp_path) -> Path:
    return write_scene(tmp_path / "scene" / "shot.usda", [p.rsplit("/", 1)[1] for p in PRIMS])


def test_a_ci_job_reuses_the_cache_and_check_gates_a_moved_prop(scene, tmp_path):
    cache = tmp_path / "cache"
    first = stylize(scene, tmp_path / "branch-a", "--cache", cache)
    assert set(reasons(first).values()) == {"new"}

    # A second job: a new, empty output folder and the same cache computes nothing ...
    second = stylize(scene, tmp_path / "branch-b", "--cache", cache)
    assert set(reasons(second).values()) == {"cache"}
    assert all(o["cached"] for o in json.loads(second.stdout)["objects"])
    assert "taken from the cache" in second.stderr
    # ... and writes the same bytes: textures and layer.
    assert textures(tmp_path / "branch-a") == textures(tmp_path / "branch-b") != {}
    layer_a = (tmp_path / "branch-a" / "shot.styletex.usda").read_bytes()
    assert layer_a == (tmp_path / "branch-b" / "shot.styletex.usda").read_bytes()

    # Up to date: --check exits 0 and touches nothing.
    out = tmp_path / "branch-b"
    before = snapshot(out, cache)
    gate = stylize(scene, out, "--cache", cache, "--check", check=False)
    assert gate.returncode == 0, gate.stderr
    assert json.loads(gate.stdout)["up_to_date"] is True
    assert snapshot(out, cache) == before

    # Someone moves a prop and does not regenerate: --check names exactly that prim, with "mesh".
    move_points(scene, "/World/Barrel")
    gate = stylize(scene, out, "--cache", cache, "--check", check=False)
    assert gate.returncode == 1, gate.stderr
    verdict = json.loads(gate.stdout)
    assert verdict["stale"] == ["/World/Barrel"] and verdict["layer"] == "stale"
    barrel = next(o for o in verdict["objects"] if o["prim"] == "/World/Barrel")
    assert barrel["reason"] == "mesh" and barrel["changed"] == ["mesh"]
    assert "</World/Barrel>: would be computed: its mesh changed" in gate.stderr
    assert snapshot(out, cache) == before

    # The rerun computes that prop alone, and says why; then the gate passes.
    rerun = stylize(scene, out, "--cache", cache)
    assert reasons(rerun) == {"/World/Barrel": "mesh", "/World/Crate": "reused", "/World/Lamp": "reused"}
    assert "</World/Barrel>: done in" in rerun.stderr and "(its mesh changed)" in rerun.stderr
    gate = stylize(scene, out, "--cache", cache, "--check", check=False)
    assert gate.returncode == 0, gate.stdout


def test_check_on_a_folder_that_does_not_exist_writes_nothing_and_exits_1(scene, tmp_path):
    out = tmp_path / "never-made"
    gate = stylize(scene, out, "--check", check=False)
    assert gate.returncode == 1, gate.stderr
    verdict = json.loads(gate.stdout)
    assert verdict["layer"] == "missing" and verdict["stale"] == sorted(PRIMS)
    assert {o["reason"] for o in verdict["objects"]} == {"new"}
    assert not out.exists()
    # Bad usage is still 2, with one line.
    bad = run_cli(["stylize", scene, "--style", STYLE_IMAGE, "--check", "--usdz", "-o", out])
    assert bad.returncode == 2 and "--check writes nothing" in bad.stderr and not out.exists()


def test_every_object_says_why_it_was_computed(scene, tmp_path):
    out = tmp_path / "out"
    stylize_here(scene, out)
    assert set(reasons(stylize_here(scene, out)).values()) == {"reused"}
    assert set(reasons(stylize_here(scene, out, "--seed", "7")).values()) == {"seed"}
    assert set(reasons(stylize_here(scene, out, "--seed", "7", "--force")).values()) == {"forced"}
    other_style = tmp_path / "ink-copy.png"
    other_style.write_bytes(STYLE_IMAGE.read_bytes() + b"\0")  # other bytes, the same picture
    assert set(reasons(stylize_here(scene, out, "--seed", "7", style=other_style)).values()) == {"style"}
    bigger = [*PREVIEW[:-1], "48"]
    assert set(reasons(stylize_here(scene, out, "--seed", "7", style=other_style, preview=bigger)).values()) == {
        "preset"
    }


def test_two_runs_sharing_one_cache_at_once_are_safe(scene, tmp_path):
    """Two processes fill one empty cache at the same time: both succeed with the same bytes, and
    every entry is whole (no half-written entry, no leftover of either publish)."""
    cache = tmp_path / "cache"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    runs = [
        subprocess.Popen(
            [*styletex_exe(), "stylize", str(scene), "--style", str(STYLE_IMAGE), *PREVIEW]
            + ["-o", str(tmp_path / name), "--cache", str(cache), "--json", "--workers", "1"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name in ("one", "two")
    ]
    for run in runs:
        _, stderr = run.communicate(timeout=300)
        assert run.returncode == 0, stderr
    assert textures(tmp_path / "one") == textures(tmp_path / "two") != {}
    entries = [p for p in (cache / "v1").glob("*/*") if p.is_dir()]
    assert len(entries) == len(PRIMS)
    for entry in entries:
        record = json.loads((entry / "entry.json").read_text())
        for name, digest in record["files"].items():
            assert hashlib.sha256((entry / name).read_bytes()).hexdigest() == digest
    assert list((cache / "tmp").iterdir()) == []
    # A third job finds everything.
    assert set(reasons(stylize(scene, tmp_path / "three", "--cache", cache)).values()) == {"cache"}


def test_a_plan_records_the_cache_in_every_task_and_tasks_honour_it(scene, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    stylize_here(scene, tmp_path / "single", "--cache", cache)
    out = tmp_path / "farm"
    monkeypatch.setenv("STYLETEX_CACHE", str(cache))  # a plan takes the cache from the environment too
    planned = invoke(["plan", scene, "--style", STYLE_IMAGE, *PREVIEW, "--tasks", "2", "-o", out, "--json"])
    assert planned.exit_code == 0, planned.output
    monkeypatch.delenv("STYLETEX_CACHE")  # each task has it in its argv
    manifest = json.loads(planned.stdout)
    for task in manifest["tasks"]:
        assert task["argv"][task["argv"].index("--cache") + 1] == str(cache.absolute())
        done = invoke([*task["argv"][3:], "--json"])
        assert done.exit_code == 0, done.output
        assert set(reasons(done).values()) == {"cache"}
    assembled = invoke(["assemble", out / "manifest.json"])
    assert assembled.exit_code == 0, assembled.output
    assert textures(out) == textures(tmp_path / "single")


def test_cache_prune_keeps_it_bounded_and_refuses_other_folders(scene, tmp_path):
    cache = tmp_path / "cache"
    stylize_here(scene, tmp_path / "out", "--cache", cache)
    pruned = invoke(["cache", "prune", cache, "--max-size", "0", "--json"])
    assert pruned.exit_code == 0, pruned.output
    assert json.loads(pruned.stdout)["removed"] == len(PRIMS) and not list((cache / "v1").glob("*/*"))
    # The output folder keeps its files (they are its own links or copies).
    assert len(textures(tmp_path / "out")) == len(PRIMS)
    assert set(reasons(stylize_here(scene, tmp_path / "fresh", "--cache", cache)).values()) == {"new"}

    theirs = tmp_path / "home"
    theirs.mkdir()
    (theirs / "tmp").mkdir()
    (theirs / "tmp" / "draft.txt").write_text("mine")
    refused = invoke(["cache", "prune", theirs, "--max-size", "0"])
    assert refused.exit_code == 2 and "is not a styletex-usd cache" in refused.output
    assert (theirs / "tmp" / "draft.txt").read_text() == "mine"
    assert invoke(["cache", "prune", cache]).exit_code == 2  # neither bound given


def test_check_of_the_painter_imports_no_torch(scene, tmp_path):
    """--check costs what inspect and hashing cost: the painter's path never loads torch."""
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from styletex_usd.cli.main import app\n"
        f"done = CliRunner().invoke(app, ['stylize', {str(scene)!r}, '--style', {str(STYLE_IMAGE)!r},"
        f" '--preset', 'preview', '-o', {str(tmp_path / 'out')!r}, '--check'])\n"
        "print(done.exit_code, 'torch' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["1", "False"], done.stdout + done.stderr
