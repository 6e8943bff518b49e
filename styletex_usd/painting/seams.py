"""Seams between charts: where two charts meet, cut between their two paintings along the path where
they already agree (a graph cut, Kwatra et al. 2003, over texels in 3-D).

Two neighbouring charts each paint the band around their shared border with their own projection.
Each texel of the band takes one of the two colours, never a blend (a blend would show both sets of
marks at half strength: ghosting). Which one is a minimum s-t cut: texels far inside either chart
are tied to that chart, and cutting between two neighbouring texels costs how much the two
paintings differ at both, so the cut wanders to where the paintings look alike and no straight
seam line is left. Neighbours are texels closer than a radius in 3-D, so the cut also runs across
UV island borders, which are invisible on the surface.
"""

from __future__ import annotations

import numpy as np

#: Capacities are integers for the max-flow solver: colour differences in 1/SCALE steps.
SCALE = 1000.0


def cut_between(
    positions: np.ndarray,
    color_a: np.ndarray,
    color_b: np.ndarray,
    tied_a: np.ndarray,
    tied_b: np.ndarray,
    radius: float,
    own_a: np.ndarray,
) -> np.ndarray:
    """(N,) bool: True where a texel takes ``color_a``. ``tied_a``/``tied_b`` mark texels that must
    keep a / b; texels closer than ``radius`` are neighbours. Where nothing decides (no ties on one
    side, no neighbours), each texel keeps its own chart's painting, ``own_a``."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow
    from scipy.spatial import cKDTree

    n = len(positions)
    own_a = np.asarray(own_a, bool)
    if n == 0 or not np.any(tied_a) or not np.any(tied_b):
        return own_a.copy()
    pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return own_a.copy()
    difference = np.linalg.norm(np.asarray(color_a, np.float64) - np.asarray(color_b, np.float64), axis=1)
    # +1: among cuts through equally agreeing texels, prefer the shorter one.
    capacity = (SCALE * (difference[pairs[:, 0]] + difference[pairs[:, 1]])).astype(np.int64) + 1
    source, sink = n, n + 1
    unlimited = int(capacity.sum()) + 1
    ties_a = np.flatnonzero(tied_a)
    ties_b = np.flatnonzero(tied_b)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1], np.full(len(ties_a), source), ties_b])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0], ties_a, np.full(len(ties_b), sink)])
    caps = np.concatenate([capacity, capacity, np.full(len(ties_a), unlimited), np.full(len(ties_b), unlimited)])
    if unlimited >= np.iinfo(np.int32).max:  # the solver takes int32: coarsen the scale for huge bands
        caps = np.maximum(caps * (np.iinfo(np.int32).max // 4) // unlimited, 1)
    graph = csr_matrix((caps.astype(np.int32), (rows, cols)), shape=(n + 2, n + 2))
    graph.sum_duplicates()
    flow = maximum_flow(graph, source, sink).flow
    residual = (graph - flow).tocsr()
    residual.data = np.where(residual.data > 0, 1, 0).astype(np.int32)
    residual.eliminate_zeros()
    reached = breadth_first_order(residual, source, directed=True, return_predecessors=False)
    take_a = np.zeros(n + 2, bool)
    take_a[reached] = True
    return take_a[:n]
