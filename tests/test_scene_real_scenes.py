"""The third-party USD Working Group scenes in ../shared/scenes: every one scans, and what each is
known to contain is found. Expected values are read from the files with plain USD calls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _paths import SCENES_DIR
from pxr import Gf, Usd, UsdGeom

from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.stage_io import open_stage

pytestmark = pytest.mark.skipif(not SCENES_DIR.is_dir(), reason=f"no shared scenes at {SCENES_DIR}")

ALL_SCENES = sorted(SCENES_DIR.rglob("*.usd*")) if SCENES_DIR.is_dir() else []
CAR_KIT = SCENES_DIR / "full_assets/Vehicles/USD_Mini_Car_Kit/assets"
TEXCOORD = SCENES_DIR / "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda"
PYRAMIDS = SCENES_DIR / "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda"
MESHES = SCENES_DIR / "test_assets/schemaTests/usdGeom/meshes"


def scan(path: Path, **kwargs):
    return scan_stage(open_stage(path), **kwargs)


@pytest.mark.parametrize("path", ALL_SCENES, ids=lambda p: str(p.relative_to(SCENES_DIR)))
def test_every_scene_scans_into_consistent_meshes(path: Path) -> None:
    result = scan(path)
    stage = Usd.Stage.Open(str(path))
    meshes = [p for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Mesh)]
    accounted = {m.prim_path for m in result.objects} | {p for p, _ in result.skipped} | {p for p, _ in result.invalid}
    # Every mesh is textured, skipped with a reason or invalid with an error.
    assert {str(p.GetPath()) for p in meshes} <= accounted
    for mesh in result.objects:
        face_count = mesh.triangle_face.max() + 1 if mesh.triangle_count else 0
        assert mesh.triangles.shape == mesh.corner_face_vertex.shape == (mesh.triangle_count, 3)
        assert mesh.triangles.min() >= 0 and mesh.triangles.max() < len(mesh.points)
        assert mesh.corner_face_vertex.max() < mesh.face_vertex_count
        assert np.all(np.isfinite(mesh.points))
        assert face_count <= mesh.face_vertex_count
        if mesh.uv is not None:
            assert mesh.uv.corners.shape == (mesh.triangle_count, 3, 2)
            assert np.all(np.isfinite(mesh.uv.corners))


def test_car_kit_map1_uvs_subsets_and_world_extents() -> None:
    path = CAR_KIT / "vehicles/vehicleVariants.usda"
    result = scan(path)
    assert result.up_axis == "Y" and len(result.objects) >= 5
    stage = Usd.Stage.Open(str(path))
    bbox = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
    subset_count = 0
    for mesh in result.objects:
        assert mesh.uv is not None and mesh.uv.name == "map1" and mesh.uv.interpolation == "faceVarying"
        prim = stage.GetPrimAtPath(mesh.prim_path)
        authored = {
            str(s.GetPath())
            for s in UsdGeom.Subset.GetGeomSubsets(UsdGeom.Imageable(prim), UsdGeom.Tokens.face, "materialBind")
        }
        binds = [s for s in mesh.subsets if s.family == "materialBind"]
        assert {s.path for s in binds} == authored
        assert all(s.triangles.size for s in binds)
        subset_count += len(binds)
        # World-space points are the authored points through USD's own local-to-world matrix...
        matrix = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        authored = UsdGeom.Mesh(prim).GetPointsAttr().Get()
        expected = np.array([tuple(matrix.Transform(Gf.Vec3d(*p))) for p in authored[::7]])
        assert np.allclose(mesh.points[::7], expected, atol=1e-6)
        # ...and lie in the world box USD computes from the authored extent.
        box = bbox.ComputeWorldBound(prim).ComputeAlignedRange()
        assert np.all(mesh.points.min(0) >= np.asarray(box.GetMin()) - 1e-3)
        assert np.all(mesh.points.max(0) <= np.asarray(box.GetMax()) + 1e-3)

    assert subset_count >= 10

    # Y is up in world space: the four wheels (authored in Z-up geometry layers) stand on one
    # ground plane perpendicular to Y, below the body's centre, their thin (axle) dimension along X.
    wheels = [m for m in result.objects if "/wheel" in m.prim_path]
    body = next(m for m in result.objects if m.prim_path.endswith("/geo/tractor"))
    assert len(wheels) == 4
    bottoms = [w.points[:, 1].min() for w in wheels]
    assert np.ptp(bottoms) < 1e-3
    for wheel in wheels:
        size = wheel.points.max(0) - wheel.points.min(0)
        assert np.argmin(size) == 0
        assert wheel.points[:, 1].mean() < body.points[:, 1].mean()


def test_car_kit_geometry_layer_is_z_up_in_inches() -> None:
    result = scan(CAR_KIT / "wheels/wheelBlack/geo/wheelBlackGeo.usd")
    assert result.up_axis == "Z" and result.meters_per_unit == pytest.approx(0.0254)
    assert result.objects[0].up_axis == "Z"


def test_texture_coordinate_test_uses_st0_and_reports_the_mesh_without_uvs() -> None:
    result = scan(TEXCOORD)
    uvs = {m.prim_path: m.uv for m in result.objects}
    with_uv = {p for p, uv in uvs.items() if uv is not None}
    without = {p for p, uv in uvs.items() if uv is None}
    assert len(with_uv) == 4 and all(uvs[p].name == "st0" for p in with_uv)
    assert without == {"/Asset/Scenes/Scene/BackPlane/BackPlaneMesh/submesh"}
    # The quads' UV corners are the authored st0 values, pushed through the triangulation.
    stage = Usd.Stage.Open(str(TEXCOORD))
    for path in with_uv:
        primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(path)).GetPrimvar("st0")
        values = np.asarray(primvar.ComputeFlattened(), dtype=np.float32)
        mesh = next(m for m in result.objects if m.prim_path == path)
        assert primvar.GetInterpolation() == "vertex"
        assert np.allclose(mesh.uv.corners, values[mesh.triangles])


def test_spinning_pyramids_instances_are_textured_once_per_prototype() -> None:
    result = scan(PYRAMIDS)
    stage = Usd.Stage.Open(str(PYRAMIDS))
    prototypes = stage.GetPrototypes()
    instanced = [m for m in result.objects if m.instanced]
    assert len(instanced) == len(prototypes) == 3
    assert len({m.prototype_key for m in instanced}) == 3
    for mesh in instanced:
        root = stage.GetPrimAtPath(mesh.instance_roots[0])
        assert root.IsInstance() and mesh.prim_path.startswith(mesh.instance_roots[0] + "/")
    # USD numbers prototypes differently from one opening to the next; the key must not follow.
    again = scan(PYRAMIDS)
    assert sorted(m.prototype_key for m in again.objects) == sorted(m.prototype_key for m in instanced)


def test_empty_mesh_is_skipped_and_five_sided_faces_triangulate() -> None:
    empty = scan(MESHES / "empty_mesh/empty.usda")
    assert empty.objects == [] and empty.skipped[0][1].startswith("empty")

    five = scan(MESHES / "5_face/5_face.usda")
    stage = Usd.Stage.Open(str(MESHES / "5_face/5_face.usda"))
    counts = np.asarray(UsdGeom.Mesh(stage.GetPrimAtPath(five.objects[0].prim_path)).GetFaceVertexCountsAttr().Get())
    assert 5 in counts
    assert five.objects[0].triangle_count == int((counts - 2).sum())


def test_implicit_primitives_are_reported_as_not_meshes() -> None:
    result = scan(SCENES_DIR / "test_assets/schemaTests/usdGeom/primitives/all_primitives.usda")
    assert result.objects == []
    reasons = dict(result.skipped)
    assert reasons == {f"/World/{t}": f"not a mesh ({t})" for t in ("Capsule", "Cone", "Cube", "Cylinder", "Sphere")}
