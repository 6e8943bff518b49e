"""The output layer: relative sublayer, root metadata, materials, bindings, xatlas st, determinism,
validation, and an untouched input. Fake ObjectResult records with tiny textures stand in for a run,
so these tests check the writer alone, against the composed stage that USD itself computes."""

from __future__ import annotations

import hashlib
import random
import shutil
from pathlib import Path

import numpy as np
import pytest
from _paths import EXAMPLES_DIR, SCENES_DIR
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from styletex_usd.errors import OutputError
from styletex_usd.naming import prim_slug
from styletex_usd.results import ObjectResult
from styletex_usd.scene.validate import new_errors, validate_stage
from styletex_usd.scene.write_layer import (
    EXR_ATTRIBUTE,
    FALLBACK_LOOKS_ROOT,
    material_name,
    material_path_for,
    new_uv_names,
    write_output_layer,
)

MARKET = EXAMPLES_DIR / "scenes" / "market"


def write_tiny_texture(path: Path, color=(0.8, 0.2, 0.1)) -> None:
    import OpenImageIO as oiio

    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.tile(np.round(np.array(color) * 255).astype(np.uint8), (4, 4, 1))
    buf = oiio.ImageBuf(oiio.ImageSpec(4, 4, 3, oiio.UINT8))
    buf.set_pixels(oiio.ROI(0, 4, 0, 4, 0, 1, 0, 3), pixels)
    assert buf.write(str(path)), oiio.geterror()


def fake_result(
    stage: Usd.Stage,
    outdir: Path,
    prim: str,
    *,
    uv: str,
    uv_primvar: str = "st",
    bind_targets: list[str] | None = None,
    subsets: list[str] | None = None,
    formats: tuple[str, ...] = ("png",),
    rng: np.random.Generator | None = None,
) -> ObjectResult:
    folder = outdir / "objects" / prim_slug(prim)
    textures = []
    for fmt in formats:
        path = folder / f"basecolor.{fmt}"
        write_tiny_texture(path)
        textures.append(str(path.resolve()))
    uv_values = None
    if uv == "xatlas":
        count = len(UsdGeom.Mesh(stage.GetPrimAtPath(prim)).GetFaceVertexIndicesAttr().Get())
        rng = rng or np.random.default_rng(0)
        np.save(folder / "st.npy", rng.uniform(0, 1, (count, 2)).astype(np.float32), allow_pickle=False)
        uv_values = "st.npy"
    return ObjectResult(
        prim=prim,
        name=prim.rsplit("/", 1)[-1],
        key=f"key-{prim_slug(prim)}",
        status="ok",
        texture=textures,
        material=material_path_for(stage, prim),
        uv=uv,
        uv_primvar=uv_primvar,
        uv_values=uv_values,
        bind_targets=bind_targets or [prim],
        subsets=subsets or [],
        guidance="embedded",
    )


def market_results(stage: Usd.Stage, outdir: Path) -> list[ObjectResult]:
    apples = [f"/Market/Apples/Apple_{n:02d}" for n in range(1, 5)]
    results = [
        fake_result(
            stage,
            outdir,
            "/Market/Counter/Counter",
            uv="existing:st",
            subsets=["/Market/Counter/Counter/Legs", "/Market/Counter/Counter/Top"],
        ),
        fake_result(stage, outdir, "/Market/Barrel/Barrel", uv="existing:st", formats=("png", "exr")),
        fake_result(stage, outdir, "/Market/Crate/Crate", uv="existing:map1", uv_primvar="map1", formats=("exr",)),
        fake_result(stage, outdir, "/Market/Vase/Vase", uv="xatlas"),
        fake_result(stage, outdir, "/Market/Sign/Sign", uv="xatlas"),
        fake_result(stage, outdir, "/Market/Lantern/Lantern", uv="xatlas"),
        fake_result(stage, outdir, "/Market/Apples/Apple_01/Apple", uv="existing:st", bind_targets=apples),
    ]
    failed = ObjectResult(
        prim="/Market/Bowl/Bowl", name="Bowl", key="k", status="failed", error="boom", guidance="embedded"
    )
    return [*results, failed]


def tree_hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture()
def market(tmp_path):
    """A private copy of the example scene, an output folder, the input stage and fake results."""
    scene_dir = tmp_path / "scene"
    shutil.copytree(MARKET, scene_dir)
    scene = scene_dir / "market.usda"
    outdir = tmp_path / "out"
    stage = Usd.Stage.Open(str(scene))
    results = market_results(stage, outdir)
    before = tree_hashes(scene_dir)
    layer = outdir / "market.styletex.usda"
    write_output_layer(stage, scene, layer, results)
    return {
        "scene": scene,
        "scene_dir": scene_dir,
        "outdir": outdir,
        "stage": stage,
        "results": results,
        "layer": layer,
        "before": before,
    }


def bound(prim: Usd.Prim, purpose: str = UsdShade.Tokens.allPurpose) -> str:
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial(purpose)
    return str(material.GetPath()) if material else ""


def test_layer_sublayers_the_input_relatively_and_carries_root_metadata(market):
    layer = Sdf.Layer.OpenAsAnonymous(str(market["layer"]))
    assert list(layer.subLayerPaths) == ["../scene/market.usda"]
    out = Usd.Stage.Open(str(market["layer"]))
    assert UsdGeom.GetStageUpAxis(out) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(out) == pytest.approx(0.01)
    assert out.GetDefaultPrim().GetPath() == Sdf.Path("/Market")
    data = out.GetRootLayer().customLayerData["styletex"]
    assert data["guidance"] == "embedded" and data["version"]
    # Nothing but the new layer and the input's own layers took part (instances included: their look
    # is a class in the new layer).
    used = sorted(Path(lyr.realPath).name for lyr in out.GetUsedLayers() if lyr.realPath)
    assert used == ["apple.usda", "lantern.usda", "market.styletex.usda", "market.usda"]


def _texture_file(stage, material_path: str) -> str:
    """The file the material's surface reads its base colour from."""
    surface, _, _ = UsdShade.Material(stage.GetPrimAtPath(material_path)).ComputeSurfaceSource()
    source = surface.GetInput("diffuseColor").GetConnectedSources()[0][0].source
    return UsdShade.Shader(source.GetPrim()).GetInput("file").Get().resolvedPath


def test_every_ok_object_renders_with_its_new_material(market):
    out = Usd.Stage.Open(str(market["layer"]))
    for result in market["results"]:
        if result.status != "ok":
            continue
        assert bound(out.GetPrimAtPath(result.prim)) == result.material, result.prim
        texture = _texture_file(out, result.material)
        for subset in result.subsets:
            # A subset of its own old material gets its own edit of it, reading the object's texture.
            material = bound(out.GetPrimAtPath(subset))
            assert material.rsplit("/", 1)[-1].startswith("StyleTex_"), subset
            assert _texture_file(out, material) == texture, subset
    # Every instance's mesh (an instance proxy), not only the first, gets the apple material: one
    # material in the prototype, seen under each instance.
    apple = next(r for r in market["results"] if "Apple" in r.prim)
    assert apple.material == f"/Market/Apples/Apple_01/StyleTexLooks/{material_name(apple.prim)}"
    for n in range(1, 5):
        mesh = out.GetPrimAtPath(f"/Market/Apples/Apple_{n:02d}/Apple")
        assert mesh.IsInstanceProxy()
        expected = apple.material.replace("/Apple_01/", f"/Apple_{n:02d}/")
        assert bound(mesh) == expected
        # On the mesh itself, not through an ancestor's strength: what Blender's importer reads.
        assert str(UsdShade.MaterialBindingAPI(mesh).GetDirectBinding().GetMaterialPath()) == expected
    assert len(out.GetPrototypes()) == len(market["stage"].GetPrototypes()) == 1
    # The input's own binding is overridden by a stronger arc, not removed.
    assert bound(market["stage"].GetPrimAtPath(apple.prim)).endswith("/Looks/AppleRed")


def test_failed_results_leave_their_prims_as_they_were(market):
    out = Usd.Stage.Open(str(market["layer"]))
    before = bound(market["stage"].GetPrimAtPath("/Market/Bowl/Bowl"))
    assert before.startswith("/Market/Looks/")  # the bowl has a look of its own in the input
    assert bound(out.GetPrimAtPath("/Market/Bowl/Bowl")) == before
    assert not out.GetPrimAtPath(material_path_for(market["stage"], "/Market/Bowl/Bowl"))


def shader_network(out: Usd.Stage, material_path: str):
    material = UsdShade.Material(out.GetPrimAtPath(material_path))
    surface = material.ComputeSurfaceSource()[0]
    assert surface.GetIdAttr().Get() == "UsdPreviewSurface"
    (texture_source,) = surface.GetInput("diffuseColor").GetConnectedSources()[0]
    texture = UsdShade.Shader(texture_source.source.GetPrim())
    assert texture.GetIdAttr().Get() == "UsdUVTexture"
    (reader_source,) = texture.GetInput("st").GetConnectedSources()[0]
    reader = UsdShade.Shader(reader_source.source.GetPrim())
    assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float2"
    return material, surface, texture, reader


def test_texture_resolves_and_reader_reads_a_primvar_the_mesh_has(market):
    out = Usd.Stage.Open(str(market["layer"]))
    scene = Usd.Stage.Open(str(market["scene"]))
    for result in market["results"]:
        if result.status != "ok":
            continue
        material, surface, texture, reader = shader_network(out, result.material)
        file_value = texture.GetInput("file").Get()
        assert file_value.path.startswith("./objects/")
        assert Path(file_value.resolvedPath).is_file()
        png = [t for t in result.texture if t.endswith(".png")]
        expected = png[0] if png else result.texture[0]
        assert Path(file_value.resolvedPath).resolve() == Path(expected).resolve()
        assert texture.GetInput("sourceColorSpace").Get() == ("sRGB" if png else "raw")
        source = material.GetPrim().GetCustomDataByKey("styletex:sourceMaterial")
        if source:  # an edit of the old material: every input but the base colour as it was
            old_surface = UsdShade.Material(scene.GetPrimAtPath(source)).ComputeSurfaceSource()[0]
            for old_input in old_surface.GetInputs():
                if old_input.GetBaseName() != "diffuseColor":
                    assert surface.GetInput(old_input.GetBaseName()).Get() == old_input.Get(), result.prim
        else:  # nothing to keep: an unlit albedo
            assert surface.GetInput("roughness").Get() == 1.0 and surface.GetInput("metallic").Get() == 0.0
        varname = reader.GetInput("varname").Get()
        assert varname == result.uv_primvar
        mesh_prim = out.GetPrimAtPath(result.prim)
        primvar = UsdGeom.PrimvarsAPI(mesh_prim).GetPrimvar(varname)
        assert primvar and primvar.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray, result.prim
        exr = material.GetPrim().GetAttribute(EXR_ATTRIBUTE)
        if png and any(t.endswith(".exr") for t in result.texture):
            assert Path(exr.Get().resolvedPath).suffix == ".exr"
        else:
            assert not exr


def test_xatlas_st_is_authored_facevarying_with_the_saved_values(market):
    out = Usd.Stage.Open(str(market["layer"]))
    for result in market["results"]:
        if result.uv != "xatlas":
            continue
        mesh = UsdGeom.Mesh(out.GetPrimAtPath(result.prim))
        primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        assert primvar.GetInterpolation() == UsdGeom.Tokens.faceVarying
        values = np.asarray(primvar.ComputeFlattened())
        assert values.shape == (len(mesh.GetFaceVertexIndicesAttr().Get()), 2)
        saved = np.load(Path(result.texture[0]).parent / "st.npy")
        np.testing.assert_array_equal(values, saved)


def test_input_files_are_untouched(market):
    Usd.Stage.Open(str(market["layer"]))  # composing the output must not write either
    assert tree_hashes(market["scene_dir"]) == market["before"]


def test_same_results_give_byte_identical_layers_in_any_order(market):
    again = market["outdir"] / "again.usda"
    shuffled = list(market["results"])
    random.Random(3).shuffle(shuffled)
    write_output_layer(market["stage"], market["scene"], again, shuffled)
    assert again.read_bytes() == market["layer"].read_bytes()
    assert not list(market["outdir"].glob(".tmp-*"))


def test_validation_reports_nothing_new_on_the_output(market):
    out = Usd.Stage.Open(str(market["layer"]))
    assert validate_stage(market["stage"]) == []  # the example scene itself is clean
    assert new_errors(market["stage"], out) == []
    assert validate_stage(out) == []


def test_material_names_are_valid_unique_and_stable():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/World"))
    paths = ["/World/a-b", "/World/a_b", "/World/9lives", "/World/caf\u00e9/mesh", "/World/x" * 30]
    names = [material_name(p) for p in paths]
    assert len(set(names)) == len(names)
    for path, name in zip(paths, names, strict=True):
        assert Sdf.Path.IsValidIdentifier(name) and len(name) <= 63, name  # Blender keeps 63 bytes
        assert material_path_for(stage, path) == f"/World/Looks/{name}"
        assert material_name(path) == name
    bare = Usd.Stage.CreateInMemory()
    assert material_path_for(bare, "/a/b") == f"{FALLBACK_LOOKS_ROOT}/{material_name('/a/b')}"


def build_mini_scene(folder: Path) -> Path:
    """No defaultPrim, Z-up metres at 30 fps; a mesh with a rejected indexed st and a 'full'
    purpose binding; a Looks prim that is an Xform; an instanced prototype with bound subsets."""
    folder.mkdir(parents=True, exist_ok=True)
    proto = Usd.Stage.CreateNew(str(folder / "proto.usda"))
    UsdGeom.SetStageUpAxis(proto, "Z")
    UsdGeom.SetStageMetersPerUnit(proto, 1.0)
    root = UsdGeom.Xform.Define(proto, "/Thing")
    proto.SetDefaultPrim(root.GetPrim())
    mesh = quad_strip(proto, "/Thing/Geo")
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "vertex").Set(
        Vt.Vec2fArray([(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0), (0.5, 1)])
    )
    red = plain_material(proto, "/Thing/Red")
    for name, faces in (("Left", [0]), ("Right", [1])):
        subset = UsdGeom.Subset.Define(proto, f"/Thing/Geo/{name}")
        subset.CreateElementTypeAttr("face")
        subset.CreateIndicesAttr(faces)
        subset.CreateFamilyNameAttr("materialBind")
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(red)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
    proto.GetRootLayer().Save()

    stage = Usd.Stage.CreateNew(str(folder / "mini.usda"))
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(30)
    stage.SetFramesPerSecond(30)
    UsdGeom.Xform.Define(stage, "/Looks")  # not a Scope: must not be retyped
    plain = quad_strip(stage, "/Plain")
    st = UsdGeom.PrimvarsAPI(plain).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    st.Set(Vt.Vec2fArray([(0, 0)]))
    st.SetIndices(Vt.IntArray([0] * 8))
    old = plain_material(stage, "/Mats/Old")
    UsdShade.MaterialBindingAPI.Apply(plain.GetPrim()).Bind(old, materialPurpose="full")
    for n in (1, 2):
        inst = UsdGeom.Xform.Define(stage, f"/Inst{n}")
        inst.AddTranslateOp().Set(Gf.Vec3d(0, 5 * n, 0))
        inst.GetPrim().GetReferences().AddReference("./proto.usda")
        inst.GetPrim().SetInstanceable(True)
    stage.GetRootLayer().Save()
    return folder / "mini.usda"


def quad_strip(stage: Usd.Stage, path: str) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = [(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0)]
    mesh.CreatePointsAttr(pts)
    mesh.CreateFaceVertexCountsAttr([4, 4])
    mesh.CreateFaceVertexIndicesAttr([0, 4, 5, 3, 4, 1, 2, 5])
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(pts))
    return mesh


def plain_material(stage: Usd.Stage, path: str) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


@pytest.fixture()
def mini(tmp_path):
    scene = build_mini_scene(tmp_path / "in")
    stage = Usd.Stage.Open(str(scene))
    outdir = tmp_path / "out" / "deep"
    results = [
        fake_result(stage, outdir, "/Plain", uv="xatlas", uv_primvar=new_uv_names(stage, "/Plain")[0]),
        fake_result(
            stage,
            outdir,
            "/Inst1/Geo",
            uv="existing:st",
            bind_targets=["/Inst1", "/Inst2"],
            subsets=["/Inst1/Geo/Left", "/Inst1/Geo/Right"],
        ),
    ]
    before = tree_hashes(scene.parent)
    layer = outdir / "mini.styletex.usda"
    write_output_layer(stage, scene, layer, results)
    return {"scene": scene, "stage": stage, "results": results, "layer": layer, "before": before}


def test_mini_scene_metadata_time_and_fallback_looks_scope(mini):
    out = Usd.Stage.Open(str(mini["layer"]))
    layer = Sdf.Layer.OpenAsAnonymous(str(mini["layer"]))
    assert list(layer.subLayerPaths) == ["../../in/mini.usda"]
    assert UsdGeom.GetStageUpAxis(out) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(out) == 1.0
    assert out.GetTimeCodesPerSecond() == 30 and out.GetFramesPerSecond() == 30
    assert not out.GetRootLayer().HasDefaultPrim()
    plain = next(r for r in mini["results"] if r.prim == "/Plain")
    assert plain.material.startswith(FALLBACK_LOOKS_ROOT + "/")
    inst = next(r for r in mini["results"] if r.prim == "/Inst1/Geo")
    assert inst.material.startswith("/Inst1/StyleTexLooks/")  # instanced: under the instance
    assert out.GetPrimAtPath("/Looks").GetTypeName() == "Xform"  # the input's prim kept its type
    assert tree_hashes(mini["scene"].parent) == mini["before"]


def test_mini_scene_purpose_binding_and_a_new_uv_set_beside_the_rejected_st(mini):
    out = Usd.Stage.Open(str(mini["layer"]))
    plain = next(r for r in mini["results"] if r.prim == "/Plain")
    prim = out.GetPrimAtPath("/Plain")
    assert bound(prim) == plain.material
    assert bound(prim, "full") == plain.material  # else a 'full' render would keep the old one
    # The authored (indexed, unusable) st stays as the input has it; the new UVs get their own name.
    assert plain.uv_primvar == "st_styletex"
    authored = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
    assert authored.IsIndexed() and list(authored.GetIndices()) == [0] * 8
    assert not Sdf.Layer.OpenAsAnonymous(str(mini["layer"])).GetPropertyAtPath("/Plain.primvars:st")
    primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st_styletex")
    assert not primvar.IsIndexed()
    assert primvar.GetInterpolation() == "faceVarying"
    np.testing.assert_array_equal(
        np.asarray(primvar.ComputeFlattened()), np.load(Path(plain.texture[0]).parent / "st.npy")
    )
    _, _, _, reader = shader_network(out, plain.material)
    assert reader.GetInput("varname").Get() == "st_styletex"


def test_a_new_uv_set_never_takes_an_authored_primvar_name(mini):
    stage = mini["stage"]
    assert new_uv_names(stage, "/Plain") == ("st_styletex", "st_styletex")  # it has an st
    assert new_uv_names(stage, "/Inst1/Geo") == ("st_styletex", "st_styletex")
    taken = Usd.Stage.Open(str(mini["scene"]))
    mesh = taken.GetPrimAtPath("/Plain")
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st_styletex", Sdf.ValueTypeNames.TexCoord2fArray)
    assert new_uv_names(taken, "/Plain") == ("st_styletex1", "st_styletex1")
    bare = Usd.Stage.CreateInMemory()
    quad_strip(bare, "/Bare")
    assert new_uv_names(bare, "/Bare") == ("st", "st_styletex")  # xatlas on a mesh without UVs: st
    # A result naming a primvar the scene has is refused, never written over it.
    result = mini["results"][0]
    result.uv_primvar = "st"
    with pytest.raises(OutputError, match="primvar 'st'"):
        write_output_layer(stage, mini["scene"], mini["layer"].with_name("again.usda"), [result])


def test_instance_layer_binds_the_mesh_and_its_subsets_inside_the_prototype(mini):
    out = Usd.Stage.Open(str(mini["layer"]))
    inst = next(r for r in mini["results"] if r.prim == "/Inst1/Geo")
    for root in ("/Inst1", "/Inst2"):
        assert out.GetPrimAtPath(root).IsInstance()  # still instanced: nothing de-instanced
        expected = inst.material.replace("/Inst1/", f"{root}/")
        assert bound(out.GetPrimAtPath(f"{root}/Geo")) == expected
        for name in ("Left", "Right"):
            subset = out.GetPrimAtPath(f"{root}/Geo/{name}")
            assert subset.IsInstanceProxy()
            # The subsets' own red binding is overridden by an edit of that red material.
            material = out.GetPrimAtPath(bound(subset))
            assert material.GetParent().GetPath() == out.GetPrimAtPath(expected).GetParent().GetPath()
            assert material.GetCustomDataByKey("styletex:sourcePrim") == inst.prim
    assert len(out.GetPrototypes()) == 1
    assert new_errors(mini["stage"], out) == []


def test_mini_car_kit_asset_bindings_and_validation(tmp_path):
    """A real asset with materialBind subsets bound to their own materials, Z-up geometry layers."""
    scene = SCENES_DIR / "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/4wd/asset/4wdFullAsset.usda"
    if not scene.is_file():
        pytest.skip(f"shared scene missing: {scene}")
    stage = Usd.Stage.Open(str(scene))
    outdir = tmp_path / "out"
    results = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        subsets = [str(s.GetPrim().GetPath()) for s in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()]
        names = [
            p.GetPrimvarName()
            for p in UsdGeom.PrimvarsAPI(prim).GetPrimvars()
            if p.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
        ]
        uv = ("existing:" + names[0]) if names else "xatlas"
        results.append(
            fake_result(
                stage, outdir, str(prim.GetPath()), uv=uv, uv_primvar=names[0] if names else "st", subsets=subsets
            )
        )
    assert results and any(r.subsets for r in results)
    layer = outdir / "4wd.styletex.usda"
    write_output_layer(stage, scene, layer, results)
    out = Usd.Stage.Open(str(layer))
    for result in results:
        assert bound(out.GetPrimAtPath(result.prim)) == result.material
        for subset in result.subsets:
            material = out.GetPrimAtPath(bound(out.GetPrimAtPath(subset)))
            assert material.GetCustomDataByKey("styletex:sourcePrim") == result.prim
    assert new_errors(stage, out) == []


def test_a_failing_write_leaves_no_layer_and_no_temporary(tmp_path):
    scene_dir = tmp_path / "scene"
    shutil.copytree(MARKET, scene_dir)
    scene = scene_dir / "market.usda"
    stage = Usd.Stage.Open(str(scene))
    outdir = tmp_path / "out"
    good = fake_result(stage, outdir, "/Market/Barrel/Barrel", uv="existing:st")
    broken = fake_result(stage, outdir, "/Market/Vase/Vase", uv="xatlas")
    (Path(broken.texture[0]).parent / "st.npy").write_bytes(b"not numpy")
    layer = outdir / "market.styletex.usda"
    from styletex_usd.errors import OutputError

    with pytest.raises(OutputError, match=r"<\/Market\/Vase\/Vase>.*st\.npy"):
        write_output_layer(stage, scene, layer, [good, broken])
    assert not layer.exists()
    assert not list(outdir.glob(".tmp-*"))
    # A previous layer stays whole when the new one fails.
    write_output_layer(stage, scene, layer, [good])
    previous = layer.read_bytes()
    with pytest.raises(OutputError):
        write_output_layer(stage, scene, layer, [good, broken])
    assert layer.read_bytes() == previous
