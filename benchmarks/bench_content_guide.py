"""How a content guide steers the painting: per guide, whether each object keeps its own look, and
how much of the guide maps the painting follows (a benchmark, not a test; weights-free, CPU).

    python benchmarks/bench_content_guide.py [--style examples/styles/ink.png] [--resolution 256]
        [--blockout]

Every object of the example scene is painted straight by the painter (``paint_texture``) with no
guide, with the albedo guide (each object's old look mapped scene-wide onto the style, what a run
does by default: ``painting/looks.py``) and with the shading guide (its geometry under a fixed
light). Columns:

- rank: across objects, the rank correlation of old mean lightness with new mean lightness
  (``evaluate/looks.py``; 1: every object keeps its place from dark to light);
- per object whose old look varies (the Counter's pale top and dark legs, the Sign's yellow star on
  a dark post): the correlation of the new lightness, low-passed on the surface, with the old;
- shading: the correlation, over texels, of the painted luminance with the shading map (the mean
  over objects): how much the form reads through the painting.

``--blockout`` paints the scene as a grey blockout would be (every object one mid grey): the albedo
guide then has nothing to keep apart and paints as no guide does, and the shading guide shows what
painting the form in would do.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package


def main(argv: list[str] | None = None) -> int:
    from benchmarks.evaluate.looks import object_look, rank_correlation
    from styletex_usd.colour import luminance
    from styletex_usd.geometry.clean import clean_mesh
    from styletex_usd.geometry.uv_unwrap import ensure_uvs
    from styletex_usd.io.images import read_image_rgb
    from styletex_usd.painting.config import PainterConfig
    from styletex_usd.painting.guides import shading_guide
    from styletex_usd.painting.looks import LookGuide, LookMap, scene_look
    from styletex_usd.painting.painter import paint_texture
    from styletex_usd.parallel import one_thread
    from styletex_usd.run import choose_style_scale
    from styletex_usd.scene.base_color import read_base_color
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage
    from styletex_usd.uv_raster import rasterize_uv

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=ROOT / "examples" / "scenes" / "market" / "market.usda")
    parser.add_argument("--style", type=Path, default=ROOT / "examples" / "styles" / "ink.png")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--blockout", action="store_true", help="every object one mid grey")
    args = parser.parse_args(argv)

    stage = open_stage(args.scene)
    objects = [ensure_uvs(clean_mesh(m)) for m in scan_stage(stage).objects]
    scale, _ = choose_style_scale(objects, None)
    style = read_image_rgb(args.style)
    bases = {m.prim_path: None if args.blockout else read_base_color(stage, m) for m in objects}
    look = scene_look([(m, bases[m.prim_path]) for m in objects])
    look_map = LookMap.build(look, style)
    base = PainterConfig()
    rows = {}
    started = time.perf_counter()
    with one_thread():
        for painted_with in ("none", "albedo", "shading"):
            config = replace(base, content_guide=painted_with)
            looks, shading = [], []
            for mesh in objects:
                old = bases[mesh.prim_path]
                guide = None
                if painted_with == "albedo" and old is not None and not look.flat:
                    guide = LookGuide(look_map, old)
                elif painted_with == "shading":
                    guide = shading_guide(mesh)
                painting = paint_texture(
                    mesh,
                    style,
                    style_scale=scale,
                    resolution=args.resolution,
                    padding=2,
                    config=config,
                    seed=0,
                    guide=guide,
                )
                looks.append(object_look(mesh, old, painting.rgb, radius=scale / 8))
                raster = rasterize_uv(mesh.uv.corners, args.resolution)
                tri, bary = raster.triangle[raster.covered], raster.barycentric[raster.covered]
                light = shading_guide(mesh)(tri, bary)
                lum = luminance(painting.rgb[raster.covered])
                if np.std(light) > 1e-6 and np.std(lum) > 1e-6:
                    shading.append(float(np.corrcoef(lum, light)[0, 1]))
            rows[painted_with] = (looks, shading)
    what = "grey blockout of the market" if args.blockout else "market"
    took = time.perf_counter() - started
    print(f"{what} scene, {len(objects)} objects, style {args.style.name} ({took:.0f} s)")
    print(f"scene look: {look.describe()}\n")
    inside = [o.prim for o in rows["none"][0] if o.inside is not None]
    names = [p.rsplit("/", 1)[-1] for p in inside]
    head = "| painted with | rank (old vs new lightness, across objects) | "
    print(head + "".join(f"{n} | " for n in names) + "shading |")
    print("|---|---|" + "---|" * len(names) + "---|")
    for name, (looks, shading) in rows.items():
        rank = rank_correlation([o.old for o in looks], [o.new for o in looks])
        cells = [f"{next(o.inside for o in looks if o.prim == p):.2f}" for p in inside]
        # One flat old look has no order to keep: the rank is undefined there, not a failure.
        rank_cell = "-" if np.isnan(rank) else f"{rank:.2f}"
        print(f"| {name} | {rank_cell} | " + "".join(f"{c} | " for c in cells) + f"{np.mean(shading):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
