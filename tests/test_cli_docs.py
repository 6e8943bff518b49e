"""docs/cli.md is the command reference as the code gives it now: a new or changed option, command
or help text without the file written again fails here, naming the command that writes it."""

from __future__ import annotations

import difflib
from pathlib import Path

from styletex_usd.cli.docs import REGENERATE, render

CLI_MD = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


def test_docs_cli_md_is_what_the_app_generates_now():
    written = CLI_MD.read_text(encoding="utf-8") if CLI_MD.is_file() else ""
    expected = render()
    if written != expected:
        diff = "".join(
            difflib.unified_diff(
                written.splitlines(keepends=True),
                expected.splitlines(keepends=True),
                "docs/cli.md",
                "the app now",
                n=1,
            )
        )
        raise AssertionError(f"docs/cli.md is out of date: run `{REGENERATE}` and commit it\n{diff[:4000]}")


def test_the_reference_names_every_command_and_option():
    """Each command has its own section, and every option of it is listed there (the check above
    compares the file with the generator; this one, the generator with the app)."""
    import re

    from typer.main import get_command

    from styletex_usd.cli.main import app

    text = render()
    sections = dict(re.findall(r"^#+ `([^`]+)`\n(.*?)(?=^#|\Z)", text, flags=re.M | re.S))

    def walk(command, prefix):
        yield prefix, command
        for name, sub in getattr(command, "commands", {}).items():
            yield from walk(sub, f"{prefix} {name}")

    commands = list(walk(get_command(app), "styletex-usd"))
    assert len(commands) > 7
    for path, command in commands[1:]:
        assert path in sections, f"no section for {path}"
        listed = re.findall(r"^\* `([^`]+)`", sections[path], flags=re.M)
        for param in command.params:
            if param.param_type_name == "option":
                assert any(param.opts[0] in entry.split() or f"{param.opts[0]}," in entry for entry in listed), (
                    path,
                    param.opts,
                )


def test_angle_brackets_outside_code_are_escaped_and_the_text_is_width_independent(monkeypatch):
    text = render()
    monkeypatch.setenv("COLUMNS", "30")
    assert render() == text
    assert "OUTDIR/\\<scene\\>.styletex.usdz" in text  # else a Markdown page drops "<scene>"
    assert "`-o, --output PATH`" in text and "`--models PATH`" in text  # code spans are left as they are
