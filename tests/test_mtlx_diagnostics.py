"""Said once, in words: a stage whose .mtlx references USD cannot compose opens with one note and
nothing on stderr; the run's own output stage repeats nothing; --debug shows USD's own text;
``inspect`` says where each old look comes from."""

from __future__ import annotations

import json

import pytest
from _mtlx_scene import write_mtlx_scene
from typer.testing import CliRunner

from styletex_usd.cli.main import app
from styletex_usd.scene import stage_io
from styletex_usd.scene.extract import scan_stage

NOTE = (
    "1 MaterialX file is referenced (props.mtlx); this USD build cannot compose it, so its materials "
    "are read with MaterialX"
)


@pytest.fixture
def no_echo():
    yield
    stage_io.echo_usd_diagnostics(False)


def test_debug_shows_usd_text_for_that_command_only(tmp_path, capfd):
    scene = write_mtlx_scene(tmp_path)
    done = CliRunner().invoke(app, ["inspect", str(scene), "--json", "--debug"])
    assert done.exit_code == 0, done.output
    assert "Could not open asset" in capfd.readouterr().err
    stage_io.open_stage(scene)  # the next opening in this process is quiet again
    assert capfd.readouterr().err == ""


def test_one_note_and_nothing_on_stderr(tmp_path, capfd):
    scene = write_mtlx_scene(tmp_path)
    warnings = scan_stage(stage_io.open_stage(scene)).warnings
    assert warnings == [NOTE]
    assert capfd.readouterr().err == ""


def test_several_files_are_one_line(tmp_path, capfd):
    scene = write_mtlx_scene(tmp_path)
    text = scene.read_text()
    for index in range(4):  # four more scopes, each referencing its own copy
        (tmp_path / f"extra{index}.mtlx").write_bytes((tmp_path / "props.mtlx").read_bytes())
        text += f'\nover "Extra{index}" (\n    references = @./extra{index}.mtlx@</MaterialX/Materials>\n)\n{{\n}}\n'
    scene.write_text(text)
    warnings = scan_stage(stage_io.open_stage(scene)).warnings
    assert len(warnings) == 1, warnings
    assert warnings[0].startswith("5 MaterialX files are referenced (")
    assert ", ...); this USD build cannot compose them, so their materials" in warnings[0]
    assert capfd.readouterr().err == ""


def test_the_output_stage_repeats_nothing_and_debug_shows_usd(tmp_path, capfd, no_echo):
    scene = write_mtlx_scene(tmp_path)
    stage_io.open_output_stage(scene)
    assert capfd.readouterr().err == ""
    stage_io.echo_usd_diagnostics()
    stage_io.open_stage(scene)
    assert "Could not open asset" in capfd.readouterr().err


def test_inspect_says_where_each_look_comes_from(tmp_path):
    scene = write_mtlx_scene(tmp_path)
    done = CliRunner().invoke(app, ["inspect", str(scene), "--json"])
    assert done.exit_code == 0, done.output
    report = json.loads(done.stdout)
    looks = {row["prim"]: row["look"] for row in report["objects"]}
    assert looks["/Props/Board"]["source"] == "props.mtlx: M_Checker"
    assert looks["/Props/Board"]["texture"] == "checker.png"
    assert looks["/Props/PieceDark/Geo"]["source"] == "props.mtlx: M_Black"
    # The new material of a .mtlx look is a UsdPreviewSurface carrying what the surface shows besides
    # its base colour: here standard_surface's own roughness (0.2, its definition's default).
    carried = looks["/Props/PieceLight/Geo"].pop("new_material")
    assert carried["how"] == "new" and carried["inputs"] == ["roughness"]
    assert looks["/Props/PieceLight/Geo"] == {
        "source": "props.mtlx: M_White",
        "material": "/Props/Materials/M_White",
        "texture": None,
        "texture_status": None,
        "texture_problem": None,
        "mtlx_file": str(tmp_path / "props.mtlx"),
        "mtlx_file_status": "found",
        "mtlx_file_problem": None,
        "note": None,
        "color_input": "base_color",  # an opaque surface is painted from its base colour
    }
    assert report["warnings"] == [NOTE]
    native = CliRunner().invoke(app, ["inspect", str(write_mtlx_scene(tmp_path, native=True)), "--json"])
    rows = {row["prim"]: row["look"] for row in json.loads(native.stdout)["objects"]}
    assert rows["/Props/Board"]["source"] == "mtlx network"
    assert rows["/Props/Board"]["texture"] == "textures/checker.png"
    assert "UsdPreviewSurface says less" in rows["/Props/Board"]["note"]


def test_inspect_table_shows_the_look(tmp_path):
    scene = write_mtlx_scene(tmp_path)
    done = CliRunner().invoke(app, ["inspect", str(scene)], env={"COLUMNS": "250"})
    assert done.exit_code == 0, done.output
    assert "props.mtlx: M_Checker" in done.output and "checker.png" in done.output
    assert "old look" in done.output
