"""``styletex-usd package``: one self-contained ``.usdz`` of a styled scene (``scene/usdz.py``)."""

from __future__ import annotations

import typer

from . import options as opt


def package_command(
    layer: opt.Layer,
    output: opt.PackageOutput = None,
    force: opt.Force = False,
    quiet: opt.Quiet = False,
    debug: opt.Debug = False,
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
