"""Content leakage benchmark: how many whole copies of a style image's figures each method paints
onto the objects of a scene (a benchmark, not a test; weights-free, runs on a CPU).

    python benchmarks/bench_leakage.py [--styles sun_house,figure_hatching,...] [--preset preview]
        [--methods default,previous,pasted,triplanar] [--workdir out/bench_leakage] [--json PATH]
        [--pictures DIR]

Every planted style (``benchmarks/evaluate/planted_styles.py``: a field of marks with figures
shown once, 0.1 to 0.4 of the width) textures the scene by each method; so does its plain field
(the same marks without the figures). Each object is rendered in orthographic albedo views along
the painter's 14 chart directions at a known world size per pixel, and every figure's template is
matched there by normalised cross-correlation at the size the method gives it (``leakage.py``):

- ``default`` and ``previous`` (the quilting painter without the subject guard and the look guide):
  the style image spans the run's style scale; a copy is upright in the chart's own view;
- ``triplanar``: the style spans the triplanar width; searched upright and mirrored (and turned on
  the views from above and below), on the 6 axis views;
- ``pasted``: the style spans each object's UV layout; searched like triplanar, at the size the
  object's texel density gives, over a wider range of sizes.

The table gives, per planted style and method, the copies of each figure over all objects. The
detector is proven in the same run: ``pasted`` and ``triplanar`` must find the figures, and the
plain field must give no detection with any method (no false copies).

A painting (an image path in ``--styles``, or ``--paintings DIR`` for every painting of that folder
with recorded subjects) is counted the same way: its subjects are the boxes recorded in
``benchmarks/evaluate/painting_subjects.py``, each matched whole (the box's pixels) at the size the
method paints it. A painting has no plain field; ``pasted`` and ``triplanar`` prove the detector on
its subjects as on the planted figures (a subject larger than any face the projection shows it on
whole cannot be found; the proof line names what was not).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package
DEFAULT_SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"
QUILTING = ("default", "previous")
PROOF = ("pasted", "triplanar")
TEMPLATE_PX = 22  # the smallest figure's larger side in the views, pixels
UPRIGHT = (0.92, 1.0, 1.08)  # sizes tried where the method paints the figure at a known size
LOOSE = (0.8, 1.0, 1.25)  # and where the UV layout or a projection's blend bends it
PASTED = (0.62, 0.8, 1.0, 1.25, 1.6)
PASTED_ASPECTS = (0.7, 1.0, 1.4)  # a UV layout can show the style wider than tall (a lathe's unrolled side)


def parse_args(argv: list[str]) -> argparse.Namespace:
    from benchmarks.evaluate.planted_styles import PLANTED_NAMES

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--preset", default="preview")
    parser.add_argument("--styles", default=",".join(PLANTED_NAMES), help="planted styles, or painting paths")
    parser.add_argument(
        "--paintings", type=Path, default=None, help="also every painting with recorded subjects in this folder"
    )
    parser.add_argument("--methods", default="default,previous,pasted,triplanar")
    parser.add_argument("--style-size", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--workdir", type=Path, default=ROOT / "out" / "bench_leakage")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--pictures", type=Path, default=None, help="one PNG per planted style into this folder")
    parser.add_argument("--picture-size", type=int, default=160)
    args = parser.parse_args(argv)
    from benchmarks.evaluate.painting_subjects import PAINTING_SUBJECTS

    args.styles = [s for s in args.styles.split(",") if s]
    if args.paintings is not None:
        args.styles += [str(args.paintings / n) for n in PAINTING_SUBJECTS if (args.paintings / n).is_file()]
    args.methods = [m for m in args.methods.split(",") if m]
    unknown = sorted(s for s in set(args.styles) - set(PLANTED_NAMES) if not _is_painting(s))
    if unknown:
        parser.error(
            f"--styles: unknown {', '.join(unknown)}; choose from {', '.join(PLANTED_NAMES)}"
            " or give a painting with recorded subjects"
        )
    known = (*QUILTING, *PROOF)
    if set(args.methods) - set(known):
        parser.error(f"--methods: choose from {', '.join(known)}")
    return args


def _is_painting(style: str) -> bool:
    from benchmarks.evaluate.painting_subjects import painting_subjects

    return Path(style).is_file() and bool(painting_subjects(style))


def texture(method: str, args, meshes, image: np.ndarray, path: Path, folder: Path):
    """Every object's result for one method on one style image."""
    from benchmarks.evaluate import methods as M

    if method in QUILTING:
        preset = M.method_preset(method, args.preset, args.workdir)
        out = M.stylize_folder(folder, preset, None)
        return M.run_stylize(
            args.scene, path, "", out, preset=preset, guidance=None, seed=args.seed, workers=args.workers
        )
    config = M.stylize_config(args.preset, None)
    if method == "pasted":
        return M.write_pasted(meshes, image, folder / method, config.bake.resolution)
    width = M.triplanar_width(meshes)
    return M.write_triplanar(meshes, image, folder / method, config.bake.resolution, config.bake.padding, width)


def figure_sizes(method: str, mesh, texture_px: int, style_scale: float, triplanar_width: float) -> float:
    """World units per style pixel on ``mesh`` for a method (the style's width is 1 in these)."""
    from styletex_usd.painting.painter import texel_density

    if method in QUILTING:
        return style_scale
    if method == "triplanar":
        return triplanar_width
    return texture_px / texel_density(mesh, texture_px)  # pasted: the style spans the texture


def count_object(method: str, textured, figures, world_width: float, style_image: np.ndarray) -> dict[str, int]:
    """Copies of each figure on one object."""
    from benchmarks.evaluate.leakage import count_copies, ortho_views

    sizes = {f.name: f.size_in(style_image) * world_width for f in figures}
    pixel = min(sizes.values()) / TEMPLATE_PX
    views = ortho_views(textured.mesh, textured.texture, pixel)
    counts = {}
    for figure in figures:
        template, mask = figure.template(style_image)
        if method in QUILTING:
            found = count_copies(views, template, mask, sizes[figure.name], factors=UPRIGHT)
        else:
            axis = [v for v, d in zip(views, _directions(), strict=True) if _is_axis(d)]
            sides = [v for v, d in zip(views, _directions(), strict=True) if _is_axis(d) and not _is_up(d, textured)]
            tops = [v for v in axis if all(v is not s for s in sides)]
            pasted = method == "pasted"
            search = dict(factors=PASTED if pasted else LOOSE, aspects=PASTED_ASPECTS if pasted else (1.0,))
            found = count_copies(sides, template, mask, sizes[figure.name], mirror=True, **search)
            found += count_copies(tops, template, mask, sizes[figure.name], turns=True, mirror=True, **search)
        counts[figure.name] = len(found)
    return counts


def _directions():
    from styletex_usd.painting.charts import chart_directions

    return list(chart_directions(14))


def _is_axis(direction) -> bool:
    return int(np.count_nonzero(np.abs(direction) > 1e-6)) == 1


def _is_up(direction, textured) -> bool:
    from styletex_usd.geometry.cameras import up_vector

    return abs(float(np.dot(direction, up_vector(textured.mesh.up_axis)))) > 0.5


def format_table(rows: list[dict]) -> str:
    lines = [f"{'style':18s} {'field':7s} {'method':10s} copies per figure (all objects)", "-" * 78]
    for row in rows:
        cells = ", ".join(f"{name} {n}" for name, n in row["copies"].items())
        lines.append(f"{row['style']:18s} {row['field']:7s} {row['method']:10s} {row['total']:3d}  ({cells})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.evaluate import methods as M
    from benchmarks.evaluate.planted_styles import planted_style
    from styletex_usd.io.images import read_image_rgb, write_texture
    from styletex_usd.parallel import one_thread
    from styletex_usd.run import choose_style_scale
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage

    args = parse_args(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()
    meshes = M.scene_meshes(args.scene)
    style_scale, _ = choose_style_scale(scan_stage(open_stage(args.scene)).objects, None)
    tri_width = M.triplanar_width(meshes)
    resolution = M.stylize_config(args.preset, None).bake.resolution
    rows = []
    shown = {}  # per style, its figures (planted) or subjects (painting)
    for style_arg in args.styles:
        if _is_painting(style_arg):
            name = Path(style_arg).stem
            planted = painting_style(Path(style_arg))
            fields = (("painting", planted),)
        else:
            name = style_arg
            planted = planted_style(name, size=args.style_size, seed=args.seed)
            plain = planted_style(name, size=args.style_size, seed=args.seed, plain=True)
            fields = (("planted", planted), ("plain", plain))
        shown[name] = planted
        pictures = []
        for field, style in fields:
            if field == "painting":
                path = Path(style_arg)
            else:
                path = args.workdir / "styles" / f"{name}-{field}-{args.style_size}-seed{args.seed}.png"
                if not path.is_file():
                    write_texture(path, style.image, "png")
            image = read_image_rgb(path)  # exactly what the methods read
            methods = args.methods if field != "plain" else [m for m in args.methods if m != "previous"]
            for method in methods:
                t0 = time.perf_counter()
                results = texture(method, args, meshes, image, path, args.workdir / name / field)
                textured = M.load_textured(meshes, results)
                t1 = time.perf_counter()
                copies = {f.name: 0 for f in planted.figures}
                per_object = {}
                with one_thread():
                    for t in textured:
                        world = figure_sizes(method, t.mesh, resolution, style_scale, tri_width)
                        counts = count_object(method, t, planted.figures, world, planted.image)
                        per_object[t.mesh.prim_path] = counts
                        for k, v in counts.items():
                            copies[k] += v
                t2 = time.perf_counter()
                row = dict(style=name, field=field, method=method, copies=copies, total=sum(copies.values()))
                row.update(per_object=per_object, texture_s=t1 - t0, detect_s=t2 - t1)
                rows.append(row)
                pictures.append((f"{method} ({field})", image, textured))
                print(
                    f"{name} {field} {method}: {row['total']} copies ({t1 - t0:.0f} s + {t2 - t1:.0f} s)",
                    file=sys.stderr,
                )
        if args.pictures is not None:
            write_pictures(args, name, planted, pictures)
    print(format_table(rows))
    default_total = sum(r["total"] for r in rows if r["method"] == "default" and r["field"] == "planted")
    painting_total = sum(r["total"] for r in rows if r["method"] == "default" and r["field"] == "painting")
    plain_total = sum(r["total"] for r in rows if r["field"] == "plain")
    proof = {}  # per planted figure or painting subject: copies the proof methods found (must be > 0)
    for s, style in shown.items():
        for f in style.figure_names:
            proving = [r for r in rows if r["method"] in PROOF and r["style"] == s and r["field"] != "plain"]
            proof[f"{s}: {f}"] = int(sum(r["copies"][f] for r in proving))
    print(
        f"\ndefault: {default_total} copies on the planted styles (target 0); plain fields: {plain_total} (must be 0)"
    )
    if any(r["field"] == "painting" for r in rows):
        print(f"default: {painting_total} copies of the paintings' subjects (target 0)")
    missed = [k for k, v in proof.items() if v == 0]
    seen = "every figure" if not missed else f"all but {', '.join(missed)}"
    print(f"pasted and triplanar show {seen} (the detector sees what is there)")
    total = time.perf_counter() - started
    print(f"{len(rows)} rows in {total:.0f} s (preset {args.preset})")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {"scene": str(args.scene), "preset": args.preset, "rows": rows, "seconds": total}
        report["style_scale"] = style_scale
        report["triplanar_width"] = tri_width
        report["detector_proof"] = proof
        args.json.write_text(json.dumps(report, indent=2, default=_plain) + "\n", encoding="utf-8")
    return 0 if math.isfinite(total) else 1


def painting_style(path: Path):
    """A painting as the bench counts it: its image and its recorded subjects as figures."""
    from benchmarks.evaluate.painting_subjects import painting_subjects
    from benchmarks.evaluate.planted_styles import PlantedStyle
    from styletex_usd.io.images import read_image_rgb

    return PlantedStyle(
        name=path.stem,
        image=read_image_rgb(path),
        figures=painting_subjects(path),
        field="painting",
        description=f"{path.name}, its subjects ({', '.join(s.name for s in painting_subjects(path))})",
    )


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value).__name__)


def write_pictures(args, name: str, planted, rows) -> None:
    """One PNG per planted style: per method and field a row of the style image it was given, the
    whole scene and, per object, the held-out view that shows most of it (as ``bench_quality``)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_quality as bq

    from benchmarks.evaluate.pictures import grid, on_background
    from styletex_usd.io.images import write_texture
    from styletex_usd.parallel import one_thread

    view_args = argparse.Namespace(
        views=2, view_size=192, seed=args.seed, supersample=2, picture_size=args.picture_size
    )
    cache = bq.ViewCache(view_args)
    picture_rows, names = [], ["style", "scene"]
    with one_thread():
        for label, image, textured in rows:
            scene = cache.scene_view(textured)
            largest = [max(cache.object_views(t), key=lambda v: int(v.mask.sum())) for t in textured]
            tiles = [image, on_background(scene.image, scene.mask)] + [on_background(v.image, v.mask) for v in largest]
            names = max(names, ["style", "scene"] + [t.mesh.name for t in textured], key=len)
            picture_rows.append((label, tiles))
        title = f"{name}: {planted.description} (preset {args.preset})"
        write_texture(args.pictures / f"{name}.png", grid(picture_rows, names, args.picture_size, title=title), "png")


if __name__ == "__main__":
    raise SystemExit(main())
