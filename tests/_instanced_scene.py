"""A generated scene with every kind of instancing the output must handle, in the structures real
geometry-subset scenes use (class mesh prototypes referenced internally, materialBind subsets with
their own bindings, a PointInstancer whose prototypes are instanceable prims that inherit invisible
sources, and an instance that inherits that whole instancer: nested instancing), plus:

- a prop asset file of two meshes (one with UVs and subsets, one without UVs), instanced three times:
  several meshes per prototype, no usable UVs;
- a shelf asset holding two instanced props, itself instanced twice: nested instances that only a
  layer around them can reach (no class arc brings the reference in);
- a PointInstancer whose prototype is a plain (not instanceable) prim.

``write_instanced_scene(folder)`` writes ``scene.usda``, ``prop.usda`` and ``shelf.usda`` and
returns the scene's path.
"""

from __future__ import annotations

from pathlib import Path

QUAD_POINTS = [(x, 0.1 * (x * z % 2), z) for z in (-1.0, 0.0, 1.0) for x in (-1.0, 0.0, 1.0)]
QUAD_COUNTS = [4, 4, 4, 4]
QUAD_INDICES = [0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7]
POLY_POINTS = [(-2, 0, -0.5), (-1, -1, 0), (-1, 1, 0), (0, -1, 0.2), (0, 1, 0.2), (1, -1, 0), (2, 0, -0.5), (1, 1, 0)]
POLY_COUNTS = [3, 4, 5]
POLY_INDICES = [0, 1, 2, 1, 3, 4, 2, 3, 5, 6, 7, 4]
COLORS = {"Cyan": (0.1, 1.0, 1.0), "Magenta": (1.0, 0.1, 1.0), "Yellow": (1.0, 1.0, 0.1)}


def _mesh(stage, path: str, points, counts, indices, *, st: bool = False, define=None):
    from pxr import Gf, Sdf, UsdGeom, Vt

    mesh = (define or UsdGeom.Mesh.Define)(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in points]))
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(indices)
    mesh.CreateSubdivisionSchemeAttr("none")
    lo = [min(p[i] for p in points) for i in range(3)]
    hi = [max(p[i] for p in points) for i in range(3)]
    mesh.CreateExtentAttr([Gf.Vec3f(*lo), Gf.Vec3f(*hi)])
    if st:  # indexed faceVarying, as the imaging tests author them
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(p[0] / 2 + 0.5, p[2] / 2 + 0.5) for p in points]))
        primvar.SetIndices(Vt.IntArray(indices))
    return mesh


def _class_mesh(stage, path: str):
    """``class Mesh "..."``: a prototype that is only reached through internal references."""
    from pxr import UsdGeom

    prim = stage.CreateClassPrim(path)
    prim.SetTypeName("Mesh")
    return UsdGeom.Mesh(prim)


def _subsets(stage, mesh_path: str, faces: dict[str, list[int]]) -> None:
    from pxr import UsdGeom, UsdShade

    for index, (color, indices) in enumerate(faces.items()):
        subset = UsdGeom.Subset.Define(stage, f"{mesh_path}/Subset{index + 1}")
        subset.CreateElementTypeAttr(UsdGeom.Tokens.face)
        subset.CreateFamilyNameAttr(UsdShade.Tokens.materialBind)
        subset.CreateIndicesAttr(indices)
        material = UsdShade.Material.Get(stage, f"/Materials/{color}")
        if material:
            UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)


def _materials(stage, root: str = "/Materials") -> None:
    from pxr import Gf, Sdf, UsdGeom, UsdShade

    UsdGeom.Scope.Define(stage, root)
    for name, color in COLORS.items():
        material = UsdShade.Material.Define(stage, f"{root}/{name}")
        shader = UsdShade.Shader.Define(stage, f"{root}/{name}/Surface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")


def _new_stage(path: Path, default: str):
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, f"/{default}").GetPrim())
    return stage


def _instance(stage, path: str, *, reference: str | None = None, inherit: str | None = None, x: float = 0.0):
    from pxr import Gf, UsdGeom

    prim = UsdGeom.Xform.Define(stage, path).GetPrim()
    if reference is not None:
        prim.GetReferences().AddReference(reference)
    if inherit is not None:
        prim.GetInherits().AddInherit(inherit)
    prim.SetInstanceable(True)
    UsdGeom.XformCommonAPI(prim).SetTranslate(Gf.Vec3d(x, 0.0, 0.0))
    return prim


def write_instanced_scene(folder: Path) -> Path:
    from pxr import Gf, UsdGeom, UsdShade, Vt

    folder.mkdir(parents=True, exist_ok=True)

    prop = _new_stage(folder / "prop.usda", "Prop")
    _materials(prop, "/Prop/Looks")
    _mesh(prop, "/Prop/Body", QUAD_POINTS, QUAD_COUNTS, QUAD_INDICES, st=True)
    for index, color in enumerate(("Cyan", "Magenta")):  # subsets bound to the asset's own materials
        subset = UsdGeom.Subset.Define(prop, f"/Prop/Body/Part{index}")
        subset.CreateElementTypeAttr(UsdGeom.Tokens.face)
        subset.CreateFamilyNameAttr(UsdShade.Tokens.materialBind)
        subset.CreateIndicesAttr([2 * index, 2 * index + 1])
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(UsdShade.Material.Get(prop, f"/Prop/Looks/{color}"))
    lid = _mesh(prop, "/Prop/Lid", POLY_POINTS, POLY_COUNTS, POLY_INDICES)  # no UVs
    UsdGeom.XformCommonAPI(lid).SetTranslate(Gf.Vec3d(0.0, 1.5, 0.0))
    prop.GetRootLayer().Save()

    shelf = _new_stage(folder / "shelf.usda", "Shelf")
    for index in range(2):
        _instance(shelf, f"/Shelf/Slot{index}", reference="./prop.usda", x=3.0 * index)
    shelf.GetRootLayer().Save()

    stage = _new_stage(folder / "scene.usda", "Geom")
    stage.GetRootLayer().startTimeCode = stage.GetRootLayer().endTimeCode = 1
    _materials(stage)
    _mesh(stage, "/QuadMeshProto", QUAD_POINTS, QUAD_COUNTS, QUAD_INDICES, st=True, define=_class_mesh)
    _mesh(stage, "/PolygonMeshProto", POLY_POINTS, POLY_COUNTS, POLY_INDICES, define=_class_mesh)

    for name, proto, x in (("QuadMesh", "/QuadMeshProto", -3.0), ("PolygonMesh", "/PolygonMeshProto", 0.0)):
        mesh = UsdGeom.Mesh.Define(stage, f"/Geom/{name}")
        mesh.GetPrim().GetReferences().AddInternalReference(proto)
        UsdGeom.XformCommonAPI(mesh).SetTranslate(Gf.Vec3d(x, 0.0, 3.0))
        _subsets(stage, f"/Geom/{name}", {"Cyan": [0], "Magenta": [1], "Yellow": [2]})

    nested = "/Geom/NestedInstancing"
    UsdGeom.Xform.Define(stage, nested)
    for name, faces in (("ProtoRed", {"Cyan": [0], "Yellow": [2]}), ("ProtoGreen", {"Magenta": [1]})):
        source = UsdGeom.Xform.Define(stage, f"{nested}/{name}")
        source.CreateVisibilityAttr(UsdGeom.Tokens.invisible)
        mesh = UsdGeom.Mesh.Define(stage, f"{nested}/{name}/PolygonMesh")
        mesh.GetPrim().GetReferences().AddInternalReference("/PolygonMeshProto")
        _subsets(stage, f"{nested}/{name}/PolygonMesh", faces)
    instancer = UsdGeom.PointInstancer.Define(stage, f"{nested}/Instance1/Instancer")
    protos = []
    for index, source in enumerate(("ProtoRed", "ProtoGreen")):
        proto = stage.DefinePrim(f"{nested}/Instance1/Instancer/Protos/Proto{index + 1}", "Xform")
        proto.GetInherits().AddInherit(f"{nested}/{source}")
        proto.SetInstanceable(True)
        UsdGeom.Imageable(proto).CreateVisibilityAttr(UsdGeom.Tokens.inherited)
        protos.append(proto.GetPath())
    instancer.CreatePrototypesRel().SetTargets(protos)
    instancer.CreatePositionsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 0, -2)]))
    instancer.CreateProtoIndicesAttr(Vt.IntArray([0, 1]))
    _instance(stage, f"{nested}/Instance2/C1", inherit=f"{nested}/Instance1", x=2.5)

    for index in range(3):
        _instance(stage, f"/Geom/Props/Prop_{index}", reference="./prop.usda", x=2.5 * index)
    for index in range(2):
        _instance(stage, f"/Geom/Shelves/Shelf_{index}", reference="./shelf.usda", x=7.0 * index)

    forest = UsdGeom.PointInstancer.Define(stage, "/Geom/Forest")
    tree = UsdGeom.Xform.Define(stage, "/Geom/Forest/Protos/Tree")
    _mesh(stage, "/Geom/Forest/Protos/Tree/Trunk", POLY_POINTS, POLY_COUNTS, POLY_INDICES)
    forest.CreatePrototypesRel().SetTargets([tree.GetPath()])
    forest.CreatePositionsAttr(Vt.Vec3fArray([Gf.Vec3f(5, 0, -5), Gf.Vec3f(8, 0, -5)]))
    forest.CreateProtoIndicesAttr(Vt.IntArray([0, 0]))
    stage.GetRootLayer().Save()
    return folder / "scene.usda"
