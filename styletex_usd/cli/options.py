"""Every command-line option, declared once: the commands share these ``Annotated`` aliases, so the
same option reads the same in every ``--help`` (a test compares them) and parses the same.

A command gives an option its default in its own signature (no default: required). Options whose
values are a closed set show the choices; a value outside them is refused by the library in one
line naming the option and the choices (``--format jpg: choose png, exr, both or tx.``), like every
other usage error. Nothing heavy is imported here: the CLI starts fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..config import guidance_choices
from ..devices import DEVICE_CHOICES
from ..farm import EXECUTORS

#: ``--format`` -> the texture formats written.
FORMATS = {"png": ("png",), "exr": ("exr",), "both": ("png", "exr"), "tx": ("png", "tx")}
#: ``styletex-usd models random --size``.
RANDOM_SIZES = ("tiny", "full")


def choices(names) -> str:
    return "[" + "|".join(names) + "]"


def _shipped_presets() -> list[tuple[str, dict | None]]:
    """(name, TOML table or None when unreadable) of every preset under ``pipelines/``, the default
    preset first; read once (no validation: fast)."""
    global _PRESETS
    if _PRESETS is None:
        import tomllib

        from ..paths import PIPELINES_DIR

        _PRESETS = []
        for path in sorted(PIPELINES_DIR.glob("*.toml"), key=lambda p: (p.stem != "default", p.stem)):
            try:
                _PRESETS.append((path.stem, tomllib.loads(path.read_text(encoding="utf-8"))))
            except (OSError, ValueError):
                _PRESETS.append((path.stem, None))  # reported when it is used, not by --help
    return _PRESETS


_PRESETS: list[tuple[str, dict | None]] | None = None


def preset_values(pick, *, applies=lambda data: True) -> str:
    """What the shipped presets give an option, for its ``--help``: ``the preset's: 1024 (default),
    512 (preview), ...``, one entry per value, the default preset's first. ``pick`` reads the value
    from a preset's TOML table; ``applies`` leaves out presets where the option does nothing."""
    by_value: dict[str, list[str]] = {}
    presets = _shipped_presets()
    for name, data in presets:
        try:
            if data is not None and applies(data):
                by_value.setdefault(str(pick(data)), []).append(name)
        except (KeyError, TypeError, AttributeError):
            continue
    if not by_value:
        return "the preset's"
    if len(by_value) == 1 and len(next(iter(by_value.values()))) == len(presets) > 1:
        return f"the preset's: {next(iter(by_value))} (every preset)"
    return "the preset's: " + ", ".join(f"{value} ({', '.join(users)})" for value, users in by_value.items())


def _preset_format(data) -> str:
    written = tuple(data.get("bake", {}).get("formats", ["png"]))
    return next((flag for flag, formats in FORMATS.items() if formats == written), "+".join(written))


def _quilting(data) -> bool:
    return data.get("guidance", {}).get("name") == "quilting"


def _colors(data) -> str:
    return data["guidance"].get("quilting", {}).get("colors", "objects")


def _content_guide(data) -> str:
    # What the quilting painter's own config falls back to when a preset names none.
    return data["guidance"].get("quilting", {}).get("content_guide", "albedo")


# -- what to read -----------------------------------------------------------------------------------
Scene = Annotated[
    Path, typer.Argument(help="The USD scene (.usd, .usda, .usdc, .usdz); it is only read, never modified.")
]
Style = Annotated[
    list[str],
    typer.Option(
        "--style",
        "-s",
        help="Reference style image; repeat as PATTERN=IMAGE to give prims matching a glob their own.",
    ),
]
StyleContent = Annotated[
    str,
    typer.Option(
        "--style-content",
        help="What the default style image shows (ODCR removes it), e.g. 'a woman with an umbrella'.",
    ),
]
StylePrompt = Annotated[
    str | None,
    typer.Option(
        "--style-prompt",
        help="The {style} words of the prompt.",
        show_default="from the image name, e.g. 'ink style'",
    ),
]
Prompt = Annotated[str, typer.Option("--prompt", help="Prompt template per object: {name} and {style}.")]
Prim = Annotated[list[str], typer.Option("--prim", help="Only prims matching this glob (repeatable).")]
Exclude = Annotated[list[str], typer.Option("--exclude", help="Skip prims matching this glob (repeatable).")]
UV = Annotated[
    str | None,
    typer.Option("--uv", help="UV primvar to use.", show_default="st, then any texCoord2f primvar"),
]
Time = Annotated[
    float | None,
    typer.Option("--time", help="Time code for points and transforms.", show_default="the default time"),
]
Variant = Annotated[
    list[str],
    typer.Option(
        "--variant",
        help=(
            "Compose the scene with this variant selected: SET=NAME on every prim that has the variant set,"
            " PRIM:SET=NAME on one prim (e.g. /World/Chair:model=detailed); repeatable. The output layer"
            " selects the same variants. The input is not modified."
        ),
        show_default="the scene's own selections",
    ),
]

# -- how to run ------------------------------------------------------------------------------------
Preset = Annotated[
    str, typer.Option("--preset", "-p", help="A preset: a name under pipelines/ or the path of a .toml file.")
]
Guidance = Annotated[
    str | None,
    typer.Option(
        "--guidance",
        "-g",
        help="Which guidance styles the textures (the README compares them).",
        metavar=choices(guidance_choices()),
        show_default=preset_values(lambda d: d["guidance"]["name"]),
    ),
]
Resolution = Annotated[
    int | None,
    typer.Option(
        "--resolution",
        "-r",
        help="Texture size in texels.",
        show_default=preset_values(lambda d: d["bake"]["resolution"]),
    ),
]
Iterations = Annotated[
    int | None,
    typer.Option(
        "--iterations",
        "-n",
        help="Optimisation steps per object.",
        show_default=preset_values(lambda d: d["optimize"]["iterations"]),
    ),
]
Format = Annotated[
    str | None,
    typer.Option(
        "--format",
        help="png (8-bit sRGB), exr (half float, linear), both, or tx (png + a tiled, MIP-mapped .tx).",
        metavar=choices(FORMATS),
        show_default=preset_values(_preset_format),
    ),
]
Seed = Annotated[int, typer.Option("--seed", help="Random seed: the same seed gives the same result.")]
Force = Annotated[
    bool,
    typer.Option(
        "--force", help="Redo finished work and overwrite earlier outputs, even files styletex-usd did not write."
    ),
]
Preview = Annotated[bool, typer.Option("--preview", help="Also write PNG contact sheets of the result.")]
Check = Annotated[
    bool,
    typer.Option(
        "--check",
        help=(
            "Compute and write nothing: list each object a run would compute, with why; exit 0 when"
            " every object and the layer are up to date, 1 when not."
        ),
    ),
]
CACHE_HELP = (
    "A folder of finished object results shared by runs into any output folder: looked in before computing,"
    " added to after."
)
Cache = Annotated[
    Path | None,
    typer.Option("--cache", envvar="STYLETEX_CACHE", help=CACHE_HELP, show_default="none"),
]
CacheDir = Annotated[Path, typer.Argument(help="The cache folder (what --cache or $STYLETEX_CACHE names).")]
MaxSize = Annotated[
    str | None,
    typer.Option("--max-size", help="Keep at most this much, least recently used removed first: 20GB, 500MiB."),
]
MaxAge = Annotated[str | None, typer.Option("--max-age", help="Remove entries not used for this long: 30d, 12h, 2w.")]
Usdz = Annotated[
    bool,
    typer.Option(
        "--usdz", help="Also package the styled scene into OUTDIR/<scene>.styletex.usdz (self-contained, PNG)."
    ),
]
Device = Annotated[
    str,
    typer.Option(
        "--device", help="Where the guidance computes (auto: CUDA if present).", metavar=choices(DEVICE_CHOICES)
    ),
]
StyleScale = Annotated[
    float | None,
    typer.Option(
        "--style-scale",
        help=(
            "World-space width, in scene units, that the style image covers on every object, so marks have"
            " one size across the scene (painting guidances)."
        ),
        show_default="the median object size, printed",
    ),
]
TexelDensity = Annotated[
    float | None,
    typer.Option(
        "--texel-density",
        help=(
            "Texels per scene unit on every object (the stage's metersPerUnit converts: 0.01 m units at 8"
            " are 800 per metre); each texture is the power of two that reaches it."
        ),
        show_default="the preset's texel budget shared out by area, printed",
    ),
]
UV_REPACK_CHOICES = ("auto", "never", "always")
UVRepack = Annotated[
    str | None,
    typer.Option(
        "--uv-repack",
        help=(
            "Pack authored UV islands anew into a new UV set (the artist's cuts kept, the authored set"
            " untouched): auto when they use little of their square."
        ),
        metavar=choices(UV_REPACK_CHOICES),
        show_default=preset_values(lambda d: d.get("bake", {}).get("uv_repack", "auto")),
    ),
]
CONTENT_GUIDE_CHOICES = ("none", "albedo", "shading")
ContentGuide = Annotated[
    str | None,
    typer.Option(
        "--content-guide",
        help=(
            "What steers where the style's dark and light marks go (quilting guidance): albedo, the prim's"
            " old look; shading, its geometry lit from a fixed light; none."
        ),
        metavar=choices(CONTENT_GUIDE_CHOICES),
        show_default=preset_values(_content_guide, applies=_quilting),
    ),
]
COLOR_CHOICES = ("objects", "painting")
Colors = Annotated[
    str | None,
    typer.Option(
        "--colors",
        help=(
            "Whose colours the restyled objects wear (quilting guidance): objects, each its own hue under the"
            " painting's brushwork and lightness, drawn from the painting's colours of that hue where it has"
            " them; painting, the painting's palette, every texel a colour the painting has."
        ),
        metavar=choices(COLOR_CHOICES),
        show_default=preset_values(_colors, applies=_quilting),
    ),
]
Workers = Annotated[
    int | None,
    typer.Option(
        "--workers",
        envvar="STYLETEX_WORKERS",
        help=(
            "Worker processes texturing objects side by side, one thread each; 1 computes every object in"
            " this process. The same bytes for any N. A guidance on a GPU, and the styletex guidance, always"
            " compute in this process."
        ),
        show_default="the CPU cores",
    ),
]
MODELS_HELP = "Models root, laid out DIR/<org>/<repo>/... as on the Hugging Face hub."
Models = Annotated[
    Path | None,
    typer.Option("--models", envvar="STYLETEX_MODELS", help=MODELS_HELP, show_default="the Hugging Face cache"),
]
# `models random` writes into its root, so it is never taken from the environment.
NewModels = Annotated[Path, typer.Option("--models", help=MODELS_HELP)]

# -- where to write, what to print ------------------------------------------------------------------
OUTPUT_HELP = "Where to write: the output folder (for `package`, the .usdz file)."
Output = Annotated[
    Path | None,
    typer.Option("--output", "-o", help=OUTPUT_HELP, show_default="./styletex-out/<scene name>"),
]
PackageOutput = Annotated[
    Path | None,
    typer.Option("--output", "-o", help=OUTPUT_HELP, show_default="LAYER's name with .usdz, beside it"),
]
Json = Annotated[
    bool, typer.Option("--json", help="Print the result as one JSON object on stdout (messages stay on stderr).")
]
Strict = Annotated[
    bool,
    typer.Option(
        "--strict",
        help=(
            "Exit 1 when an object's old look could not be read wholly (a texture that does not resolve or"
            " cannot be opened). The run still finishes: every object is painted (from the rest of its"
            " look) and every output written. Without it such a run warns and exits 0."
        ),
    ),
]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Only warnings and errors.")]
Verbose = Annotated[
    bool,
    typer.Option(
        "--verbose",
        "-v",
        help="List every skipped prim on its own row (by default: one row per reason, with a count).",
    ),
]
Debug = Annotated[bool, typer.Option("--debug", help="Show tracebacks.")]

# -- farms ------------------------------------------------------------------------------------------
Tasks = Annotated[
    int | None, typer.Option("--tasks", "-t", help="Split the scene into N tasks balanced by estimated cost.")
]
Executor = Annotated[
    str,
    typer.Option(
        "--executor",
        help="Where --tasks run: local (this process) or ray (a Ray cluster), then assembled.",
        metavar=choices(EXECUTORS),
    ),
]
Address = Annotated[
    str | None,
    typer.Option(
        "--address", help="Ray cluster address for --executor ray.", show_default="a private local one on 127.0.0.1"
    ),
]
Task = Annotated[
    str | None,
    typer.Option("--task", help="Run one task of a plan, MANIFEST:ID (what each 'argv' of a plan does)."),
]
Manifest = Annotated[Path, typer.Argument(help="OUTDIR/manifest.json, as written by `styletex-usd plan`.")]

# -- hand-off ---------------------------------------------------------------------------------------
Layer = Annotated[Path, typer.Argument(help="An output layer of stylize or assemble (OUTDIR/<scene>.styletex.usda).")]
