"""End-to-end timing of `styletex-usd stylize`, in one process and in worker processes side by side.

1. The bundled example scene (8 objects) per preset, once per `--workers` value: total and
   per-object wall time, the CPU time of the command and its workers together, the peak resident
   memory of the largest process (the command or one of its workers), and whether the textures are
   the same bytes as the first value's (they must be).
2. A generated scene of 100 props of mixed sizes (boxes, cylinders, spheres of 12 to ~4,000
   triangles; `benchmarks/evaluate/props_scene.py`, which the tests share) the same way: many small objects are
   where worker processes pay most.
3. A scaling table (the same prop copied 1, 2, 4, 8 times) to show that time grows linearly with the
   number of objects.

Every run is a fresh process with a fresh output folder, so nothing is reused. Wall times on a shared
machine move with its load (workers only help where cores are free): the load average is printed
before and after every run, and the CPU time shows what the workers cost whatever the load.

    python benchmarks/bench_scene.py                                 # preview + default, workers 1 and 2, 100 props
    python benchmarks/bench_scene.py --presets preview --props 20 --props-iterations 10 --no-scaling
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"
STYLE = ROOT / "examples" / "styles" / "ink.png"
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package

from benchmarks.evaluate.props_scene import write_props_scene  # noqa: E402 - the scene the tests share, found once on sys.path


def load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "?"


def run_stylize(scene: Path, preset: str, outdir: Path, extra: list[str]) -> dict:
    """One stylize process; its summary with the wall seconds, the peak RSS (MiB) of the largest
    process of its tree (wait4 reports the command and the workers it reaped) and the load around it."""
    cmd = [sys.executable, "-m", "styletex_usd.cli.main", "stylize", str(scene), "--style", str(STYLE)]
    cmd += ["--preset", preset, "-o", str(outdir), "--json", "--quiet", *extra]
    before = load()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        _, status, usage = os.wait4(proc.pid, 0)  # reaps it, with the rusage of its whole tree
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if proc.returncode not in (0, 1):
        raise SystemExit(f"stylize failed ({proc.returncode}):\n{stderr.decode()}")
    summary = json.loads(stdout)
    cpu = usage.ru_utime + usage.ru_stime  # the command and its workers together
    summary.update(wall=wall, cpu=cpu, peak_mib=usage.ru_maxrss / 1024.0, load=f"{before} -> {load()}")
    summary["digest"] = textures_digest(outdir)
    return summary


def textures_digest(outdir: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(outdir.glob("objects/*/basecolor.*")):
        digest.update(path.relative_to(outdir).as_posix().encode() + path.read_bytes())
    return digest.hexdigest()


def compare(label: str, scene: Path, preset: str, workers: list[int], folder: Path, extra: list[str]) -> list[dict]:
    runs = []
    for count in workers:
        runs.append(run_stylize(scene, preset, folder / f"{label}-w{count}", [*extra, "--workers", str(count)]))
    first = runs[0]
    secs = [o["seconds"] for o in first["objects"]]
    cells = [label, str(len(secs))]
    for run in runs:
        speedup = first["wall"] / run["wall"]
        same = "yes" if run["digest"] == first["digest"] else "NO"
        cells += [f"{run['wall']:.1f}", f"{speedup:.2f}", f"{run['cpu']:.1f}", f"{run['peak_mib']:.0f}"]
        cells += [same, run["load"]]
    print("| " + " | ".join(cells) + " |", flush=True)
    return runs


def header(workers: list[int]) -> None:
    cells = ["scene / preset", "objects"]
    for count in workers:
        cells += [f"w{count} wall s", f"w{count} speed-up", f"w{count} CPU s", f"w{count} peak RSS MiB"]
        cells += [f"w{count} same bytes", "load"]
    print("\n| " + " | ".join(cells) + " |")
    print("|" + "---|" * len(cells))


def make_copies_scene(folder: Path, copies: int) -> Path:
    """A scene with `copies` independent (not instanced) copies of one prop of the example scene."""
    from pxr import Gf, Sdf, Usd, UsdGeom

    source = Usd.Stage.Open(str(EXAMPLE_SCENE))
    meshes = [p for p in source.Traverse() if p.IsA(UsdGeom.Mesh)]
    prop = max(meshes[:4], key=lambda p: len(UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get() or []))
    path = folder / f"copies_{copies}.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.GetStageUpAxis(source))
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(source))
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    for i in range(copies):
        xform = UsdGeom.Xform.Define(stage, f"/World/Copy_{i}")
        xform.AddTranslateOp().Set(Gf.Vec3d(i * 100.0, 0, 0))
        dst = stage.GetRootLayer()
        Sdf.CopySpec(source.Flatten(), prop.GetPath(), dst, Sdf.Path(f"/World/Copy_{i}/Prop"))
    stage.GetRootLayer().Save()
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="+", default=["preview", "default"])
    parser.add_argument("--workers", nargs="+", type=int, default=[1, 2], help="--workers values, side by side")
    parser.add_argument("--props", type=int, default=100, help="props in the generated scene (0: skip it)")
    parser.add_argument("--props-preset", default="preview")
    parser.add_argument("--props-iterations", type=int, default=None, help="cut the props runs' iterations")
    parser.add_argument("--no-scaling", action="store_true")
    args = parser.parse_args()

    threads = os.environ.get("OMP_NUM_THREADS", "default")
    print(f"machine: {os.cpu_count()} CPU cores, load average {load()} (1/5/15 min); OMP_NUM_THREADS {threads}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        print("\nexample scene (market):")
        header(args.workers)
        per_object = {p: compare(p, EXAMPLE_SCENE, p, args.workers, tmp_path, []) for p in args.presets}
        for preset, runs in per_object.items():
            print(f"\nper object, preset {preset} (s, as each run measured it):")
            print("| prim | " + " | ".join(f"w{w}" for w in args.workers) + " |")
            print("|---|" + "---|" * len(args.workers))
            for i, obj in enumerate(runs[0]["objects"]):
                print(f"| {obj['prim']} | " + " | ".join(f"{r['objects'][i]['seconds']:.1f}" for r in runs) + " |")

        if args.props:
            scene = write_props_scene(tmp_path / "props" / "props.usda", args.props)
            extra = ["--iterations", str(args.props_iterations)] if args.props_iterations else []
            cut = f", {args.props_iterations} iterations" if args.props_iterations else ""
            print(f"\n{args.props} props of mixed sizes, preset {args.props_preset}{cut}:")
            header(args.workers)
            compare(f"{args.props} props", scene, args.props_preset, args.workers, tmp_path, extra)

        if not args.no_scaling:
            print("\nscaling, preset preview (copies of one prop), wall s:")
            print("| objects | " + " | ".join(f"w{w} total s | w{w} s per object" for w in args.workers) + " |")
            print("|---|" + "---|---|" * len(args.workers))
            for copies in (1, 2, 4, 8):
                scene = make_copies_scene(tmp_path, copies)
                cells = [str(copies)]
                for count in args.workers:
                    out = tmp_path / f"scale{copies}-w{count}"
                    run = run_stylize(scene, "preview", out, ["--workers", str(count)])
                    cells += [f"{run['wall']:.1f}", f"{run['wall'] / copies:.2f}"]
                print("| " + " | ".join(cells) + " |", flush=True)
    print(f"\nload average at the end: {load()}")


if __name__ == "__main__":
    main()
