"""End-to-end timing of `styletex-usd stylize` on the bundled example scene, per preset.

Prints a table of per-object and total wall time and peak memory for each preset, then a scaling
table (the same prop copied 1, 2, 4, 8 times) to show that time grows linearly with the number of
objects. Every run is a fresh subprocess with a fresh output folder, so nothing is reused.

    python benchmarks/bench_scene.py                  # preview and default presets
    python benchmarks/bench_scene.py --presets preview --no-scaling
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"
STYLE = ROOT / "examples" / "styles" / "ink.png"


def run_stylize(scene: Path, preset: str, outdir: Path, extra: list[str] | None = None) -> tuple[dict, float, float]:
    """Run one stylize subprocess; return (json summary, wall seconds, peak RSS MiB of the child)."""
    cmd = [
        sys.executable,
        "-m",
        "styletex_usd.cli.main",
        "stylize",
        str(scene),
        "--style",
        str(STYLE),
        "--preset",
        preset,
        "-o",
        str(outdir),
        "--json",
        "--quiet",
        *(extra or []),
    ]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        raise SystemExit(f"stylize failed ({proc.returncode}):\n{proc.stderr}")
    peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return json.loads(proc.stdout), wall, peak_mib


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
    parser.add_argument("--no-scaling", action="store_true")
    args = parser.parse_args()

    print(f"machine: {os.cpu_count()} CPU cores; torch threads {os.environ.get('OMP_NUM_THREADS', 'default')}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        print("\n| preset | objects | total s | slowest object s | mean object s | peak RSS MiB |")
        print("|---|---|---|---|---|---|")
        per_object: dict[str, list[tuple[str, float]]] = {}
        for preset in args.presets:
            summary, wall, peak = run_stylize(EXAMPLE_SCENE, preset, tmp_path / preset)
            secs = [o["seconds"] for o in summary["objects"]]
            per_object[preset] = [(o["prim"], o["seconds"]) for o in summary["objects"]]
            print(
                f"| {preset} | {len(secs)} | {wall:.1f} | {max(secs):.1f} | {sum(secs) / len(secs):.1f} | {peak:.0f} |"
            )
        for preset, rows in per_object.items():
            print(f"\nper object, preset {preset}:")
            print("| prim | s |")
            print("|---|---|")
            for prim, sec in rows:
                print(f"| {prim} | {sec:.1f} |")
        if not args.no_scaling:
            print("\nscaling, preset preview (copies of one prop):")
            print("| objects | total s | s per object |")
            print("|---|---|---|")
            for copies in (1, 2, 4, 8):
                scene = make_copies_scene(tmp_path, copies)
                _, wall, _ = run_stylize(scene, "preview", tmp_path / f"scale{copies}")
                print(f"| {copies} | {wall:.1f} | {wall / copies:.2f} |")


if __name__ == "__main__":
    main()
