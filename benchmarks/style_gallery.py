"""Per style, one picture: the style image beside the example scene textured with it, rendered by
Blender (its own USD importer, Cycles on the CPU), as an artist opening the output would see it.

    python benchmarks/style_gallery.py --out docs/img [--styles ink,mosaic,...] [--preset preview]

Needs ``.venv-blender`` (the README's test command makes it) or ``--blender PYTHON``. Each style is
one `styletex-usd stylize` run (kept in ``--workdir``, so a rerun resumes), then one render; the
picture is ``OUT/<style>.png``: the style image on the left, the render on the right, one height.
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
SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"


def main(argv: list[str] | None = None) -> int:
    from styletex_usd.evaluate.procedural_styles import STYLE_NAMES, style_content, style_image
    from styletex_usd.io.images import write_texture
    from styletex_usd.preview import fit_height
    from styletex_usd.run import StylizeOptions, stylize

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    parser.add_argument("--styles", default=",".join(STYLE_NAMES))
    parser.add_argument("--preset", default="default")
    parser.add_argument("--scene", type=Path, default=SCENE)
    parser.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "styletex-gallery")
    parser.add_argument("--blender", type=Path, default=ROOT / ".venv-blender" / "bin" / "python")
    parser.add_argument("--size", type=int, default=360, help="picture height, pixels")
    parser.add_argument("--samples", type=int, default=16)
    args = parser.parse_args(argv)

    args.out.mkdir(parents=True, exist_ok=True)
    print(f"{'style':<10} {'stylize s':>9} {'render s':>8}  picture")
    for name in args.styles.split(","):
        style = style_image(name)
        style_path = args.workdir / "styles" / f"{name}.png"
        write_texture(style_path, style, "png")
        started = time.perf_counter()
        summary = stylize(
            StylizeOptions(
                scene=args.scene,
                output_dir=args.workdir / name,
                style=style_path,
                style_content=style_content(name),
                preset=args.preset,
            )
        )
        painted = time.perf_counter() - started
        render = args.workdir / f"{name}-render.png"
        started = time.perf_counter()
        command = [
            str(args.blender),
            str(ROOT / "benchmarks" / "blender_render.py"),
            summary.output_layer,
            str(render),
        ]
        command += ["--size", str(args.size * 2), "--samples", str(args.samples)]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            print(done.stdout[-2000:], done.stderr[-2000:], file=sys.stderr)
            return 1
        rendered = time.perf_counter() - started
        from styletex_usd.io.images import read_image_rgb

        view = fit_height(read_image_rgb(render), args.size)
        gap = np.full((args.size, 8, 3), 1.0, np.float32)
        picture = np.concatenate([fit_height(style, args.size), gap, view], axis=1)
        path = args.out / f"{name}.png"
        write_texture(path, picture, "png")
        print(f"{name:<10} {painted:>9.1f} {rendered:>8.1f}  {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
