"""How strongly a content guide steers the painting: per guide, the correlation between the painted
texture's luminance and the guide's, over the texels of every object of the example scene.

    python benchmarks/bench_content_guide.py [--style examples/styles/ink.png] [--resolution 256]

Rows: the painting made with no guide, with the albedo guide (each prim's old look) and with the
shading guide (its geometry under a fixed light); columns: the correlation with each guide map, the
mean over objects (objects whose guide is flat, such as one constant colour, are left out of that
guide's mean). The no-guide row is the baseline: what chance gives.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from styletex_usd.geometry.clean import clean_mesh
    from styletex_usd.geometry.uv_unwrap import ensure_uvs
    from styletex_usd.io.images import read_image_rgb
    from styletex_usd.painting.guides import albedo_guide, shading_guide
    from styletex_usd.painting.painter import PainterConfig, paint_texture
    from styletex_usd.painting.resample import luminance
    from styletex_usd.run import choose_style_scale
    from styletex_usd.scene.base_color import read_base_color
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage
    from styletex_usd.uv_raster import rasterize_uv

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=ROOT / "examples" / "scenes" / "market" / "market.usda")
    parser.add_argument("--style", type=Path, default=ROOT / "examples" / "styles" / "ink.png")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--guide-weight", type=float, default=PainterConfig().guide_weight)
    args = parser.parse_args(argv)

    stage = open_stage(args.scene)
    objects = scan_stage(stage).objects
    scale, _ = choose_style_scale(objects, None)
    style = read_image_rgb(args.style)
    base = PainterConfig(guide_weight=args.guide_weight)
    rows = {name: {"albedo": [], "shading": []} for name in ("none", "albedo", "shading")}
    started = time.perf_counter()
    for mesh in objects:
        mesh = ensure_uvs(clean_mesh(mesh))
        guides = {"albedo": albedo_guide(read_base_color(stage, mesh)), "shading": shading_guide(mesh)}
        raster = rasterize_uv(mesh.uv.corners, args.resolution)
        tri, bary = raster.triangle[raster.covered], raster.barycentric[raster.covered]
        maps = {name: guide(tri, bary) for name, guide in guides.items()}
        for painted_with in rows:
            config = replace(base, content_guide=painted_with)
            painting = paint_texture(
                mesh,
                style,
                style_scale=scale,
                resolution=args.resolution,
                padding=2,
                config=config,
                seed=0,
                guide=guides.get(painted_with),
            )
            lum = luminance(painting.rgb[raster.covered])
            for name, values in maps.items():
                if np.std(values) > 1e-6 and np.std(lum) > 1e-6:
                    rows[painted_with][name].append(float(np.corrcoef(lum, values)[0, 1]))
    print(f"market scene, {len(objects)} objects, style {args.style.name}, guide weight {args.guide_weight}")
    print(f"({time.perf_counter() - started:.0f} s)\n")
    print("| painted with | corr. with albedo | objects | corr. with shading | objects |")
    print("|---|---|---|---|---|")
    for name, values in rows.items():
        a, s = values["albedo"], values["shading"]
        print(f"| {name} | {np.mean(a):.2f} | {len(a)} | {np.mean(s):.2f} | {len(s)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
