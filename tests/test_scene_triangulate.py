"""Triangulation of authored polygons: concave faces, winding, bookkeeping, invalid topology.

References are computed independently: polygon areas by the shoelace formula, insideness by a
crossing-number point-in-polygon test, winding from signed areas in the polygon's own plane.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from styletex_usd.scene.triangulate import TopologyError, ear_clip, triangulate


def shoelace(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    """Crossing-number test (independent of the ear clipper's own inside test)."""
    inside = False
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        if (a[1] > p[1]) != (b[1] > p[1]):
            x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if p[0] < x:
                inside = not inside
    return inside


def signed_areas(xy: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = xy[tris[:, 0]], xy[tris[:, 1]], xy[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def check_polygon_triangulation(xy: np.ndarray, tris: np.ndarray) -> None:
    """Triangles exactly tile the (counter-clockwise) polygon: n-2 of them, every one positively
    oriented, centroids inside, areas summing to the polygon's."""
    n = len(xy)
    assert tris.shape == (n - 2, 3)
    areas = signed_areas(xy, tris)
    assert np.all(areas > -1e-12), areas
    assert areas.sum() == pytest.approx(shoelace(xy), rel=1e-9, abs=1e-12)
    for tri, area in zip(tris, areas, strict=True):
        if area > 1e-9:
            assert point_in_polygon(xy[tri].mean(axis=0), xy)


L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
# Starting at (2, 1): a fan from vertex 0 would put a triangle outside the polygon.
L_FAN_FAILS = np.roll(L_SHAPE, -2, axis=0)
_STAR_ANGLES = np.linspace(0, 2 * np.pi, 10, endpoint=False)
STAR = np.array([[np.cos(a) * r, np.sin(a) * r] for a, r in zip(_STAR_ANGLES, [1.0, 0.4] * 5, strict=True)])


@pytest.mark.parametrize("xy", [L_SHAPE, L_FAN_FAILS, STAR], ids=["L", "L-fan-fails", "star"])
def test_concave_polygons_are_tiled_exactly(xy: np.ndarray) -> None:
    points = np.c_[xy, np.zeros(len(xy))]
    result = triangulate([len(xy)], np.arange(len(xy)), points)
    assert result.concave_faces == 1
    check_polygon_triangulation(xy, result.triangles)


def test_a_fan_of_that_l_would_be_wrong() -> None:
    # The premise of the test above: the naive fan really does leave the polygon here.
    n = len(L_FAN_FAILS)
    fan = np.stack([np.zeros(n - 2, int), np.arange(1, n - 1), np.arange(2, n)], axis=1)
    areas = signed_areas(L_FAN_FAILS, fan)
    assert areas.min() < 0 or any(not point_in_polygon(L_FAN_FAILS[t].mean(0), L_FAN_FAILS) for t in fan)


def test_concave_polygon_in_a_tilted_plane() -> None:
    # The same star, rotated out of the XY plane and shifted: clipping happens in its own plane.
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    points = np.c_[STAR, np.zeros(len(STAR))] @ q.T + np.array([5.0, -2.0, 7.0])
    result = triangulate([len(STAR)], np.arange(len(STAR)), points)
    local = (points - points[0]) @ q  # back into the star's plane: z ~ 0
    assert np.abs(local[:, 2]).max() < 1e-9
    check_polygon_triangulation(local[:, :2] + STAR[0], result.triangles)


def test_bookkeeping_for_mixed_faces() -> None:
    # A triangle, a quad, a concave pentagon and a hexagon, sharing points through an index array.
    points = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [2, 0, 0],
            [3, 0, 0],
            [3, 2, 0],
            [2.5, 0.5, 0],
            [2, 2, 0],
            [4, 0, 0],
            [5, 0, 0],
            [5.5, 1, 0],
            [5, 2, 0],
            [4, 2, 0],
            [3.5, 1, 0],
        ],
        dtype=float,
    )
    counts = [3, 4, 5, 6]
    indices = [0, 1, 2, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14]
    result = triangulate(counts, indices, points)
    assert result.triangles.shape == (1 + 2 + 3 + 4, 3)
    assert result.triangle_face.tolist() == [0, 1, 1, 2, 2, 2, 3, 3, 3, 3]
    offsets = np.r_[0, np.cumsum(counts)[:-1]]
    idx = np.asarray(indices)
    # Every corner's face-vertex belongs to its own face, and the point is that face-vertex's point.
    for tri, cfv, face in zip(result.triangles, result.corner_face_vertex, result.triangle_face, strict=True):
        assert np.all((cfv >= offsets[face]) & (cfv < offsets[face] + counts[face]))
        assert np.array_equal(tri, idx[cfv])
    # Each face's triangles tile it (the pentagon is concave at (2.5, 0.5)).
    assert result.concave_faces == 1
    for face, n in enumerate(counts):
        sel = result.triangle_face == face
        local = result.corner_face_vertex[sel] - offsets[face]
        check_polygon_triangulation(points[idx[offsets[face] : offsets[face] + n], :2], local)


def test_flip_reverses_every_triangle_and_keeps_the_corners() -> None:
    points = np.c_[L_SHAPE, np.zeros(6)]
    kept = triangulate([6], np.arange(6), points)
    flipped = triangulate([6], np.arange(6), points, flip=True)
    assert np.array_equal(flipped.corner_face_vertex, kept.corner_face_vertex[:, [0, 2, 1]])
    assert np.all(signed_areas(L_SHAPE, flipped.triangles) <= 1e-12)


@pytest.mark.parametrize(
    "counts, indices, n_points, message",
    [
        ([3, 2], [0, 1, 2, 0, 1], 3, "face 1 has 2 vertices"),
        ([3, 3], [0, 1, 2, 0, 1], 3, "sum to 6"),
        ([3], [0, 1, 5], 3, "faceVertexIndices holds 5"),
        ([3], [0, -1, 2], 3, "faceVertexIndices holds -1"),
    ],
)
def test_invalid_topology_is_a_clear_error(counts, indices, n_points, message) -> None:
    with pytest.raises(TopologyError, match=message):
        triangulate(counts, indices, np.zeros((n_points, 3)))


def test_degenerate_and_self_touching_polygons_still_give_n_minus_2_triangles() -> None:
    collinear = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], dtype=float)
    assert ear_clip(collinear).shape == (2, 3)
    bowtie = np.array([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    tris = triangulate([4], np.arange(4), bowtie).triangles
    assert tris.shape == (2, 3) and set(tris.ravel()) == {0, 1, 2, 3}


# --- property test: random soups of random simple polygons -------------------------------------


@st.composite
def star_polygon(draw):
    """A random simple polygon: star-shaped around its centre (so possibly very concave)."""
    n = draw(st.integers(3, 12))
    radii = draw(st.lists(st.floats(0.25, 1.0), min_size=n, max_size=n))
    jitter = draw(st.lists(st.floats(-0.3, 0.3), min_size=n, max_size=n))
    angles = (np.arange(n) + np.asarray(jitter)) * (2 * np.pi / n)
    return np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=1)


@settings(max_examples=60, deadline=None)
@given(polygons=st.lists(star_polygon(), min_size=1, max_size=6), seed=st.integers(0, 2**16), flip=st.booleans())
def test_random_polygon_soups(polygons, seed, flip) -> None:
    rng = np.random.default_rng(seed)
    # Each polygon in its own random plane, with its points shuffled in the point array.
    rotations = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in polygons]
    planar = [np.c_[p, np.zeros(len(p))] for p in polygons]
    points3 = [p @ q.T + rng.normal(size=3) * 5 for p, q in zip(planar, rotations, strict=True)]
    all_points = np.concatenate(points3)
    order = rng.permutation(len(all_points))
    shuffled = all_points[order]
    where = np.argsort(order)  # original point i now lives at where[i]
    counts = [len(p) for p in polygons]
    indices = where  # the polygons' vertices in order, through the shuffle
    result = triangulate(counts, indices, shuffled, flip=flip)

    assert result.triangles.shape == (sum(c - 2 for c in counts), 3)
    assert np.array_equal(result.triangles, indices[result.corner_face_vertex])
    # A per-corner attribute (UVs) read through corner_face_vertex lands on the same points.
    uv_per_face_vertex = all_points[:, :2] * 0.5 + 0.5
    assert np.allclose(
        uv_per_face_vertex[result.corner_face_vertex], uv_per_face_vertex[np.argsort(where)[result.triangles]]
    )
    offsets = np.r_[0, np.cumsum(counts)[:-1]]
    for face, poly in enumerate(polygons):
        sel = result.triangle_face == face
        local = result.corner_face_vertex[sel] - offsets[face]
        assert local.min() >= 0 and local.max() < counts[face]
        if flip:
            local = local[:, [0, 2, 1]]
        check_polygon_triangulation(poly, local)


@settings(max_examples=80, deadline=None)
@given(counts=st.lists(st.integers(0, 7), min_size=1, max_size=8), n_points=st.integers(1, 12), data=st.data())
def test_random_topology_is_triangulated_or_refused_clearly(counts, n_points, data) -> None:
    # Arbitrary (often broken) topology: either a consistent triangulation, or TopologyError,
    # and exactly when the topology is broken (independent check below).
    total = sum(counts)
    extra = data.draw(st.integers(-2, 2))
    indices = data.draw(
        st.lists(st.integers(-1, n_points), min_size=max(total + extra, 0), max_size=max(total + extra, 0))
    )
    broken = min(counts) < 3 or len(indices) != total or any(i < 0 or i >= n_points for i in indices)
    points = np.random.default_rng(0).normal(size=(n_points, 3))
    if broken:
        with pytest.raises(TopologyError):
            triangulate(counts, indices, points)
        return
    result = triangulate(counts, indices, points)
    assert result.triangles.shape == (sum(c - 2 for c in counts), 3)
    assert np.array_equal(result.triangles, np.asarray(indices)[result.corner_face_vertex])
    assert np.array_equal(np.bincount(result.triangle_face, minlength=len(counts)), np.asarray(counts) - 2)
