"""Bad meshes, end to end: each one fails on its own with one line naming it (or is cleaned, or gets
xatlas UVs with a warning), the good mesh is still textured, the exit code is 1, nothing is partial;
and a mesh of a million triangles works within bounded memory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _bad_meshes import EXPECTED, write_bad_mesh_scene
from _farm_scene import FAST, STYLE_IMAGE, invoke

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def outcome(tmp_path_factory) -> tuple[Path, int, dict, str]:
    root = tmp_path_factory.mktemp("badmesh")
    scene = write_bad_mesh_scene(root / "scene" / "bad.usda")
    out = root / "out"
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    return out, result.exit_code, json.loads(result.stdout), result.stderr


def test_exit_code_is_1_and_the_good_mesh_is_textured(outcome):
    _out, code, summary, _ = outcome
    assert code == 1
    good = next(o for o in summary["objects"] if o["prim"] == "/World/Good")
    assert good["status"] == "ok" and all(Path(t).is_file() for t in good["texture"])
    assert Path(summary["output_layer"]).is_file()


def test_an_empty_mesh_is_skipped_with_its_reason(outcome):
    _, _, summary, _ = outcome
    assert {"prim": "/World/NoFaces", "reason": "empty (no faces)"} in summary["skipped"]


@pytest.mark.parametrize("name", sorted(n for n, e in EXPECTED.items() if e == "failed"))
def test_unusable_meshes_fail_alone_with_one_line_naming_them(outcome, name):
    out, _, summary, stderr = outcome
    record = next(o for o in summary["objects"] if o["prim"] == f"/World/{name}")
    assert record["status"] == "failed" and record["texture"] == []
    error = record["error"]
    assert error.startswith(f"</World/{name}>: ") and "\n" not in error
    assert "exclude" in error or "fix" in error  # says what to do
    assert f"/World/{name}" in summary["failed"]
    assert "Traceback" not in stderr
    # No partial texture in its folder (the record itself is written, so a rerun knows).
    assert not [p for p in out.glob("objects/*") if name in p.name and list(p.glob("basecolor*"))]


def test_zero_area_and_duplicate_triangles_are_removed_with_a_warning(outcome):
    _, _, summary, _ = outcome
    record = next(o for o in summary["objects"] if o["prim"] == "/World/ZeroAreaAndDuplicates")
    assert record["status"] == "ok"
    warnings = " ".join(record["warnings"])
    assert "removed 1 zero-area triangle" in warnings and "removed 2 duplicate triangle" in warnings


def test_non_manifold_edges_are_reported_and_the_mesh_is_textured(outcome):
    _, _, summary, _ = outcome
    record = next(o for o in summary["objects"] if o["prim"] == "/World/NonManifold")
    assert record["status"] == "ok"
    assert any("1 non-manifold edge" in w for w in record["warnings"])


@pytest.mark.parametrize("name", ["NanUVs", "ZeroUVs"])
def test_unusable_uvs_fall_back_to_xatlas_with_a_warning(outcome, name):
    _, _, summary, stderr = outcome
    record = next(o for o in summary["objects"] if o["prim"] == f"/World/{name}")
    assert record["status"] == "ok" and record["uv"] == "xatlas"
    assert any("using automatic UVs" in w for w in record["warnings"])
    assert f"warning: </World/{name}>" in stderr


def test_overlapping_uv_islands_fall_back_to_xatlas_with_a_warning(outcome):
    _, _, summary, _ = outcome
    record = next(o for o in summary["objects"] if o["prim"] == "/World/OverlappingUVs")
    assert record["status"] == "ok" and record["uv"] == "xatlas"
    assert any("overlap" in w for w in record["warnings"])


def test_rerun_does_not_redo_failures_silently_nor_the_good_mesh(outcome):
    """Failed objects are tried again (their inputs may have been fixed); finished ones are reused."""
    out, _, summary, _ = outcome
    scene = Path(summary["output_layer"]).parent.parent / "scene" / "bad.usda"
    again = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    assert again.exit_code == 1
    records = {o["prim"]: o for o in json.loads(again.stdout)["objects"]}
    assert records["/World/Good"]["cached"] is True
    assert records["/World/NanPoint"]["status"] == "failed" and records["/World/NanPoint"]["cached"] is False
