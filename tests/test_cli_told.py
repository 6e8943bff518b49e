"""What the CLI tells a user of a real scene: the UV sets ``stylize`` will not use, said once per
kind on the console with the primvar it writes instead, and per mesh by ``inspect``; skipped prims
summed up per reason (a layout of many instances of one prop is one row); names that keep the
prim's own name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, add_box, invoke

from styletex_usd.naming import prim_slug

# Each face's UVs cover the whole square: every face lies on the others (100 % overlap).
STACKED = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] * 6


def _uv(mesh, name: str, values) -> None:
    from pxr import Gf, Sdf, UsdGeom, Vt

    primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(name, Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*uv) for uv in values]))


def write_uv_scene(path: Path) -> Path:
    """Boxes under /World: one with a clean atlas (``Good``, which also holds an unread ``lightmap``
    set), two whose ``st`` islands lie on each other, one whose only set (``uv``) overlaps, one whose
    ``st`` is all zero, two with no UVs."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    good = add_box(stage, "/World/Good", offset=(0, 0, 0))
    _uv(good, "lightmap", STACKED)
    for index, name in enumerate(("StackedA", "StackedB")):
        _uv(add_box(stage, f"/World/{name}", offset=(2.0 + 2 * index, 0, 0), uvs=False), "st", STACKED)
    _uv(add_box(stage, "/World/OnlyUv", offset=(6, 0, 0), uvs=False), "uv", STACKED)
    _uv(add_box(stage, "/World/Zero", offset=(8, 0, 0), uvs=False), "st", [(0.0, 0.0)] * 24)
    add_box(stage, "/World/BareA", offset=(10, 0, 0), uvs=False)
    add_box(stage, "/World/BareB", offset=(12, 0, 0), uvs=False)
    stage.GetRootLayer().Save()
    return path


def write_teapots(path: Path, count: int = 40) -> Path:
    """``count`` instances of one two-mesh prototype (``Body`` with UVs, ``Lid`` without), five
    meshes under ``/World/Junk`` to exclude, and a guide mesh."""
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    proto = stage.CreateClassPrim("/Proto")
    add_box(stage, "/Proto/Body")
    add_box(stage, "/Proto/Lid", offset=(0, 1, 0), uvs=False)
    assert proto
    for index in range(count):
        prim = UsdGeom.Xform.Define(stage, f"/World/Teapots/Teapot_{index:02d}").GetPrim()
        prim.GetInherits().AddInherit("/Proto")
        prim.SetInstanceable(True)
        UsdGeom.XformCommonAPI(prim).SetTranslate(Gf.Vec3d(2.0 * index, 0, 0))
    for index in range(5):
        add_box(stage, f"/World/Junk/Box_{index}", offset=(0, 0, 3.0 + 2 * index))
    guide = add_box(stage, "/World/Guide", offset=(0, 0, -3))
    UsdGeom.Imageable(guide).CreatePurposeAttr(UsdGeom.Tokens.guide)
    stage.GetRootLayer().Save()
    return path


def inspect(*args) -> object:
    from typer.testing import CliRunner

    from styletex_usd.cli.main import app

    return CliRunner().invoke(app, ["inspect", *map(str, args)], env={"COLUMNS": "300"})


def test_inspect_sums_up_the_instance_proxies_of_a_prototype_in_one_row(tmp_path):
    scene = write_teapots(tmp_path / "teapots.usda")
    table = inspect(scene, "--exclude", "/World/Junk/*")
    assert table.exit_code == 0, table.output
    lines = table.stderr.splitlines()
    proxies = [line for line in lines if "instance proxies of" in line]
    assert len(proxies) == 1, table.stderr  # 78 proxies (39 instances x 2 meshes): one row
    assert "78 instance proxies of </World/Teapots/Teapot_00>" in proxies[0]
    assert (
        "textured once through its 2 meshes: </World/Teapots/Teapot_00/Body>, </World/Teapots/Teapot_00/Lid>"
        in (proxies[0])
    )
    assert any("5 prims: /World/Junk/Box_0, /World/Junk/Box_1, /World/Junk/Box_2, ..." in line for line in lines)
    assert "excluded by --exclude" in table.stderr and "guide purpose" in table.stderr
    assert "84 skipped (one row per reason; --verbose lists all 84)" in table.stderr
    assert len(lines) < 40, table.stderr  # not a row per instance
    assert "Teapot_39/Body" not in table.stderr

    verbose = inspect(scene, "--exclude", "/World/Junk/*", "-v")
    assert verbose.exit_code == 0, verbose.output
    assert "/World/Teapots/Teapot_39/Body" in verbose.stderr and "/World/Junk/Box_4" in verbose.stderr
    assert "84 skipped" in verbose.stderr and "one row per reason" not in verbose.stderr

    report = json.loads(inspect(scene, "--exclude", "/World/Junk/*", "--json").stdout)
    assert len(report["skipped"]) == 84  # every prim, as before
    summary = {entry["label"]: entry for entry in report["skipped_summary"]}
    assert sum(entry["count"] for entry in summary.values()) == 84
    teapots = summary["78 instance proxies of </World/Teapots/Teapot_00>"]
    assert teapots["prototype"] == "/World/Teapots/Teapot_00"
    assert teapots["textured_through"] == ["/World/Teapots/Teapot_00/Body", "/World/Teapots/Teapot_00/Lid"]
    assert len(teapots["prims"]) == 3
    assert summary["/World/Guide"] == {
        "label": "/World/Guide",
        "reason": "guide purpose",
        "count": 1,
        "prims": ["/World/Guide"],
    }
    # The prototype's meshes are the objects, once each, with every instance.
    assert [(o["prim"], len(o["instance_roots"])) for o in report["objects"]] == [
        ("/World/Teapots/Teapot_00/Body", 40),
        ("/World/Teapots/Teapot_00/Lid", 40),
    ]


@pytest.fixture(scope="module")
def uv_run(tmp_path_factory):
    """``stylize --json`` of the UV scene, and ``inspect --json`` of it."""
    folder = tmp_path_factory.mktemp("uvs")
    scene = write_uv_scene(folder / "uvs.usda")
    run = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", folder / "out", "--json"])
    assert run.exit_code == 0, run.output
    report = inspect(scene, "--style", STYLE_IMAGE, "--json")
    assert report.exit_code == 0, report.output
    summary = json.loads(run.stdout)
    for record in summary["objects"]:  # the primvar each material reads, from the object's result
        kept = json.loads((folder / "out" / "objects" / prim_slug(record["prim"]) / "result.json").read_text())
        record["uv_primvar"] = kept["uv_primvar"]
    return scene, run, summary, json.loads(report.stdout)


def test_stylize_says_each_kind_of_uv_fallback_once_with_the_primvar_it_writes(uv_run):
    from pxr import Usd

    _, run, summary, _ = uv_run
    lines = [line for line in run.stderr.splitlines() if line.startswith("uv: ")]
    assert lines == [
        "uv: 4 meshes have UV sets that overlap or are unusable (3 overlapping islands, 1 all one value): they get"
        " new xatlas UVs, written as primvars:st_styletex (1 as primvars:st); their own sets stay as authored",
        "uv: 2 meshes have no UVs: they get xatlas UVs, written as primvars:st",
    ]
    # What the lines say is what the layer holds: the new set under that name, the authored one kept.
    stage = Usd.Stage.Open(summary["output_layer"])
    layer = Usd.Stage.Open(summary["output_layer"]).GetRootLayer()
    written = {}
    for record in summary["objects"]:
        spec = layer.GetPropertyAtPath(f"{record['prim']}.primvars:{record['uv_primvar']}")
        written[record["prim"]] = record["uv_primvar"] if spec is not None else None
        assert stage.GetPrimAtPath(record["prim"]).GetAttribute(f"primvars:{record['uv_primvar']}").HasValue()
    assert written == {
        "/World/Good": None,  # its own st: nothing new written
        "/World/StackedA": "st_styletex",
        "/World/StackedB": "st_styletex",
        "/World/OnlyUv": "st",
        "/World/Zero": "st_styletex",
        "/World/BareA": "st",
        "/World/BareB": "st",
    }
    # The per-object words stay in --json.
    stacked = next(r for r in summary["objects"] if r["prim"] == "/World/StackedA")
    assert any("overlapping islands" in w for w in stacked["warnings"])


def test_inspect_says_which_uv_sets_stylize_will_not_use_and_why(uv_run):
    scene, _, summary, report = uv_run
    objects = {o["prim"]: o for o in report["objects"]}
    unused = {prim: [(u["name"], u["kind"]) for u in o["uv_unused"]] for prim, o in objects.items()}
    assert unused == {
        "/World/Good": [("lightmap", "not read")],
        "/World/StackedA": [("st", "overlapping islands")],
        "/World/StackedB": [("st", "overlapping islands")],
        "/World/OnlyUv": [("uv", "overlapping islands")],
        "/World/Zero": [("st", "all one value")],
        "/World/BareA": [],
        "/World/BareB": [],
    }
    assert objects["/World/StackedA"]["uv_unused"][0]["reason"] == (
        "100% of the UV area is covered by overlapping islands"
    )
    assert objects["/World/Good"]["uv"]["name"] == "st" and objects["/World/StackedA"]["uv"] is None
    # inspect foretells what stylize did: the set it read, or the primvar of the new one.
    for record in summary["objects"]:
        row = objects[record["prim"]]
        if record["uv"] == "xatlas":
            assert row["uv"] is None and row["new_uv"] == {"source": "xatlas", "primvar": record["uv_primvar"]}
        else:
            assert row["new_uv"] is None and record["uv"] == f"existing:{row['uv']['name']}"

    table = inspect(scene, "--style", STYLE_IMAGE)
    assert table.exit_code == 0, table.output
    assert "xatlas, new primvars:st_styletex" in table.stderr
    assert "not used: st (faceVarying): 100% of the UV area is covered by overlapping islands" in table.stderr
    assert "not used: lightmap (faceVarying): not read: stylize reads one UV set, 'st'" in table.stderr


def test_a_folder_of_an_earlier_name_is_computed_anew_and_the_rest_reused(tmp_path):
    """Object folders are named after their prim: a result kept under another name (an earlier
    version's) is not found, so that object is computed again (``new``); the others are reused."""
    from pxr import Usd, UsdGeom

    scene = tmp_path / "long.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    long = "/World/Scene/Objects/Object__Elefant_Monochord_Play/Body/ElefantWithMonochord"
    add_box(stage, long)
    add_box(stage, "/World/Crate", offset=(3, 0, 0))
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    first = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    assert first.exit_code == 0, first.output
    folder = next((out / "objects").glob("World--*ElefantWithMonochord-*"))
    folder.rename(out / "objects" / ("ject__Elefant_Monochord_Play__Body__ElefantWithMonochord-" + folder.name[-10:]))
    again = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    assert again.exit_code == 0, again.output
    reasons = {r["prim"]: r["reason"] for r in json.loads(again.stdout)["objects"]}
    assert reasons == {long: "new", "/World/Crate": "reused"}
    assert folder.is_dir() and (folder / "result.json").is_file()
