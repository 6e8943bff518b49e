"""``stylize --variant`` restyles the chosen model: its meshes get the textures, the output layer
selects the same variants (the composed output shows them, with the new materials bound, over an
input whose own layer selects another), ``--json`` records the selections, another selection redoes
exactly the objects whose composed content it changes and the same selection redoes nothing;
``plan`` records them in the manifest, so every task and ``assemble`` compose the same stage."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from _farm_scene import FAST, PREVIEW, STYLE_IMAGE, invoke, run_cli
from _variant_scene import BACK_TRIANGLES, BODY_TRIANGLES, write_instanced_scene, write_variant_scene

pytestmark = pytest.mark.slow  # a few real runs of the tool (a second or two each)

DETAILED = ["--variant", "model=detailed", "--variant", "lod=hi"]
CHOSEN = [
    {"prim": "/World/Chair", "set": "model", "name": "detailed"},
    {"prim": "/World/Chair/Geom/BackRoot", "set": "lod", "name": "hi"},
]


@pytest.fixture()
def scene(tmp_path) -> Path:
    return write_variant_scene(tmp_path / "scene")


def stylize(scene: Path, out: Path, *args, preset=PREVIEW) -> dict:
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *preset, "-o", out, "--json", *map(str, args)])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def reasons(summary: dict) -> dict[str, str]:
    return {o["prim"]: o["reason"] for o in summary["objects"]}


def digests(folder: Path) -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def composed(layer: Path) -> dict[str, tuple[int, str, str | None]]:
    """Per mesh of the output layer's composed stage: (triangles, bound material, the file its
    diffuse colour reads)."""
    from pxr import Usd, UsdGeom, UsdShade

    stage = Usd.Stage.Open(str(layer))
    found = {}
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        triangles = sum(n - 2 for n in UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        surface = material.ComputeSurfaceSource()[0]
        source = surface.GetInput("diffuseColor").GetConnectedSources()[0]
        file = source[0].source.GetPrim().GetAttribute("inputs:file").Get() if source else None
        found[str(prim.GetPath())] = (triangles, str(material.GetPath()), file.resolvedPath if file else None)
    return found


def test_the_chosen_model_is_restyled_and_the_output_shows_it(scene, tmp_path):
    before = digests(scene.parent)
    out = tmp_path / "out"
    plain = stylize(scene, out)
    assert set(reasons(plain)) == {"/World/Chair/Geom/Body", "/World/Chair/Geom/Seat", "/World/Lamp/Shade"}
    assert plain["variants"] == []

    detailed = stylize(scene, out, *DETAILED)
    assert detailed["variants"] == CHOSEN
    # Body is another mesh at the same path, Back exists only in the detailed model; the scene-wide
    # settings (the median size the style scale is, the texel density, the old look) follow the
    # scene's objects, so the other two are painted anew too.
    assert reasons(detailed) == {
        "/World/Chair/Geom/Body": "mesh",
        "/World/Chair/Geom/BackRoot/Back": "new",
        "/World/Chair/Geom/Seat": "scale",
        "/World/Lamp/Shade": "scale",
    }
    shown = composed(out / "shot.styletex.usda")
    assert {p: t for p, (t, _, _) in shown.items()} == {
        "/World/Chair/Geom/Body": BODY_TRIANGLES["detailed"],
        "/World/Chair/Geom/BackRoot/Back": BACK_TRIANGLES["hi"],
        "/World/Chair/Geom/Seat": 12,
        "/World/Lamp/Shade": 12,
    }
    textures = {o["prim"]: o["texture"][0] for o in detailed["objects"]}
    for prim, (_, material, file) in shown.items():
        assert Path(material).name.startswith("StyleTex_"), prim
        assert Path(file) == Path(textures[prim]).resolve(), prim  # the new texture, not the painted one
    assert digests(scene.parent) == before  # the input is only read

    again = stylize(scene, out, "--variant", "lod=hi", "--variant", "model=detailed")  # the same, reordered
    assert set(reasons(again).values()) == {"reused"}
    assert again["variants"] == CHOSEN
    assert invoke(["stylize", scene, "--style", STYLE_IMAGE, *PREVIEW, "-o", out, "--check", *DETAILED]).exit_code == 0
    assert invoke(["stylize", scene, "--style", STYLE_IMAGE, *PREVIEW, "-o", out, "--check"]).exit_code == 1


def test_another_selection_redoes_only_the_objects_whose_content_it_changes(scene, tmp_path):
    """With the scene-wide settings given (not derived from the objects) and an optimising guidance
    (no scene-wide look), an object's texture is its own alone."""
    out = tmp_path / "out"
    pinned = ["--texel-density", "16"]
    stylize(scene, out, *pinned, preset=FAST)
    detailed = stylize(scene, out, *pinned, *DETAILED, preset=FAST)
    assert reasons(detailed) == {
        "/World/Chair/Geom/Body": "mesh",
        "/World/Chair/Geom/BackRoot/Back": "new",
        "/World/Chair/Geom/Seat": "reused",  # the same box under either model
        "/World/Lamp/Shade": "reused",
    }


def test_a_shading_variant_repaints_the_objects_it_gives_another_look(scene, tmp_path):
    out = tmp_path / "out"
    stylize(scene, out)
    glossy = stylize(scene, out, "--variant", "/World/Lamp:shading=glossy")
    assert glossy["variants"] == [{"prim": "/World/Lamp", "set": "shading", "name": "glossy"}]
    shade = next(o for o in glossy["objects"] if o["prim"] == "/World/Lamp/Shade")
    assert shade["reason"] == "look"
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(str(out / "shot.styletex.usda"))
    lamp = stage.GetPrimAtPath("/World/Lamp")
    assert lamp.GetVariantSets().GetVariantSelection("shading") == "glossy"
    material, _ = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Lamp/Shade")).ComputeBoundMaterial()
    assert material.GetPath().name.startswith("StyleTex_")


def test_the_same_objects_under_another_selection_leave_the_layer_stale(scene, tmp_path):
    """A selection that changes no object (the input's own) still changes the layer: --check says so."""
    out = tmp_path / "out"
    stylize(scene, out, preset=FAST)
    check = invoke(
        ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--check", "--json", "--variant", "shading=matte"]
    )
    assert check.exit_code == 1, check.output
    verdict = json.loads(check.stdout)
    assert verdict["stale"] == [] and verdict["layer"] == "stale"
    matte = stylize(scene, out, "--variant", "shading=matte", preset=FAST)
    assert set(reasons(matte).values()) == {"reused"}
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(out / "shot.styletex.usda"))
    layer.Reload()
    assert layer.GetPrimAtPath("/World/Lamp").variantSelections["shading"] == "matte"


def test_instances_of_the_chosen_model_stay_instanced_and_show_it(tmp_path):
    from pxr import Usd, UsdGeom, UsdShade

    scene = write_instanced_scene(tmp_path / "scene")
    out = tmp_path / "out"
    summary = stylize(scene, out, "--variant", "model=detailed")
    assert not summary["failed"] and len(summary["objects"]) == 3  # one per prototype mesh
    stage = Usd.Stage.Open(str(out / "instances.styletex.usda"))
    shown = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.Mesh):
            material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            triangles = sum(n - 2 for n in UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
            shown[str(prim.GetPath())] = (prim.IsInstanceProxy(), triangles, material.GetPath().name[:9])
    assert len(shown) == 9
    for index in range(3):
        assert shown[f"/World/Chair_{index}/Geom/Body"] == (True, BODY_TRIANGLES["detailed"], "StyleTex_")
        assert shown[f"/World/Chair_{index}/Geom/BackRoot/Back"] == (True, BACK_TRIANGLES["lo"], "StyleTex_")


def test_worker_processes_compose_the_same_variants(scene, tmp_path):
    """A real run with worker processes: each reopens the scene with the selections."""
    out = tmp_path / "out"
    args = ["stylize", scene, "--style", STYLE_IMAGE, *PREVIEW, "-o", out, "--json", "--workers", "2", *DETAILED]
    done = run_cli(args, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["variants"] == CHOSEN and not summary["failed"]
    assert len(summary["objects"]) == 4


def test_plan_records_the_selections_and_tasks_and_assemble_compose_them(scene, tmp_path):
    single = tmp_path / "single"
    single_summary = stylize(scene, single, *DETAILED, "--seed", "2", preset=FAST)
    out = tmp_path / "farm"
    planned = invoke(
        ["plan", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "2", "--tasks", "2", "-o", out, "--json", *DETAILED]
    )
    assert planned.exit_code == 0, planned.output
    manifest = json.loads(planned.stdout)
    assert manifest["options"]["variant"] == ["model=detailed", "lod=hi"]
    assert "/World/Chair/Geom/BackRoot/Back" in manifest["objects"]
    for task in manifest["tasks"]:
        argv = task["argv"][task["argv"].index("stylize") :]
        assert argv[argv.index("--variant") :][:4] == DETAILED
        done = invoke(argv)
        assert done.exit_code == 0, done.output
    assembled = invoke(["assemble", out / "manifest.json", "--json"])
    assert assembled.exit_code == 0, assembled.output
    summary = json.loads(assembled.stdout)
    assert summary["variants"] == CHOSEN
    layer = Path(summary["output_layer"])
    assert layer.read_bytes() == Path(single_summary["output_layer"]).read_bytes()
    assert composed(layer)["/World/Chair/Geom/BackRoot/Back"][0] == BACK_TRIANGLES["hi"]

    argv = manifest["tasks"][0]["argv"]
    argv = argv[argv.index("stylize") :]
    other = argv[: argv.index("--variant")] + argv[argv.index("--variant") + 4 :]  # no --variant
    refused = invoke(other)
    assert refused.exit_code == 2
    assert "--variant is [] here but ['model=detailed', 'lod=hi'] in the plan" in refused.stderr
