"""Command-line options are declared once: the same option reads the same in every command's
``--help``, closed sets show their choices, and a value outside them is one line naming the option."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from styletex_usd.cli.main import app


def commands() -> dict[str, object]:
    """Every command by its words on the command line ("stylize", "models check", ...)."""
    found = {}
    for name, command in typer.main.get_command(app).commands.items():
        sub = getattr(command, "commands", None)
        if sub:
            found.update({f"{name} {n}": c for n, c in sub.items()})
        else:
            found[name] = command
    return found


def options_by_flag() -> dict[str, dict[str, object]]:
    """flag -> {command: its click parameter}, for every option and argument."""
    table: dict[str, dict[str, object]] = {}
    for name, command in commands().items():
        for param in command.params:
            flag = param.opts[0] if param.opts[0].startswith("-") else f"<{param.name}>"
            table.setdefault(flag, {})[name] = param
    return table


def help_text(words: str) -> str:
    result = CliRunner().invoke(app, [*words.split(), "--help"], env={"COLUMNS": "400"}, terminal_width=400)
    assert result.exit_code == 0, result.output
    return result.output


def test_the_run_commands_share_their_options():
    table = options_by_flag()
    for flag in ("--style", "--prim", "--exclude", "--uv", "--time", "--prompt", "--style-prompt", "--style-content"):
        assert {"stylize", "plan", "inspect"} <= set(table[flag]), flag
    for flag in ("--preset", "--guidance", "--format", "--device", "--models", "--seed", "--force", "--output"):
        assert {"stylize", "plan"} <= set(table[flag]), flag
    everywhere = {"stylize", "plan", "inspect", "assemble", "package", "models check", "models fetch"}
    assert everywhere <= set(table["--debug"])
    for flag in ("--output", "--force", "--quiet"):
        assert {"stylize", "package"} <= set(table[flag]), flag


def test_the_same_option_has_the_same_flags_help_and_choices_everywhere():
    shared = {flag: by for flag, by in options_by_flag().items() if len(by) > 1 and flag != "--help"}
    assert len(shared) >= 20
    for flag, by in shared.items():
        seen = {(tuple(p.opts), tuple(p.secondary_opts), p.help, p.metavar) for p in by.values()}
        assert len(seen) == 1, f"{flag} differs between {sorted(by)}: {seen}"


def test_every_help_screen_shows_the_same_text_for_the_same_option():
    shared = {flag: by for flag, by in options_by_flag().items() if len(by) > 1 and flag.startswith("--")}
    screens = {name: help_text(name) for name in commands()}
    for flag, by in shared.items():
        if flag == "--help":
            continue
        text = next(iter(by.values())).help
        for name in by:
            row = re.compile(rf"^\s*│\s+(\*\s+)?{re.escape(flag)}\s")  # the option's own row of its panel
            lines = [line for line in screens[name].splitlines() if row.match(line)]
            assert lines, f"`{name} --help` does not show {flag}"
            assert text in lines[0], f"`{name} --help` shows {flag} as {lines[0].strip()!r}, not {text!r}"


def test_closed_sets_show_their_choices():
    from styletex_usd.guidance.registry import GUIDANCES

    screen = help_text("stylize")
    assert f"[{'|'.join(GUIDANCES.names())}]" in screen  # the registry's guidances, in its order
    for choices in ("[png|exr|both|tx]", "[auto|cpu|cuda|cuda:N]", "[local|ray]"):
        assert choices in screen
    assert "[tiny|full]" in help_text("models random")


@pytest.mark.parametrize(
    "command, extra, line",
    [
        ("stylize", ["--format", "jpg"], "error: --format jpg: choose png, exr, both or tx."),
        ("plan", ["--format", "jpg", "--tasks", "2"], "error: --format jpg: choose png, exr, both or tx."),
        ("stylize", ["--device", "tpu"], "error: --device tpu: unknown device; use auto, cpu or cuda[:N]."),
        (
            "plan",
            ["--device", "tpu", "--tasks", "2"],
            "error: --device tpu: unknown device; use auto, cpu or cuda[:N].",
        ),
        (
            "stylize",
            ["--guidance", "magic"],
            "error: --guidance magic: unknown guidance; choose one of quilting, embedded, styletex.",
        ),
        (
            "plan",
            ["--guidance", "magic", "--tasks", "2"],
            "error: --guidance magic: unknown guidance; choose one of quilting, embedded, styletex.",
        ),
    ],
)
def test_a_value_outside_a_closed_set_is_one_line_before_any_work(tmp_path: Path, command, extra, line):
    scene = tmp_path / "scene.usda"
    scene.write_text("#usda 1.0\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(app, [command, str(scene), "--style", "ink.png", "-o", str(out), *extra])
    assert result.exit_code == 2, result.output
    assert [row for row in result.stderr.splitlines() if row.strip()] == [line]
    assert not out.exists()


def test_options_the_preset_sets_show_every_presets_real_value():
    """``--help`` says what each shipped preset gives an option it sets (not a stale word), the
    default preset's first; the values are those the validated presets load to."""
    from styletex_usd.cli.options import FORMATS
    from styletex_usd.config import available_presets, load_preset

    presets = {name: load_preset(name) for name in available_presets()}
    default = presets["default"]
    wanted = {
        "--guidance": lambda c: c.guidance,
        "--resolution": lambda c: c.bake.resolution,
        "--iterations": lambda c: c.optimize.iterations,
        "--format": lambda c: next(flag for flag, formats in FORMATS.items() if formats == c.bake.formats),
        "--uv-repack": lambda c: c.bake.uv_repack,
        "--content-guide": lambda c: c.guidance_options["quilting"].get("content_guide", "albedo"),
    }
    for words in ("stylize", "plan"):
        params = {p.opts[0]: p for p in typer.main.get_command(app).commands[words].params}
        shown = {flag: str(p.show_default) for flag, p in params.items() if "preset's" in str(p.show_default)}
        assert set(wanted) <= set(shown), sorted(shown)
        for flag, pick in wanted.items():
            text = shown[flag]
            users = [n for n, c in presets.items() if flag != "--content-guide" or c.guidance == "quilting"]
            assert text.startswith(f"the preset's: {pick(default)} ("), (flag, text)
            for name in users:
                value = str(pick(presets[name]))
                entry = re.search(rf"(?:: |, |\) ){re.escape(value)} \(([^)]*)\)", text)
                assert entry and (name in entry.group(1).split(", ") or entry.group(1) == "every preset"), (
                    flag,
                    name,
                    value,
                    text,
                )
    assert "albedo (default, preview)" in help_text("stylize") and "(the preset's (none))" not in help_text("stylize")
