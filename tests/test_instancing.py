"""Instanced props are textured and stay instanced (``scene/instancing.py``), through the whole CLI.

Two scenes: the example market (four instanced apples) and a generated one with every kind of
instancing (``_instanced_scene.py``: prototypes with several meshes, without UVs, with bound subsets,
PointInstancer prototypes, instances nested through an inherit and through a referenced asset).
What must hold on the composed output, as USD computes it:

- the instance count (nested ones included) and the prototype count are those of the input;
- every visible mesh and instance proxy resolves to a new material, bound on the mesh itself (its
  subsets too), and has the UV primvar that material reads;
- validation reports nothing new, the input is byte-identical, a rerun writes the same bytes.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, tree_digest
from _instanced_scene import write_instanced_scene
from _paths import EXAMPLES_DIR
from pxr import Sdf, Usd, UsdGeom, UsdShade

from styletex_usd.scene.instancing import CLASSES_NAME, LOOKS_NAME, innermost_instance
from styletex_usd.scene.validate import new_errors
from styletex_usd.scene.write_layer import material_name

pytestmark = pytest.mark.slow


def instancing_counts(stage: Usd.Stage) -> tuple[int, int]:
    """(instances, nested ones included; prototypes) of a composed stage."""
    instances = [
        p for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)) if p.IsInstance()
    ]
    return len(instances), len(stage.GetPrototypes())


def visible_meshes(stage: Usd.Stage) -> list[Usd.Prim]:
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    return [
        p
        for p in Usd.PrimRange.Stage(stage, predicate)
        if p.IsA(UsdGeom.Mesh) and UsdGeom.Imageable(p).ComputeVisibility() != UsdGeom.Tokens.invisible
    ]


def stylize(scene: Path, out: Path):
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.fixture(scope="module", params=["market", "generated"])
def run(request, tmp_path_factory):
    root = tmp_path_factory.mktemp(request.param)
    if request.param == "market":
        shutil.copytree(EXAMPLES_DIR / "scenes" / "market", root / "scene")
        scene = root / "scene" / "market.usda"
    else:
        scene = write_instanced_scene(root / "scene")
    before = tree_digest(scene.parent)
    summary = stylize(scene, root / "out")
    return {"name": request.param, "scene": scene, "out": root / "out", "before": before, "summary": summary}


def test_instance_and_prototype_counts_are_unchanged(run):
    source = Usd.Stage.Open(str(run["scene"]))
    output = Usd.Stage.Open(run["summary"]["output_layer"])
    counts = instancing_counts(source)
    assert counts[1] >= 1
    assert instancing_counts(output) == counts
    if run["name"] == "generated":
        assert counts == (14, 5)  # what the generator builds: nested instances and five prototypes
        assert any(
            p.IsInstanceProxy() and p.IsInstance()
            for p in Usd.PrimRange.Stage(output, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))
        )


def test_every_visible_mesh_and_instance_proxy_shows_its_new_material(run):
    output = Usd.Stage.Open(run["summary"]["output_layer"])
    assert run["summary"]["failed"] == []
    by_prim = {o["prim"]: o for o in run["summary"]["objects"]}
    meshes = visible_meshes(output)
    proxies = [m for m in meshes if m.IsInstanceProxy()]
    assert proxies, "the scene should have instanced meshes"
    for mesh in meshes:
        material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
        assert material and material.GetPath().name.startswith("StyleTex_"), f"<{mesh.GetPath()}> kept {material}"
        # The binding is the mesh's own: importers that ignore ancestor bindings see it too.
        direct = UsdShade.MaterialBindingAPI(mesh).GetDirectBinding().GetMaterialPath()
        assert direct == material.GetPath(), mesh.GetPath()
        for subset in UsdShade.MaterialBindingAPI(mesh).GetMaterialBindSubsets():
            # Its own edit of its own old material, made for the same object (or the mesh's).
            subset_material = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()[0]
            made_for = subset_material.GetPrim().GetCustomDataByKey("styletex:sourcePrim")
            assert made_for == material.GetPrim().GetCustomDataByKey("styletex:sourcePrim"), subset.GetPath()
        if mesh.IsInstanceProxy():
            # In the prototype, seen under this instance.
            assert material.GetPath().GetParentPath() == innermost_instance(mesh).GetPath().AppendChild(LOOKS_NAME)
            assert material.GetPrim().IsInstanceProxy()
        source = material.GetPrim().GetCustomDataByKey("styletex:sourcePrim")
        assert source in by_prim, source
        texture, varname = texture_of(material)
        assert texture.resolve() == Path(by_prim[source]["texture"][0]).resolve()
        primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(varname)
        assert primvar and len(primvar.ComputeFlattened()) > 0, f"<{mesh.GetPath()}> lacks {varname}"


def texture_of(material: UsdShade.Material) -> tuple[Path, str]:
    surface = material.ComputeSurfaceSource()[0]
    texture = UsdShade.Shader(surface.GetInput("diffuseColor").GetConnectedSources()[0][0].source.GetPrim())
    reader = UsdShade.Shader(texture.GetInput("st").GetConnectedSources()[0][0].source.GetPrim())
    return Path(texture.GetInput("file").Get().resolvedPath), reader.GetInput("varname").Get()


@pytest.mark.parametrize("run", ["generated"], indirect=True)  # the market's apple has UVs
def test_instanced_prototypes_without_uvs_get_facevarying_uvs_in_the_prototype(run):
    output = Usd.Stage.Open(run["summary"]["output_layer"])
    xatlas = [o for o in run["summary"]["objects"] if o["uv"] == "xatlas" and "Props" in o["prim"]]
    assert [o["prim"] for o in xatlas] == ["/Geom/Props/Prop_0/Lid"]
    for path in ("/Geom/Props/Prop_2/Lid", "/Geom/Shelves/Shelf_1/Slot0/Lid"):
        mesh = output.GetPrimAtPath(path)
        primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        assert mesh.IsInstanceProxy() and primvar.GetInterpolation() == UsdGeom.Tokens.faceVarying
        assert len(primvar.ComputeFlattened()) == len(UsdGeom.Mesh(mesh).GetFaceVertexIndicesAttr().Get())


@pytest.mark.parametrize("run", ["generated"], indirect=True)  # the market has no nested instances
def test_nested_instances_are_reached_through_the_class_around_them(run):
    layer = Sdf.Layer.OpenAsAnonymous(run["summary"]["output_layer"])
    scope = Sdf.Path("/Geom").AppendChild(CLASSES_NAME)
    prop, shelf = (scope.AppendChild(material_name(p)) for p in ("/Geom/Props/Prop_0", "/Geom/Shelves/Shelf_0"))
    assert layer.GetPrimAtPath(scope).specifier == Sdf.SpecifierClass
    for slot in ("Slot0", "Slot1"):  # the shelf's class gives its nested props the prop's class
        assert list(layer.GetPrimAtPath(shelf.AppendChild(slot)).inheritPathList.prependedItems) == [prop]
    for name in ("Shelf_0", "Shelf_1"):
        assert list(layer.GetPrimAtPath(f"/Geom/Shelves/{name}").inheritPathList.prependedItems) == [shelf]
    # The PointInstancer's prototypes inherit a prim we edit: the instances inside the inheriting
    # C1 take their class through that inherit, and get no second one (which would split them).
    assert layer.GetPrimAtPath("/Geom/NestedInstancing/Instance2/C1") is None
    proto1 = layer.GetPrimAtPath("/Geom/NestedInstancing/Instance1/Instancer/Protos/Proto1")
    assert len(proto1.inheritPathList.prependedItems) == 1


def test_validation_adds_nothing_and_the_input_is_untouched(run):
    source = Usd.Stage.Open(str(run["scene"]))
    output = Usd.Stage.Open(run["summary"]["output_layer"])
    assert new_errors(source, output) == []
    assert tree_digest(run["scene"].parent) == run["before"]


def test_a_rerun_writes_the_same_layers(run):
    before = tree_digest(run["out"], skip=(".styletex",))
    stylize(run["scene"], run["out"])
    assert tree_digest(run["out"], skip=(".styletex",)) == before


def test_an_excluded_instance_keeps_its_look_and_the_others_share_one_prototype(tmp_path):
    shutil.copytree(EXAMPLES_DIR / "scenes" / "market", tmp_path / "scene")
    scene = tmp_path / "scene" / "market.usda"
    summary = invoke(
        ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", tmp_path / "out", "--json", "--quiet"]
        + ["--prim", "/Market/Apples/*", "--exclude", "/Market/Apples/Apple_03/*"]
    )
    assert summary.exit_code == 0, summary.output
    output = Usd.Stage.Open(json.loads(summary.stdout)["output_layer"])
    looks = {}
    for n in range(1, 5):
        root = output.GetPrimAtPath(f"/Market/Apples/Apple_{n:02d}")
        material = UsdShade.MaterialBindingAPI(root.GetChild("Apple")).ComputeBoundMaterial()[0]
        looks[n] = (material.GetPath().name, root.GetPrototype())
    assert looks[3][0] == "AppleRed"
    assert {looks[n][0] for n in (1, 2, 4)} == {next(iter({looks[1][0]}))} and looks[1][0].startswith("StyleTex_")
    assert len({looks[n][1] for n in (1, 2, 4)}) == 1 and looks[3][1] != looks[1][1]
