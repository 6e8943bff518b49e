"""Time the preview contact sheets on the example scene (a benchmark, not a test).

    python benchmarks/bench_preview.py [--view-size 256] [--supersample 1]

Fake results with flat textures stand in for a run (sheets cost the same whatever the texture), so
this measures only the writer's and the previewer's work. Prints wall and CPU seconds per sheet;
CPU time is the figure to compare on a shared machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package


def main(argv: list[str]) -> int:
    from pxr import Usd

    from benchmarks.evaluate.stand_ins import stand_in_result
    from styletex_usd.io.images import write_texture
    from styletex_usd.naming import prim_slug
    from styletex_usd.preview import PreviewConfig, write_previews
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.write_layer import write_output_layer

    parser = argparse.ArgumentParser()
    parser.add_argument("--view-size", type=int, default=256)
    parser.add_argument("--supersample", type=int, default=1)
    args = parser.parse_args(argv[1:])
    scene = ROOT / "examples" / "scenes" / "market" / "market.usda"
    stage = Usd.Stage.Open(str(scene))
    objects = scan_stage(stage).objects
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        results = []
        for mesh in objects:
            texture = out / "objects" / prim_slug(mesh.prim_path) / "basecolor.png"
            write_texture(texture, rng.uniform(0, 1, (64, 64, 3)).astype(np.float32), "png")
            results.append(stand_in_result(stage, mesh, texture, rng))
        layer = out / "market.styletex.usda"
        t0, c0 = time.perf_counter(), time.process_time()
        write_output_layer(stage, scene, layer, results)
        layer_wall, layer_cpu = time.perf_counter() - t0, time.process_time() - c0
        config = PreviewConfig(view_size=args.view_size, supersample=args.supersample)
        print(f"{'sheet':48s} {'tris':>6s} {'wall s':>7s} {'cpu s':>7s}")
        print(f"{'(output layer, all objects)':48s} {'':>6s} {layer_wall:7.2f} {layer_cpu:7.2f}")
        for mesh, result in zip(objects, results, strict=True):
            t0, c0 = time.perf_counter(), time.process_time()
            write_previews(layer, [mesh], [result], out / "one", config)  # its sheet + a one-object scene
            wall, cpu = (time.perf_counter() - t0) / 2, (time.process_time() - c0) / 2
            print(f"{mesh.prim_path:48s} {mesh.triangle_count:6d} {wall:7.2f} {cpu:7.2f}")
        t0, c0 = time.perf_counter(), time.process_time()
        paths = write_previews(layer, objects, results, out / "all", config)
        print(
            f"{'all sheets (' + str(len(paths)) + ')':48s} {'':>6s} {time.perf_counter() - t0:7.2f} "
            f"{time.process_time() - c0:7.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
