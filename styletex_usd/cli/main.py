"""``styletex-usd``: the command-line entry point. Each command lives in its own module."""

from __future__ import annotations

import importlib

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


def _register_commands() -> None:
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"{__package__}.{name}")
        module.register(app)


_register_commands()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
