"""The exit codes the README promises: 0 all done, 1 some objects failed, 2 bad usage or unreadable
input, 3 an internal error (one line, the traceback only with --debug)."""

from __future__ import annotations

from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, write_scene

from styletex_usd.errors import EXIT_INTERNAL, EXIT_OK, EXIT_SOME_FAILED, EXIT_USAGE


def error_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error:")]


def test_0_when_every_object_is_done(tmp_path: Path):
    scene = write_scene(tmp_path / "ok.usda", ["Crate"])
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", tmp_path / "out"])
    assert done.exit_code == EXIT_OK == 0, done.output


def test_1_when_some_objects_failed(tmp_path: Path):
    from _bad_meshes import write_bad_mesh_scene

    scene = write_bad_mesh_scene(tmp_path / "bad.usda")
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", tmp_path / "out"])
    assert done.exit_code == EXIT_SOME_FAILED == 1, done.output
    assert (tmp_path / "out" / "bad.styletex.usda").is_file()  # the others are still written


@pytest.mark.parametrize("args", [["inspect", "missing.usda"], ["stylize", "missing.usda", "--style", "x.png"]])
def test_2_for_unreadable_input(tmp_path: Path, args):
    done = invoke([args[0], tmp_path / args[1], *args[2:]])
    assert done.exit_code == EXIT_USAGE == 2
    assert len(error_lines(done)) == 1 and "does not exist" in error_lines(done)[0]


def test_3_for_an_internal_error_with_the_debug_hint(tmp_path: Path, monkeypatch):
    from styletex_usd.scene import extract

    def broken(*args, **kwargs):
        raise ValueError("a bug\nover two lines")

    monkeypatch.setattr(extract, "scan_stage", broken)
    scene = write_scene(tmp_path / "ok.usda", ["Crate"])
    done = invoke(["inspect", scene])
    assert done.exit_code == EXIT_INTERNAL == 3
    assert error_lines(done) == [
        "error: internal error: ValueError: a bug over two lines (rerun with --debug for the traceback and report it)"
    ]
    assert "Traceback" not in done.output

    debug = invoke(["inspect", scene, "--debug"])
    assert debug.exit_code == 3
    assert "Traceback" in debug.stderr and "the traceback is above" in error_lines(debug)[0]
