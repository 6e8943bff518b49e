"""Scene reading speed: ``inspect`` (open + scan + prompts) against a bare ``Usd.Stage.Open`` plus
traversal of the same file, on generated scenes of N small meshes (the target: at most 3x through
the library and 3.5x through the CLI on 1,000 meshes). Every run is a fresh subprocess, so USD's
layer registry holds nothing from the previous one, and the measures are interleaved and repeated;
the table gives medians with their range. "inspect" is the library path (open_stage +
scan_stage(geometry=False) + prompts, imports included); "CLI" is the real command, which also
pays Python's and typer's start-up; "check" is ``stylize --check`` (the default painter, an output
folder that does not exist: every object's inputs read in full and hashed, nothing written), what a
CI gate pays.

    python benchmarks/bench_scan.py                # 100, 1000 and 3000 meshes
    python benchmarks/bench_scan.py --meshes 1000 --repeats 15
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

BARE = """
import sys, time
t, c = time.perf_counter(), time.process_time()
from pxr import Usd
stage = Usd.Stage.Open(sys.argv[1])
n = sum(1 for _ in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()))
print(time.perf_counter() - t, time.process_time() - c)
"""

INSPECT = """
import sys, time
t, c = time.perf_counter(), time.process_time()
import json
from pathlib import Path
from styletex_usd.scene.stage_io import open_stage
from styletex_usd.scene.extract import scan_stage
from styletex_usd.cli.inspect import object_settings, scan_report
stage = open_stage(Path(sys.argv[1]))
scan = scan_stage(stage, geometry=False)
settings = object_settings(
    stage, scan.objects, default_style=Path("ink.png"), overrides=[], default_content="",
    prompt_template="{name}, {style}", style_prompt=None,
)
text = json.dumps(scan_report(scan, settings), indent=2)
print(time.perf_counter() - t, len(scan.objects), time.process_time() - c)
"""


def make_scene(path: Path, meshes: int) -> None:
    """N small meshes (a 6x6-quad grid each, with faceVarying st and a subset every tenth), in
    nested Xforms, like a set-dressing scene of props."""
    import numpy as np
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    n = 7
    grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
    points = Vt.Vec3fArray.FromNumpy(np.c_[grid, np.zeros(len(grid))].astype(np.float32))
    quads = [
        (i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1) for i in range(n - 1) for j in range(n - 1)
    ]
    indices = Vt.IntArray([v for q in quads for v in q])
    counts = Vt.IntArray([4] * len(quads))
    st = Vt.Vec2fArray.FromNumpy((grid[np.asarray(indices)] / (n - 1)).astype(np.float32))
    for k in range(meshes):
        group = UsdGeom.Xform.Define(stage, f"/World/Group_{k // 50}/Prop_{k}")
        group.AddTranslateOp().Set(Gf.Vec3d(k % 50, 0, k // 50))
        mesh = UsdGeom.Mesh.Define(stage, f"/World/Group_{k // 50}/Prop_{k}/Mesh")
        mesh.CreatePointsAttr(points)
        mesh.CreateFaceVertexCountsAttr(counts)
        mesh.CreateFaceVertexIndicesAttr(indices)
        UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        ).Set(st)
        if k % 10 == 0:
            UsdGeom.Subset.CreateGeomSubset(
                mesh, "top", UsdGeom.Tokens.face, Vt.IntArray([0, 1, 2]), familyName="materialBind"
            )
    stage.GetRootLayer().Save()


CLI = """
import subprocess, sys, time, resource
argv = [sys.executable, "-m", "styletex_usd.cli.main", "inspect", sys.argv[1], "--style", "ink.png", "--json"]
t = time.perf_counter()
subprocess.run(argv, capture_output=True, check=True)
wall = time.perf_counter() - t
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(wall, usage.ru_utime + usage.ru_stime)
"""

STYLE = Path(__file__).resolve().parents[1] / "examples" / "styles" / "ink.png"
CHECK = f"""
import subprocess, sys, time, resource, tempfile, os
out = os.path.join(tempfile.mkdtemp(), "never-written")
argv = [sys.executable, "-m", "styletex_usd.cli.main", "stylize", sys.argv[1], "--style", {str(STYLE)!r},
        "-o", out, "--check", "--json"]
t = time.perf_counter()
done = subprocess.run(argv, capture_output=True)
wall = time.perf_counter() - t
assert done.returncode == 1 and not os.path.exists(out), done.stderr
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(wall, usage.ru_utime + usage.ru_stime)
"""


def run_once(code: str, scene: Path) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of one fresh process running ``code``: the first and last numbers
    it prints."""
    out = subprocess.run(
        [sys.executable, "-c", code, str(scene)], capture_output=True, text=True, check=True
    ).stdout.split()
    return float(out[0]), float(out[-1])


def spread(values: list[float]) -> str:
    return f"{statistics.median(values):.3f} ({min(values):.3f}-{max(values):.3f})"


def measure(scene: Path, repeats: int) -> dict:
    """Every measure ``repeats`` times, interleaved (bare, library, CLI, then the next round in a
    rotated order) so that a load change on a shared machine hits all of them alike. Ratios are taken
    per round (library / bare of the same round), then their median."""
    codes = {"bare": BARE, "inspect": INSPECT, "cli": CLI, "check": CHECK}
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in codes}
    order = list(codes)
    for round_ in range(repeats):
        turn = round_ % len(order)
        for name in order[turn:] + order[:turn]:
            runs[name].append(run_once(codes[name], scene))
    wall = {name: [w for w, _ in values] for name, values in runs.items()}
    cpu = {name: [c for _, c in values] for name, values in runs.items()}
    return {
        "wall": wall,
        "cpu": cpu,
        "ratio": [i / b for i, b in zip(wall["inspect"], wall["bare"], strict=True)],
        "cli_ratio": [c / b for c, b in zip(wall["cli"], wall["bare"], strict=True)],
        "cpu_ratio": [i / b for i, b in zip(cpu["inspect"], cpu["bare"], strict=True)],
        "cli_cpu_ratio": [c / b for c, b in zip(cpu["cli"], cpu["bare"], strict=True)],
        "check_to_cli": [k / c for k, c in zip(wall["check"], wall["cli"], strict=True)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=int, nargs="*", default=[100, 1000, 3000])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--format", default="usda", choices=["usda", "usdc"])
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for count in args.meshes:
            scene = Path(tmp) / f"props_{count}.{args.format}"
            make_scene(scene, count)
            rows.append({"meshes": count, **measure(scene, args.repeats)})
    # Medians of interleaved runs, (min-max) beside them: the spread says how loaded the machine was.
    print(f"{args.repeats} interleaved runs each; median (min-max)")
    for r in rows:
        print(f"{r['meshes']} meshes")
        print(
            f"  wall s   bare open+traverse {spread(r['wall']['bare'])}   inspect (library) "
            f"{spread(r['wall']['inspect'])}   CLI {spread(r['wall']['cli'])}   stylize --check "
            f"{spread(r['wall']['check'])}"
        )
        print(
            f"  cpu s    bare open+traverse {spread(r['cpu']['bare'])}   inspect (library) "
            f"{spread(r['cpu']['inspect'])}   CLI {spread(r['cpu']['cli'])}   stylize --check "
            f"{spread(r['cpu']['check'])}"
        )
        print(f"  --check / inspect CLI (wall) {spread(r['check_to_cli'])}")
        print(
            f"  ratio    library {spread(r['ratio'])} (cpu {spread(r['cpu_ratio'])})   "
            f"CLI {spread(r['cli_ratio'])} (cpu {spread(r['cli_cpu_ratio'])})"
        )
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
