"""``styletex-usd models check|fetch``: are the StyleTex model components here, and get them.

``check`` looks (loads nothing) exactly where ``stylize --guidance styletex`` will look, and prints each
component as found / missing with the path it looked at; exit 0 when all are found, 2 otherwise.
``fetch`` downloads only the files the loader reads (configs, tokenizers, safetensors weights) with
``huggingface_hub.snapshot_download``: into ``--models DIR/<org>/<repo>`` when given, else the Hugging
Face cache.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from . import options as opt

models_app = typer.Typer(
    name="models",
    help="Check or fetch the StyleTex model components (SD1.5, ControlNets, IP-Adapter, CLIP ViT-H/14).",
    no_args_is_help=True,
)


def _spec_from_preset(preset: str):
    from ..config import load_preset
    from ..guidance.styletex.spec import ModelSpec

    config = load_preset(preset)
    return ModelSpec.from_dict(config.guidance_options.get("styletex", {}).get("models", {}))


def _where(models_dir: Path | None) -> str:
    from ..guidance.styletex.models import hf_cache_dir, models_root

    root = models_root(models_dir)
    return f"models root {root}" if root is not None else f"Hugging Face cache {hf_cache_dir()}"


@models_app.command("check")
def check_command(
    models: opt.Models = None,
    preset: opt.Preset = "styletex-sd15",
    json_out: opt.Json = False,
    debug: opt.Debug = False,
) -> None:
    """List every component the preset's guidance.styletex.models table names as found / missing, with
    the path looked at (loads nothing)."""
    from ..console import make_output
    from ..errors import EXIT_OK, EXIT_USAGE
    from .common import handle_errors

    out = make_output(json_mode=json_out)
    with handle_errors(out, debug):
        from ..guidance.styletex.models import check_components

        spec = _spec_from_preset(preset)
        checks = check_components(spec, models_dir=models)
        ok = all(c.found for c in checks)
        if json_out:
            out.print_json(
                json.dumps(
                    {"ok": ok, "where": _where(models), "preset": preset, "components": [c.to_dict() for c in checks]},
                    indent=2,
                )
            )
        else:
            _print_table(out, checks, _where(models))
            if not ok:
                missing = sum(not c.found for c in checks)
                out.error(
                    f"{missing} of {len(checks)} components missing or unusable; "
                    "get them with `styletex-usd models fetch` or --models DIR."
                )
    raise typer.Exit(EXIT_OK if ok else EXIT_USAGE)


def _print_table(out, checks, where: str) -> None:
    if out.interactive:
        from rich.table import Table

        table = Table(title=f"StyleTex components ({where})", title_justify="left")
        for column in ("component", "repo", "status", "path"):
            table.add_column(column, overflow="fold")
        for c in checks:
            status = f"[green]found[/] ({c.detail})" if c.found else f"[red]missing[/] ({c.detail})"
            table.add_row(c.name, c.repo, status, str(c.path))
        from .tables import print_table

        print_table(out.console, table)
        return
    out.info(f"StyleTex components ({where}):")
    for c in checks:
        out.info(f"{'found  ' if c.found else 'MISSING'} {c.name:<18} {c.repo}  {c.path}  ({c.detail})")


@models_app.command("fetch")
def fetch_command(
    models: opt.Models = None,
    preset: opt.Preset = "styletex-sd15",
    fp16: Annotated[bool, typer.Option("--fp16", help="Fetch the half-size *.fp16.safetensors weights.")] = False,
    debug: opt.Debug = False,
) -> None:
    """Download the components the preset's guidance.styletex.models table names (needs a network;
    safetensors, configs and tokenizers only)."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output()
    with handle_errors(out, debug):
        from ..guidance.styletex.models import check_components, fetch_components

        spec = _spec_from_preset(preset)
        out.info(f"fetching into the {_where(models)}")
        fetch_components(
            spec, models_dir=models, variant="fp16" if fp16 else None, on_repo=lambda repo: out.info(f"  {repo}")
        )
        missing = [c for c in check_components(spec, models_dir=models) if not c.found]
        if missing:
            from ..errors import ModelError

            raise ModelError(f"models fetch finished but {missing[0].error}")
        out.info("all components present.")


@models_app.command("random")
def random_command(
    models: opt.NewModels,
    size: Annotated[
        str,
        typer.Option(
            "--size",
            help="tiny (toy widths, SD1.5 block structure) or full (the published architectures: several GB).",
            metavar=opt.choices(opt.RANDOM_SIZES),
        ),
    ] = "tiny",
    seed: opt.Seed = 0,
    preset: opt.Preset = "styletex-sd15",
    debug: opt.Debug = False,
) -> None:
    """Write RANDOM-weight components in the hub layouts, for smoke runs and tests without downloads;
    the preset's repo ids name the folders. Textures made with them are noise, not styles. Refuses to
    write over any existing repo folder."""
    from ..console import make_output
    from ..errors import OutputError, UsageError
    from .common import handle_errors

    out = make_output()
    with handle_errors(out, debug):
        from ..guidance.styletex.models import is_local_folder
        from ..guidance.styletex.random_init import save_random_components

        if size not in opt.RANDOM_SIZES:
            raise UsageError(f"--size {size}: use tiny or full.")
        spec = _spec_from_preset(preset)
        for repo in spec.repo_ids():
            if is_local_folder(repo):
                raise UsageError(
                    f"--preset {preset}: {repo} is a local folder; random components are only "
                    "written for hub repo ids."
                )
            if (models / repo).exists():
                raise OutputError(
                    f"@{models / repo}@ already exists; random weights are never written over "
                    "a component: choose an empty --models DIR."
                )
        save_random_components(models, size, spec, seed=seed)
        out.warn(
            f"wrote {size} RANDOM-weight components under {models}: for smoke tests only, their textures are noise."
        )


def register(app) -> None:
    app.add_typer(models_app, name="models")
