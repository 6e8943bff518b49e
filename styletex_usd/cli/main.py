"""``styletex-usd``: the command-line entry point. Each command lives in its own module."""

from __future__ import annotations

import importlib
from typing import Annotated

import typer

app = typer.Typer(
    name="styletex-usd",
    help="Stylize every mesh of a USD scene from one reference image (StyleTex).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Each module defines ``register(app)``; heavy imports live inside the command functions, so
# ``styletex-usd --help`` stays fast.
COMMAND_MODULES = ("stylize", "inspect", "plan", "assemble", "package", "models", "cache")


def installed_version() -> str:
    """The version the installed package's metadata gives (what pip and a farm node's install say),
    or the source tree's when it runs uninstalled."""
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    try:
        return version("styletex-usd")
    except PackageNotFoundError:
        return __version__


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"styletex-usd {installed_version()}")
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_print_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    pass


def _register_commands() -> None:
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"{__package__}.{name}")
        module.register(app)


_register_commands()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
