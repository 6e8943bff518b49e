"""Scale benchmark: a scene of many small meshes through plan -> tasks -> assemble, and inspect.

1. Writes a scene of N small boxes (default 1,000; half with UVs, half unwrapped by xatlas).
2. ``styletex-usd plan`` into T tasks, runs every task's argv as a separate process, then
   ``styletex-usd assemble``; each phase's wall time and peak resident memory (the process's own
   maxrss, from wait4) are printed. Uses a trivial preset (1 iteration, 1 view of 16^2, 8^2 texture)
   so the figures are the tool's per-object overhead, not the guidance's work.
3. Peak memory of a task against the number of objects it handled: the pipeline frees each object's
   G-buffers and field, so memory must follow the largest object, not the scene (run a second, 10x
   smaller scene to compare: ``--compare-small``).
4. ``inspect`` (its command, in a warm process) against a bare ``Usd.Stage.Open`` + ``Traverse()`` of
   the same file (in a fresh process each, so USD's layer cache does not help either); the target
   is a ratio of at most 3 (``bench_scan.py`` measures it with repeated, interleaved runs).

    python benchmarks/bench_scale.py [--meshes 1000] [--tasks 2] [--compare-small] [--inspect-only] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO))  # benchmarks.evaluate, which the tests' scene helpers build with

from _farm_scene import STYLE_IMAGE, add_box  # noqa: E402 - the tests' scene helpers, importable once on sys.path

TRIVIAL_PRESET = """\
name = "bench-trivial"
description = "Scale benchmark: the tool's per-object overhead, almost no optimisation."
[render]
views = 1
[optimize]
iterations = 1
[bake]
resolution = 8
padding = 1
formats = ["png"]
[field]
type = "uv_pyramid"
base_resolution = 4
max_resolution = 8
[guidance]
name = "embedded"
[guidance.embedded]
render_resolution = 16
supersample = 1
levels = 1
patches = 32
style_patches = 128
directions = 4
color_samples = 128
"""


def write_many_meshes(path: Path, count: int) -> Path:
    from pxr import Usd, UsdGeom

    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    side = int(count**0.5) + 1
    for i in range(count):
        add_box(
            stage,
            f"/World/Props/Box_{i:05d}",
            size=0.5 + 0.01 * (i % 7),
            offset=(2.0 * (i % side), 0.0, 2.0 * (i // side)),
            uvs=(i % 2 == 0),
        )
    stage.GetRootLayer().Save()
    return path


def run_measured(argv: list[str]) -> tuple[float, float, str]:
    """Wall seconds, peak RSS (MiB) and stdout of one command; a small wrapper process reports the
    command's own maxrss (RUSAGE_CHILDREN of a process with that one child)."""
    exe = Path(sys.executable).with_name("styletex-usd")
    command = [str(exe), *argv[1:]] if argv[0] == "styletex-usd" else argv
    wrapper = (
        "import json, os, resource, subprocess, sys, time\n"
        "t = time.perf_counter(); p = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "w = time.perf_counter() - t\n"
        "r = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0\n"
        "sys.stderr.write(p.stderr); print(json.dumps({'wall': w, 'rss': r, 'rc': p.returncode, 'out': p.stdout}))\n"
    )
    done = subprocess.run([sys.executable, "-c", wrapper, *command], capture_output=True, text=True)
    data = json.loads(done.stdout)
    if data["rc"] not in (0, 1):
        raise SystemExit(f"{' '.join(command[:3])} failed ({data['rc']}): {done.stderr.strip()[-400:]}")
    return data["wall"], data["rss"], data["out"]


def bare_open_traverse(scene: Path) -> float:
    code = (
        "import sys, time; from pxr import Usd; t = time.perf_counter(); s = Usd.Stage.Open(sys.argv[1]); "
        "n = sum(1 for _ in s.Traverse()); print(time.perf_counter() - t)"
    )
    return float(
        subprocess.run([sys.executable, "-c", code, str(scene)], capture_output=True, text=True, check=True).stdout
    )


def inspect_warm(scene: Path, warm_up: Path) -> float:
    """Seconds of one ``inspect SCENE --json`` in a process that already ran it on a one-mesh file
    (imports and lazy set-up done), so only the per-scene work is timed, as for the bare open."""
    code = (
        "import sys, time; from typer.testing import CliRunner; from styletex_usd.cli.main import app; "
        "r = CliRunner().invoke(app, ['inspect', sys.argv[2], '--json']); assert r.exit_code == 0, r.output; "
        "t = time.perf_counter(); r = CliRunner().invoke(app, ['inspect', sys.argv[1], '--json']); "
        "w = time.perf_counter() - t; assert r.exit_code == 0, r.output; print(w)"
    )
    return float(
        subprocess.run(
            [sys.executable, "-c", code, str(scene), str(warm_up)], capture_output=True, text=True, check=True
        ).stdout
    )


def inspect_rows(root: Path, scene: Path) -> list[tuple[str, float, float, str]]:
    bare = min(bare_open_traverse(scene) for _ in range(3))
    warm_up = write_many_meshes(root / "scene" / "one.usda", 1)
    inspect = min(inspect_warm(scene, warm_up) for _ in range(2))
    return [
        ("bare Usd.Stage.Open + Traverse", bare, float("nan"), ""),
        ("inspect --json (warm process)", inspect, float("nan"), f"ratio {inspect / bare:.2f} (target <= 3)"),
    ]


def farm_pipeline(root: Path, count: int, tasks: int, inspect_only: bool) -> list[tuple[str, float, float, str]]:
    scene = write_many_meshes(root / "scene" / f"props{count}.usda", count)
    if inspect_only:
        return inspect_rows(root, scene)
    preset = root / "bench-trivial.toml"
    preset.write_text(TRIVIAL_PRESET)
    out = root / f"out{count}"
    rows = []
    wall, rss, text = run_measured(
        [
            "styletex-usd",
            "plan",
            str(scene),
            "--style",
            str(STYLE_IMAGE),
            "--preset",
            str(preset),
            "--tasks",
            str(tasks),
            "-o",
            str(out),
            "--json",
            "--quiet",
        ]
    )
    manifest = json.loads(text)
    rows.append((f"plan ({count} meshes -> {len(manifest['tasks'])} tasks)", wall, rss, ""))
    for task in manifest["tasks"]:
        wall, rss, _ = run_measured([*task["argv"], "--quiet"])
        per = wall / len(task["objects"])
        rows.append((f"task {task['id']} ({len(task['objects'])} objects)", wall, rss, f"{per * 1000:.0f} ms/object"))
    wall, rss, text = run_measured(["styletex-usd", "assemble", str(out / "manifest.json"), "--json", "--quiet"])
    summary = json.loads(text)
    ok = sum(1 for o in summary["objects"] if o["status"] == "ok")
    rows.append((f"assemble ({ok}/{len(summary['objects'])} ok)", wall, rss, ""))
    return rows + inspect_rows(root, scene)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--meshes", type=int, default=1000)
    parser.add_argument("--tasks", type=int, default=2)
    parser.add_argument("--compare-small", action="store_true", help="also run a 10x smaller scene")
    parser.add_argument("--keep", type=Path, help="write everything here and keep it")
    parser.add_argument("--inspect-only", action="store_true", help="only time inspect against the bare open")
    args = parser.parse_args()
    root = args.keep or Path(tempfile.mkdtemp(prefix="styletex-bench-scale-"))
    try:
        sizes = [args.meshes] + ([max(1, args.meshes // 10)] if args.compare_small else [])
        print(f"{'phase':<44} {'wall s':>9} {'peak MiB':>9}  note")
        for count in sizes:
            for name, wall, rss, note in farm_pipeline(root, count, args.tasks, args.inspect_only):
                print(f"{name:<44} {wall:>9.2f} {rss:>9.0f}  {note}")
        print(f"(cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}; peak = the process's maxrss)")
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
