"""``inspect``'s table in a log (a pipe, CI: no terminal) is one row per mesh, on as few lines as its
cells hold, whatever width the environment claims; on a terminal Rich still fits it to the window."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _farm_scene import add_box
from typer.testing import CliRunner

from styletex_usd.cli.inspect import look_label, print_report, uv_cell
from styletex_usd.cli.main import app
from styletex_usd.console import Output

MESHES = 24


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """Many meshes at long prim paths (a set-dressing layout), a third of them without UVs."""
    from pxr import Usd, UsdGeom

    path = tmp_path_factory.mktemp("log_table") / "kitchen.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    for k in range(MESHES):
        prim = (
            f"/World/Environment/SetDressing_Kitchen_Counter/Props_Group_{k // 5}/"
            f"Ceramic_Storage_Jar_With_Lid_{k:03d}/Geometry/Mesh_Body"
        )
        add_box(stage, prim, offset=(2.0 * k, 0.0, 0.0), uvs=k % 3 != 0)
    stage.GetRootLayer().Save()
    return path


def report_of(scene: Path) -> dict:
    result = CliRunner().invoke(app, ["inspect", str(scene), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def table_rows(text: str) -> list[str]:
    """The lines of the mesh table between its header rule and its bottom rule."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(("┡", "|-")))
    stop = next(i for i, line in enumerate(lines) if i > start and line.startswith(("└", "+-")))
    return lines[start + 1 : stop]


def needed_lines(row: dict) -> int:
    """The most lines one of the row's cells holds of its own (the UV and old-look cells here)."""
    return max(1, len(uv_cell(row).splitlines()), len(look_label(row.get("look")).splitlines()))


def assert_one_row_per_mesh(text: str, report: dict) -> None:
    rows = table_rows(text)
    assert len(report["objects"]) == MESHES
    assert len(rows) == sum(needed_lines(row) for row in report["objects"])
    for row in report["objects"]:
        holding = [line for line in rows if f" {row['prim']} " in line]
        assert len(holding) == 1, row["prim"]  # the whole path, once
        assert f" {row['prompt']} " in holding[0]  # the prompt, not broken, on the row's first line


def run_piped(scene: Path, columns: str) -> str:
    env = {**os.environ, "COLUMNS": columns}
    done = subprocess.run(
        [sys.executable, "-m", "styletex_usd.cli.main", "inspect", str(scene)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return done.stderr


def test_piped_the_table_has_one_row_per_mesh_whatever_columns_says(scene):
    report = report_of(scene)
    narrow = run_piped(scene, "40")
    assert_one_row_per_mesh(narrow, report)
    assert run_piped(scene, "250") == narrow  # the claimed width plays no part
    assert all(line == line.rstrip() for line in narrow.splitlines())  # no padding out to the width


def test_through_the_cli_runner_the_table_has_one_row_per_mesh(scene):
    result = CliRunner().invoke(app, ["inspect", str(scene)], env={"COLUMNS": "60"})
    assert result.exit_code == 0, result.output
    assert_one_row_per_mesh(result.stderr, report_of(scene))


def test_on_a_terminal_the_table_is_fitted_to_its_width(scene):
    from rich.console import Console

    report = report_of(scene)
    stream = io.StringIO()
    out = Output()
    out._console = Console(file=stream, force_terminal=True, width=100, color_system=None)
    print_report(out, report)
    lines = stream.getvalue().splitlines()
    assert max(len(line) for line in lines) <= 100
    # Folded to fit, as Rich does on a terminal: no line holds a whole prim path.
    assert not any(row["prim"] in line for row in report["objects"] for line in lines)
    assert len(table_rows(stream.getvalue())) > 2 * MESHES


def test_stylize_s_results_table_in_a_log_keeps_every_prim_path_and_texture_whole(tmp_path):
    """The same for ``stylize``'s table of results (prim, status, UV set, seconds, texture): piped,
    each object is one line holding its whole prim path and texture path, at any claimed width."""
    from _farm_scene import FAST, STYLE_IMAGE
    from pxr import Usd, UsdGeom

    scene = tmp_path / "shelf.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    shelf = "/World/Environment/SetDressing_Pantry_Shelf"
    prims = [f"{shelf}/Ceramic_Storage_Jar_{k:03d}/Geometry/Body" for k in range(2)]
    for k, prim in enumerate(prims):
        add_box(stage, prim, offset=(2.0 * k, 0.0, 0.0))
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "styletex_usd.cli.main", "stylize", str(scene), "--style", str(STYLE_IMAGE)]
    done = subprocess.run(
        [*argv, *FAST, "-o", str(out), "--workers", "1"],
        capture_output=True,
        text=True,
        env={**os.environ, "COLUMNS": "40"},
        check=True,
    )
    rows = table_rows(done.stderr)
    assert len(rows) == len(prims)
    results = {json.loads(p.read_text())["prim"]: p.parent for p in (out / "objects").glob("*/result.json")}
    for prim, row in zip(prims, rows, strict=True):
        assert f" {prim} " in row
        assert f"objects/{results[prim].name}/basecolor.png" in row
