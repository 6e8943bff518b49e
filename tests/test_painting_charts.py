"""Charts: directions, assignment, plane bases, welding."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import uv_sphere

from styletex_usd.painting.charts import (
    assign_charts,
    chart_basis,
    chart_directions,
    face_normals,
    triangle_neighbours,
    welded_triangles,
)


@pytest.mark.parametrize("count", [6, 14, 26])
def test_directions_are_unit_distinct_and_symmetric(count):
    d = chart_directions(count)
    assert d.shape == (count, 3)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert len(np.unique(np.round(d, 6), axis=0)) == count
    # Every direction's opposite is in the set: both faces of a plate are painted alike.
    for v in d:
        assert np.isclose(d @ -v, 1.0).any()


def test_worst_angle_to_the_nearest_direction():
    # Sample the sphere densely: the largest angle from any normal to its nearest direction.
    rng = np.random.default_rng(0)
    n = rng.normal(size=(20000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    worst = {c: np.degrees(np.arccos((n @ chart_directions(c).T).max(axis=1).min())) for c in (6, 14)}
    assert 50 < worst[6] < 56  # a cube's corner: arccos(1/sqrt(3)) = 54.7
    assert worst[14] < 40


def test_unknown_direction_count_is_refused():
    with pytest.raises(ValueError, match="directions"):
        chart_directions(10)


@pytest.mark.parametrize("up", [np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])])
def test_basis_is_upright_and_unmirrored(up):
    for d in chart_directions(26):
        u, v = chart_basis(d, up)
        assert np.isclose(np.linalg.norm(u), 1) and np.isclose(np.linalg.norm(v), 1)
        assert abs(u @ d) < 1e-9 and abs(v @ d) < 1e-9 and abs(u @ v) < 1e-9
        # Unmirrored: (u, v, d) is right-handed, as (right, up, towards the viewer) is.
        assert np.allclose(np.cross(u, v), d)
        if abs(d @ up) < 0.99:
            # Upright: v is the plane's steepest "up", so it never points down.
            assert v @ up > 0
            assert abs(u @ up) < 1e-9


def test_front_face_basis_matches_an_image_seen_from_the_front():
    # Y-up stage, the +Z face seen from the front: u is +X (right), v is +Y (up).
    u, v = chart_basis(np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
    assert np.allclose(u, [1, 0, 0]) and np.allclose(v, [0, 1, 0])


def test_cube_faces_get_six_charts_of_their_own_direction():
    # A unit cube, each face two triangles, vertices shared.
    pts = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    tris = np.array(tris)
    normals, _ = face_normals(pts, tris)
    centre = pts[tris].mean(axis=1) - 0.5
    tris[np.einsum("ij,ij->i", normals, centre) < 0] = tris[np.einsum("ij,ij->i", normals, centre) < 0][:, ::-1]
    charts = assign_charts(pts, tris, chart_directions(14))
    assert charts.count == 6
    normals, _ = face_normals(pts, tris)
    assert np.allclose(charts.directions[charts.direction], normals)


def test_sphere_charts_are_connected_pieces_and_specks_are_merged():
    mesh = uv_sphere(24, 48)
    directions = chart_directions(14)
    raw = np.argmax(face_normals(mesh.points, mesh.triangles)[0] @ directions.T, axis=1)
    charts = assign_charts(mesh.points, mesh.triangles, directions)
    # Each direction makes exactly one connected chart on a sphere.
    assert charts.count == len(np.unique(charts.direction)) == 14
    # Smoothing changes few triangles, and only to directions within the tolerance.
    changed = charts.direction != raw
    assert changed.mean() < 0.2
    normals, _ = face_normals(mesh.points, mesh.triangles)
    loss = (normals * directions[raw]).sum(1) - (normals * directions[charts.direction]).sum(1)
    assert loss[changed].max() <= 0.1 + 1e-9
    # Every chart is one piece: its triangles are reachable through same-chart neighbours.
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = triangle_neighbours(mesh.triangles)
    for c in range(charts.count):
        inside = np.flatnonzero(charts.chart == c)
        keep = np.isin(a, inside) & np.isin(b, inside)
        index = {t: i for i, t in enumerate(inside)}
        rows = [index[t] for t in a[keep]]
        cols = [index[t] for t in b[keep]]
        graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(inside), len(inside)))
        assert connected_components(graph, directed=False)[0] == 1


def test_welding_joins_split_vertices():
    # Two triangles sharing an edge geometrically but with duplicated vertices.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    tris = np.array([[0, 1, 2], [3, 4, 5]])
    assert len(triangle_neighbours(tris)[0]) == 0
    assert len(triangle_neighbours(welded_triangles(pts, tris))[0]) == 1


def test_welded_triangles_index_the_same_points():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    tris = np.array([[0, 1, 2], [3, 4, 5]])
    welded = welded_triangles(pts, tris)
    assert np.array_equal(pts[welded], pts[tris])
