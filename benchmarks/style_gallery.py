"""Per style, one picture: the style image beside the example scene textured with it, rendered by
Blender (its own USD importer, Cycles on the CPU), as an artist opening the output would see it.

    python benchmarks/style_gallery.py --out docs/img [--styles ink,mosaic,...,sun_house] [--preset preview]
        [--scene SCENE] [--content-guide none|albedo|shading] [--suffix -blockout] [--before]
        [--colors objects,painting]

Styles are the benchmark's (``evaluate/procedural_styles.py``), the planted paintings with a subject
(``evaluate/planted_styles.py``: what they show once must not appear on the props) or image paths.
Needs ``.venv-blender`` (the README's test command makes it) or ``--blender PYTHON``. Each style is
one `styletex-usd stylize` run (kept in ``--workdir``, so a rerun resumes), then one render; the
picture is ``OUT/<style><suffix>.png``: the style image on the left, the render on the right, one
height. ``--before`` adds the scene as it was (its own materials) between them; ``--colors`` with
several modes (``objects,painting``) paints the scene once per mode and shows them side by side.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package
SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"


def style_image_of(name: str) -> np.ndarray:
    from benchmarks.evaluate.planted_styles import PLANTED_NAMES, planted_style
    from benchmarks.evaluate.procedural_styles import style_image
    from styletex_usd.io.images import read_image_rgb

    if Path(name).is_file():  # a painting or any image of the user's
        return read_image_rgb(Path(name))
    return planted_style(name).image if name in PLANTED_NAMES else style_image(name)


def render(args, layer: str, path: Path) -> float:
    started = time.perf_counter()
    command = [str(args.blender), str(ROOT / "benchmarks" / "blender_render.py"), layer, str(path)]
    command += ["--size", str(args.size * 2), "--samples", str(args.samples)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        print(done.stdout[-2000:], done.stderr[-2000:], file=sys.stderr)
        raise SystemExit(1)
    return time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    from benchmarks.evaluate.procedural_styles import STYLE_NAMES, style_content
    from styletex_usd.io.images import read_image_rgb, write_texture
    from styletex_usd.preview import fit_height
    from styletex_usd.run import StylizeOptions, stylize

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    parser.add_argument("--styles", default=",".join(STYLE_NAMES))
    parser.add_argument("--preset", default="default")
    parser.add_argument("--scene", type=Path, default=SCENE)
    parser.add_argument("--content-guide", default=None, help="as stylize's --content-guide (default: the preset's)")
    parser.add_argument("--suffix", default="", help="appended to each picture's name")
    parser.add_argument("--colors", default="", help="as stylize's --colors; several, comma-separated, side by side")
    parser.add_argument("--before", action="store_true", help="also show the scene as it was, rendered")
    parser.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "styletex-gallery")
    parser.add_argument("--blender", type=Path, default=ROOT / ".venv-blender" / "bin" / "python")
    parser.add_argument("--size", type=int, default=360, help="picture height, pixels")
    parser.add_argument("--samples", type=int, default=16)
    args = parser.parse_args(argv)

    args.out.mkdir(parents=True, exist_ok=True)
    gap = np.full((args.size, 8, 3), 1.0, np.float32)
    before = None
    if args.before:
        path = args.workdir / f"{args.scene.stem}{args.suffix}-before.png"
        render(args, str(args.scene), path)
        before = fit_height(read_image_rgb(path), args.size)
    print(f"{'style':<18} {'stylize s':>9} {'render s':>8}  picture")
    for entry in args.styles.split(","):
        style = style_image_of(entry)
        name = Path(entry).stem if Path(entry).is_file() else entry
        style_path = args.workdir / "styles" / f"{name}.png"
        write_texture(style_path, style, "png")
        parts = [fit_height(style, args.size), gap] + ([before, gap] if before is not None else [])
        painted = rendered = 0.0
        for colors in args.colors.split(",") if args.colors else [None]:
            label = f"{args.suffix}-{colors}" if colors else args.suffix
            started = time.perf_counter()
            summary = stylize(
                StylizeOptions(
                    scene=args.scene,
                    output_dir=args.workdir / f"{name}{label}",
                    style=style_path,
                    style_content=style_content(name),
                    preset=args.preset,
                    content_guide=args.content_guide,
                    colors=colors,
                )
            )
            painted += time.perf_counter() - started
            shot = args.workdir / f"{name}{label}-render.png"
            rendered += render(args, summary.output_layer, shot)
            parts += [fit_height(read_image_rgb(shot), args.size), gap]
        parts = parts[:-1]
        path = args.out / f"{name}{args.suffix}.png"
        write_texture(path, np.concatenate(parts, axis=1), "png")
        print(f"{name:<18} {painted:>9.1f} {rendered:>8.1f}  {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
