"""One stage holding every kind of real production asset the tool meets, so that one ``stylize`` run
covers them all (a module-scoped fixture runs it once; each kind has its own assertions).

``write_asset_matrix(folder)`` writes ``matrix.usda``, whose root layer sublayers three scenes the
other test builders write (reused, not copied):

- ``materials/materials.usda`` (``benchmarks.evaluate.material_scene``): a crate with many maps, a cut-out fern
  card, an emissive lava box, a USD-native MaterialX board;
- ``mtlx/props_native.usda`` (``_mtlx_scene``): MaterialX networks inside NodeGraphs and two pieces
  whose material comes from a ``shadingVariant``;
- ``instanced/scene.usda`` (``_instanced_scene``): instanceable prims, nested instancing,
  PointInstancers, materialBind GeomSubsets bound to other materials;

and adds, under ``/Matrix`` (its default prim), one prim per remaining kind (``KINDS`` names the
mesh each kind is checked on):

- ``SparseCard``: a cut-out card whose UVs use 16 % of the square (under 20 %, above the repack
  threshold, so the baker's gutter fill meets most of the texture);
- ``Sign``: a UsdPreviewSurface whose diffuseColor comes through a UsdShade NodeGraph's output;
- ``Model``: a ``modelVariant`` set (Plain: a box with a constant colour; Detailed: a finer box with a
  texture), the stage selecting Detailed;
- ``Payloaded``: a textured box brought in by a payload;
- ``Character``: a mesh skinned by UsdSkel (SkelRoot, Skeleton, joint indices and weights, an
  animation);
- ``Ground``: a floor whose UVs repeat 6 times across it (tiling UVs);
- ``Glass`` (standard_surface, transmission 1, its colour in transmission_color), ``GlassPbr``
  (open_pbr_surface, transmission_weight 1, transmission_color from an image) and ``Marble``
  (standard_surface, subsurface 1 with subsurface_color from a map, sheen 0.5);
- ``Pawns``: a PointInstancer showing its pawn 8 times; the pawn's glass top has UVs using 6 % of
  the square (``stylize`` repacks them).
"""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
from _instanced_scene import write_instanced_scene
from _mtlx_scene import _grid, write_mtlx_scene
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, Vt

from benchmarks.evaluate.authoring import bind as _bind
from benchmarks.evaluate.material_scene import (
    _box,
    _card,
    _preview,
    _texture,
    cutout_material,
    leaf_alpha,
    write_material_scene,
)
from styletex_usd.io.images import write_texture
from styletex_usd.scene.stage_io import captured_usd_diagnostics

GLASS_TINT = (0.2, 0.5, 0.9)  # linear transmission_color of /Matrix/Glass
CARD_SQUARE = (0.05, 0.45)  # the sparse card's st span on each axis: 16 % of the UV square
PAWN_SQUARE = (0.6, 0.9)  # the pawn top's six faces: 6 % of the square
PAWNS = 8
TILE_REPEATS = 6.0

#: kind -> the mesh (as stylize names it) whose result shows that kind was handled.
KINDS = {
    "cut-out card, sparse UVs": "/Matrix/SparseCard",
    "cut-out card": "/World/Fern",
    "NodeGraph surface": "/Matrix/Sign",
    "MaterialX NodeGraph": "/Props/Board",
    "model variant": "/Matrix/Model/Geo",
    "shading variant": "/Props/PieceDark/Geo",
    "payload": "/Matrix/Payloaded/Box",
    "geom subsets": "/Geom/QuadMesh",
    "skinned mesh": "/Matrix/Character/Body",
    "instanceable prototype": "/Geom/Props/Prop_0/Body",
    "PointInstancer": "/Matrix/Pawns/Protos/Pawn/Top",
    "tiling UVs": "/Matrix/Ground",
    "glass (standard_surface)": "/Matrix/Glass",
    "glass (open_pbr)": "/Matrix/GlassPbr",
    "subsurface": "/Matrix/Marble",
}


def write_asset_matrix(folder: Path) -> Path:
    with captured_usd_diagnostics():  # the authoring stages' recompositions say nothing a test checks
        return _write(Path(folder))


def _write(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    parts = [
        write_material_scene(folder / "materials"),
        write_mtlx_scene(folder / "mtlx", native=True),
        write_instanced_scene(folder / "instanced"),
    ]
    files = _textures(folder / "textures")
    _payload_asset(folder / "payload.usda", files)

    path = folder / "matrix.usda"
    stage = Usd.Stage.CreateNew(str(path))
    for part in parts:
        stage.GetRootLayer().subLayerPaths.append("./" + part.relative_to(folder).as_posix())
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/Matrix").GetPrim())
    UsdGeom.Scope.Define(stage, "/Matrix/Materials")

    _sparse_card(stage, files)
    _node_graph_sign(stage, files)
    _model_variants(stage, files)
    payloaded = UsdGeom.Xform.Define(stage, "/Matrix/Payloaded").GetPrim()
    payloaded.GetPayloads().AddPayload("./payload.usda", Sdf.Path("/Crate"))
    UsdGeom.XformCommonAPI(payloaded).SetTranslate(Gf.Vec3d(0.0, 0.0, -6.0))
    _skinned(stage)
    _ground(stage, files)
    _glass_and_marble(stage, files)
    _pawns(stage)
    stage.GetRootLayer().Save()
    del stage
    gc.collect()
    return path


def _textures(folder: Path) -> dict[str, str]:
    folder.mkdir(parents=True, exist_ok=True)
    side = 64
    rows, cols = np.mgrid[0:side, 0:side]
    checks = (((rows // 8) + (cols // 8)) % 2).astype(np.float32)
    # The sparse card's leaf fills its part of the square: t up from the bottom row, s from the left.
    card = np.zeros((side, side, 4), np.float32)
    lo, hi = (round(v * side) for v in CARD_SQUARE)
    card[side - hi : side - lo, lo:hi, 3] = leaf_alpha(hi - lo)
    card[..., 0], card[..., 1], card[..., 2] = 0.2 + 0.2 * checks, 0.6, 0.15
    images = {
        "card.png": card,
        "sign.png": np.stack([0.9 * checks + 0.05, 0.3 + 0.0 * checks, 0.2 + 0.5 * checks], axis=2),
        "wood.png": np.stack([0.5 + 0.2 * checks, 0.3 + 0.1 * checks, 0.1 + 0.0 * checks], axis=2),
        "tile.png": np.repeat((0.3 + 0.4 * checks)[..., None], 3, axis=2),
        "tint.png": np.stack([0.1 + 0.0 * checks, 0.6 + 0.3 * checks, 0.3 + 0.0 * checks], axis=2),
        "marble.png": np.stack([0.8 + 0.1 * checks, 0.75 + 0.1 * checks, 0.7 + 0.1 * checks], axis=2),
    }
    for name, pixels in images.items():
        write_texture(folder / name, np.asarray(pixels, np.float32), "png")
    return {name: f"./textures/{name}" for name in images}


def _set_st(mesh, values) -> None:
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set([Gf.Vec2f(*uv) for uv in values])


def _textured(stage, path: str, file: str, **surface_inputs) -> UsdShade.Material:
    """A UsdPreviewSurface reading ``file`` through st for its diffuseColor."""
    material, surface, st = _preview(stage, path)
    tex = _texture(stage, path, "Base", file, st)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    for name, value in surface_inputs.items():
        surface.CreateInput(name, Sdf.ValueTypeNames.Float).Set(value)
    return material


def _sparse_card(stage, files) -> None:
    material = cutout_material(stage, "/Matrix/Materials/CardMat", files["card.png"], 0.5)
    card = _card(stage, "/Matrix/SparseCard", (4.0, 0.6, 0.0), 1.2)
    lo, hi = CARD_SQUARE
    _set_st(card, [(lo, lo), (hi, lo), (hi, hi), (lo, hi)])
    _bind(card, material)


def _node_graph_sign(stage, files) -> None:
    """diffuseColor <- a NodeGraph's output <- UsdUVTexture inside it (as Houdini and Maya write)."""
    path = "/Matrix/Materials/SignMat"
    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    graph = UsdShade.NodeGraph.Define(stage, f"{path}/Graph")
    reader = UsdShade.Shader.Define(stage, f"{path}/Graph/Reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    tex = _texture(
        stage, f"{path}/Graph", "Image", files["sign.png"], reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    )
    out = graph.CreateOutput("color", Sdf.ValueTypeNames.Color3f)
    out.ConnectToSource(tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(out)
    _bind(_card(stage, "/Matrix/Sign", (6.0, 0.6, 0.0), 1.0), material)  # fmt: skip


def _model_variants(stage, files) -> None:
    plain = UsdShade.Material.Define(stage, "/Matrix/Materials/PlainMat")
    shader = UsdShade.Shader.Define(stage, "/Matrix/Materials/PlainMat/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.5, 0.5))
    plain.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    detailed = _textured(stage, "/Matrix/Materials/DetailedMat", files["wood.png"])
    model = UsdGeom.Xform.Define(stage, "/Matrix/Model").GetPrim()
    UsdGeom.XformCommonAPI(model).SetTranslate(Gf.Vec3d(-4.0, 0.0, -3.0))
    variants = model.GetVariantSets().AddVariantSet("modelVariant")
    for name, material in (("Plain", plain), ("Detailed", detailed)):
        variants.AddVariant(name)
        variants.SetVariantSelection(name)
        with variants.GetVariantEditContext():
            if name == "Plain":
                geo = _box(stage, "/Matrix/Model/Geo", (0, 0.5, 0), 1.0)
            else:  # another model: a flat slab, its UVs one square per face too
                geo = _box(stage, "/Matrix/Model/Geo", (0, 0.25, 0), 1.4)
            _bind(geo, material)
    variants.SetVariantSelection("Detailed")


def _payload_asset(path: Path, files) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/Crate").GetPrim())
    material = _textured(stage, "/Crate/Looks/WoodMat", files["wood.png"])
    box = _box(stage, "/Crate/Box", (0, 0.5, 0), 1.0)
    # One square per face side by side: a clean layout the run keeps.
    quads = [[(i / 6, 0), ((i + 1) / 6, 0), ((i + 1) / 6, 1), (i / 6, 1)] for i in range(6)]
    _set_st(box, [uv for quad in quads for uv in quad])
    _bind(box, material)
    stage.GetRootLayer().Save()


def _skinned(stage) -> None:
    root = UsdSkel.Root.Define(stage, "/Matrix/Character")
    UsdGeom.XformCommonAPI(root).SetTranslate(Gf.Vec3d(-6.0, 0.0, 0.0))
    skeleton = UsdSkel.Skeleton.Define(stage, "/Matrix/Character/Skel")
    joints = ["Hip", "Hip/Knee"]
    skeleton.CreateJointsAttr(joints)
    rest = [Gf.Matrix4d(1.0), Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(0, 1, 0))]
    skeleton.CreateBindTransformsAttr([rest[0], rest[0] * rest[1]])
    skeleton.CreateRestTransformsAttr(rest)
    anim = UsdSkel.Animation.Define(stage, "/Matrix/Character/Skel/Walk")
    anim.CreateJointsAttr(joints)
    anim.CreateTranslationsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 1, 0)])
    anim.CreateScalesAttr([Gf.Vec3h(1, 1, 1), Gf.Vec3h(1, 1, 1)])
    rotations = anim.CreateRotationsAttr()
    for frame, angle in ((1, 0.0), (10, 40.0)):
        bend = Gf.Rotation(Gf.Vec3d(1, 0, 0), angle).GetQuat()
        rotations.Set([Gf.Quatf(1, 0, 0, 0), Gf.Quatf(bend)], frame)
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])

    body = _box(stage, "/Matrix/Character/Body", (0, 0.25, 0), 0.5)
    body.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.asarray(body.GetPointsAttr().Get(), np.float32) * [1, 4, 1]))
    binding = UsdSkel.BindingAPI.Apply(body.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skeleton.GetPath()])
    points = np.asarray(body.GetPointsAttr().Get())
    upper = (points[:, 1] > 1.0).astype(np.int32)
    binding.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray(upper.tolist()))
    binding.CreateJointWeightsPrimvar(False, 1).Set(Vt.FloatArray([1.0] * len(points)))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    shader_material = UsdShade.Material.Define(stage, "/Matrix/Materials/SkinMat")
    shader = UsdShade.Shader.Define(stage, "/Matrix/Materials/SkinMat/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.8, 0.45, 0.3))
    shader_material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    _bind(body, shader_material)


def _ground(stage, files) -> None:
    ground = _grid(stage, "/Matrix/Ground", size=4.0, cells=4)
    UsdGeom.XformCommonAPI(ground).SetTranslate(Gf.Vec3d(0.0, -0.01, -10.0))
    st = UsdGeom.PrimvarsAPI(ground).GetPrimvar("st")
    st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(st.Get(), np.float32) * TILE_REPEATS))
    _bind(ground, _textured(stage, "/Matrix/Materials/TileMat", files["tile.png"]))


def _mtlx_material(stage, name: str, shader_id: str, values: dict, images: dict, files) -> UsdShade.Material:
    """A USD-native MaterialX material: ``values`` set on the surface, ``images`` (input -> file)
    each from an ND_image node reading st."""
    path = f"/Matrix/Materials/{name}"
    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/Surface")
    surface.CreateIdAttr(shader_id)
    for key, value in values.items():
        if isinstance(value, tuple):
            surface.CreateInput(key, Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*value))
        else:
            surface.CreateInput(key, Sdf.ValueTypeNames.Float).Set(float(value))
    coords = UsdShade.Shader.Define(stage, f"{path}/Coords")
    coords.CreateIdAttr("ND_texcoord_vector2")
    uv = coords.CreateOutput("out", Sdf.ValueTypeNames.Float2)
    made: dict[str, UsdShade.Output] = {}
    for key, file in images.items():
        if file not in made:
            node = UsdShade.Shader.Define(stage, f"{path}/Image{len(made)}")
            node.CreateIdAttr("ND_image_color3")
            node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(files[file])
            node.GetInput("file").GetAttr().SetColorSpace("srgb_texture")
            node.CreateInput("texcoord", Sdf.ValueTypeNames.Float2).ConnectToSource(uv)
            made[file] = node.CreateOutput("out", Sdf.ValueTypeNames.Color3f)
        surface.CreateInput(key, Sdf.ValueTypeNames.Color3f).ConnectToSource(made[file])
    material.CreateSurfaceOutput("mtlx").ConnectToSource(surface.CreateOutput("out", Sdf.ValueTypeNames.Token))
    return material


def _glass_and_marble(stage, files) -> None:
    glass = _mtlx_material(
        stage, "GlassMat", "ND_standard_surface_surfaceshader",
        {"transmission": 1.0, "transmission_color": GLASS_TINT, "specular_roughness": 0.05}, {}, files,
    )  # fmt: skip
    _bind(_box(stage, "/Matrix/Glass", (2.0, 0.5, -3.0), 1.0), glass)
    pbr = _mtlx_material(
        stage, "GlassPbrMat", "ND_open_pbr_surface_surfaceshader",
        {"transmission_weight": 1.0}, {"transmission_color": "tint.png"}, files,
    )  # fmt: skip
    _bind(_box(stage, "/Matrix/GlassPbr", (4.0, 0.5, -3.0), 1.0), pbr)
    marble = _mtlx_material(
        stage, "MarbleMat", "ND_standard_surface_surfaceshader",
        {"subsurface": 1.0, "sheen": 0.5}, {"base_color": "marble.png", "subsurface_color": "marble.png"}, files,
    )  # fmt: skip
    _bind(_box(stage, "/Matrix/Marble", (6.0, 0.5, -3.0), 1.0), marble)


def _pawns(stage) -> None:
    instancer = UsdGeom.PointInstancer.Define(stage, "/Matrix/Pawns")
    UsdGeom.Xform.Define(stage, "/Matrix/Pawns/Protos/Pawn")
    base = _box(stage, "/Matrix/Pawns/Protos/Pawn/Base", (0, 0.2, 0), 0.4)
    top = _box(stage, "/Matrix/Pawns/Protos/Pawn/Top", (0, 0.55, 0), 0.25)
    lo, hi = PAWN_SQUARE
    cell = (hi - lo) / 3  # six faces in a 3 x 2 block of the sub-square
    quads = []
    for face in range(6):
        s0, t0 = lo + (face % 3) * cell, lo + (face // 3) * cell
        quads += [(s0, t0), (s0 + cell, t0), (s0 + cell, t0 + cell), (s0, t0 + cell)]
    _set_st(top, quads)
    glass = UsdShade.Material.Get(stage, "/Matrix/Materials/GlassMat")
    _bind(top, glass)
    _bind(base, UsdShade.Material.Get(stage, "/Matrix/Materials/PlainMat"))
    instancer.CreatePrototypesRel().SetTargets([Sdf.Path("/Matrix/Pawns/Protos/Pawn")])
    instancer.CreatePositionsAttr(Vt.Vec3fArray([Gf.Vec3f(0.6 * i, 0, 3.0) for i in range(PAWNS)]))
    instancer.CreateProtoIndicesAttr(Vt.IntArray([0] * PAWNS))
