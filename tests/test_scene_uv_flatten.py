"""UV primvars: choice of primvar, and flattening of every interpolation (indexed or not) through
the triangulation, checked against corners written out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, Vt

from styletex_usd.scene.extract import scan_stage

# A quad (0 1 2 3) and a triangle (1 4 2). Fan triangulation gives, in face-vertex terms,
# (0 1 2), (0 2 3) for the quad and (4 5 6) for the triangle; in point terms (0 1 2), (0 2 3), (1 4 2).
POINTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0.5, 0)]
COUNTS = [4, 3]
INDICES = [0, 1, 2, 3, 1, 4, 2]


def make_stage(orientation: str = "rightHanded") -> tuple[Usd.Stage, UsdGeom.Mesh]:
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/M")
    mesh.CreatePointsAttr(POINTS)
    mesh.CreateFaceVertexCountsAttr(COUNTS)
    mesh.CreateFaceVertexIndicesAttr(INDICES)
    mesh.CreateOrientationAttr(orientation)
    return stage, mesh


def add_uv(
    mesh: UsdGeom.Mesh,
    name: str,
    interpolation: str,
    values,
    indices=None,
    type_name=Sdf.ValueTypeNames.TexCoord2fArray,
) -> None:
    primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(name, type_name, interpolation)
    primvar.Set(Vt.Vec2fArray([tuple(v) for v in values]))
    if indices is not None:
        primvar.SetIndices(Vt.IntArray(list(indices)))


def only_mesh(stage: Usd.Stage, **kwargs):
    scan = scan_stage(stage, **kwargs)
    assert len(scan.objects) == 1, scan
    return scan.objects[0]


def test_vertex_interpolation() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "vertex", [(0.0, 0.1), (0.2, 0.3), (0.4, 0.5), (0.6, 0.7), (0.8, 0.9)])
    uv = only_mesh(stage).uv
    assert uv.name == "st" and uv.interpolation == "vertex" and uv.source == "existing:st"
    expected = [
        [(0.0, 0.1), (0.2, 0.3), (0.4, 0.5)],
        [(0.0, 0.1), (0.4, 0.5), (0.6, 0.7)],
        [(0.2, 0.3), (0.8, 0.9), (0.4, 0.5)],
    ]
    assert uv.corners.dtype == np.float32 and uv.corners.shape == (3, 3, 2)
    assert np.allclose(uv.corners, expected)


def test_varying_is_per_point_like_vertex() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "varying", [(0.0, 0.1), (0.2, 0.3), (0.4, 0.5), (0.6, 0.7), (0.8, 0.9)])
    assert np.allclose(only_mesh(stage).uv.corners[2], [(0.2, 0.3), (0.8, 0.9), (0.4, 0.5)])


def test_face_varying() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "faceVarying", [(0, 0), (1, 0), (1, 1), (0, 1), (0.1, 0.2), (0.3, 0.4), (0.5, 0.6)])
    expected = [[(0, 0), (1, 0), (1, 1)], [(0, 0), (1, 1), (0, 1)], [(0.1, 0.2), (0.3, 0.4), (0.5, 0.6)]]
    assert np.allclose(only_mesh(stage).uv.corners, expected)


def test_face_varying_indexed() -> None:
    # Four distinct values shared by seven face-vertices.
    stage, mesh = make_stage()
    add_uv(mesh, "st", "faceVarying", [(0, 0), (1, 0), (1, 1), (0, 1)], indices=[0, 1, 2, 3, 1, 3, 2])
    expected = [[(0, 0), (1, 0), (1, 1)], [(0, 0), (1, 1), (0, 1)], [(1, 0), (0, 1), (1, 1)]]
    assert np.allclose(only_mesh(stage).uv.corners, expected)


def test_vertex_indexed() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "vertex", [(0.5, 0.5), (0.25, 0.75)], indices=[0, 1, 0, 1, 1])
    expected = [
        [(0.5, 0.5), (0.25, 0.75), (0.5, 0.5)],
        [(0.5, 0.5), (0.5, 0.5), (0.25, 0.75)],
        [(0.25, 0.75), (0.25, 0.75), (0.5, 0.5)],
    ]
    assert np.allclose(only_mesh(stage).uv.corners, expected)


def test_uniform_plain_and_indexed() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "uniform", [(0.1, 0.2), (0.7, 0.8)])
    expected = [[(0.1, 0.2)] * 3, [(0.1, 0.2)] * 3, [(0.7, 0.8)] * 3]
    assert np.allclose(only_mesh(stage).uv.corners, expected)

    stage, mesh = make_stage()
    add_uv(mesh, "st", "uniform", [(0.7, 0.8), (0.1, 0.2)], indices=[1, 0])
    assert np.allclose(only_mesh(stage).uv.corners, expected)


def test_constant_uvs_are_flattened_then_dropped_as_useless() -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", "constant", [(0.3, 0.6)])
    result = only_mesh(stage)
    assert result.uv is None
    assert any("all the same value" in w for w in result.warnings)


def test_left_handed_flips_triangles_and_uvs_follow() -> None:
    stage, mesh = make_stage("leftHanded")
    fv_values = [(0, 0), (1, 0), (1, 1), (0, 1), (0.1, 0.2), (0.3, 0.4), (0.5, 0.6)]
    add_uv(mesh, "st", "faceVarying", fv_values)
    result = only_mesh(stage)
    assert result.triangles.tolist() == [[0, 2, 1], [0, 3, 2], [1, 2, 4]]
    expected = [[(0, 0), (1, 1), (1, 0)], [(0, 0), (0, 1), (1, 1)], [(0.1, 0.2), (0.5, 0.6), (0.3, 0.4)]]
    assert np.allclose(result.uv.corners, expected)
    # And the per-corner face-vertex record agrees with the UVs.
    assert np.allclose(np.asarray(fv_values)[result.corner_face_vertex], result.uv.corners)


def test_choice_order_st_then_texcoord_then_uv_like_float2() -> None:
    stage, mesh = make_stage()
    values = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.5)]
    add_uv(mesh, "uvB", "vertex", values, type_name=Sdf.ValueTypeNames.Float2Array)
    add_uv(mesh, "zeta", "vertex", values)
    add_uv(mesh, "alpha", "vertex", values)
    add_uv(mesh, "other", "vertex", values, type_name=Sdf.ValueTypeNames.Float2Array)
    assert only_mesh(stage).uv.name == "alpha"  # texCoord2f, first by name
    add_uv(mesh, "st", "vertex", values)
    assert only_mesh(stage).uv.name == "st"

    stage, mesh = make_stage()
    add_uv(mesh, "other", "vertex", values, type_name=Sdf.ValueTypeNames.Float2Array)
    assert only_mesh(stage).uv is None  # a float2 not named like UVs is not a UV set
    add_uv(mesh, "map2", "vertex", values, type_name=Sdf.ValueTypeNames.Float2Array)
    assert only_mesh(stage).uv.name == "map2"


def test_uv_option_picks_a_primvar_and_warns_when_missing() -> None:
    stage, mesh = make_stage()
    values = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.5)]
    add_uv(mesh, "st", "vertex", values)
    add_uv(mesh, "lightmap", "vertex", [(v[1], v[0]) for v in values])
    picked = only_mesh(stage, uv_name="lightmap")
    assert picked.uv.name == "lightmap"
    assert np.allclose(picked.uv.corners[0], [(0, 0), (0, 1), (1, 1)])

    fallback = only_mesh(stage, uv_name="nope")
    assert fallback.uv.name == "st"
    warning = " ".join(fallback.warnings)
    assert "</M>" in warning and "nope" in warning and "lightmap" in warning and "st" in warning


@pytest.mark.parametrize(
    "values, indices, interpolation, message",
    [
        ([(0, 0), (1, np.nan), (1, 1), (0, 1), (0.5, 0.5)], None, "vertex", "NaN"),
        ([(0, 0)] * 5, None, "vertex", "all zero"),
        ([(0, 0), (1, 0), (1, 1)], None, "vertex", "3 elements where vertex needs 5"),
        ([(0, 0), (1, 0)], [0, 1, 2, 0, 1, 0, 1], "faceVarying", "indices outside"),
    ],
)
def test_unusable_uvs_fall_back_to_automatic_with_a_warning(values, indices, interpolation, message) -> None:
    stage, mesh = make_stage()
    add_uv(mesh, "st", interpolation, values, indices=indices)
    result = only_mesh(stage)
    assert result.uv is None
    assert any(message in w and "automatic UVs" in w for w in result.warnings), result.warnings


def test_uvs_at_a_time_code() -> None:
    stage, mesh = make_stage()
    primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "uniform")
    primvar.Set(Vt.Vec2fArray([(0, 0), (1, 1)]), 1.0)
    primvar.Set(Vt.Vec2fArray([(0.5, 0.5), (0.25, 0.25)]), 10.0)
    assert np.allclose(only_mesh(stage, time=10.0).uv.corners[2], [(0.25, 0.25)] * 3)
    assert np.allclose(only_mesh(stage, time=1.0).uv.corners[0], [(0, 0)] * 3)
