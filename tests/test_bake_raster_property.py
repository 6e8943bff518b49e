"""Property test of the conservative UV rasteriser on arbitrary triangles (slivers, degenerate,
axis-aligned, straddling the texture edge): every bilinear tap of every point is covered."""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from styletex_usd.uv_coverage import coverage_counts
from styletex_usd.uv_raster import rasterize_uv

coord = st.floats(min_value=-0.25, max_value=1.25, allow_nan=False)
# Snap some coordinates to texel centres/edges, where off-by-one errors live.
snapped = st.integers(min_value=-2, max_value=34).map(lambda k: k / 32.0)
point = st.tuples(st.one_of(coord, snapped), st.one_of(coord, snapped))
triangle = st.tuples(point, point, point)


@settings(max_examples=60, deadline=None)
# Texel centres 1e-7..3e-7 texels outside an edge (the tiny negative s moves it off them), and
# degenerate triangles (zero area) passing that close to centres: coverage_counts and
# UVRaster.inside must agree on whether such a centre lies on the triangle.
@example(tris=[((0.0, 0.0), (1.25, 0.15625), (-5.96e-08, 0.65625))], seed=0)
@example(tris=[((0.0, 0.5), (0.0, 1e-09), (1.0, 1.0))], seed=0)
@example(tris=[((0.0, 0.0), (0.0, 0.0), (1.0, 1.000001))], seed=0)
@given(st.lists(triangle, min_size=1, max_size=4), st.integers(min_value=0, max_value=2**31 - 1))
def test_every_bilinear_tap_of_every_surface_point_is_covered(tris, seed):
    res = 16
    corners = np.array(tris, dtype=np.float64)
    raster = rasterize_uv(corners, res)
    rng = np.random.default_rng(seed)
    w = rng.dirichlet([0.3, 0.3, 0.3], size=(len(corners), 40))  # near edges and corners too
    pts = np.einsum("fkc,fcd->fkd", w, corners).reshape(-1, 2)
    pts = np.concatenate([pts, corners.reshape(-1, 2)])
    x = pts[:, 0] * res - 0.5
    y = (1.0 - pts[:, 1]) * res - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    for dy in (0, 1):
        for dx in (0, 1):
            weight = (fx if dx else 1 - fx) * (fy if dy else 1 - fy)
            taps = weight > 1e-9
            assert raster.covered[(y0 + dy)[taps] % res, (x0 + dx)[taps] % res].all()
    # A texel whose centre lies strictly inside some triangle is counted by coverage_counts.
    counts = coverage_counts(corners, res)
    assert (counts[raster.inside] >= 1).all() or not raster.inside.any()


def test_a_centre_a_hair_off_an_edge_is_inside_for_the_raster_and_the_counts_alike():
    # The tiny negative s shifts the long edge 1e-7..3e-7 texels off three texel centres at 16 x 16.
    corners = np.array([((0.0, 0.0), (1.25, 0.15625), (-5.96e-08, 0.65625))])
    raster = rasterize_uv(corners, 16)
    counts = coverage_counts(corners, 16)
    near = raster.covered & (raster.distance > 0) & (raster.distance < 1e-6)
    assert near.sum() == 3  # the case is still the one it was written for
    np.testing.assert_array_equal(counts > 0, raster.inside)
