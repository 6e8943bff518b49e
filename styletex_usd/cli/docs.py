"""``docs/cli.md``, the command reference, written from the Typer app itself (every command, argument
and option with its help, default and environment variable), so it cannot drift from the code:
``tests/test_cli_docs.py`` fails when the file differs from what this module writes now.

    python -m styletex_usd.cli.docs docs/cli.md

The text is Typer's own Markdown (``typer ... utils docs``) with the help strings taken as written:
Typer's rich rendering would drop a ``[table.name]`` of a preset as markup. What the reference does
not hold (exit codes, per-prim USD settings, the options at length) is in ``docs/usage.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer
import typer.cli
import typer.main

from .main import app

REGENERATE = "python -m styletex_usd.cli.docs docs/cli.md"

HEADER = f"""\
<!-- Written by `{REGENERATE}` from the command-line app: do not edit by hand. -->

# Command reference

Every command, argument and option of `styletex-usd`, as its `--help` gives them. Exit codes, the
per-prim settings a scene can carry in USD, and the options explained at length:
[usage.md](usage.md).

"""


def _escape_angle_brackets(line: str) -> str:
    """``<scene>`` outside code spans would be read as an HTML tag and vanish from the page."""
    parts = line.split("`")
    parts[::2] = [part.replace("<", "\\<").replace(">", "\\>") for part in parts[::2]]
    return "`".join(parts)


def render() -> str:
    """The reference as Markdown; the same text at any terminal width and in any environment."""
    command = typer.main.get_command(app)
    body = typer.cli.get_docs_for_click(obj=command, ctx=typer.Context(command), name="styletex-usd")
    lines, fenced = [], False
    for line in body.strip().splitlines()[1:]:  # Typer's title: ours is in the header
        if line.startswith("```"):
            fenced = not fenced
        lines.append(line.rstrip() if fenced else _escape_angle_brackets(line.rstrip()))
    return HEADER + "\n".join(lines).lstrip("\n") + "\n"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(f"usage: {REGENERATE}", file=sys.stderr)
        return 2
    Path(argv[0]).write_text(render(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
