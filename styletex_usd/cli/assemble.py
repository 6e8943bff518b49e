"""``styletex-usd assemble``: compose a plan's finished tasks into the final layer over the input."""

from __future__ import annotations

import typer

from . import options as opt


def assemble_command(
    manifest: opt.Manifest,
    json_out: opt.Json = False,
    quiet: opt.Quiet = False,
    debug: opt.Debug = False,
) -> None:
    """Check every task of MANIFEST finished and write the final root layer (exit 1 if not)."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        from ..farm.assemble import assemble
        from .progress import finish

        summary = assemble(manifest)
        raise typer.Exit(finish(out, summary, json_out=json_out))


def register(app: typer.Typer) -> None:
    app.command("assemble")(assemble_command)
