"""``styletex-usd stylize``: texture every mesh of a scene in the style of a reference image."""

from __future__ import annotations

from pathlib import Path

import typer

from . import options as opt
from .options import FORMATS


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


def default_output(scene: Path) -> Path:
    return (Path("styletex-out") / scene.stem).absolute()


def stylize_command(
    scene: opt.Scene,
    style: opt.Style,
    output: opt.Output = None,
    preset: opt.Preset = "default",
    guidance: opt.Guidance = None,
    resolution: opt.Resolution = None,
    iterations: opt.Iterations = None,
    fmt: opt.Format = None,
    prompt: opt.Prompt = "{name}, {style}",
    style_prompt: opt.StylePrompt = None,
    style_content: opt.StyleContent = "",
    prim: opt.Prim = (),
    exclude: opt.Exclude = (),
    uv: opt.UV = None,
    time: opt.Time = None,
    variant: opt.Variant = (),
    seed: opt.Seed = 0,
    force: opt.Force = False,
    preview: opt.Preview = False,
    usdz: opt.Usdz = False,
    models: opt.Models = None,
    device: opt.Device = "auto",
    workers: opt.Workers = None,
    style_scale: opt.StyleScale = None,
    content_guide: opt.ContentGuide = None,
    colors: opt.Colors = None,
    cache: opt.Cache = None,
    check: opt.Check = False,
    strict: opt.Strict = False,
    texel_density: opt.TexelDensity = None,
    uv_repack: opt.UVRepack = None,
    json_out: opt.Json = False,
    quiet: opt.Quiet = False,
    debug: opt.Debug = False,
    executor: opt.Executor = "local",
    address: opt.Address = None,
    tasks: opt.Tasks = None,
    task: opt.Task = None,
) -> None:
    """Stylize every mesh of SCENE from one reference image; writes textures and a USD layer over it.

    With --tasks N (or --executor ray, one task per CPU) the scene is planned into tasks, run, and
    assembled into the same output; --task MANIFEST:ID runs one task of a `styletex-usd plan`.
    """
    from ..console import make_output
    from .common import handle_errors
    from .progress import finish

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        options = stylize_options(
            scene=scene,
            output_dir=(output or default_output(scene)).absolute(),
            style=style,
            fmt=fmt,
            style_content=style_content,
            style_prompt=style_prompt,
            prompt_template=prompt,
            preset=preset,
            resolution=resolution,
            iterations=iterations,
            guidance=guidance,
            include=list(prim),
            exclude=list(exclude),
            uv_name=uv,
            time=time,
            variants=list(variant),
            seed=seed,
            force=force,
            preview=preview,
            models_dir=models,
            device=device,
            workers=workers,
            style_scale=style_scale,
            content_guide=content_guide,
            colors=colors,
            cache_dir=cache.absolute() if cache else None,
            texel_density=texel_density,
            uv_repack=uv_repack,
        )
        if check:
            check_refusals(usdz=usdz, preview=preview, task=task)
            raise typer.Exit(check_outputs(options, out, json_out=json_out))
        if usdz:
            check_usdz(options, fmt, task)
        summary = run_with_progress(options, out, farm_runner(executor, address, tasks, task, workers))
        if usdz:
            from ..scene.usdz import default_usdz_path, write_usdz

            layer = Path(summary.output_layer)
            summary.usdz = str(write_usdz(layer, default_usdz_path(layer)))
        code = finish(out, summary, json_out=json_out)
        raise typer.Exit(strict_exit(out, summary, code) if strict else code)


def strict_exit(out, summary, code: int) -> int:
    """--strict: 1 when some object's old look could not be read wholly (each was warned of, and is
    in --json as ``unreadable``), after the run finished and wrote everything; else ``code``."""
    from ..errors import EXIT_SOME_FAILED

    unread = sorted(o.prim for o in summary.objects if o.unreadable)
    if not unread or code != 0:
        return code
    names = ", ".join(f"<{prim}>" for prim in unread[:3]) + (f" and {len(unread) - 3} more" if len(unread) > 3 else "")
    out.warn(f"--strict: the old look of {len(unread)} object(s) could not be read wholly ({names}): exit 1")
    return EXIT_SOME_FAILED


def check_refusals(*, usdz: bool, preview: bool, task: str | None) -> None:
    """What --check cannot be combined with: it writes nothing and looks at the whole scene (with
    --tasks or --executor it checks the same outputs: where work would run does not matter)."""
    from ..errors import UsageError

    for given, flag in ((usdz, "--usdz"), (preview, "--preview"), (task is not None, "--task")):
        if given:
            raise UsageError(f"--check writes nothing and looks at the whole scene: drop {flag}.")


def check_outputs(options, out, *, json_out: bool) -> int:
    """``--check``: each object a run would compute and why, then exit 0 (up to date) or 1."""
    import json

    from ..errors import EXIT_OK, EXIT_SOME_FAILED
    from ..run.check import check
    from ..run.resume import reason_words
    from .progress import reporter_for

    summary = check(options, reporter_for(out))
    for unreadable, error in summary.unreadable:
        out.warn(f"<{unreadable}> cannot be read, a run fails it: {error}")
    # The lines go to stderr as a run's progress lines do; with --json the verdict goes to stdout.
    if not out.quiet:
        for obj in sorted(summary.stale, key=lambda o: o.prim):
            what = (
                "copied from the cache"
                if obj.reason == "cache"
                else f"computed: {reason_words(obj.reason, obj.changed)}"
            )
            out.info(f"<{obj.prim}>: would be {what}")
        fresh = len(summary.objects) - len(summary.stale)
        layer = f"output layer {summary.layer}: {summary.output_layer}"
        out.info(f"{fresh} of {len(summary.objects)} objects up to date; {layer}")
    if json_out:
        out.print_json(json.dumps(summary.to_json(), indent=2))
    return EXIT_OK if summary.up_to_date else EXIT_SOME_FAILED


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


def farm_runner(executor, address, tasks, task, workers=None):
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
    if executor == "ray" and workers is not None:
        raise UsageError("--workers is for runs on this machine; Ray gives each task one CPU: drop --workers.")
    executors.make_executor(executor, address=address)  # checks the name and --address
    return lambda options, reporter: executors.run_planned(
        options, executor=executor, address=address, tasks=tasks, reporter=reporter
    )


def run_with_progress(options, out, runner=None):
    from ..run import stylize as run_stylize
    from .progress import RichReporter, reporter_for

    stylize = runner or run_stylize
    if out.interactive:
        with RichReporter(out) as reporter:
            return stylize(options, reporter)
    return stylize(options, reporter_for(out))


def register(app: typer.Typer) -> None:
    app.command("stylize")(stylize_command)
