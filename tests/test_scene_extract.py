"""scan_stage on small stages built in memory: what is textured, what is skipped and why, world
space, winding, subsets, instancing."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from styletex_usd.scene.extract import scan_stage

# A unit cube centred at the origin, every quad counter-clockwise seen from outside.
CUBE_POINTS = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
CUBE_FACES = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]]


def cube(stage: Usd.Stage, path: str, *, reverse: bool = False, uv: bool = True) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    faces = [f[::-1] for f in CUBE_FACES] if reverse else CUBE_FACES
    mesh.CreatePointsAttr(CUBE_POINTS)
    mesh.CreateFaceVertexCountsAttr([4] * 6)
    mesh.CreateFaceVertexIndicesAttr([i for f in faces for i in f])
    if uv:
        primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec2fArray([(0, 0), (1, 0), (1, 1), (0, 1)] * 6))
    return mesh


def outward_fraction(mesh) -> float:
    """Share of triangles whose right-handed normal points away from the mesh centre."""
    p = mesh.points[mesh.triangles]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    centre = mesh.points.mean(axis=0)
    return float(np.mean(np.einsum("ij,ij->i", normal, p.mean(axis=1) - centre) > 0))


def by_path(scan):
    return {m.prim_path: m for m in scan.objects}, dict(scan.skipped)


def test_skip_reasons() -> None:
    stage = Usd.Stage.CreateInMemory()
    cube(stage, "/World/Kept")
    UsdGeom.Xform.Define(stage, "/World/Guides").CreatePurposeAttr(UsdGeom.Tokens.guide)
    cube(stage, "/World/Guides/Helper")
    cube(stage, "/World/ProxyMesh").CreatePurposeAttr(UsdGeom.Tokens.proxy)
    cube(stage, "/World/RenderMesh").CreatePurposeAttr(UsdGeom.Tokens.render)
    UsdGeom.Xform.Define(stage, "/World/Hidden").CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    cube(stage, "/World/Hidden/Inside")
    cube(stage, "/World/Off").GetPrim().SetActive(False)
    UsdGeom.Xform.Define(stage, "/World/OffGroup")
    cube(stage, "/World/OffGroup/Child")
    stage.GetPrimAtPath("/World/OffGroup").SetActive(False)
    UsdGeom.Cube.Define(stage, "/World/Box")
    UsdGeom.Sphere.Define(stage, "/World/Ball")
    empty = UsdGeom.Mesh.Define(stage, "/World/Empty")
    empty.CreatePointsAttr([])
    UsdGeom.Xform.Define(stage, "/World/NoTex").GetPrim().CreateAttribute(
        "styletex:skip", Sdf.ValueTypeNames.Bool
    ).Set(True)
    cube(stage, "/World/NoTex/Child")
    cube(stage, "/World/SelfSkip").GetPrim().CreateAttribute("styletex:skip", Sdf.ValueTypeNames.Bool).Set(True)
    over = stage.OverridePrim("/World/JustAnOver")
    assert not over.IsDefined()

    objects, skipped = by_path(scan_stage(stage))
    assert set(objects) == {"/World/Kept", "/World/RenderMesh"}
    assert skipped == {
        "/World/Guides/Helper": "guide purpose",
        "/World/ProxyMesh": "proxy purpose",
        "/World/Hidden/Inside": "invisible",
        "/World/Off": "inactive",
        "/World/OffGroup": "inactive (nothing under it is loaded)",
        "/World/Box": "not a mesh (Cube)",
        "/World/Ball": "not a mesh (Sphere)",
        "/World/Empty": "empty (no points)",
        "/World/NoTex/Child": "styletex:skip on </World/NoTex>",
        "/World/SelfSkip": "styletex:skip",
    }


def test_a_child_can_not_unskip_but_can_opt_back_in_explicitly() -> None:
    # Nearest authored styletex:skip wins: a child authoring false is textured.
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/A").GetPrim().CreateAttribute("styletex:skip", Sdf.ValueTypeNames.Bool).Set(True)
    cube(stage, "/A/Back").GetPrim().CreateAttribute("styletex:skip", Sdf.ValueTypeNames.Bool).Set(False)
    cube(stage, "/A/Gone")
    objects, skipped = by_path(scan_stage(stage))
    assert list(objects) == ["/A/Back"] and "/A/Gone" in skipped


def test_visibility_is_evaluated_at_the_time_and_matches_usd() -> None:
    stage = Usd.Stage.CreateInMemory()
    group = UsdGeom.Xform.Define(stage, "/G")
    visibility = group.CreateVisibilityAttr()
    visibility.Set(UsdGeom.Tokens.inherited, 1.0)
    visibility.Set(UsdGeom.Tokens.invisible, 5.0)
    cube(stage, "/G/C")
    for time, hidden in ((1.0, False), (5.0, True)):
        expected = UsdGeom.Imageable(stage.GetPrimAtPath("/G/C")).ComputeVisibility(time) == "invisible"
        assert expected == hidden
        objects, skipped = by_path(scan_stage(stage, time=time))
        assert (skipped.get("/G/C") == "invisible") == hidden and ("/G/C" in objects) != hidden


def test_include_and_exclude_globs() -> None:
    stage = Usd.Stage.CreateInMemory()
    for name in ("Chair_01", "Chair_02", "Table"):
        cube(stage, f"/Room/{name}")
    objects, skipped = by_path(scan_stage(stage, include=["/Room/Chair_*"], exclude=["*_02"]))
    assert list(objects) == ["/Room/Chair_01"]
    assert skipped == {"/Room/Chair_02": "excluded by --exclude", "/Room/Table": "not matched by --prim"}


def test_world_space_points_and_stage_metrics() -> None:
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.0254)
    parent = UsdGeom.Xform.Define(stage, "/P")
    parent.AddTranslateOp().Set(Gf.Vec3d(10, 0, 0))
    child = cube(stage, "/P/C")
    child.AddScaleOp().Set(Gf.Vec3f(2, 3, 4))
    scan = scan_stage(stage)
    mesh = scan.objects[0]
    expected = np.asarray(CUBE_POINTS, dtype=float) * [2, 3, 4] + [10, 0, 0]
    assert np.allclose(mesh.points, expected)
    assert (scan.up_axis, mesh.up_axis) == ("Z", "Z")
    assert scan.meters_per_unit == pytest.approx(0.0254) and mesh.meters_per_unit == pytest.approx(0.0254)


def test_animated_points_and_transforms_follow_the_time() -> None:
    stage = Usd.Stage.CreateInMemory()
    mesh = cube(stage, "/C")
    op = mesh.AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 1.0)
    op.Set(Gf.Vec3d(0, 100, 0), 2.0)
    # Time samples win over the default at any numeric time, so both times get one.
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.asarray(CUBE_POINTS, dtype=np.float32)), 1.0)
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.asarray(CUBE_POINTS, dtype=np.float32) * 2), 2.0)
    at1 = scan_stage(stage, time=1.0).objects[0]
    at2 = scan_stage(stage, time=2.0).objects[0]
    assert np.allclose(at1.points, CUBE_POINTS)
    assert np.allclose(at2.points, np.asarray(CUBE_POINTS) * 2 + [0, 100, 0])


@pytest.mark.parametrize(
    "reverse, orientation, scale, outward",
    [
        (False, "rightHanded", (1, 1, 1), 1.0),
        (True, "leftHanded", (1, 1, 1), 1.0),  # authored clockwise, declared so
        (True, "rightHanded", (1, 1, 1), 0.0),  # authored inside out: kept as authored
        (False, "rightHanded", (-1, 1, 1), 1.0),  # mirrored transform flips winding back
        (True, "leftHanded", (1, -1, 1), 1.0),  # both at once
    ],
)
def test_winding_is_counter_clockwise_from_outside(reverse, orientation, scale, outward) -> None:
    stage = Usd.Stage.CreateInMemory()
    mesh = cube(stage, "/C", reverse=reverse)
    mesh.CreateOrientationAttr(orientation)
    mesh.AddScaleOp().Set(Gf.Vec3f(*scale))
    assert outward_fraction(scan_stage(stage).objects[0]) == outward


def test_bad_topology_is_invalid_and_the_rest_goes_on() -> None:
    stage = Usd.Stage.CreateInMemory()
    cube(stage, "/Good")
    bad = UsdGeom.Mesh.Define(stage, "/OutOfRange")
    bad.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    bad.CreateFaceVertexCountsAttr([3])
    bad.CreateFaceVertexIndicesAttr([0, 1, 7])
    short = UsdGeom.Mesh.Define(stage, "/CountsMismatch")
    short.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    short.CreateFaceVertexCountsAttr([3, 3])
    short.CreateFaceVertexIndicesAttr([0, 1, 2])
    nan = cube(stage, "/NaN", uv=False)
    nan.GetPointsAttr().Set(Vt.Vec3fArray([(float("nan"), 0, 0), *CUBE_POINTS[1:]]))
    scan = scan_stage(stage)
    assert [m.prim_path for m in scan.objects] == ["/Good"]
    invalid = dict(scan.invalid)
    assert set(invalid) == {"/OutOfRange", "/CountsMismatch", "/NaN"}
    assert "faceVertexIndices holds 7" in invalid["/OutOfRange"]
    assert "sum to 6" in invalid["/CountsMismatch"]
    assert "NaN" in invalid["/NaN"]
    for message in invalid.values():
        assert "\n" not in message and message.startswith("<")


def test_zero_area_and_duplicate_faces_are_not_fatal() -> None:
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/M")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0), (2, 0, 0)])
    mesh.CreateFaceVertexCountsAttr([3, 3, 3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 0, 1, 2, 0, 1, 3])  # duplicate, then collinear
    scan = scan_stage(stage)
    assert scan.objects[0].triangle_count == 3 and not scan.invalid


def test_subsets_map_to_triangles_and_material_binding_is_read() -> None:
    stage = Usd.Stage.CreateInMemory()
    mesh = cube(stage, "/C")
    material = UsdShade.Material.Define(stage, "/Looks/Paint")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    top = UsdGeom.Subset.CreateGeomSubset(
        mesh, "top", UsdGeom.Tokens.face, [1, 3], familyName=UsdShade.Tokens.materialBind
    )
    UsdGeom.Subset.CreateGeomSubset(mesh, "sel", UsdGeom.Tokens.face, [0], familyName="selection")
    UsdGeom.Subset.CreateGeomSubset(mesh, "pts", UsdGeom.Tokens.point, [0, 1], familyName="points")
    result = scan_stage(stage).objects[0]
    assert result.bound_material == "/Looks/Paint"
    subsets = {s.path: s for s in result.subsets}
    assert set(subsets) == {"/C/top", "/C/sel"}  # point subsets carry no material
    assert subsets["/C/top"].family == "materialBind" and subsets["/C/sel"].family == "selection"
    # Quad f becomes triangles 2f and 2f+1.
    assert subsets["/C/top"].triangles.tolist() == [2, 3, 6, 7]
    assert subsets["/C/sel"].triangles.tolist() == [0, 1]
    assert np.all(np.isin(result.triangle_face[subsets["/C/top"].triangles], top.GetIndicesAttr().Get()))


def instanced_stage(prototype_meshes=("Body",), uv: bool = True, instances=("I_c", "I_a", "I_b")):
    stage = Usd.Stage.CreateInMemory()
    proto = stage.CreateClassPrim("/Proto")
    for name in prototype_meshes:
        cube(stage, f"/Proto/{name}", uv=uv)
    for i, name in enumerate(instances):
        xform = UsdGeom.Xform.Define(stage, f"/World/{name}")
        xform.AddTranslateOp().Set(Gf.Vec3d(10 * (i + 1), 0, 0))
        xform.GetPrim().GetReferences().AddInternalReference(proto.GetPath())
        xform.GetPrim().SetInstanceable(True)
    return stage


def test_instanced_prototype_mesh_is_textured_once_through_the_first_instance() -> None:
    stage = instanced_stage()
    scan = scan_stage(stage)
    assert len(scan.objects) == 1
    mesh = scan.objects[0]
    assert mesh.instanced and mesh.prim_path == "/World/I_a/Body"
    assert mesh.instance_roots == ["/World/I_a", "/World/I_b", "/World/I_c"]
    # A key that names the prototype by its first instance, not by USD's /__Prototype_N numbering
    # (which changes from one opening of the stage to the next).
    assert mesh.prototype_key == "/World/I_a:Body"
    # World transform of the first (sorted) instance: I_a is the second one defined, at x + 20.
    assert np.allclose(mesh.points, np.asarray(CUBE_POINTS) + [20, 0, 0])
    assert dict(scan.skipped) == {
        "/World/I_b/Body": "instance proxy: textured through its prototype via </World/I_a/Body>",
        "/World/I_c/Body": "instance proxy: textured through its prototype via </World/I_a/Body>",
    }


def test_hidden_or_excluded_instances_are_not_bind_targets() -> None:
    stage = instanced_stage()
    UsdGeom.Imageable(stage.GetPrimAtPath("/World/I_a")).CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    scan = scan_stage(stage, exclude=["/World/I_c*"])
    assert [m.prim_path for m in scan.objects] == ["/World/I_b/Body"]
    assert scan.objects[0].instance_roots == ["/World/I_b"]
    skipped = dict(scan.skipped)
    assert skipped["/World/I_a/Body"] == "invisible" and skipped["/World/I_c/Body"] == "excluded by --exclude"


@pytest.mark.parametrize("meshes, uv", [(("Body", "Wheel"), True), (("Body",), False), (("Body", "Wheel"), False)])
def test_every_prototype_mesh_is_offered_with_or_without_uvs_however_many(meshes, uv) -> None:
    scan = scan_stage(instanced_stage(meshes, uv=uv))
    assert sorted(m.prim_path for m in scan.objects) == [f"/World/I_a/{m}" for m in sorted(meshes)]
    for mesh in scan.objects:
        assert mesh.instanced and mesh.instance_roots == ["/World/I_a", "/World/I_b", "/World/I_c"]
        assert (mesh.uv is not None) == uv  # no UVs: xatlas makes them, the output authors them per prototype
    skipped = dict(scan.skipped)
    assert set(skipped) == {f"/World/{i}/{m}" for i in ("I_b", "I_c") for m in meshes}
    assert all(reason.startswith("instance proxy: textured through its prototype") for reason in skipped.values())


def test_nested_instances_are_offered_once_with_every_instance_that_shows_them() -> None:
    stage = instanced_stage()
    outer = stage.CreateClassPrim("/Outer")
    for name in ("In_a", "In_b"):
        inner = stage.DefinePrim(f"/Outer/{name}")
        inner.GetReferences().AddInternalReference("/Proto")
        inner.SetInstanceable(True)
    for name in ("O_1", "O_2"):
        prim = UsdGeom.Xform.Define(stage, f"/World/{name}").GetPrim()
        prim.GetReferences().AddInternalReference(outer.GetPath())
        prim.SetInstanceable(True)
    scan = scan_stage(stage)
    (mesh,) = scan.objects
    nested = [f"/World/{o}/{i}" for o in ("O_1", "O_2") for i in ("In_a", "In_b")]
    assert mesh.instance_roots == sorted(["/World/I_a", "/World/I_b", "/World/I_c", *nested])
    assert all(stage.GetPrimAtPath(root).IsInstance() for root in mesh.instance_roots)
    assert len(scan.skipped) == len(mesh.instance_roots) - 1


def test_only_instance_proxies_and_no_meshes() -> None:
    assert scan_stage(Usd.Stage.CreateInMemory()).objects == []
    scan = scan_stage(instanced_stage(instances=("Only",)))
    assert [m.prim_path for m in scan.objects] == ["/World/Only/Body"] and scan.skipped == []


def test_purpose_and_visibility_agree_with_usd_on_nested_opinions() -> None:
    # Every combination of purpose/visibility on three nesting levels, checked against USD's own
    # ComputePurpose/ComputeVisibility (the scan computes them incrementally).
    stage = Usd.Stage.CreateInMemory()
    choices = [None, "default", "render", "proxy", "guide"]
    rng = np.random.default_rng(7)
    for k in range(60):
        a, b, c = rng.choice(len(choices), size=3)
        hide = rng.random(3) < 0.15
        root = UsdGeom.Xform.Define(stage, f"/S{k}")
        mid = UsdGeom.Xform.Define(stage, f"/S{k}/Mid")
        mesh = cube(stage, f"/S{k}/Mid/Mesh")
        for prim, choice, hidden in ((root, a, hide[0]), (mid, b, hide[1]), (mesh, c, hide[2])):
            if choices[choice] is not None:
                prim.CreatePurposeAttr(choices[choice])
            if hidden:
                prim.CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    objects, skipped = by_path(scan_stage(stage))
    for k in range(60):
        path = f"/S{k}/Mid/Mesh"
        imageable = UsdGeom.Imageable(stage.GetPrimAtPath(path))
        purpose = imageable.ComputePurpose()
        if purpose in ("guide", "proxy"):
            assert skipped[path] == f"{purpose} purpose"
        elif imageable.ComputeVisibility() == UsdGeom.Tokens.invisible:
            assert skipped[path] == "invisible"
        else:
            assert path in objects
