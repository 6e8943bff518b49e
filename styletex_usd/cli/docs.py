"""``docs/cli.md``, the command reference, written from the Typer app itself (every command, argument
and option with its help, default and environment variable), so it cannot drift from the code:
``tests/test_cli_docs.py`` fails when the file differs from what this module writes now.

    python -m styletex_usd.cli.docs docs/cli.md

It reads what the commands declare (their signatures and the ``typer.Option``/``typer.Argument`` of
each parameter, ``options.py``), not how a Typer release renders them, so the same code gives the
same file under Typer 0.28 and 0.29 alike (their renderers differ), at any terminal width. What the reference does not
hold (exit codes, per-prim USD settings, the options at length) is in ``docs/usage.md``.
"""

from __future__ import annotations

import inspect
import sys
import types
import typing
from pathlib import Path

import typer
from typer.models import ArgumentInfo, OptionInfo

from .main import app

REGENERATE = "python -m styletex_usd.cli.docs docs/cli.md"
NAME = "styletex-usd"

HEADER = f"""\
<!-- Written by `{REGENERATE}` from the command-line app: do not edit by hand. -->

# Command reference

Every command, argument and option of `{NAME}`, as the commands declare them. Exit codes, the
per-prim settings a scene can carry in USD, and the options explained at length:
[usage.md](usage.md). Every command also takes `--help`.
"""

#: The value a user types, by the Python type a parameter is declared with.
VALUE_NAMES = {Path: "PATH", str: "TEXT", int: "INTEGER", float: "NUMBER"}


def _escape(text: str) -> str:
    """``<scene>`` outside code spans would be read as an HTML tag and vanish from the page."""
    parts = text.split("`")
    parts[::2] = [part.replace("<", "\\<").replace(">", "\\>") for part in parts[::2]]
    return "`".join(parts)


def _value_type(annotation) -> tuple[type | None, bool]:
    """(the type of one value, whether the parameter repeats) of ``X``, ``X | None`` or ``list[X]``."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        annotation = next(a for a in typing.get_args(annotation) if a is not type(None))
    if typing.get_origin(annotation) is list:
        return typing.get_args(annotation)[0], True
    return annotation, False


def _parameters(callback):
    """(name, value type, repeats, OptionInfo or ArgumentInfo, signature default) per parameter."""
    for name, parameter in inspect.signature(callback, eval_str=True).parameters.items():
        base, *meta = typing.get_args(parameter.annotation) or (parameter.annotation,)
        info = next((m for m in meta if isinstance(m, OptionInfo | ArgumentInfo)), None)
        if info is None:
            continue
        kind, repeats = _value_type(base)
        yield name, kind, repeats, info, parameter.default


def _flags(name: str, info: OptionInfo) -> list[str]:
    declared = [info.default] if isinstance(info.default, str) and info.default.startswith("-") else []
    declared += list(info.param_decls or ())
    return declared or ["--" + name.replace("_", "-")]


def _default(info, default) -> str | None:
    if isinstance(info.show_default, str):
        return info.show_default
    if default is inspect.Parameter.empty or default is None or default is False or default in ((), [], ""):
        return None
    return str(default)


def _option_line(name, kind, repeats, info: OptionInfo, default) -> str:
    flags = sorted(_flags(name, info), key=lambda flag: (flag.startswith("--"), flag))
    value = "" if kind is bool else f" {info.metavar or VALUE_NAMES.get(kind, 'TEXT')}"
    line = f"* `{', '.join(flags)}{value}`: {_escape(info.help or '')}"
    notes = []
    if default is inspect.Parameter.empty:
        notes.append("required")
    if repeats:
        notes.append("repeatable")
    if info.envvar:
        notes.append(f"environment: `{info.envvar}`")
    shown = _default(info, default)
    if shown is not None:
        notes.append(f"default: {_escape(shown)}")
    return line + (f" ({'; '.join(notes)})" if notes else "")


def _command(path: str, callback, help_text: str | None, depth: int) -> list[str]:
    params = list(_parameters(callback))
    arguments = [p for p in params if isinstance(p[3], ArgumentInfo)]
    options = [p for p in params if isinstance(p[3], OptionInfo)]
    usage = " ".join([path, "[OPTIONS]", *(name.upper() for name, *_ in arguments)])
    lines = ["", f"{'#' * depth} `{path}`", "", _escape(inspect.cleandoc(help_text or callback.__doc__ or ""))]
    lines += ["", "```console", f"$ {usage}", "```"]
    if arguments:
        lines += ["", "**Arguments**:", ""]
        lines += [f"* `{name.upper()}`: {_escape(info.help or '')}" for name, _, _, info, _ in arguments]
    if options:
        lines += ["", "**Options**:", ""]
        lines += [_option_line(*option) for option in options]
    return lines


def _group(group: typer.Typer, path: str, depth: int) -> list[str]:
    lines = []
    for command in group.registered_commands:
        name = command.name or command.callback.__name__.replace("_", "-")
        lines += _command(f"{path} {name}", command.callback, command.help, depth)
    for sub in group.registered_groups:
        lines += ["", f"{'#' * depth} `{path} {sub.name}`", "", _escape(sub.typer_instance.info.help or "")]
        lines += _group(sub.typer_instance, f"{path} {sub.name}", depth + 1)
    return lines


def render() -> str:
    """The reference as Markdown."""
    lines = [HEADER.rstrip("\n")]
    root = app.registered_callback
    if root is not None:
        lines += ["", "```console", f"$ {NAME} [OPTIONS] COMMAND [ARGS]...", "```", "", "**Options**:", ""]
        lines += [_option_line(*p) for p in _parameters(root.callback) if isinstance(p[3], OptionInfo)]
    lines += _group(app, NAME, 2)
    return "\n".join(line.rstrip() for line in lines) + "\n"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(f"usage: {REGENERATE}", file=sys.stderr)
        return 2
    Path(argv[0]).write_text(render(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
