"""The overlap check's texel-centre counts by scanline spans (and the covered and overlapped totals
it asks for) are the very numbers that measuring every candidate centre gives (the definition,
``uv_raster``'s exact test), on arbitrary layouts: centres on edges and corners, slivers,
degenerate and wrapping triangles."""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from styletex_usd import uv_raster as raster
from styletex_usd.uv_coverage import coverage_counts, covered_and_overlapped
from styletex_usd.uv_raster import _candidates, _on_triangle


def measured_counts(corners: np.ndarray, resolution: int) -> np.ndarray:
    """Every candidate centre measured: ``coverage_counts`` by its definition."""
    counts = np.zeros(resolution * resolution, dtype=np.int64)
    for cand in _candidates(np.asarray(corners, dtype=np.float64), resolution):
        counts += np.bincount(cand.texel[_on_triangle(cand.distance)], minlength=resolution * resolution)
    return counts.reshape(resolution, resolution)


coord = st.floats(min_value=-0.25, max_value=1.25, allow_nan=False)
# Texel centres and edges at 8..64 texels, where a span's end meets a centre exactly.
snapped = st.integers(min_value=-4, max_value=132).map(lambda k: k / 128.0)
point = st.tuples(st.one_of(coord, snapped), st.one_of(coord, snapped))


@settings(max_examples=150, deadline=None)
@example(tris=[((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)), ((1.0, 1.0), (0.0, 1.0), (1.0, 0.0))], res=16)
@example(tris=[((0.0, 0.0), (1.25, 0.15625), (-5.96e-08, 0.65625))], res=16)  # a hair off three centres
@example(tris=[((0.0, 0.5), (0.0, 1e-09), (1.0, 1.0))], res=16)
@example(tris=[((0.0, 0.0), (0.0, 0.0), (1.0, 1.000001))], res=16)  # degenerate
@example(tris=[((0.03125, 0.5), (0.96875, 0.5), (0.5, 0.5 + 1e-7))], res=16)  # a sliver along a row
@example(tris=[((0.9, 0.2), (1.2, 0.2), (1.0, 0.6))], res=32)  # wraps across the right edge
@given(st.lists(st.tuples(point, point, point), min_size=1, max_size=6), st.sampled_from([8, 16, 32, 64]))
def test_span_counts_are_the_measured_counts(tris, res):
    corners = np.array(tris, dtype=np.float64)
    measured = measured_counts(corners, res)
    np.testing.assert_array_equal(coverage_counts(corners, res), measured)
    # What the overlap check asks, without a raster: the same two numbers.
    assert covered_and_overlapped(corners, res) == ((measured > 0).sum(), (measured > 1).sum())


def test_a_grid_layout_at_the_check_resolution_is_counted_alike_and_mostly_by_spans(monkeypatch):
    # A 6x6-quad grid filling the UV square, as a prop's layout; the span test decides almost every
    # centre, only those near an edge are measured.
    n = 7
    grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) / (n - 1)
    quads = [
        (i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1) for i in range(n - 1) for j in range(n - 1)
    ]
    tris = np.array([[a, b, c] for a, b, c, _ in quads] + [[a, c, d] for a, _, c, d in quads])
    corners = grid[tris]
    measured: list[int] = []
    original = raster._closest_point_barycentric  # the exact measure, looked up at each call

    def counting(p, a, b, c):
        measured.append(len(p))
        return original(p, a, b, c)

    monkeypatch.setattr(raster, "_closest_point_barycentric", counting)
    counts = coverage_counts(corners, 256)
    monkeypatch.undo()
    np.testing.assert_array_equal(counts, measured_counts(corners, 256))
    assert covered_and_overlapped(corners, 256) == ((counts > 0).sum(), (counts > 1).sum())
    assert counts.min() >= 1  # the grid covers the square
    assert 0 < sum(measured) < 0.1 * 256 * 256
