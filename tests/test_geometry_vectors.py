"""``cross3`` is ``np.cross`` of (N, 3) arrays to the bit, so the triangle areas that decide which
triangles a mesh keeps, and every texture's size, are unchanged by it."""

from __future__ import annotations

import numpy as np

from styletex_usd.geometry.clean import triangle_areas
from styletex_usd.geometry.vectors import cross3


def test_cross3_is_np_cross_to_the_bit_and_so_is_its_norm():
    rng = np.random.default_rng(3)
    for trial in range(100):
        n = int(rng.integers(0, 400))
        a = rng.normal(size=(n, 3)) * 10.0 ** int(rng.integers(-8, 8))
        b = rng.normal(size=(n, 3)) * 10.0 ** int(rng.integers(-8, 8))
        if trial % 4 == 0:  # whole numbers, zeros, parallel vectors: exact cancellations
            a[: n // 2] = np.round(a[: n // 2])
            b[: n // 3] = 0.0
            b[n // 3 : n // 2] = 2.0 * a[n // 3 : n // 2]
        if trial % 5 == 0:
            a, b = a.astype(np.float32), b.astype(np.float32)
        expected = np.cross(np.asarray(a, np.float64), np.asarray(b, np.float64))
        got = cross3(a, b)
        assert got.tobytes() == expected.tobytes() and got.strides == expected.strides
        assert np.linalg.norm(got, axis=1).tobytes() == np.linalg.norm(expected, axis=1).tobytes()


def test_triangle_areas_are_those_of_np_cross():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(50, 3))
    triangles = rng.integers(0, 50, (200, 3))
    a, b, c = points[triangles[:, 0]], points[triangles[:, 1]], points[triangles[:, 2]]
    expected = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    assert triangle_areas(points, triangles).tobytes() == expected.tobytes()
