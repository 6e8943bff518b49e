"""Texel density per object, before and after: every texture at the preset's one size through the
UV layout it has (authored, or xatlas where there is none) against textures sized to one density
for the scene (``geometry/texel_density.py``). Prints a table per scene and preset: per object its
texture side, texels per scene unit, the layout and what capped it; the spread (max / min density),
the counter-style check (each object's density over the median) and the total texels against the
preset's fixed size.

    python benchmarks/bench_texel_density.py                       # the example scene, default + preview
    python benchmarks/bench_texel_density.py --scene SCENE.usda --presets preview
    python benchmarks/bench_texel_density.py --ground 100          # props beside a ground plane 100x their size

With ``--paint STYLE.png`` it also paints every object both ways (the quilting painter at the
preset, one object at a time) into ``--workdir`` and reports the palette check of each texture
(``evaluate.measures.palette_check``: p80 and occupancy over its covered texels), and writes
``before.usda`` / ``after.usda`` there, layers that show the whole scene either way (``before``
composes one run per object at today's size); render them with ``benchmarks/blender_render.py``.
Only numbers from this machine: nothing is looked up.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package
EXAMPLE_SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"
sys.path.insert(0, str(ROOT / "tests"))


def scan(scene: Path):
    from styletex_usd.geometry.clean import clean_mesh
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage

    objects = scan_stage(open_stage(scene), include=[], exclude=[], uv_name=None, time=None).objects
    return [clean_mesh(m) for m in objects]


def before_rows(meshes, resolution: int) -> list[dict]:
    """Today: the preset's size through each object's own layout (xatlas where it has none)."""
    from styletex_usd.geometry.texel_density import layout_density, triangle_uv_areas, triangle_world_areas
    from styletex_usd.geometry.udim import udim_tiles
    from styletex_usd.geometry.uv_unwrap import ensure_uvs

    rows = []
    for mesh in meshes:
        if mesh.uv is not None and udim_tiles(mesh.uv.corners) is not None:
            mesh = dataclasses.replace(mesh, uv=None)  # today a UDIM set counts as repeating: xatlas
        laid = ensure_uvs(mesh)
        uv = float(min(triangle_uv_areas(laid.uv.corners).sum(), 1.0))
        area = float(triangle_world_areas(mesh).sum())
        kind = "xatlas" if laid.uv.source == "xatlas" else "authored"
        rows.append(
            {
                "prim": mesh.prim_path,
                "size": resolution,
                "density": layout_density(resolution, uv, area),
                "layout": kind,
                "select": _through_every_instance(mesh),
            }
        )
    return rows


def _through_every_instance(mesh) -> list[str]:
    """The prim paths that select ``mesh`` in every instance that shows it (``--prim`` each)."""
    if not mesh.instanced:
        return [mesh.prim_path]
    first = next(r for r in mesh.instance_roots if mesh.prim_path.startswith(r + "/"))
    return [root + mesh.prim_path[len(first) :] for root in sorted(mesh.instance_roots)]


def after_rows(scene: Path, preset: str, resolution: int | None):
    from styletex_usd.geometry.texture_layout import plan_texture
    from styletex_usd.run import StylizeOptions, prepare_run

    with tempfile.TemporaryDirectory() as folder:
        style = ROOT / "examples" / "styles" / "ink.png"
        options = StylizeOptions(
            scene=scene, output_dir=Path(folder) / "out", style=style, preset=preset, resolution=resolution
        )
        run = prepare_run(options, load_guidance=False)
    rows = []
    for mesh in run.objects:
        _, layout = plan_texture(
            mesh, run.texel_density.value, run.config.bake, tileable=True, tile_world=run.tile_world
        )
        info = layout.describe()
        kind = info["layout"] if info["layout"] != "single" else info["uv"]
        rows.append(
            {
                "prim": mesh.prim_path,
                "size": info["size"],
                "density": layout.density,
                "layout": kind,
                "capped": info["capped"],
                "texels": layout.texels,
                "tiles": len(layout.tiles),
            }
        )
    return run, rows


def print_table(title: str, before: list[dict], after: list[dict], resolution: int, meters: float) -> dict:
    print(f"\n{title}")
    print("| object | before: size | texels/unit | layout | after: size | texels/unit | layout | capped |")
    print("|---|---|---|---|---|---|---|---|")
    for b, a in zip(before, after, strict=True):
        size = f"{a['tiles']} x {a['size']}^2" if a["tiles"] > 1 else f"{a['size']}^2"
        print(
            f"| {Path(a['prim']).name} | {b['size']}^2 | {b['density']:.3g} | {b['layout']} | {size} | "
            f"{a['density']:.3g} | {a['layout']} | {a['capped'] or ''} |"
        )
    stats = {}
    for name, rows in (("before", before), ("after", after)):
        values = [r["density"] for r in rows if r["layout"] != "tiled"]
        median = float(np.median(values))
        texels = sum(r.get("texels", r["size"] ** 2) for r in rows)
        stats[name] = {
            "spread": max(values) / min(values),
            "lowest_over_median": min(values) / median,
            "texels": texels,
            "median_per_metre": median / meters,
        }
    today = len(before) * resolution**2
    for name, s in stats.items():
        print(
            f"{name}: spread max/min {s['spread']:.2f}x, lowest / median {s['lowest_over_median']:.2f}, "
            f"median {s['median_per_metre']:.4g} texels per metre, total texels {s['texels']:,} "
            f"({s['texels'] / today:.2f} of {len(before)} x {resolution}^2)"
        )
    return stats


def stylize(scene: Path, out: Path, style: Path, preset: str, extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "styletex_usd.cli.main", "stylize", str(scene), "--style", str(style)]
    cmd += ["--preset", preset, "-o", str(out), "--json", "--quiet", "--workers", "1", *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"stylize failed: {done.stderr[-2000:]}")
    return json.loads(done.stdout)


def covered_masks(scene: Path, obj: dict) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """The object's PNG textures and which of their texels a surface point reads, through the UVs its
    material reads (the run's new set where it made one; each UDIM tile in its own square); every
    texel of a repeating texture."""
    from styletex_usd.geometry.udim import tile_offset, triangle_tiles
    from styletex_usd.io.images import read_image_rgb
    from styletex_usd.results import ObjectResult
    from styletex_usd.uv_raster import rasterize_uv

    paths = [Path(t) for t in obj["texture"] if t.endswith(".png")]
    images = [read_image_rgb(p) for p in paths]
    if obj["texels"]["layout"] == "tiled":
        return images, None
    folder = paths[0].parent
    result = ObjectResult.load(folder)
    mesh = next(m for m in scan(scene) if m.prim_path == obj["prim"])
    corners = mesh.uv.corners if mesh.uv is not None else None
    if result.uv_values:
        corners = np.load(folder / result.uv_values)[mesh.corner_face_vertex]
    if obj["texels"]["layout"] != "udim":
        return images, [rasterize_uv(corners, images[0].shape[0]).inside]
    tiles = triangle_tiles(corners)
    masks = []
    for path, image in zip(paths, images, strict=True):
        number = int(path.name.split(".")[1])
        local = corners[tiles == number] - np.array(tile_offset(number), np.float32)
        masks.append(rasterize_uv(local, image.shape[0]).inside)
    return images, masks


def paint_both(
    scene: Path, style: Path, preset: str, workdir: Path, before: list[dict], resolution: int | None, scale: float
):
    from benchmarks.evaluate.measures import palette_check
    from styletex_usd.io.images import read_image_rgb

    # The scene's style scale for every run: an object alone would take its own size for it.
    extra = (["--resolution", str(resolution)] if resolution else []) + ["--style-scale", repr(scale)]
    image = read_image_rgb(style)
    results = []
    checks = {}
    for row in before:
        out = workdir / "before" / Path(row["prim"]).name
        # Today's texture, exactly: the object alone at its own density through its own layout.
        summary = stylize(
            scene,
            out,
            style,
            preset,
            extra
            + [arg for prim in row["select"] for arg in ("--prim", prim)]
            + ["--uv-repack", "never", "--texel-density", repr(row["density"])],
        )
        obj = summary["objects"][0]
        results.append(Path(obj["texture"][0]).parent)
        checks[row["prim"]] = {"before": palette_check(*covered_masks(scene, obj), image)}
    after = stylize(scene, workdir / "after", style, preset, extra)
    for obj in after["objects"]:
        checks[obj["prim"]]["after"] = palette_check(*covered_masks(scene, obj), image)
    _compose(workdir / "before.usda", results, scene)
    _compose(workdir / "after.usda", [Path(t).parent for o in after["objects"] for t in o["texture"][:1]], scene)
    print("\n| object | before: p80 | occupancy | after: p80 | occupancy |")
    print("|---|---|---|---|---|")
    for prim, c in checks.items():
        b, a = c["before"], c["after"]
        print(f"| {Path(prim).name} | {b['p80']:.3f} | {b['occupancy']:.3f} | {a['p80']:.3f} | {a['occupancy']:.3f} |")
    print(f"layers: {workdir / 'before.usda'} {workdir / 'after.usda'}")
    return checks


def _compose(path: Path, folders: list[Path], scene: Path) -> None:
    """One output layer over the scene binding the results saved in ``folders`` (the runs' object
    folders), written by the tool's own writer."""
    from styletex_usd.results import ObjectResult
    from styletex_usd.scene.stage_io import open_stage
    from styletex_usd.scene.write_layer import write_output_layer

    results = [ObjectResult.load(folder) for folder in folders]
    write_output_layer(open_stage(scene), scene, path, [r for r in results if r is not None])


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", type=Path, default=EXAMPLE_SCENE)
    parser.add_argument("--presets", default="default,preview")
    parser.add_argument("--resolution", type=int, default=None, help="the preset's texel budget per object")
    parser.add_argument(
        "--ground", type=float, default=None, help="instead: props beside a ground plane this many times their size"
    )
    parser.add_argument(
        "--paint", type=Path, default=None, help="paint both ways with this style and check the palettes"
    )
    parser.add_argument("--workdir", type=Path, default=ROOT / "out" / "bench_texel_density")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)

    from styletex_usd.config import load_preset

    scene = args.scene
    if args.ground:
        from _texel_scenes import write_ground_scene

        scene = write_ground_scene(args.workdir / "ground" / "ground.usda", size=args.ground)
    report = {}
    for preset in args.presets.split(","):
        resolution = args.resolution or load_preset(preset).bake.resolution
        meshes = scan(scene)
        run, after = after_rows(scene, preset, args.resolution)
        before = before_rows(meshes, resolution)
        title = f"{scene.name}, --preset {preset}: {run.texel_density.describe()}"
        stats = print_table(title, before, after, resolution, meshes[0].meters_per_unit)
        report[preset] = {"density": run.texel_density.to_json(), "before": before, "after": after, "stats": stats}
        if args.paint:
            report[preset]["palette"] = paint_both(
                scene, args.paint, preset, args.workdir / preset, before, args.resolution, run.style_scale
            )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
