"""Scene reading speed: ``inspect`` (open + scan + prompts) against a bare ``Usd.Stage.Open`` plus
traversal of the same file, on generated scenes of N small meshes (the farm issue asks for at most
3x on 1,000 meshes). Prints a table; each timing is the best of a few repeats, each in a fresh
subprocess so USD's layer registry holds nothing from the previous one. "inspect" is the library
path (open_stage + scan_stage(geometry=False) + prompts, imports included); "CLI" is the real
command, which also pays typer's start-up.

    python benchmarks/bench_scan.py                # 100, 1000 and 3000 meshes
    python benchmarks/bench_scan.py --meshes 1000 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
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
from pathlib import Path
from styletex_usd.scene.stage_io import open_stage
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.prompts import resolve_object_texts
from styletex_usd.cli.inspect import scan_report
stage = open_stage(Path(sys.argv[1]))
t_open = time.perf_counter()
scan = scan_stage(stage)
t_scan = time.perf_counter()
texts = resolve_object_texts(stage, scan.objects, default_style=Path("ink.png"))
report = scan_report(scan, {p: {"prompt": x.prompt} for p, x in texts.items()})
end = time.perf_counter()
print(end - t, t_open - t, t_scan - t_open, end - t_scan, len(scan.objects), time.process_time() - c)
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


def cli_best_of(scene: Path, repeats: int) -> tuple[float, float]:
    """`styletex-usd inspect SCENE --json` as a user runs it: (wall, CPU of the child), best of N."""
    import resource

    best = None
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "styletex_usd.cli.main", "inspect", str(scene), "--style", "ink.png", "--json"],
            capture_output=True,
            check=True,
        )
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if best is None or cpu < best[1]:
            best = (wall, cpu)
    return best


def best_of(code: str, scene: Path, repeats: int) -> list[float]:
    runs = []
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", code, str(scene)], capture_output=True, text=True, check=True
        ).stdout.split()
        runs.append([float(x) for x in out])
    return min(runs, key=lambda r: r[-1])  # the least disturbed run, by CPU time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=int, nargs="*", default=[100, 1000, 3000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--format", default="usda", choices=["usda", "usdc"])
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for count in args.meshes:
            scene = Path(tmp) / f"props_{count}.{args.format}"
            make_scene(scene, count)
            bare, bare_cpu = best_of(BARE, scene, args.repeats)
            total, t_open, t_scan, t_prompts, found, cpu = best_of(INSPECT, scene, args.repeats)
            cli_wall, cli_cpu = cli_best_of(scene, args.repeats)
            rows.append(
                {
                    "meshes": count,
                    "found": int(found),
                    "bare_open_traverse_s": bare,
                    "inspect_s": total,
                    "open_s": t_open,
                    "scan_s": t_scan,
                    "prompts_s": t_prompts,
                    "ratio": total / bare,
                    "bare_cpu_s": bare_cpu,
                    "inspect_cpu_s": cpu,
                    "cpu_ratio": cpu / bare_cpu,
                    "cli_wall_s": cli_wall,
                    "cli_cpu_s": cli_cpu,
                    "cli_cpu_ratio": cli_cpu / bare_cpu,
                }
            )
    # Wall time is what the issue asks about; on a shared machine CPU time is the steadier of the two.
    print(
        f"{'meshes':>7} {'bare open+traverse':>19} {'inspect':>9} {'(open':>7} {'scan':>7} "
        f"{'prompts)':>9} {'ratio':>6} {'bare cpu':>9} {'inspect cpu':>12} {'cpu ratio':>10} "
        f"{'CLI wall':>9} {'CLI cpu':>8} {'CLI cpu ratio':>14}"
    )
    for r in rows:
        print(
            f"{r['meshes']:>7} {r['bare_open_traverse_s']:>18.3f}s {r['inspect_s']:>8.3f}s "
            f"{r['open_s']:>6.3f}s {r['scan_s']:>6.3f}s {r['prompts_s']:>8.3f}s {r['ratio']:>6.2f} "
            f"{r['bare_cpu_s']:>8.3f}s {r['inspect_cpu_s']:>11.3f}s {r['cpu_ratio']:>10.2f} "
            f"{r['cli_wall_s']:>8.3f}s {r['cli_cpu_s']:>7.3f}s {r['cli_cpu_ratio']:>14.2f}"
        )
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
