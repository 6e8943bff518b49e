"""``styletex-usd plan``: split a scene into farm tasks balanced by cost; writes OUTDIR/manifest.json.

It takes the stylize options (they become every task's command line) plus ``--tasks N``.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer


def plan_command(
    scene: Path = typer.Argument(..., help="The USD scene (.usd, .usda, .usdc, .usdz). Never modified."),
    style: list[str] = typer.Option(
        ...,
        "--style",
        "-s",
        help="Reference style image; repeat as PATTERN=IMAGE to give prims matching a glob their own.",
    ),
    tasks: int = typer.Option(..., "--tasks", "-t", help="How many tasks to split the scene into."),
    output: Path = typer.Option(..., "--output", "-o", help="Output folder shared by every task."),
    preset: str = typer.Option("default", "--preset", "-p", help="A preset under pipelines/ or a .toml path."),
    guidance: str | None = typer.Option(None, "--guidance", "-g", help="embedded or styletex."),
    resolution: int | None = typer.Option(None, "--resolution", "-r", help="Texture size in texels."),
    iterations: int | None = typer.Option(None, "--iterations", "-n", help="Optimisation steps per object."),
    fmt: str | None = typer.Option(None, "--format", help="png, exr, both or tx."),
    prompt: str = typer.Option("{name}, {style}", "--prompt", help="Prompt template: {name} and {style}."),
    style_prompt: str | None = typer.Option(None, "--style-prompt", help="The {style} words."),
    style_content: str = typer.Option("", "--style-content", help="What the default style image shows."),
    prim: list[str] = typer.Option([], "--prim", help="Only prims matching this glob (repeatable)."),
    exclude: list[str] = typer.Option([], "--exclude", help="Skip prims matching this glob (repeatable)."),
    uv: str | None = typer.Option(None, "--uv", help="UV primvar to use."),
    time: float | None = typer.Option(None, "--time", help="Time code for points and transforms."),
    seed: int = typer.Option(0, "--seed", help="Random seed; same seed, same textures."),
    force: bool = typer.Option(False, "--force", help="Tasks redo finished objects and overwrite outputs."),
    models: Path | None = typer.Option(None, "--models", envvar="STYLETEX_MODELS", help="Model root."),
    device: str = typer.Option("auto", "--device", help="auto, cpu or cuda."),
    json_out: bool = typer.Option(False, "--json", help="Print the manifest as JSON on stdout."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only warnings and errors."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
) -> None:
    """Plan SCENE into --tasks N farm tasks; each task's 'argv' in OUTDIR/manifest.json runs it."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        from ..farm.manifest import MANIFEST_FILE, plan
        from .stylize import stylize_options

        options = stylize_options(
            scene=scene.absolute(),
            output_dir=output.absolute(),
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
            models_dir=models,
            device=device,
        )
        manifest = plan(options, tasks, reporter=out)
        if json_out:
            out.print_json(json.dumps(manifest, indent=2, ensure_ascii=False))
        elif not quiet:
            from rich.table import Table

            table = Table(
                title=f"{len(manifest['objects'])} objects in {len(manifest['tasks'])} tasks", title_justify="left"
            )
            for column in ("task", "objects", "estimated cost"):
                table.add_column(column, justify="left" if column == "task" else "right")
            for task in manifest["tasks"]:
                table.add_row(task["id"], str(len(task["objects"])), f"{task['cost']:.3g}")
            out.console.print(table)
            manifest_path = Path(manifest["output_dir"]) / MANIFEST_FILE
            out.info(f"manifest: {manifest_path}")
            out.info(f"run every task's 'argv', then: styletex-usd assemble {manifest_path}")


def register(app: typer.Typer) -> None:
    app.command("plan")(plan_command)
