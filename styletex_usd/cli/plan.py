"""``styletex-usd plan``: split a scene into farm tasks balanced by cost; writes OUTDIR/manifest.json.

It takes the stylize options (they become every task's command line) plus ``--tasks N``.
"""

from __future__ import annotations

import json

import typer

from . import options as opt


def plan_command(
    scene: opt.Scene,
    style: opt.Style,
    tasks: opt.Tasks,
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
    models: opt.Models = None,
    device: opt.Device = "auto",
    style_scale: opt.StyleScale = None,
    content_guide: opt.ContentGuide = None,
    colors: opt.Colors = None,
    cache: opt.Cache = None,
    texel_density: opt.TexelDensity = None,
    uv_repack: opt.UVRepack = None,
    json_out: opt.Json = False,
    quiet: opt.Quiet = False,
    debug: opt.Debug = False,
) -> None:
    """Plan SCENE into --tasks N farm tasks; each task's 'argv' in OUTDIR/manifest.json runs it
    (with the options given here), and `styletex-usd assemble` composes their results."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        from ..farm.manifest import MANIFEST_FILE, plan
        from .progress import reporter_for
        from .stylize import default_output, stylize_options

        options = stylize_options(
            scene=scene.absolute(),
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
            models_dir=models,
            device=device,
            style_scale=style_scale,
            content_guide=content_guide,
            colors=colors,
            cache_dir=cache.absolute() if cache else None,
            texel_density=texel_density,
            uv_repack=uv_repack,
        )
        manifest = plan(options, tasks, reporter=reporter_for(out))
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
            from .tables import print_table

            print_table(out.console, table)
            manifest_path = options.output_dir / MANIFEST_FILE
            out.info(f"manifest: {manifest_path}")
            out.info(f"run every task's 'argv', then: styletex-usd assemble {manifest_path}")


def register(app: typer.Typer) -> None:
    app.command("plan")(plan_command)
