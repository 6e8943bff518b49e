"""``styletex-usd inspect`` through the real CLI app: the JSON contract, the table, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _paths import EXAMPLES_DIR, SCENES_DIR
from typer.testing import CliRunner

from styletex_usd.cli.main import app

MARKET = EXAMPLES_DIR / "scenes" / "market" / "market.usda"
TEXCOORD = SCENES_DIR / "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda"
PYRAMIDS = SCENES_DIR / "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda"


def invoke(*args: str):
    return CliRunner().invoke(app, ["inspect", *args], env={"COLUMNS": "300"})


def inspect_json(*args: str) -> dict:
    result = invoke(*args, "--json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.mark.skipif(not TEXCOORD.is_file(), reason="no shared scenes")
def test_json_lists_uvs_and_the_mesh_without_uvs() -> None:
    report = inspect_json(str(TEXCOORD), "--style", "styles/ink_wash.png")
    assert set(report) >= {"objects", "skipped", "invalid", "warnings", "up_axis", "meters_per_unit"}
    labels = {o["prim"]: o["uv_label"] for o in report["objects"]}
    assert labels.pop("/Asset/Scenes/Scene/BackPlane/BackPlaneMesh/submesh") == "none: xatlas, new primvars:st"
    assert set(labels.values()) == {"st0 (vertex)"}
    back = next(o for o in report["objects"] if o["prim"].endswith("/BackPlaneMesh/submesh"))
    assert back["uv"] is None and back["uv_unused"] == [] and back["new_uv"] == {"source": "xatlas", "primvar": "st"}
    first = report["objects"][0]
    assert first["triangles"] == 2 and first["prompt"].endswith("ink wash style")
    assert first["bound_material"].startswith("/Asset/Materials/")


@pytest.mark.skipif(not PYRAMIDS.is_file(), reason="no shared scenes")
def test_json_reports_instancing() -> None:
    report = inspect_json(str(PYRAMIDS))
    assert all(o["instanced"] and len(o["instance_roots"]) == 1 for o in report["objects"])
    assert {o["instance_roots"][0] for o in report["objects"]} == {
        "/World/Pyramid_NoCreases",
        "/World/Pyramid_EdgeCreases",
        "/World/Pyramid_CornerCreases",
    }
    # No --style: the scan is still shown, the prompt says the style is missing.
    assert all(o["style"] is None and o["style_error"] for o in report["objects"])


@pytest.mark.skipif(not MARKET.is_file(), reason="no example scene")
def test_selection_options_and_the_table() -> None:
    report = inspect_json(
        str(MARKET),
        "--exclude",
        "*/Apples/*",
        "--style",
        "ink.png",
        "--prompt",
        "a {name} painted in {style}",
        "--style-prompt",
        "sumi-e",
    )
    prims = [o["prim"] for o in report["objects"]]
    assert prims and not any("/Apples/" in p for p in prims)
    assert all(o["prompt"].startswith("a ") and o["prompt"].endswith(" painted in sumi-e") for o in report["objects"])
    assert {s["reason"] for s in report["skipped"] if "/Apples/" in s["prim"]} == {"excluded by --exclude"}

    table = invoke(str(MARKET), "--style", "ink.png")
    assert table.exit_code == 0
    assert table.stdout == ""  # the table is for people: on stderr
    assert "/Market/Barrel/Barrel" in table.stderr and "skipped" in table.stderr


def test_exit_2_for_unreadable_input(tmp_path: Path) -> None:
    missing = invoke(str(tmp_path / "missing.usda"))
    assert missing.exit_code == 2 and "does not exist" in missing.stderr

    folder = invoke(str(tmp_path))
    assert folder.exit_code == 2 and "is a directory" in folder.stderr

    garbage = tmp_path / "garbage.usda"
    garbage.write_text("hello, this is plain text\n")
    result = invoke(str(garbage), "--json")
    assert result.exit_code == 2 and result.stdout == ""
    error_lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(error_lines) == 1 and error_lines[0].startswith("error: ") and "garbage.usda" in error_lines[0]
    assert "Traceback" not in result.stderr and "pxrInternal" not in result.stderr


def test_bad_prompt_template_is_exit_2(tmp_path: Path) -> None:
    result = invoke(str(tmp_path / "any.usda"), "--prompt", "{name} {color}")
    assert result.exit_code == 2 and "--prompt" in result.stderr
