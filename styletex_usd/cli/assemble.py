"""``styletex-usd assemble``: compose a plan's finished tasks into the final layer over the input."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def assemble_command(
    manifest: Path = typer.Argument(..., help="OUTDIR/manifest.json, as written by `styletex-usd plan`."),
    json_out: bool = typer.Option(False, "--json", help="Print the same JSON summary as `stylize --json`."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only warnings and errors."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
) -> None:
    """Check every task of MANIFEST finished and write the final root layer (exit 1 if not)."""
    from ..console import make_output
    from ..errors import EXIT_OK, EXIT_SOME_FAILED
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        from ..farm.assemble import assemble

        summary = assemble(manifest)
        if json_out:
            out.print_json(json.dumps(summary.to_json(), indent=2))
        elif not quiet:
            from .progress import summary_table

            out.console.print(summary_table(summary))
            out.info(f"output layer: {summary.output_layer}")
        raise typer.Exit(EXIT_SOME_FAILED if summary.failed else EXIT_OK)


def register(app: typer.Typer) -> None:
    app.command("assemble")(assemble_command)
