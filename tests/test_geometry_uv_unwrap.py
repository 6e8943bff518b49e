"""xatlas UVs: every triangle gets UVs in [0, 1], deterministically; faceVarying values round-trip."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import mesh_from, unit_quad, uv_sphere

from styletex_usd.geometry.uv_unwrap import (
    ensure_uvs,
    facevarying_st,
    facevarying_st_with_conflicts,
    uv_overlap_fraction,
    uv_problem,
)
from styletex_usd.uv_raster import to_texel_space


def test_existing_uvs_are_kept():
    mesh = unit_quad()
    assert ensure_uvs(mesh) is mesh


def test_xatlas_uvs_cover_every_triangle_in_unit_square():
    mesh = uv_sphere(10, 20)
    out = ensure_uvs(mesh)
    assert mesh.uv is None  # input untouched
    uv = out.uv
    assert uv.name == "st" and uv.interpolation == "faceVarying" and uv.source == "xatlas"
    assert uv.corners.shape == (mesh.triangle_count, 3, 2) and uv.corners.dtype == np.float32
    assert uv.corners.min() >= 0.0 and uv.corners.max() <= 1.0
    # Every triangle has a non-degenerate UV triangle (xatlas collapses none of them).
    px = to_texel_space(uv.corners, 1024)
    e1, e2 = px[:, 1] - px[:, 0], px[:, 2] - px[:, 0]
    area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
    assert (area > 1e-3).all()
    # Charts do not overlap.
    assert uv_overlap_fraction(out, 256) < 0.01


def test_xatlas_is_deterministic():
    a = ensure_uvs(uv_sphere(10, 20)).uv.corners
    b = ensure_uvs(uv_sphere(10, 20)).uv.corners
    assert np.array_equal(a, b)


def test_facevarying_st_round_trips_through_corner_face_vertex():
    out = ensure_uvs(uv_sphere(8, 12))
    values, conflicts = facevarying_st_with_conflicts(out)
    assert values.shape == (out.face_vertex_count, 2) and values.dtype == np.float32
    assert conflicts == 0  # one polygon per triangle: nothing to disagree on
    np.testing.assert_array_equal(values[out.corner_face_vertex], out.uv.corners)


def test_facevarying_st_first_triangle_wins_and_counts_conflicts():
    # One authored quad (face-vertices 0..3) split into two triangles that disagree on the
    # shared face-vertices 0 and 2 (a seam through the diagonal); face-vertex 4 is unreferenced.
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    corners = np.array([[[0.1, 0.1], [0.2, 0.1], [0.2, 0.2]], [[0.6, 0.6], [0.7, 0.7], [0.6, 0.7]]], dtype=np.float32)
    mesh = mesh_from(
        pts,
        tris,
        uv_corners=corners,
        corner_face_vertex=tris.copy(),
        triangle_face=np.array([0, 0]),
        face_vertex_count=5,
    )
    values, conflicts = facevarying_st_with_conflicts(mesh)
    assert conflicts == 2
    np.testing.assert_allclose(values, [[0.1, 0.1], [0.2, 0.1], [0.2, 0.2], [0.6, 0.7], [0.0, 0.0]])
    np.testing.assert_array_equal(facevarying_st(mesh), values)


def test_overlap_fraction_detects_stacked_islands():
    quad = unit_quad()
    stacked = mesh_from(
        np.concatenate([quad.points, quad.points + [0, 0, 1]]),
        np.concatenate([quad.triangles, quad.triangles + 4]),
        uv_corners=np.concatenate([quad.uv.corners, quad.uv.corners]),
    )
    assert uv_overlap_fraction(stacked, 64) > 0.95
    assert uv_overlap_fraction(quad, 64) < 0.05  # only the shared diagonal's texels


def test_large_meshes_are_unwrapped_in_pieces_into_one_atlas():
    from styletex_usd.geometry.uv_unwrap import UnwrapConfig, split_spatially

    mesh = uv_sphere(10, 20)
    config = UnwrapConfig(max_piece_triangles=100)  # force the piecewise path on a small mesh
    out = ensure_uvs(mesh, config)
    corners = out.uv.corners
    assert corners.shape == (mesh.triangle_count, 3, 2)
    assert corners.min() >= 0.0 and corners.max() <= 1.0
    assert uv_overlap_fraction(out, 256) == 0.0  # pieces do not land on each other
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    assert (np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) > 0).all()
    # Texel density is common to all pieces: UV area / 3-D area varies little across triangles.
    p = mesh.points[mesh.triangles]
    area3 = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    area2 = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    ratio = area2 / area3
    assert np.percentile(ratio, 90) / np.percentile(ratio, 10) < 3.0
    np.testing.assert_array_equal(ensure_uvs(mesh, config).uv.corners, corners)  # deterministic
    pieces = split_spatially(np.random.default_rng(0).random((1000, 3)), 130)
    assert all(len(q) <= 130 for q in pieces)
    assert np.array_equal(np.sort(np.concatenate(pieces)), np.arange(1000))


def test_tiny_and_huge_objects_unwrap_like_unit_ones():
    # xatlas' epsilons are absolute: a prop 1e-4 units across used to come back NaN.
    for scale in (1e-4, 1e4):
        mesh = uv_sphere(6, 12)
        mesh.points = mesh.points * scale + 5e3
        corners = ensure_uvs(mesh).uv.corners
        assert np.isfinite(corners).all() and corners.min() >= 0 and corners.max() <= 1
        e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
        assert (np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) > 0).all()


def test_pieces_never_split_an_authored_polygon():
    from styletex_usd.geometry.uv_unwrap import UnwrapConfig

    # A bumpy grid of quads, two triangles per authored polygon, unwrapped in many pieces. (With
    # 13 x 13 quads, triangle-level median cuts would cut 72 face-vertices' polygons in two.)
    n = 13
    ys, xs = np.mgrid[0 : n + 1, 0 : n + 1]
    pts = np.stack([xs.ravel(), ys.ravel(), 0.3 * np.sin(xs.ravel()) * np.cos(ys.ravel())], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()], 1)
    fv = np.arange(quads.size).reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    cfv = np.concatenate([fv[:, [0, 1, 2]], fv[:, [0, 2, 3]]])
    faces = np.concatenate([np.arange(len(quads))] * 2)
    mesh = mesh_from(pts, tris, corner_face_vertex=cfv, triangle_face=faces, face_vertex_count=quads.size)
    out = ensure_uvs(mesh, UnwrapConfig(max_piece_triangles=50))
    _, conflicts = facevarying_st_with_conflicts(out)
    assert conflicts == 0 and not out.warnings
    assert uv_overlap_fraction(out, 256) == 0.0


@pytest.mark.parametrize(
    "case, reason",
    [
        ("nan", "NaN/Inf"),
        ("zero", "zero UV area"),
        ("stacked", "overlapping islands"),
        ("tiled", "repeating"),  # world-scale UVs (-38..38) repeat the texture many times
    ],
)
def test_unusable_existing_uvs_fall_back_to_xatlas_with_a_warning(case, reason):
    mesh = uv_sphere(6, 12)
    corners = ensure_uvs(mesh).uv.corners.copy()
    if case == "nan":
        corners[3, 1, 0] = np.nan
    elif case == "zero":
        corners[:] = 0.0
    elif case == "stacked":
        corners = np.tile(corners[:1], (len(corners), 1, 1))  # every triangle on the same spot
    elif case == "tiled":
        corners = corners * 77.0 - 38.0
    existing = mesh_from(mesh.points, mesh.triangles, uv_corners=corners, prim_path="/World/Car")
    existing.uv.name = "map1"
    assert uv_problem(existing) is not None and reason in uv_problem(existing)
    out = ensure_uvs(existing)
    assert out.uv.source == "xatlas" and out.uv.name == "st"
    assert np.isfinite(out.uv.corners).all() and uv_overlap_fraction(out) < 0.01
    assert len(out.warnings) == 1 and "</World/Car>" in out.warnings[0] and "'map1'" in out.warnings[0]
    assert reason in out.warnings[0]


def test_clean_existing_uvs_have_no_problem():
    assert uv_problem(unit_quad()) is None
    assert uv_problem(ensure_uvs(uv_sphere(6, 12))) is None
