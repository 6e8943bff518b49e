"""validate_mesh refuses unusable meshes; clean_mesh drops only useless triangles, bookkeeping intact."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import mesh_from, unit_quad, uv_sphere

from styletex_usd.datatypes import Subset
from styletex_usd.errors import MeshError
from styletex_usd.geometry.clean import clean_mesh, count_nonmanifold_edges, validate_mesh


def test_valid_meshes_pass():
    validate_mesh(unit_quad())
    validate_mesh(uv_sphere(6, 8))


@pytest.mark.parametrize(
    "case, fragment",
    [
        ("empty", "no triangles"),
        ("nan", "NaN"),
        ("inf", "NaN or infinite"),
        ("degenerate", "zero area"),
        ("out_of_range", "reference vertex 7"),
    ],
)
def test_bad_meshes_raise_one_line_naming_the_prim(case, fragment):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    tris = np.array([[0, 1, 2]])
    if case == "empty":
        tris = np.zeros((0, 3), dtype=np.int64)
    elif case == "nan":
        pts[1, 0] = np.nan
    elif case == "inf":
        pts[2, 2] = np.inf
    elif case == "degenerate":
        pts = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2]], dtype=np.float64)  # collinear
    elif case == "out_of_range":
        tris = np.array([[0, 1, 7]])
    mesh = mesh_from(
        pts,
        tris,
        prim_path="/World/Bad",
        face_vertex_count=3,
        corner_face_vertex=np.zeros((len(tris), 3), dtype=np.int64),
    )
    with pytest.raises(MeshError) as info:
        validate_mesh(mesh)
    message = str(info.value)
    assert "</World/Bad>" in message and fragment in message and "\n" not in message


def test_nan_in_an_unreferenced_point_is_fine():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 0, 0]])
    validate_mesh(mesh_from(pts, [[0, 1, 2]]))


def test_clean_removes_zero_area_and_duplicates_keeping_bookkeeping():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 0]], dtype=np.float64)
    tris = np.array(
        [
            [0, 1, 2],  # keep
            [0, 0, 1],  # repeated index -> zero area
            [2, 1, 0],  # duplicate of 0 (other winding)
            [0, 2, 4],  # collinear -> zero area
            [0, 2, 3],  # keep
        ]
    )
    uv = np.random.default_rng(0).random((5, 3, 2)).astype(np.float32)
    mesh = mesh_from(pts, tris, uv_corners=uv, face_vertex_count=15)
    mesh.subsets = [
        Subset("/World/Test/a", "materialBind", np.array([0, 2, 4])),
        Subset("/World/Test/b", "materialBind", np.array([1, 3])),
    ]
    cleaned = clean_mesh(mesh)
    kept = np.array([0, 4])
    assert np.array_equal(cleaned.triangles, tris[kept])
    assert np.array_equal(cleaned.corner_face_vertex, mesh.corner_face_vertex[kept])
    assert np.array_equal(cleaned.triangle_face, mesh.triangle_face[kept])
    assert np.array_equal(cleaned.uv.corners, uv[kept])
    assert np.array_equal(cleaned.points, pts) and cleaned.face_vertex_count == 15
    assert [s.triangles.tolist() for s in cleaned.subsets] == [[0, 1], []]
    assert any("2 zero-area" in w for w in cleaned.warnings)
    assert any("1 duplicate" in w for w in cleaned.warnings)
    assert mesh.warnings == [] and len(mesh.triangles) == 5  # the input is not modified


def test_clean_mesh_returns_the_same_object_when_nothing_to_do():
    mesh = uv_sphere(6, 8)
    assert clean_mesh(mesh) is mesh


def test_nonmanifold_edges_reported_and_agree_with_pymeshlab():
    pymeshlab = pytest.importorskip("pymeshlab")
    # Three triangles sharing the edge (0, 1): a "book" with three pages.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=np.float64)
    tris = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    mesh = clean_mesh(mesh_from(pts, tris))
    assert any("1 non-manifold edge" in w for w in mesh.warnings)
    assert len(mesh.triangles) == 3
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=pts, face_matrix=tris.astype(np.int32)))
    ms.apply_filter("compute_selection_by_non_manifold_edges_per_face")
    assert ms.current_mesh().selected_face_number() == 3  # every face touches the bad edge
    assert count_nonmanifold_edges(uv_sphere(6, 8).triangles) == 0


def test_removed_triangle_count_agrees_with_pymeshlab_cleaning():
    pymeshlab = pytest.importorskip("pymeshlab")
    rng = np.random.default_rng(5)
    base = uv_sphere(6, 10)
    tris = base.triangles
    # Add duplicates (some re-wound), repeated-index and collinear triangles at random places.
    extra = [tris[rng.integers(len(tris))][[2, 1, 0]] for _ in range(5)] + [tris[3].copy()]
    extra += [np.array([k, k, k + 1]) for k in range(4)]
    pts = np.concatenate([base.points, [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [1.0, 1.0, 1.0]]])
    n = len(base.points)
    extra += [np.array([n, n + 1, n + 2])]  # collinear
    all_tris = np.concatenate([tris, np.array(extra)])
    order = rng.permutation(len(all_tris))
    all_tris = all_tris[order]
    cleaned = clean_mesh(mesh_from(pts, all_tris))
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=pts, face_matrix=all_tris.astype(np.int32)))
    ms.apply_filter("meshing_remove_duplicate_faces")
    ms.apply_filter("meshing_remove_null_faces")
    assert len(cleaned.triangles) == ms.current_mesh().face_number() == len(tris)
