"""A small production-style asset whose looks live in MaterialX: a checker board and two pieces that
pick a Black or a White material through a ``shadingVariant``.

``write_mtlx_scene(folder, native=False)`` writes the materials as a ``.mtlx`` document (built with
the MaterialX package) that the USD layer references, as Houdini and most pipelines write them;
``native=True`` authors the same materials as USD-native MaterialX networks instead, and gives the
board's material a UsdPreviewSurface too (a flat grey: the network says more).
"""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from styletex_usd.io.images import write_texture
from styletex_usd.scene.stage_io import captured_usd_diagnostics

CHECKS = 8  # squares along each side of the board
DARK, LIGHT = 0.1, 0.9  # the checker's sRGB values
BLACK = (0.02, 0.02, 0.02)  # linear base colours of the variants
WHITE = (0.7, 0.7, 0.7)
PIECES = {"PieceDark": "Black", "PieceLight": "White"}  # prim -> its variant selection


def checker(side: int = 128, checks: int = CHECKS) -> np.ndarray:
    """(side, side, 3) sRGB: row 0 is the top, the square at st (0, 0) is dark."""
    cell = side // checks
    rows = (np.arange(side)[::-1] // cell)[:, None]  # row 0 is t = 1
    cols = (np.arange(side) // cell)[None, :]
    light = (rows + cols) % 2 == 1
    return np.repeat(np.where(light, LIGHT, DARK)[..., None], 3, axis=2).astype(np.float32)


def write_mtlx_scene(folder: Path, *, native: bool = False) -> Path:
    # This USD cannot compose the .mtlx reference and says so at every recomposition while the layer
    # is authored: kept off stderr, since the tests check what the tool itself prints.
    with captured_usd_diagnostics():
        return _write_scene(folder, native=native)


def _write_scene(folder: Path, *, native: bool) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "textures").mkdir(exist_ok=True)
    write_texture(folder / "textures" / "checker.png", checker(), "png")
    path = folder / ("props_native.usda" if native else "props.usda")
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, "/Props")
    stage.SetDefaultPrim(root.GetPrim())
    if native:
        _native_materials(stage, "textures/checker.png")
    else:
        write_mtlx_document(folder / "props.mtlx")
        scope = UsdGeom.Scope.Define(stage, "/Props/Materials")
        scope.GetPrim().GetReferences().AddReference("./props.mtlx", Sdf.Path("/MaterialX/Materials"))

    board = _grid(stage, "/Props/Board", size=2.0, cells=16)
    _bind(board.GetPrim(), "/Props/Materials/M_Checker")
    for index, (name, selection) in enumerate(PIECES.items()):
        holder = UsdGeom.Xform.Define(stage, f"/Props/{name}")
        UsdGeom.XformCommonAPI(holder).SetTranslate(Gf.Vec3d(-0.5 + index, 0.2, 0.0))
        geo = _box(stage, f"/Props/{name}/Geo", half=0.15)
        UsdShade.MaterialBindingAPI.Apply(geo.GetPrim())
        variants = holder.GetPrim().GetVariantSets().AddVariantSet("shadingVariant")
        for variant in ("Black", "White"):
            variants.AddVariant(variant)
            variants.SetVariantSelection(variant)
            with variants.GetVariantEditContext():
                rel = geo.GetPrim().CreateRelationship("material:binding")
                rel.SetTargets([Sdf.Path(f"/Props/Materials/M_{variant}")])
        variants.SetVariantSelection(selection)
    stage.GetRootLayer().Save()
    del stage
    gc.collect()  # the authoring stage goes now, not during a test that watches stderr
    return path


def write_mtlx_document(path: Path) -> None:
    """M_Checker (standard_surface, base_color from an image in a node graph whose fileprefix is
    ``textures/``, st through geompropvalue), M_Black and M_White (constant base colours)."""
    import MaterialX as mx

    doc = mx.createDocument()
    graph = doc.addNodeGraph("NG_checker")
    graph.setFilePrefix("textures/")
    uv = graph.addNode("geompropvalue", "uv", "vector2")
    uv.setInputValue("geomprop", "st", "string")
    image = graph.addNode("image", "checker_image", "color3")
    file_input = image.setInputValue("file", "checker.png", "filename")
    file_input.setColorSpace("srgb_texture")
    image.addInput("texcoord", "vector2").setConnectedNode(uv)
    out = graph.addOutput("out", "color3")
    out.setConnectedNode(image)
    shaders = {"M_Checker": None, "M_Black": BLACK, "M_White": WHITE}
    for name, color in shaders.items():
        shader = doc.addNode("standard_surface", f"SR_{name}", "surfaceshader")
        shader.setInputValue("base", 1.0, "float")
        base_color = shader.addInput("base_color", "color3")
        if color is None:
            base_color.setConnectedOutput(out)
        else:
            base_color.setValue(mx.Color3(*color))
        doc.addMaterialNode(name, shader)
    mx.writeToXmlFile(doc, str(path))


def _native_materials(stage, texture: str) -> None:
    """The same materials as USD-native MaterialX networks (what Solaris and Omniverse write)."""
    UsdGeom.Scope.Define(stage, "/Props/Materials")
    checker_mat = UsdShade.Material.Define(stage, "/Props/Materials/M_Checker")
    graph = UsdShade.NodeGraph.Define(stage, "/Props/Materials/M_Checker/NG_checker")
    uv = UsdShade.Shader.Define(stage, graph.GetPath().AppendChild("uv"))
    uv.CreateIdAttr("ND_geompropvalue_vector2")
    uv.CreateInput("geomprop", Sdf.ValueTypeNames.String).Set("st")
    uv_out = uv.CreateOutput("out", Sdf.ValueTypeNames.Float2)
    image = UsdShade.Shader.Define(stage, graph.GetPath().AppendChild("checker_image"))
    image.CreateIdAttr("ND_image_color3")
    file_input = image.CreateInput("file", Sdf.ValueTypeNames.Asset)
    file_input.Set(Sdf.AssetPath(texture))
    file_input.GetAttr().SetColorSpace("srgb_texture")
    image.CreateInput("texcoord", Sdf.ValueTypeNames.Float2).ConnectToSource(uv_out)
    graph_out = graph.CreateOutput("out", Sdf.ValueTypeNames.Color3f)
    graph_out.ConnectToSource(image.CreateOutput("out", Sdf.ValueTypeNames.Color3f))
    _mtlx_surface(stage, checker_mat, graph_out)
    # A flat UsdPreviewSurface beside it, as exporters add for other clients: it says less.
    preview = UsdShade.Shader.Define(stage, checker_mat.GetPath().AppendChild("Preview"))
    preview.CreateIdAttr("UsdPreviewSurface")
    preview.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.5, 0.5))
    checker_mat.CreateSurfaceOutput().ConnectToSource(preview.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    for name, color in (("M_Black", BLACK), ("M_White", WHITE)):
        _mtlx_surface(stage, UsdShade.Material.Define(stage, f"/Props/Materials/{name}"), color)


def _mtlx_surface(stage, material, base_color) -> None:
    shader = UsdShade.Shader.Define(stage, material.GetPath().AppendChild("Surface"))
    shader.CreateIdAttr("ND_standard_surface_surfaceshader")
    shader.CreateInput("base", Sdf.ValueTypeNames.Float).Set(1.0)
    color = shader.CreateInput("base_color", Sdf.ValueTypeNames.Color3f)
    if isinstance(base_color, tuple):
        color.Set(Gf.Vec3f(*base_color))
    else:
        color.ConnectToSource(base_color)
    out = shader.CreateOutput("out", Sdf.ValueTypeNames.Token)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(out)


def _bind(prim, material_path: str) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim)
    prim.CreateRelationship("material:binding").SetTargets([Sdf.Path(material_path)])


def _grid(stage, path: str, *, size: float, cells: int) -> UsdGeom.Mesh:
    """A flat square in XZ (facing +Y) with st from 0 to 1 across it."""
    n = cells + 1
    u = np.linspace(0.0, 1.0, n)
    ss, tt = np.meshgrid(u, u)
    points = np.stack([(ss - 0.5) * size, np.zeros_like(ss), (0.5 - tt) * size], axis=-1).reshape(-1, 3)
    quads = []
    for j in range(cells):
        for i in range(cells):
            a = j * n + i
            quads += [a, a + 1, a + n + 1, a + n]
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points.tolist()]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * cells * cells))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(quads))
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray([Gf.Vec2f(float(a), float(b)) for a, b in zip(ss.ravel(), tt.ravel(), strict=True)]))
    return mesh


def _box(stage, path: str, *, half: float) -> UsdGeom.Mesh:
    """A cube with one st square per face (faceVarying)."""
    h = half
    points = [(-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h), (-h, -h, h), (h, -h, h), (h, h, h), (-h, h, h)]
    faces = [(4, 5, 6, 7), (1, 0, 3, 2), (5, 1, 2, 6), (0, 4, 7, 3), (7, 6, 2, 3), (0, 1, 5, 4)]
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * 6))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([i for face in faces for i in face]))
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set(Vt.Vec2fArray([Gf.Vec2f(*uv) for _ in faces for uv in ((0, 0), (1, 0), (1, 1), (0, 1))]))
    return mesh
