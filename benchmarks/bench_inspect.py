"""``styletex-usd inspect`` against a bare ``Usd.Stage.Open`` + traversal, on scenes of N small meshes
that differ in what the UV check has to do (the target: at most 3.5x the bare open on 1,000 meshes).

The scenes (a 6x6-quad prop each, in nested Xforms, as ``bench_scan.py`` writes them):

- ``copies``: N copies of one prop with UVs: one UV check, shared by all (keyed by content);
- ``distinct``: N props with UVs, every one with its own points and UVs: N checks;
- ``no UVs``: N distinct props without UVs: nothing to check (stylize gives each xatlas UVs).

Every run is a fresh process timed from outside (interpreter start-up included on both sides), the
bare open and inspect interleaved, the best of ``--repeats`` kept (on a shared machine the best run
is the one least disturbed); wall and CPU seconds (user + system) are both given, the CPU ratio
being the steadier under load. "inspect" is the real command, ``inspect SCENE --json``.

    python benchmarks/bench_inspect.py [--meshes 1000] [--repeats 3] [--scenes copies distinct no-uvs]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BARE = "import sys; from pxr import Usd; s = Usd.Stage.Open(sys.argv[1]); n = sum(1 for _ in s.Traverse())"
SCENES = ("copies", "distinct", "no-uvs")
TARGET = 3.5


def make_scene(path: Path, meshes: int, kind: str) -> None:
    """N 6x6-quad grids; ``kind`` says whether they carry UVs and whether they are all alike."""
    import numpy as np
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    n = 7
    grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2).astype(np.float64)
    quads = [
        (i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1) for i in range(n - 1) for j in range(n - 1)
    ]
    indices = Vt.IntArray([v for q in quads for v in q])
    counts = Vt.IntArray([4] * len(quads))
    corner_grid = grid[np.asarray(indices)] / (n - 1)
    for k in range(meshes):
        # Distinct props: each its own size and its own share of the UV square (no two hash alike).
        scale = 1.0 if kind == "copies" else 1.0 - 0.4 * k / max(meshes, 1)
        group = UsdGeom.Xform.Define(stage, f"/World/Group_{k // 50}/Prop_{k}")
        group.AddTranslateOp().Set(Gf.Vec3d(k % 50, 0, k // 50))
        mesh = UsdGeom.Mesh.Define(stage, f"/World/Group_{k // 50}/Prop_{k}/Mesh")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.c_[grid * scale, np.zeros(len(grid))].astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr(counts)
        mesh.CreateFaceVertexIndicesAttr(indices)
        if kind != "no-uvs":
            UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(
                "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
            ).Set(Vt.Vec2fArray.FromNumpy((corner_grid * scale).astype(np.float32)))
    stage.GetRootLayer().Save()


def run(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) of one fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, capture_output=True, check=True)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return elapsed, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def measure(scene: Path, repeats: int) -> dict[str, tuple[float, float]]:
    """Best (wall, CPU) seconds of the bare open + traversal and of ``inspect --json``, each a fresh
    process, the two interleaved."""
    runs: dict[str, list[tuple[float, float]]] = {"bare": [], "inspect": []}
    for _ in range(repeats):
        runs["bare"].append(run([sys.executable, "-c", BARE, str(scene)]))
        runs["inspect"].append(run([sys.executable, "-m", "styletex_usd.cli.main", "inspect", str(scene), "--json"]))
    return {name: (min(w for w, _ in values), min(c for _, c in values)) for name, values in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenes", nargs="*", default=list(SCENES), choices=SCENES)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.scenes:
            scene = Path(tmp) / f"{kind}_{args.meshes}.usda"
            make_scene(scene, args.meshes, kind)
            rows.append((kind, measure(scene, args.repeats)))
    print(
        f"| scene ({args.meshes:,} meshes) | bare open + traversal s | inspect --json s | ratio (wall) | ratio (CPU) |"
    )
    print("|---|---|---|---|---|")
    for kind, best in rows:
        (bare, bare_cpu), (inspect, inspect_cpu) = best["bare"], best["inspect"]
        verdict = "within" if inspect / bare <= TARGET else "over"
        print(
            f"| {kind} | {bare:.2f} | {inspect:.2f} | {inspect / bare:.2f} ({verdict} {TARGET}) | "
            f"{inspect_cpu / bare_cpu:.2f} |"
        )
    print(
        f"(best of {args.repeats} fresh processes each; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f})"
    )


if __name__ == "__main__":
    main()
