"""Bad scenes, end to end through ``styletex-usd stylize``: missing, a folder, not USD, a truncated
.usdc, no meshes -> one line naming the file and the fix, exit 2, nothing written; a .usdz (read-only)
and only instance proxies work; unresolved sublayers/references are warned and the rest goes on."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, add_box, invoke, tree_digest, write_scene


def stylize(scene: Path, out: Path, *extra):
    return invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json", *extra])


def assert_refused(result, out: Path, *words: str) -> None:
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output and result.stdout == ""
    for word in words:
        assert word in lines[0], lines[0]
    assert not out.exists()  # nothing written, not even the output folder


def test_missing_scene(tmp_path):
    scene = tmp_path / "nope.usda"
    assert_refused(stylize(scene, tmp_path / "out"), tmp_path / "out", f"@{scene}@")


def test_a_folder_as_scene(tmp_path):
    assert_refused(stylize(tmp_path, tmp_path / "out"), tmp_path / "out", f"@{tmp_path}@")


@pytest.mark.parametrize(
    "name, data",
    [("notes.txt", b"hello"), ("garbage.usda", b"#usda 1.0\n(((( not usd"), ("binary.usd", bytes(range(256)) * 4)],
)
def test_not_usd(tmp_path, name, data):
    scene = tmp_path / name
    scene.write_bytes(data)
    assert_refused(stylize(scene, tmp_path / "out"), tmp_path / "out", f"@{scene}@")


def test_truncated_usdc(tmp_path):
    from pxr import Usd

    source = write_scene(tmp_path / "src" / "shot.usda")
    scene = tmp_path / "shot.usdc"
    Usd.Stage.Open(str(source)).Export(str(scene))
    data = scene.read_bytes()
    scene.write_bytes(data[: len(data) // 2])
    assert_refused(stylize(scene, tmp_path / "out"), tmp_path / "out", f"@{scene}@")


def test_no_meshes(tmp_path):
    from pxr import Usd, UsdGeom

    scene = tmp_path / "empty.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    UsdGeom.Xform.Define(stage, "/World")
    UsdGeom.Camera.Define(stage, "/World/Cam")
    stage.GetRootLayer().Save()
    assert_refused(stylize(scene, tmp_path / "out"), tmp_path / "out", "no mesh to texture", "inspect")


@pytest.mark.slow
def test_usdz_is_read_and_never_written(tmp_path):
    from pxr import UsdUtils

    source = write_scene(tmp_path / "src" / "shot.usda", ["Crate"])
    scene = tmp_path / "shot.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(source), str(scene))
    before = scene.read_bytes()
    result = stylize(scene, tmp_path / "out")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert [o["status"] for o in summary["objects"]] == ["ok"]
    assert scene.read_bytes() == before
    layer = Path(summary["output_layer"]).read_text()
    assert "@../shot.usdz@" in layer


@pytest.mark.slow
def test_unresolved_sublayer_and_reference_are_warned_and_the_rest_goes_on(tmp_path):
    from pxr import Usd, UsdGeom

    scene = tmp_path / "shot.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    stage.GetRootLayer().subLayerPaths.append("./missing_sublayer.usda")
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    add_box(stage, "/World/Crate")
    stage.DefinePrim("/World/Ghost").GetReferences().AddReference("./gone.usda")
    stage.GetRootLayer().Save()
    before = tree_digest(tmp_path)
    result = stylize(scene, tmp_path / "out")
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert any("missing_sublayer.usda" in w for w in warnings), result.stderr
    assert any("gone.usda" in w for w in warnings), result.stderr
    summary = json.loads(result.stdout)
    assert [(o["prim"], o["status"]) for o in summary["objects"]] == [("/World/Crate", "ok")]
    assert {k: v for k, v in tree_digest(tmp_path).items() if not k.startswith("out/")} == before


@pytest.mark.slow
def test_only_instance_proxies_are_textured_once_through_their_prototype(tmp_path):
    from pxr import Usd, UsdGeom

    asset = write_scene(tmp_path / "asset.usda", ["Crate"])
    scene = tmp_path / "shot.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    for index in range(3):
        prim = stage.DefinePrim(f"/World/Crate_{index}")
        prim.GetReferences().AddReference(f"./{asset.name}", "/World")
        prim.SetInstanceable(True)
        UsdGeom.XformCommonAPI(prim).SetTranslate((3.0 * index, 0.0, 0.0))
    stage.GetRootLayer().Save()
    result = stylize(scene, tmp_path / "out")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert len(summary["objects"]) == 1 and summary["objects"][0]["status"] == "ok"
    from pxr import UsdShade

    layer = Usd.Stage.Open(summary["output_layer"])
    material = summary["objects"][0]["material"]
    assert material.startswith("/World/Crate_0/")  # under the first instance, in the prototype
    for index in range(3):
        mesh = layer.GetPrimAtPath(f"/World/Crate_{index}/Crate")
        assert mesh.IsInstanceProxy()  # still instanced
        # The binding a renderer resolves is the mesh's own (an instance proxy of the prototype's mesh).
        targets = UsdShade.MaterialBindingAPI(mesh).GetDirectBindingRel().GetTargets()
        assert [str(t) for t in targets] == [material.replace("/Crate_0/", f"/Crate_{index}/")]
    assert len(layer.GetPrototypes()) == 1
