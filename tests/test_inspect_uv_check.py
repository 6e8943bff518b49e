"""inspect's UV check (overlapping islands, read on the triangles as stylize reads them) runs once per
distinct mesh content and never for a mesh without a UV set."""

from __future__ import annotations

from pathlib import Path

import pytest
from _farm_scene import add_box

from styletex_usd import uv_coverage
from styletex_usd.cli import inspect
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.stage_io import open_stage

COPIES = 6


def stack_uvs(mesh) -> None:
    """Every face of the box on one and the same UV square: islands wholly overlapping."""
    from pxr import Gf, UsdGeom, Vt

    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    st.Set(Vt.Vec2fArray([Gf.Vec2f(*uv) for _ in range(6) for uv in ((0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9))]))


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """COPIES copies of one box with UVs, a box like them but with stacked UVs, one of another size,
    and three boxes without UVs."""
    from pxr import Usd, UsdGeom

    path = tmp_path_factory.mktemp("uv_check") / "props.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    for k in range(COPIES):
        add_box(stage, f"/World/Copy_{k}")
    stack_uvs(add_box(stage, "/World/Stacked"))
    add_box(stage, "/World/Larger", size=2.0)
    for k in range(3):
        add_box(stage, f"/World/Bare_{k}", size=1.0 + k, uvs=False)
    stage.GetRootLayer().Save()
    return path


@pytest.fixture
def counted(monkeypatch):
    """The meshes the check reads, and the layouts the rasteriser counts, as they happen."""
    read: list[str] = []
    rasterised: list[int] = []
    layout_problem, covered_and_overlapped = inspect._layout_problem, uv_coverage.covered_and_overlapped

    def reading(stage, prim_path, uv_name, time):
        read.append(prim_path)
        return layout_problem(stage, prim_path, uv_name, time)

    def rasterising(corners, resolution):
        rasterised.append(len(corners))
        return covered_and_overlapped(corners, resolution)

    monkeypatch.setattr(inspect, "_layout_problem", reading)
    monkeypatch.setattr(uv_coverage, "covered_and_overlapped", rasterising)
    return read, rasterised


def verdicts_of(scene: Path, include: list[str] | None = None) -> dict:
    stage = open_stage(scene)
    scan = scan_stage(stage, include=include or [], geometry=False)
    return inspect.uv_verdicts(stage, scan.objects, uv_name=None, time=None)


def test_identical_meshes_are_checked_once_and_share_the_verdict(scene, counted):
    read, rasterised = counted
    verdicts = verdicts_of(scene)
    assert len(verdicts) == COPIES + 5
    # One check for the six copies, one each for the stacked and the larger box; none for the bare.
    assert sorted(read) == ["/World/Copy_0", "/World/Larger", "/World/Stacked"]
    assert len(rasterised) == 3
    for k in range(COPIES):
        assert verdicts[f"/World/Copy_{k}"]["uv"] == {"name": "st", "interpolation": "faceVarying"}
    # Same points and faces as the copies, other UVs: a verdict of its own.
    stacked = verdicts["/World/Stacked"]
    assert stacked["uv"] is None and "overlapping islands" in stacked["uv_unused"][0]["reason"]


def test_a_mesh_without_a_uv_set_never_reaches_the_check(scene, counted):
    read, rasterised = counted
    verdicts = verdicts_of(scene, include=["/World/Bare_*"])
    assert len(verdicts) == 3
    assert read == [] and rasterised == []
    assert all(v["uv"] is None and v["new_uv"]["source"] == "xatlas" for v in verdicts.values())


def test_the_command_reads_and_checks_each_distinct_mesh_once(scene, monkeypatch):
    """inspect's table and its forecast of what stylize will do share one read of each distinct
    mesh and one check of each distinct UV layout; the verdicts are the check's."""
    import json

    from typer.testing import CliRunner

    from styletex_usd.cli.main import app
    from styletex_usd.scene import extract

    read: list[str] = []
    rasterised: list[int] = []
    read_mesh, covered_and_overlapped = extract.read_mesh, uv_coverage.covered_and_overlapped

    def reading(stage, prim_path, **options):
        read.append(prim_path)
        return read_mesh(stage, prim_path, **options)

    def rasterising(corners, resolution):
        rasterised.append(len(corners))
        return covered_and_overlapped(corners, resolution)

    monkeypatch.setattr(extract, "read_mesh", reading)
    monkeypatch.setattr(uv_coverage, "covered_and_overlapped", rasterising)
    result = CliRunner().invoke(app, ["inspect", str(scene), "--json"])
    assert result.exit_code == 0, result.output
    # The copies once, the stacked and the larger box, and each bare box (the texel density sizes it).
    assert sorted(read) == [
        "/World/Bare_0",
        "/World/Bare_1",
        "/World/Bare_2",
        "/World/Copy_0",
        "/World/Larger",
        "/World/Stacked",
    ]
    # The larger box has the copies' UV layout (the check reads the UVs alone): one check for both.
    assert len(rasterised) == 2
    rows = {row["prim"]: row for row in json.loads(result.stdout)["objects"]}
    assert rows["/World/Stacked"]["uv"] is None and rows["/World/Stacked"]["uv_plan"]["uv"] == "xatlas"
    assert "overlapping islands" in rows["/World/Stacked"]["uv_unused"][0]["reason"]
    for k in range(COPIES):
        assert rows[f"/World/Copy_{k}"]["uv"]["name"] == "st"
