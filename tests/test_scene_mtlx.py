"""MaterialX looks are read for the content guide: a ``.mtlx`` file USD cannot compose (read with the
MaterialX package) and a USD-native network give the checker, its st and the variant's colour; a
material with both surfaces is read through the one that says more; the identity covers the .mtlx
file's and the texture's bytes."""

from __future__ import annotations

import numpy as np
import pytest
from _mtlx_scene import BLACK, WHITE, checker, write_mtlx_scene
from _paths import SCENES_DIR
from pxr import Gf, Sdf, Usd, UsdShade

from styletex_usd.io.images import linear_to_srgb, write_texture
from styletex_usd.scene.base_color import read_base_color
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.mtlx_graph import Affine, encoding_of
from styletex_usd.scene.stage_io import open_stage

TEXCOORD_TEST = SCENES_DIR / "test_assets" / "TextureCoordinateTest" / "TextureCoordinateTestMaterialX.usda"


def looks(stage) -> dict:
    return {mesh.prim_path: (mesh, read_base_color(stage, mesh)) for mesh in scan_stage(stage).objects}


def srgb(linear) -> np.ndarray:
    return linear_to_srgb(np.asarray(linear)).astype(np.float32)


def st_corners(mesh) -> np.ndarray:
    return np.asarray(mesh.uv.corners, np.float32)


@pytest.mark.parametrize("native", [False, True], ids=["mtlx-file", "usd-native"])
def test_checker_and_variants_are_read(tmp_path, native):
    stage = open_stage(write_mtlx_scene(tmp_path, native=native))
    found = looks(stage)
    board_mesh, board = found["/Props/Board"]
    origin = "mtlx network" if native else "props.mtlx: M_Checker"
    assert board.source.startswith(origin), board.source
    assert board.texture is not None and board.textured is None
    # The file resolved through the node graph's fileprefix (textures/), read as sRGB as authored.
    assert np.abs(board.texture - checker()).max() < 1 / 255
    assert np.allclose(board.texture_uv, st_corners(board_mesh), atol=1e-6)
    dark, light = found["/Props/PieceDark/Geo"][1], found["/Props/PieceLight/Geo"][1]
    assert np.allclose(dark.corner_colors, srgb(BLACK), atol=1e-4), dark.source
    assert np.allclose(light.corner_colors, srgb(WHITE), atol=1e-4), light.source


def test_the_selected_variant_decides(tmp_path):
    stage = open_stage(write_mtlx_scene(tmp_path))
    stage.GetPrimAtPath("/Props/PieceDark").GetVariantSet("shadingVariant").SetVariantSelection("White")
    _, dark = looks(stage)["/Props/PieceDark/Geo"]
    assert dark.source.startswith("props.mtlx: M_White")
    assert np.allclose(dark.corner_colors, srgb(WHITE), atol=1e-4)


def test_a_textured_preview_surface_beats_an_mtlx_constant(tmp_path):
    """Which surface says more decides: the network's texture beats a flat UsdPreviewSurface (the
    board above); here a UsdPreviewSurface texture beats the network's constant."""
    stage = open_stage(write_mtlx_scene(tmp_path, native=True))
    material = UsdShade.Material(stage.GetPrimAtPath("/Props/Materials/M_Black"))
    preview = UsdShade.Shader.Define(stage, "/Props/Materials/M_Black/Preview")
    preview.CreateIdAttr("UsdPreviewSurface")
    texture = UsdShade.Shader.Define(stage, "/Props/Materials/M_Black/Texture")
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("textures/checker.png"))
    reader = UsdShade.Shader.Define(stage, "/Props/Materials/M_Black/Reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    )
    preview.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    material.CreateSurfaceOutput().ConnectToSource(preview.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    _, dark = looks(stage)["/Props/PieceDark/Geo"]
    assert dark.source.startswith("diffuse texture @textures/checker.png@"), dark.source
    assert dark.texture is not None


def test_uv_tiling_and_a_colour_space_are_honoured(tmp_path):
    stage = open_stage(write_mtlx_scene(tmp_path, native=True))
    image = UsdShade.Shader(stage.GetPrimAtPath("/Props/Materials/M_Checker/NG_checker/checker_image"))
    image.SetShaderId("ND_tiledimage_color3")
    image.CreateInput("uvtiling", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(2.0, 3.0))
    image.CreateInput("uvoffset", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(0.25, 0.0))
    image.GetInput("file").GetAttr().SetColorSpace("lin_rec709")  # the texels are linear values
    board_mesh, board = looks(stage)["/Props/Board"]
    st = st_corners(board_mesh)
    assert np.allclose(board.texture_uv, st * [2.0, 3.0] - [0.25, 0.0], atol=1e-5)
    assert np.abs(board.texture - srgb(checker())).max() < 2 / 255


def test_place2d_and_arithmetic_uv_nodes():
    """MaterialX's place2d (SRT: (st - pivot) / scale, rotated clockwise, - offset, + pivot) as an
    affine map, checked against the formula at a point."""
    from styletex_usd.scene.mtlx_graph import _place2d

    class Place:
        category, path = "place2d", "place"

        def value(self, name):
            return {"pivot": (0.5, 0.5), "scale": (2.0, 4.0), "rotate": 90.0, "offset": (0.1, 0.2)}.get(name)

    m = _place2d(Place())
    s, t = 0.9, 0.3
    x, y = (s - 0.5) / 2.0, (t - 0.5) / 4.0
    x, y = y, -x  # 90 degrees clockwise
    expected = (x - 0.1 + 0.5, y - 0.2 + 0.5)
    assert np.allclose((m.a * s + m.b * t + m.c, m.d * s + m.e * t + m.f), expected)
    assert Affine().then(Affine.scale_offset((2, 2), (1, 0))) == Affine(a=2, c=1, e=2)
    assert [encoding_of(n) for n in ("srgb_texture", "lin_rec709", "raw", "", "ocio_weird")] == [
        "srgb",
        "linear",
        "linear",
        "",
        "",
    ]


def test_identity_covers_the_mtlx_file_and_its_texture(tmp_path):
    scene = write_mtlx_scene(tmp_path)

    def identities() -> dict[str, str]:
        return {path: base.identity for path, (_, base) in looks(open_stage(scene)).items()}

    before = identities()
    mtlx = tmp_path / "props.mtlx"
    mtlx.write_text(mtlx.read_text().replace("0.7, 0.7, 0.7", "0.6, 0.7, 0.7"))
    edited = identities()
    assert all(edited[path] != before[path] for path in before)  # one file: every look it holds
    write_texture(tmp_path / "textures" / "checker.png", 1.0 - checker(), "png")
    assert identities()["/Props/Board"] != edited["/Props/Board"]


def test_a_missing_material_or_a_broken_file_is_said_not_raised(tmp_path):
    scene = write_mtlx_scene(tmp_path)
    stage = open_stage(scene)
    geo = stage.GetPrimAtPath("/Props/PieceDark/Geo")
    stage.GetPrimAtPath("/Props/PieceDark").GetVariantSet("shadingVariant").ClearVariantSelection()
    geo.GetRelationship("material:binding").SetTargets([Sdf.Path("/Props/Materials/M_Gone")])
    _, dark = looks(stage)["/Props/PieceDark/Geo"]
    assert dark.source.startswith("none (") and "no surfacematerial 'M_Gone'" in dark.source, dark.source
    (tmp_path / "props.mtlx").write_text("<materialx version='1.39'><oops></materialx>")
    _, board = looks(open_stage(scene))["/Props/Board"]
    assert "cannot be read by MaterialX" in board.source and board.texture is None


def test_the_shared_texture_coordinate_asset(tmp_path):
    if not TEXCOORD_TEST.is_file():
        pytest.skip(f"shared scene missing: {TEXCOORD_TEST}")
    found = looks(open_stage(TEXCOORD_TEST))
    textured = [base for path, (_, base) in found.items() if "BackPlane" not in path]
    assert len(textured) == 4
    for base in textured:
        assert base.source.startswith("TextureCoordinateTest.mtlx: ") and base.texture is not None, base.source
        assert "@TextureCoordinateTemplate.png@" in base.source
    (_, back), *_ = [v for p, v in found.items() if "BackPlane" in p]
    assert back.source == "TextureCoordinateTest.mtlx: BackPlaneMat: base colour (constant)"
    assert np.allclose(back.corner_colors, srgb((0.16, 0.16, 0.16)), atol=1e-4)


def test_a_stage_without_mtlx_reads_as_before(tmp_path):
    """A UsdPreviewSurface-only material still goes the old way (source text unchanged)."""
    stage = Usd.Stage.CreateInMemory()
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh.Define(stage, "/M")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    material = UsdShade.Material.Define(stage, "/Mat")
    shader = UsdShade.Shader.Define(stage, "/Mat/S")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.25, 0.1))
    material.CreateSurfaceOutput().ConnectToSource(shader.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    (_, base), *_ = looks(stage).values()
    assert base.source == "diffuseColor (constant)"
    assert np.allclose(base.corner_colors, srgb((0.5, 0.25, 0.1)), atol=1e-4)


def test_open_pbr_in_a_material_that_references_its_own_mtlx(tmp_path):
    """A reference on the bound material itself (``@x.mtlx@</MaterialX/Materials/M_Red>``), to an
    OpenPBR surface: base_color x base_weight."""
    import MaterialX as mx
    from pxr import UsdGeom

    from styletex_usd.scene.stage_io import captured_usd_diagnostics

    doc = mx.createDocument()
    shader = doc.addNode("open_pbr_surface", "SR_red", "surfaceshader")
    shader.setInputValue("base_weight", 0.5, "float")
    shader.addInput("base_color", "color3").setValue(mx.Color3(1.0, 0.2, 0.0))
    doc.addMaterialNode("M_Red", shader)
    mx.writeToXmlFile(doc, str(tmp_path / "red.mtlx"))
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/Red")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    material = UsdShade.Material.Define(stage, "/Looks/Paint")
    with captured_usd_diagnostics():
        material.GetPrim().GetReferences().AddReference(str(tmp_path / "red.mtlx"), "/MaterialX/Materials/M_Red")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    (_, base), *_ = looks(stage).values()
    assert base.source.startswith("red.mtlx: M_Red: base colour (constant)"), base.source
    assert np.allclose(base.corner_colors, srgb((0.5, 0.1, 0.0)), atol=1e-4)
