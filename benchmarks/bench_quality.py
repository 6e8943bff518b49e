"""Quality benchmark: how well each texturing method carries a style image's structure (a benchmark,
not a test; weights-free, runs on a CPU).

    python benchmarks/bench_quality.py [--styles ink,mosaic,impasto,strokes,tiles,hatching]
        [--methods default,sliced-wasserstein,pasted,triplanar] [--preset preview] [--views 4]
        [--workdir out/bench_quality] [--json PATH] [--pictures DIR]

For every style and method the scene's objects are textured (``default``: the preset's guidance
through the real ``stylize`` call; ``sliced-wasserstein``: the same preset with the embedded
guidance; ``pasted``: the style image through each object's UVs; ``triplanar``: a world-space
triplanar projection at one scene scale), rendered albedo-only from held-out cameras, and measured
against the style (``benchmarks/evaluate/measures.py``; docs/quality.md). Lower is better in every
column. Per style, ``default / pasted`` gives the ratio of the default method to the pasted style on
the structure measures (patch, orientation, gradient): "within 1.5x of pasted" is the bar for a
method that keeps the style's marks.

Stylize runs are kept under ``--workdir`` (one folder per style and resolved configuration), so a
rerun resumes them; methods that resolve to the same configuration share one run.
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
DEFAULT_STYLES = "ink,mosaic,impasto,strokes,tiles,hatching,dots,dry_brush,woodcut"
MEASURES = ("patch", "orient", "gradient", "palette", "seam", "ghost", "repeat")
STRUCTURE = ("patch", "orient", "gradient")


def parse_args(argv: list[str]) -> argparse.Namespace:
    from benchmarks.evaluate.methods import METHODS

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--preset", default="preview")
    parser.add_argument("--styles", default=DEFAULT_STYLES, help="style names (or image paths), comma-separated")
    parser.add_argument("--methods", default="default,previous,pasted,triplanar", help=f"of {', '.join(METHODS)}")
    parser.add_argument("--views", type=int, default=4, help="held-out views per object")
    parser.add_argument("--view-size", type=int, default=256, help="pixels of a held-out view's side")
    parser.add_argument("--supersample", type=int, default=2, help="rays per view pixel along each axis")
    parser.add_argument("--style-size", type=int, default=512, help="pixels of a procedural style's side")
    parser.add_argument("--resolution", type=int, default=None, help="bake resolution (default: the preset's)")
    parser.add_argument("--iterations", type=int, default=None, help="stylize iterations (default: the preset's)")
    parser.add_argument("--workers", type=int, default=None, help="stylize worker processes (default: the cores)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--measures",
        default="held-out,painted",
        help="held-out: the measures of held-out views (and the pictures); painted: vocabulary, lattice and reuse"
        " in orthographic views at the painted scale (the looks table always)",
    )
    parser.add_argument(
        "--paintings", type=Path, default=None, help="also every painting with recorded subjects in this folder"
    )
    parser.add_argument(
        "--assets",
        action="store_true",
        help="instead of --scene: the asset scenes (a painted head; blocks, cut-out cards and a MaterialX prop),"
        " written under WORKDIR/assets, measured for features, colours and cut-outs (docs/quality.md)",
    )
    parser.add_argument("--workdir", type=Path, default=ROOT / "out" / "bench_quality")
    parser.add_argument("--json", type=Path, default=None, help="write every number here")
    parser.add_argument("--pictures", type=Path, default=None, help="one PNG per style into this folder")
    parser.add_argument("--picture-size", type=int, default=160, help="pixels of a picture tile's side")
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME:KEY=VALUE,...",
        help="one more method: the preset with [guidance.quilting] options changed (for tuning)",
    )
    args = parser.parse_args(argv)
    args.variants = {}
    for spec in args.variant:
        name, _, changes = spec.partition(":")
        values = {}
        for item in filter(None, changes.split(",")):
            key, _, value = item.partition("=")
            values[key] = json.loads(value) if value not in ("none", "albedo", "shading") else value
        args.variants[name] = {"quilting": values}
    from benchmarks.evaluate.painting_subjects import PAINTING_SUBJECTS

    args.styles = [s for s in args.styles.split(",") if s]
    if args.paintings is not None:
        args.styles += [str(args.paintings / n) for n in PAINTING_SUBJECTS if (args.paintings / n).is_file()]
    args.measures = {m for m in args.measures.split(",") if m}
    if args.measures - {"held-out", "painted"}:
        parser.error("--measures: choose from held-out, painted")
    args.methods = [m for m in args.methods.split(",") if m]
    args.methods += [v for v in args.variants if v not in args.methods]
    unknown = sorted(set(args.methods) - set(METHODS) - set(args.variants))
    if unknown:
        parser.error(f"--methods: unknown {', '.join(unknown)}; choose from {', '.join(METHODS)}")
    return args


def style_file(name: str, workdir: Path, size: int, seed: int) -> Path:
    """The style as an image file stylize can read: a bundled or given file as is, a procedural
    style written once as PNG (what the measures read back is exactly what stylize saw)."""
    from benchmarks.evaluate.procedural_styles import BUNDLED, BUNDLED_DIR, GENERATORS, style_image
    from styletex_usd.io.images import write_texture

    if name in BUNDLED:
        return BUNDLED_DIR / f"{name}.png"
    if name not in GENERATORS:
        path = Path(name)
        if not path.is_file():
            raise SystemExit(f"--styles: {name!r} is neither a known style nor an image file")
        return path
    path = workdir / "styles" / f"{name}-{size}-seed{seed}.png"
    if not path.is_file():
        write_texture(path, style_image(name, size=size, seed=seed), "png")
    return path


def texture_method(method: str, args, meshes, style: np.ndarray, style_path: Path, content: str, folder: Path, cache):
    """Every object's result for one method (a stylize run, or textures written here)."""
    from benchmarks.evaluate import methods as M

    overrides = dict(resolution=args.resolution, iterations=args.iterations)
    if method in M.STYLIZE_METHODS or method in args.variants:
        guidance = M.STYLIZE_METHODS.get(method)
        if method in args.variants:
            preset = str(M.derived_preset(args.preset, args.variants[method], args.workdir, method))
        else:
            preset = M.method_preset(method, args.preset, args.workdir)
        out = M.stylize_folder(folder, preset, guidance, **overrides)
        if out not in cache:  # another method resolved to the same configuration: its run is this one
            cache[out] = M.run_stylize(
                args.scene,
                style_path,
                content,
                out,
                preset=preset,
                guidance=guidance,
                seed=args.seed,
                workers=args.workers,
                **overrides,
            )
        return cache[out]
    config = M.stylize_config(args.preset, None, **overrides)
    out = folder / method
    if method == "pasted":
        return M.write_pasted(meshes, style, out, config.bake.resolution)
    return M.write_triplanar(
        meshes, style, out, config.bake.resolution, config.bake.padding, M.triplanar_width(meshes)
    )


class ViewCache:
    """Held-out view geometry, cast once per object (and once for the whole scene) and shaded with
    each method's texture: every method has the same meshes, so the same hits."""

    def __init__(self, args) -> None:
        self.args = args
        self.objects: dict[str, list] = {}
        self.scene = None

    def object_views(self, textured) -> list:
        from benchmarks.evaluate.views import cast_views, held_out_cameras, shade

        mesh = textured.mesh
        if mesh.prim_path not in self.objects:
            cameras = held_out_cameras(mesh, self.args.views, self.args.view_size, seed=self.args.seed)
            self.objects[mesh.prim_path] = cast_views([mesh], cameras, supersample=self.args.supersample)
        return [shade(g, [mesh.uv.corners], [textured.texture]) for g in self.objects[mesh.prim_path]]

    def scene_view(self, textured):
        from benchmarks.evaluate.views import cast_views, scene_camera, shade

        meshes = [t.mesh for t in textured]
        key = tuple(m.prim_path for m in meshes)
        if self.scene is None or self.scene[0] != key:
            camera = scene_camera(meshes, 2 * self.args.picture_size)
            self.scene = (key, cast_views(meshes, [camera], supersample=2)[0])
        return shade(self.scene[1], [m.uv.corners for m in meshes], [t.texture for t in textured])


def measure(textured, style: np.ndarray, args, cache: ViewCache) -> tuple[dict[str, float], list, list[float]]:
    """The measures of one method's objects (each object's views measured at the style scale they
    show, then the mean over objects), their views and their matched style scales, per object.

    Per object, because every object fills its views: at one world scale a small object shows the
    style's marks larger than a big one does, so no single scale fits all of them."""
    from benchmarks.evaluate import measures as ms
    from benchmarks.evaluate.imageops import rescale
    from styletex_usd.parallel import one_thread

    seed = args.seed
    per_object, values, scales = [], {m: [] for m in MEASURES}, []
    # One thread: numpy's BLAS and torch spinning two threads each against the other processes of a
    # shared 2-core machine measured several times slower.
    with one_thread():
        for t in textured:
            views = cache.object_views(t)
            per_object.append(views)
            images, masks = [v.image for v in views], [v.mask for v in views]
            scale, patch = ms.match_style_scale(images, masks, style, seed=seed)
            ref = rescale(style, scale)
            scales.append(scale)
            values["patch"].append(patch)
            values["orient"].append(ms.orientation_gap(images, masks, ref))
            values["gradient"].append(ms.gradient_distance(images, masks, ref, seed=seed))
            values["palette"].append(ms.palette_distance(images, masks, style, seed=seed))
            values["seam"].append(ms.seam_score(t.mesh, t.texture))
            values["ghost"].append(ms.ghosting(images, masks, ref))
            values["repeat"].append(ms.repetition(images, masks, ref, seed=seed))
    means = {m: float(np.nanmean(v)) if v else math.nan for m, v in values.items()}
    return means, per_object, scales


class Looks:
    """Each object's old albedo (``scene.base_color``), read once, and the looks measures of a
    method's textures against it (``evaluate/looks.py``)."""

    def __init__(self, scene: Path, meshes) -> None:
        from styletex_usd.run import choose_style_scale
        from styletex_usd.scene.base_color import read_base_color
        from styletex_usd.scene.extract import scan_stage
        from styletex_usd.scene.stage_io import open_stage

        stage = open_stage(scene)
        self.style_scale, _ = choose_style_scale(scan_stage(stage).objects, None)
        self.bases = {m.prim_path: read_base_color(stage, m) for m in meshes}

    def measure(self, textured, seed: int) -> dict:
        from benchmarks.evaluate.looks import object_look, rank_correlation

        looks = [
            object_look(t.mesh, self.bases.get(t.mesh.prim_path), t.texture, radius=self.style_scale / 8, seed=seed)
            for t in textured
        ]
        return {
            "rank": rank_correlation([o.old for o in looks], [o.new for o in looks]),
            "inside": {o.prim: o.inside for o in looks if o.inside is not None},
            "structure": {o.prim: o.structure for o in looks if o.structure is not None},
            "objects": {o.prim: {"old": o.old, "new": o.new} for o in looks},
        }


def format_looks(rows: list[dict]) -> str:
    inside = sorted({p for r in rows for p in r["looks"]["inside"]})
    names = [p.rsplit("/", 1)[-1] for p in inside]
    head = f"{'style':10s} {'method':19s} {'rank':>6s} " + " ".join(f"{n:>9s}" for n in names)
    lines = ["each object keeps its look (rank: across objects >= 0.8; per object with two looks: >= 0.5)", head]
    for r in rows:
        cells = " ".join(f"{r['looks']['inside'].get(p, math.nan):9.2f}" for p in inside)
        lines.append(f"{r['style']:10s} {r['method']:19s} {r['looks']['rank']:6.2f} {cells}")
    lines += ["", "structure: old and new lightness correlated over each varying prop's surface (>= 0.5)", head]
    for r in rows:
        cells = " ".join(f"{r['looks']['structure'].get(p, math.nan):9.2f}" for p in inside)
        lines.append(f"{r['style']:10s} {r['method']:19s} {'':6s} {cells}")
    return "\n".join(lines)


def write_picture(path: Path, title: str, style: np.ndarray, rows: list[tuple], cache: ViewCache, size: int) -> None:
    """One PNG: per method a row of the style image, the whole scene and a view of each object."""
    from benchmarks.evaluate.pictures import grid, on_background
    from styletex_usd.io.images import write_texture
    from styletex_usd.parallel import one_thread

    picture_rows, names = [], ["style"]
    with one_thread():
        for method, textured, per_object in rows:
            tiles = [style]
            if textured:
                scene = cache.scene_view(textured)
                tiles.append(on_background(scene.image, scene.mask))
                # Per object the held-out view that shows most of it (a random orbit can look at a
                # flat sign edge-on); the measures use them all.
                largest = [max(views, key=lambda v: int(v.mask.sum())) for views in per_object if views]
                tiles += [on_background(v.image, v.mask) for v in largest]
                names = max(names, ["style", "scene"] + [t.mesh.name for t in textured], key=len)
            picture_rows.append((method, tiles))
        image = grid(picture_rows, names, size, title=title)
    write_texture(path, image, "png")


def format_table(rows: list[dict], ratios: dict[str, dict[str, float]]) -> str:
    head = f"{'style':10s} {'method':19s} " + " ".join(f"{m:>8s}" for m in MEASURES) + f" {'scale':>6s} {'tex s':>6s}"
    lines = [head, "-" * len(head)]
    for row in rows:
        cells = " ".join(f"{row[m]:8.4f}" for m in MEASURES)
        lines.append(
            f"{row['style']:10s} {row['method']:19s} {cells} {row['style_scale']:6.3f} {row['texture_s']:6.1f}"
        )
    if ratios:
        lines += ["", "default / pasted on the structure measures (within 1.5x: <= 1.5)"]
        for style, ratio in ratios.items():
            cells = "  ".join(f"{m} {ratio[m]:.2f}" for m in STRUCTURE)
            verdict = "yes" if all(ratio[m] <= 1.5 for m in STRUCTURE) else "no"
            lines.append(f"{style:10s} {cells}  within 1.5x: {verdict}")
    return "\n".join(lines)


def painted_bench(args, style: np.ndarray, style_path: Path, looks, meshes):
    """The painted-scale measures of one style (``evaluate/painted.py``)."""
    from benchmarks.evaluate import methods as M
    from benchmarks.evaluate.painted import PaintedBench

    config = M.stylize_config(args.preset, None, resolution=args.resolution, iterations=args.iterations)
    return PaintedBench(
        style,
        style_path,
        style_scale=looks.style_scale,
        triplanar_width=M.triplanar_width(meshes),
        quilting=config.guidance_options.get("quilting", {}),
    )


def painted_table(style: str, painted, by_method: dict[str, dict]) -> list[dict]:
    """The style's rows of the painted-scale table: the painting's own, the projection, each method."""
    from benchmarks.evaluate.painted import painted_ratios

    reference = painted.reference()
    own = dict(style=style, method="painting", scene=reference["scene"], peak_max=reference["peak"])
    own.update(reuse_max=reference["reuse"], large_evenness_min=math.nan, reference=reference)
    ratios = painted_ratios(by_method, reference)
    rows = [own] + ([by_method["projection"]] if "projection" in by_method else [])
    for method, row in by_method.items():
        if method != "projection":
            rows.append({**row, "ratios": ratios.get(method, {})})
    return rows


def format_seconds(rows: list[dict]) -> str:
    """Seconds per measure and method, summed over styles."""
    totals: dict[str, dict[str, float]] = {}
    for r in rows:
        t = totals.setdefault(r["method"], {})
        t["held-out"] = t.get("held-out", 0.0) + r["measure_s"]
        t["looks"] = t.get("looks", 0.0) + r.get("looks_s", 0.0)
        for k, v in r.get("painted_s", {}).items():
            t[k] = t.get(k, 0.0) + v
    lines = ["\nseconds per measure (all styles): " + ", ".join(totals and next(iter(totals.values())).keys())]
    for method, t in totals.items():
        lines.append(f"{method:19s} " + "  ".join(f"{k} {v:.1f}" for k, v in t.items()))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.evaluate import methods as M
    from benchmarks.evaluate.procedural_styles import style_content
    from styletex_usd.io.images import read_image_rgb

    args = parse_args(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()
    args.workdir.mkdir(parents=True, exist_ok=True)
    if args.assets:
        return assets_main(args, started)
    meshes = M.scene_meshes(args.scene)
    if not meshes:
        raise SystemExit(f"{args.scene}: no mesh to texture")
    rows, ratios, against, painted_rows = [], {}, {}, []
    views = ViewCache(args)
    looks = Looks(args.scene, meshes)
    for style_name in args.styles:
        style_path = style_file(style_name, args.workdir, args.style_size, args.seed)
        style = read_image_rgb(style_path)
        folder = args.workdir / Path(style_name).stem
        cache: dict = {}
        picture = []
        painted = painted_bench(args, style, style_path, looks, meshes) if "painted" in args.measures else None
        painted_style: dict[str, dict] = {}
        for method in args.methods:
            t0 = time.perf_counter()
            results = texture_method(method, args, meshes, style, style_path, style_content(style_name), folder, cache)
            textured = M.load_textured(meshes, results)
            t1 = time.perf_counter()
            if "held-out" in args.measures:
                values, per_object, scales = measure(textured, style, args, views)
            else:
                values, per_object, scales = dict.fromkeys(MEASURES, math.nan), [], [math.nan] * len(textured)
            t2 = time.perf_counter()
            if painted is not None:
                stem = Path(style_name).stem
                painted_style[method] = dict(style=stem, method=method, **painted.measure(method, textured))
                if "projection" not in painted_style and method in ("default", args.methods[-1]):
                    p = painted.measure("projection", textured, projected=True)
                    painted_style["projection"] = dict(style=stem, method="projection", **p)
            failed = [r.prim for r in results if r.status != "ok"]
            scale = float(np.median(scales)) if scales else math.nan
            row = dict(style=style_name, method=method, **values, style_scale=scale, objects=len(textured))
            row["object_scales"] = {t.mesh.prim_path: s for t, s in zip(textured, scales, strict=True)}
            row.update(texture_s=t1 - t0, measure_s=t2 - t1, failed=failed)
            t3 = time.perf_counter()
            row["looks"] = looks.measure(textured, args.seed)
            row["looks_s"] = time.perf_counter() - t3
            if method in painted_style:
                row["painted_s"] = painted_style[method]["seconds"]
            rows.append(row)
            picture.append((method, textured, per_object))
            print(
                f"{style_name} / {method}: textured in {t1 - t0:.1f} s, measured in {t2 - t1:.1f} s", file=sys.stderr
            )
        if painted is not None:
            painted_rows += painted_table(Path(style_name).stem, painted, painted_style)
        by_method = {r["method"]: r for r in rows if r["style"] == style_name}
        if "default" in by_method and "pasted" in by_method:
            ratios[style_name] = {m: by_method["default"][m] / max(by_method["pasted"][m], 1e-9) for m in STRUCTURE}
        if "default" in by_method and "previous" in by_method:
            d, p = by_method["default"], by_method["previous"]
            against[style_name] = {m: d[m] / p[m] if p[m] > 0 else (1.0 if d[m] <= 0 else math.inf) for m in MEASURES}
        if args.pictures is not None:
            title = f"{style_name}: held-out views, albedo only (preset {args.preset})"
            write_picture(
                args.pictures / f"{Path(style_name).stem}.png", title, style, picture, views, args.picture_size
            )
    print(format_table(rows, ratios))
    if against:
        print("\ndefault / previous (the painter before the subject guard and the look guide), every measure:")
        print(f"{'style':10s} " + " ".join(f"{m:>8s}" for m in MEASURES))
        for style, ratio in against.items():
            print(f"{style:10s} " + " ".join(f"{ratio[m]:8.2f}" for m in MEASURES))
    if painted_rows:
        from benchmarks.evaluate.painted import format_objects, format_painted

        print()
        print(format_painted(painted_rows))
        print()
        print(format_objects(painted_rows))
    print()
    print(format_looks(rows))
    print(format_seconds(rows))
    total = time.perf_counter() - started
    print(f"\n{len(rows)} style x method rows in {total:.1f} s (preset {args.preset}, {args.views} views per object)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {
            "scene": str(args.scene),
            "preset": args.preset,
            "views": args.views,
            "view_size": args.view_size,
            "rows": rows,
            "default_over_pasted": ratios,
            "default_over_previous": against,
            "painted": painted_rows,
            "seconds": total,
        }
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


# ------------------------------------------------------------------------------------ the asset scenes


class AssetLooks:
    """One asset scene's old looks (``scene.base_color``) and style scale, read once, and the
    features, colours and cut-out measures of a method's textures against them."""

    def __init__(self, scene: Path, meshes) -> None:
        from styletex_usd.run import choose_style_scale
        from styletex_usd.scene.base_color import read_base_color
        from styletex_usd.scene.extract import scan_stage
        from styletex_usd.scene.stage_io import open_stage

        stage = open_stage(scene)
        self.stage = stage
        self.style_scale, _ = choose_style_scale(scan_stage(stage).objects, None)
        self.bases = {m.prim_path: read_base_color(stage, m) for m in meshes}

    def old_textured(self, meshes) -> list:
        """Each object as it was, for pictures: its old texture through its own UVs (a flat look
        as a texture of its colour)."""
        from dataclasses import replace

        from benchmarks.evaluate.methods import Textured

        out = []
        for mesh in meshes:
            base = self.bases.get(mesh.prim_path)
            if base is not None and base.texture is not None and base.texture_uv is not None:
                texture = base.texture.copy()
                if base.alpha is not None:  # a cut-out's hidden texels white, as the views have no alpha
                    texture[base.alpha < max(base.opacity_threshold, 0.5)] = 1.0
                mesh = replace(mesh, uv=replace(mesh.uv, corners=base.texture_uv))
            else:
                colour = OLD_GREY if base is None else base.color_at(np.zeros(1), np.zeros((1, 2)))[0]
                texture = np.broadcast_to(np.asarray(colour, np.float32), (4, 4, 3)).copy()
            out.append(Textured(mesh=mesh, texture=texture, result=None))
        return out

    def keeps_old_opacity(self, texture: Path, prim: str) -> bool:
        """Whether a stylize run's output layer (beside ``texture``'s ``objects/`` folder) binds
        ``prim`` a material whose opacity still reads the old material's texture through the old
        primvar (the new texture carries no alpha): then the old silhouette is the new one."""
        from pxr import Usd

        run = texture.parents[2]
        layers = sorted(run.glob("*.styletex.usd*"))
        if not layers:
            return False  # a reference method: no material, its texture is all there is
        stage = Usd.Stage.Open(str(layers[0]))
        old, new = (_opacity_texture(s, prim) for s in (self.stage, stage))
        return old is not None and old == new

    def measure(self, textured, seed: int) -> dict:
        from benchmarks.evaluate.colours import colour_rank, hue_kept, object_colour
        from benchmarks.evaluate.features import cutout_iou, object_features
        from styletex_usd.io.images import read_image_alpha
        from styletex_usd.parallel import one_thread

        objects, colours, cutouts = {}, [], {}
        with one_thread():
            for t in textured:
                base = self.bases.get(t.mesh.prim_path)
                f = object_features(t.mesh, base, t.texture, style_scale=self.style_scale, seed=seed)
                c = object_colour(t.mesh, base, t.texture, seed=seed)
                colours.append(c)
                objects[t.mesh.prim_path] = dict(
                    agreement=f.agreement,
                    structure=f.structure,
                    feature_points=f.feature_points,
                    points=f.points,
                    old_lab=c.old,
                    new_lab=c.new,
                    old_chroma=c.old_chroma,
                    hue_shift=c.hue_shift,
                )
                if base is not None and base.alpha is not None:
                    png = next((Path(p) for p in t.result.texture if Path(p).suffix == ".png"), None)
                    if png is not None and self.keeps_old_opacity(png, t.mesh.prim_path):
                        cutouts[t.mesh.prim_path] = 1.0  # the new material's opacity reads the old texture
                        continue
                    alpha = read_image_alpha(png) if png is not None else None
                    cutouts[t.mesh.prim_path] = cutout_iou(t.mesh, base, alpha, seed=seed)
        share, kept, saturated = hue_kept(colours)
        agreements = [o["agreement"] for o in objects.values() if o["agreement"] is not None]
        structures = [o["structure"] for o in objects.values() if o["structure"] is not None]
        face = objects.get(ASSET_FACE, {})
        return dict(
            agreement=float(np.median(agreements)) if agreements else math.nan,
            structure=float(np.median(structures)) if structures else math.nan,
            face_agreement=_number(face.get("agreement")),
            face_structure=_number(face.get("structure")),
            hue_kept=_number(share),
            hue_kept_of=[kept, saturated],
            colour_rank=colour_rank(colours),
            cutout_iou=cutouts,
            cutout_iou_min=min(cutouts.values()) if cutouts else math.nan,
            per_object=objects,
        )


def _opacity_texture(stage, prim: str) -> tuple | None:
    """(resolved file, primvar name, primvar values) of the UsdUVTexture whose alpha the bound
    UsdPreviewSurface's opacity reads on ``prim``, or None."""
    from pxr import UsdGeom, UsdShade

    material, _ = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath(prim)).ComputeBoundMaterial()
    if not material:
        return None
    surface = material.ComputeSurfaceSource()[0]
    opacity = surface.GetInput("opacity") if surface else None
    sources = opacity.GetConnectedSources()[0] if opacity else []
    if not sources:
        return None
    texture = UsdShade.Shader(sources[0].source.GetPrim())
    file, st = texture.GetInput("file"), texture.GetInput("st")
    readers = st.GetConnectedSources()[0] if st else []
    if not file or not readers:
        return None
    varname = UsdShade.Shader(readers[0].source.GetPrim()).GetInput("varname").Get()
    primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(prim)).GetPrimvar(str(varname))
    values = tuple(map(tuple, primvar.Get())) if primvar else None
    return file.Get().resolvedPath, str(varname), values


ASSET_FACE = "/World/Head"
OLD_GREY = (0.5, 0.5, 0.5)  # the painted face of the character scene


def _number(value) -> float:
    return math.nan if value is None else float(value)


def format_assets(scene: str, rows: list[dict]) -> str:
    """One scene's table: per style and method the median agreement and structure over objects, the
    face's, the hue kept share, the colour rank and the lowest cut-out IoU."""
    cells = ("agreement", "structure", "face_agreement", "face_structure", "hue_kept", "colour_rank", "cutout_iou_min")
    names = ("agree", "struct", "face agr", "face str", "hue kept", "col rank", "cut IoU")
    head = f"{'style':22s} {'method':12s} " + " ".join(f"{n:>8s}" for n in names)
    lines = [
        f"{scene}: features (agreement >= 0.9, structure >= 0.5), colours (hue kept >= 0.85, rank >= 0.8),"
        " cut-outs (IoU >= 0.9)",
        head,
        "-" * len(head),
    ]
    for r in rows:
        values = " ".join("       -" if not math.isfinite(r[c]) else f"{r[c]:8.2f}" for c in cells)
        lines.append(f"{Path(r['style']).stem[:22]:22s} {r['method']:12s} {values}")
    return "\n".join(lines)


def format_asset_objects(scene: str, rows: list[dict]) -> str:
    """Per object and method: agreement / structure, and the hue shift of a saturated object."""
    prims = list(rows[0]["per_object"]) if rows else []
    lines = [f"{scene}, per object: agreement / structure (hue shift in degrees where saturated)"]
    for r in rows:
        parts = []
        for prim in prims:
            o = r["per_object"].get(prim)
            if o is None:
                continue
            a = "-" if o["agreement"] is None else f"{o['agreement']:.2f}"
            st = "-" if o["structure"] is None else f"{o['structure']:.2f}"
            hue = f" ({o['hue_shift']:.0f})" if o["old_chroma"] >= 15 else ""
            parts.append(f"{prim.rsplit('/', 1)[-1]} {a}/{st}{hue}")
        lines.append(f"{Path(r['style']).stem[:14]:14s} {r['method']:10s} " + ", ".join(parts))
    return "\n".join(lines)


def assets_main(args, started: float) -> int:
    """The asset scenes' bench: per scene, style and method the features, colours and cut-outs."""
    from benchmarks.evaluate import methods as M
    from benchmarks.evaluate.asset_scenes import write_asset_scenes
    from benchmarks.evaluate.procedural_styles import style_content
    from styletex_usd.io.images import read_image_rgb

    scenes = write_asset_scenes(args.workdir / "assets")
    report: dict[str, list[dict]] = {}
    for scene_name, scene in scenes.items():
        meshes = M.scene_meshes(scene)
        looks = AssetLooks(scene, meshes)
        scene_args = argparse.Namespace(**{**vars(args), "scene": scene})
        rows = []
        views = ViewCache(scene_args)
        for style_name in args.styles:
            style_path = style_file(style_name, args.workdir, args.style_size, args.seed)
            style = read_image_rgb(style_path)
            folder = args.workdir / "assets-runs" / scene_name / Path(style_name).stem
            cache: dict = {}
            picture = []
            if args.pictures is not None:
                old = looks.old_textured(meshes)
                picture.append(("old look", old, [views.object_views(t) for t in old]))
            for method in args.methods:
                t0 = time.perf_counter()
                results = texture_method(
                    method, scene_args, meshes, style, style_path, style_content(style_name), folder, cache
                )
                textured = M.load_textured(meshes, results)
                t1 = time.perf_counter()
                row = dict(style=style_name, method=method, style_scale=looks.style_scale, objects=len(textured))
                row.update(looks.measure(textured, args.seed))
                row.update(texture_s=t1 - t0, measure_s=time.perf_counter() - t1)
                row["failed"] = [r.prim for r in results if r.status != "ok"]
                rows.append(row)
                if args.pictures is not None:
                    picture.append((method, textured, [views.object_views(t) for t in textured]))
                print(
                    f"{scene_name} / {style_name} / {method}: textured in {t1 - t0:.1f} s,"
                    f" measured in {row['measure_s']:.1f} s",
                    file=sys.stderr,
                )
            if args.pictures is not None:
                title = f"{scene_name}, {Path(style_name).stem}: held-out views, albedo only (preset {args.preset})"
                path = args.pictures / f"assets-{scene_name}-{Path(style_name).stem}.png"
                write_picture(path, title, style, picture, views, args.picture_size)
        report[scene_name] = rows
        print(format_assets(scene_name, rows))
        print()
        print(format_asset_objects(scene_name, rows))
        print()
    total = time.perf_counter() - started
    print(f"asset scenes in {total:.1f} s (preset {args.preset})")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        out = {"preset": args.preset, "scenes": {k: str(v) for k, v in scenes.items()}, "assets": report}
        out["seconds"] = total
        args.json.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
