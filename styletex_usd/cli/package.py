"""``styletex-usd package``: one self-contained ``.usdz`` of a styled scene (``scene/usdz.py``)."""

from __future__ import annotations

from pathlib import Path

import typer


def package_command(
    layer: Path = typer.Argument(..., help="An output layer of stylize or assemble (OUTDIR/<scene>.styletex.usda)."),
    output: Path | None = typer.Option(None, "--output", "-o", help="The .usdz to write [default: beside LAYER]."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing file the tool did not write."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only warnings and errors."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
) -> None:
    """Package LAYER, the input scene's layers and every texture (as PNG) into one .usdz."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=False)
    with handle_errors(out, debug):
        from ..errors import OutputError
        from ..scene.usdz import default_usdz_path, is_our_package, write_usdz

        target = (output or default_usdz_path(layer)).absolute()
        if target.exists() and not force and not is_our_package(target):
            raise OutputError(
                f"@{target}@ exists and styletex-usd did not write it; choose another -o or pass --force "
                "to overwrite it."
            )
        written = write_usdz(layer, target)
        out.info(f"usdz package: {written}")


def register(app: typer.Typer) -> None:
    app.command("package")(package_command)
