"""``styletex-usd stylize``: texture every mesh of a scene in the style of a reference image."""

from __future__ import annotations

from pathlib import Path

import typer

FORMATS = {"png": ("png",), "exr": ("exr",), "both": ("png", "exr"), "tx": ("png", "tx")}


def parse_style_options(values: list[str]) -> tuple[Path | None, list[tuple[str, Path]]]:
    """``--style IMAGE`` sets the default; ``--style PATTERN=IMAGE`` assigns an image to matching
    prims. A value is a pattern assignment only when its left side looks like a prim path or glob,
    so image paths holding '=' still work."""
    from ..errors import UsageError

    default: Path | None = None
    overrides: list[tuple[str, Path]] = []
    for value in values:
        left, sep, right = value.partition("=")
        if sep and right and (left.startswith("/") or any(c in left for c in "*?[")):
            overrides.append((left, Path(right)))
        elif default is not None:
            raise UsageError(
                f"--style given twice ({default} and {value}); give one default image "
                "and assign others with --style '/prim/pattern*=image.png'."
            )
        else:
            default = Path(value)
    return default, overrides


def stylize_options(*, style: list[str], fmt: str | None, **fields):
    """The library's StylizeOptions from command-line values; stylize and plan share it so that a
    planned task's argv means exactly what it would mean to stylize."""
    from ..errors import UsageError
    from ..run import StylizeOptions

    if fmt is not None and fmt not in FORMATS:
        raise UsageError(f"--format {fmt}: choose png, exr, both or tx.")
    default_style, overrides = parse_style_options(style)
    return StylizeOptions(
        style=default_style, style_overrides=overrides, formats=FORMATS[fmt] if fmt else None, **fields
    )


def stylize_command(
    scene: Path = typer.Argument(..., help="The USD scene (.usd, .usda, .usdc, .usdz). Never modified."),
    style: list[str] = typer.Option(
        ...,
        "--style",
        "-s",
        help="Reference style image; repeat as PATTERN=IMAGE to give prims matching a glob their own.",
    ),
    output: Path | None = typer.Option(
        None, "--output", "-o", help="Output folder [default: ./styletex-out/<scene name>]."
    ),
    preset: str = typer.Option("default", "--preset", "-p", help="A preset under pipelines/ or a .toml path."),
    guidance: str | None = typer.Option(
        None, "--guidance", "-g", help="embedded (weights-free, default) or styletex (SD1.5 diffusion)."
    ),
    resolution: int | None = typer.Option(None, "--resolution", "-r", help="Texture size in texels."),
    iterations: int | None = typer.Option(None, "--iterations", "-n", help="Optimisation steps per object."),
    fmt: str | None = typer.Option(
        None, "--format", help="png (8-bit sRGB), exr (half, linear), both, or tx (png + tiled MIP-mapped .tx)."
    ),
    prompt: str = typer.Option("{name}, {style}", "--prompt", help="Prompt template: {name} and {style}."),
    style_prompt: str | None = typer.Option(
        None, "--style-prompt", help="The {style} words [default: from the image name, 'ink style']."
    ),
    style_content: str = typer.Option(
        "",
        "--style-content",
        help="What the default style image shows (ODCR removes it), e.g. 'a woman with an umbrella'.",
    ),
    prim: list[str] = typer.Option([], "--prim", help="Only prims matching this glob (repeatable)."),
    exclude: list[str] = typer.Option([], "--exclude", help="Skip prims matching this glob (repeatable)."),
    uv: str | None = typer.Option(None, "--uv", help="UV primvar to use [default: st, then any texCoord2f]."),
    time: float | None = typer.Option(
        None, "--time", help="Time code for points and transforms [default: default time]."
    ),
    seed: int = typer.Option(0, "--seed", help="Random seed; same seed, same textures."),
    force: bool = typer.Option(False, "--force", help="Redo finished objects and overwrite outputs."),
    preview: bool = typer.Option(False, "--preview", help="Also write PNG contact sheets of the result."),
    usdz: bool = typer.Option(
        False, "--usdz", help="Also package the styled scene into OUTDIR/<scene>.styletex.usdz (self-contained, PNG)."
    ),
    models: Path | None = typer.Option(
        None, "--models", envvar="STYLETEX_MODELS", help="Model root laid out DIR/<org>/<repo> (styletex guidance)."
    ),
    device: str = typer.Option("auto", "--device", help="auto, cpu or cuda."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON summary object on stdout."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only warnings and errors."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
    # Farm options (library side in styletex_usd/farm/).
    executor: str = typer.Option(
        "local", "--executor", help="local (this process) or ray (tasks on a Ray cluster, then assembled)."
    ),
    address: str | None = typer.Option(
        None, "--address", help="Ray cluster address for --executor ray [default: a private local one on 127.0.0.1]."
    ),
    tasks: int | None = typer.Option(
        None,
        "--tasks",
        help="Split into N planned tasks, run on --executor and assembled [default: one run; ray: one per CPU].",
    ),
    task: str | None = typer.Option(
        None, "--task", help="Run one task of a plan, MANIFEST:ID (what each 'argv' of `styletex-usd plan` does)."
    ),
) -> None:
    """Stylize every mesh of SCENE from one reference image; writes textures and a USD layer over it."""
    from ..console import make_output
    from .common import handle_errors
    from .progress import finish

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        options = stylize_options(
            scene=scene,
            output_dir=(output or Path("styletex-out") / scene.stem).absolute(),
            style=style,
            fmt=fmt,
            style_content=style_content,
            style_prompt=style_prompt,
            prompt_template=prompt,
            preset=preset,
            resolution=resolution,
            iterations=iterations,
            guidance=guidance,
            include=prim,
            exclude=exclude,
            uv_name=uv,
            time=time,
            seed=seed,
            force=force,
            preview=preview,
            models_dir=models,
            device=device,
        )
        if usdz:
            check_usdz(options, fmt, task)
        summary = run_with_progress(options, out, farm_runner(executor, address, tasks, task))
        if usdz:
            from ..scene.usdz import default_usdz_path, write_usdz

            layer = Path(summary.output_layer)
            summary.usdz = str(write_usdz(layer, default_usdz_path(layer)))
        raise typer.Exit(finish(out, summary, json_out=json_out))


def check_usdz(options, fmt: str | None, task: str | None) -> None:
    """--usdz needs PNG textures and the final layer, and clobbers no file the tool did not write."""
    from ..errors import OutputError, UsageError
    from ..io.outdir import read_marker
    from ..run import output_layer_path
    from ..scene.usdz import default_usdz_path

    if task is not None:
        raise UsageError(
            "--usdz packages the final layer, which one task does not write: run "
            "`styletex-usd package OUTDIR/<scene>.styletex.usda` after `assemble`."
        )
    if fmt == "exr":
        raise UsageError("--usdz packages PNG textures: use --format png, both or tx with it.")
    target = default_usdz_path(output_layer_path(options))
    if target.exists() and read_marker(options.output_dir) is None and not options.force:
        raise OutputError(
            f"-o @{options.output_dir}@ holds @{target}@, which styletex-usd did not write; "
            "choose an empty or new -o OUTDIR, or pass --force to overwrite it."
        )


def farm_runner(executor, address, tasks, task):
    """``run.stylize``, or one planned task (--task), or plan + Ray + assemble (--executor ray)."""
    from ..errors import UsageError
    from ..farm import executors

    if task is not None:
        if executor != "local" or address is not None or tasks is not None:
            raise UsageError("--task runs one planned task in this process; drop --executor, --address and --tasks.")
        from ..farm.manifest import parse_task_ref

        manifest_path, task_id = parse_task_ref(task)
        return lambda options, reporter: executors.run_task(options, manifest_path, task_id, reporter)
    if executor == "local" and address is None and tasks is None:
        return None
    executors.make_executor(executor, address=address)  # checks the name and --address
    return lambda options, reporter: executors.run_planned(
        options, executor=executor, address=address, tasks=tasks, reporter=reporter
    )


def run_with_progress(options, out, runner=None):
    from ..run import stylize as run_stylize

    stylize = runner or run_stylize
    from .progress import PlainReporter, QuietReporter, RichReporter

    if out.quiet:
        return stylize(options, QuietReporter(out))
    if out.interactive:
        with RichReporter(out) as reporter:
            return stylize(options, reporter)
    return stylize(options, PlainReporter(out))


def register(app: typer.Typer) -> None:
    app.command("stylize")(stylize_command)
