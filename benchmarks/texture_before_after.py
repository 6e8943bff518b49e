"""One object's texture painted with two presets, side by side with the style image.

    python benchmarks/texture_before_after.py --style PAINTING.jpg --object Barrel \
        --before PRESET_OR_KEY=VALUE,... [--preset default] [--out docs/img/barrel-STYLE.png]

``--before`` is a preset name or path, or ``key=value`` pairs applied to ``[guidance.quilting]`` of
``--preset`` (for example ``brushwork=false,coverage=0``: the painter that copies blocks as
painted). Both runs go through ``run.stylize`` on the example scene (kept in ``--workdir``, so a
rerun resumes); the picture is the style image, then the object's texture before and after, one height.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"


def derived_preset(preset: str, overrides: str, folder: Path) -> str:
    """A preset file: ``preset`` with ``key=value`` overrides in its quilting table."""
    import tomllib

    from styletex_usd.config import PIPELINES_DIR

    path = Path(preset) if preset.endswith(".toml") else PIPELINES_DIR / f"{preset}.toml"
    text = path.read_text()
    data = tomllib.loads(text)
    table = data.setdefault("guidance", {}).setdefault("quilting", {})
    for pair in overrides.split(","):
        key, value = pair.split("=", 1)
        table[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
    data["name"] = f"{data.get('name', 'preset')}-before"
    lines = []

    def emit(prefix: str, mapping: dict) -> None:
        plain = {k: v for k, v in mapping.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        for key, value in plain.items():
            lines.append(f"{key} = {_toml(value)}")
        for key, value in mapping.items():
            if isinstance(value, dict):
                emit(f"{prefix}.{key}" if prefix else key, value)

    emit("", data)
    path = folder / "before.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def texture_of(summary, name: str) -> np.ndarray:
    from styletex_usd.io.images import read_image_rgb

    for result in summary.objects:
        if result.prim.rsplit("/", 1)[-1] == name and result.texture:
            return read_image_rgb(Path(result.texture[0]))
    raise SystemExit(f"no textured object named {name!r} in {summary.output_layer}")


def main(argv: list[str] | None = None) -> int:
    from styletex_usd.io.images import read_image_rgb, write_texture
    from styletex_usd.preview import fit_height
    from styletex_usd.run import StylizeOptions, stylize

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--style", type=Path, required=True)
    parser.add_argument("--object", default="Barrel", help="the prim name of the object to show")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--before", default="brushwork=false,coverage=0")
    parser.add_argument("--scene", type=Path, default=SCENE)
    parser.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "styletex-before-after")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--size", type=int, default=360)
    args = parser.parse_args(argv)

    before = args.before
    if "=" in before:
        before = derived_preset(args.preset, before, args.workdir / args.style.stem)
    parts = [fit_height(read_image_rgb(args.style), args.size)]
    for label, preset in (("before", before), ("after", args.preset)):
        summary = stylize(
            StylizeOptions(
                scene=args.scene, output_dir=args.workdir / args.style.stem / label, style=args.style, preset=preset
            )
        )
        parts += [np.ones((args.size, 8, 3), np.float32), fit_height(texture_of(summary, args.object), args.size)]
    out = args.out or ROOT / "docs" / "img" / f"{args.object.lower()}-{args.style.stem}.png"
    write_texture(out, np.concatenate(parts, axis=1), "png")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
