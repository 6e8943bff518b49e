"""Charts: the mesh cut into pieces that each take the style from one direction.

A painted style is a 2-D image; a surface is not. Every triangle is given the projection direction
its normal is closest to, among a fixed set spread over the sphere (the 6 axes, plus the 8 cube
diagonals, plus the 12 edge midpoints), so the style is never seen at more than about 35 degrees off
the surface with 14 directions (55 with 6) and marks stretch by at most 1 / cos of that. Directions
are in world space, so a stroke's direction is the same on every object of the scene.

Each direction's plane has an upright, unmirrored basis: seen from outside (looking along
``-direction``), ``u`` points right and ``v`` points up as much as the stage's up axis allows. A chart
is a connected piece of triangles with one direction; every chart gets its own synthesised patch
of style, so two pieces with the same direction never show the same marks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DIRECTION_COUNTS = (6, 14, 26)


def chart_directions(count: int) -> np.ndarray:
    """(count, 3) unit directions: the 6 axes (6), plus the cube diagonals (14), plus the edge
    midpoints (26)."""
    if count not in DIRECTION_COUNTS:
        raise ValueError(f"directions = {count}: choose one of {', '.join(map(str, DIRECTION_COUNTS))}")
    cube = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)])
    nonzero = np.abs(cube).sum(axis=1)
    keep = {6: nonzero == 1, 14: nonzero != 2, 26: nonzero > 0}[count]
    chosen = cube[keep].astype(np.float64)
    return chosen / np.linalg.norm(chosen, axis=1, keepdims=True)


def face_normals(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (F, 3) and areas (F,) of the triangles (counter-clockwise = outside)."""
    p = np.asarray(points, dtype=np.float64)[np.asarray(triangles)]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(cross, axis=1)
    return cross / np.maximum(length, 1e-30)[:, None], length / 2.0


def triangle_neighbours(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a, b) of triangles that share an edge (by vertex index), each pair once."""
    tris = np.asarray(triangles, dtype=np.int64)
    f = len(tris)
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    edges.sort(axis=1)
    owner = np.tile(np.arange(f), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, owner = edges[order], owner[order]
    same = np.all(edges[1:] == edges[:-1], axis=1)
    a, b = owner[:-1][same], owner[1:][same]
    keep = a != b
    return a[keep], b[keep]


def welded_triangles(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Triangles re-indexed so that points at the same position (to a millionth of the mesh's size)
    are one vertex (the first of them): meshes often split vertices at hard edges or UV seams, and those triangles are
    still neighbours on the surface."""
    p = np.asarray(points, np.float64)
    used = p[np.unique(triangles)] if len(triangles) else p
    size = float(np.ptp(used, axis=0).max()) if len(used) else 1.0
    keys = np.round(p / max(size * 1e-6, 1e-30)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    # Each vertex becomes the first vertex at its position, so the result still indexes ``points``.
    return first[inverse.reshape(-1)][np.asarray(triangles, np.int64)]


@dataclass
class Charts:
    direction: np.ndarray  # (F,) int64 index into ``directions`` per triangle
    chart: np.ndarray  # (F,) int64 connected piece per triangle, 0..count-1
    directions: np.ndarray  # (D, 3)
    count: int

    def chart_direction(self) -> np.ndarray:
        """(count,) direction index of each chart."""
        out = np.zeros(self.count, dtype=np.int64)
        out[self.chart] = self.direction
        return out


def assign_charts(
    points: np.ndarray,
    triangles: np.ndarray,
    directions: np.ndarray,
    *,
    tolerance: float = 0.1,
    min_area: float = 0.005,
    passes: int = 4,
) -> Charts:
    """Each triangle's direction, then charts as connected pieces of one direction.

    A triangle takes the direction closest to its normal, except that it joins the direction most of
    its neighbours have when that is within ``tolerance`` (in cosine) of its best: this removes
    one-triangle specks and ragged borders on curved surfaces, which would each be a seam, at the
    cost of a little more stretch. Pieces under ``min_area`` of the mesh's area are then merged
    into a neighbour."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    normals, areas = face_normals(points, triangles)
    score = normals @ directions.T  # (F, D) cosines
    label = np.argmax(score, axis=1)
    a, b = triangle_neighbours(triangles)
    f, d = len(label), len(directions)
    for _ in range(passes):
        # Area-weighted votes of each triangle's neighbours for each direction.
        votes = np.zeros((f, d))
        np.add.at(votes, (a, label[b]), areas[b])
        np.add.at(votes, (b, label[a]), areas[a])
        majority = np.argmax(votes, axis=1)
        has_votes = votes.max(axis=1) > 0
        own_votes = votes[np.arange(f), label]
        acceptable = score[np.arange(f), majority] >= score[np.arange(f), label] - tolerance
        switch = has_votes & (majority != label) & acceptable & (votes[np.arange(f), majority] > own_votes)
        if not switch.any():
            break
        label = np.where(switch, majority, label)
    for _ in range(passes):
        same = label[a] == label[b]
        graph = coo_matrix((np.ones(int(same.sum())), (a[same], b[same])), shape=(f, f))
        count, chart = connected_components(graph, directed=False)
        # Specks: pieces too small to hold a mark join the neighbouring piece they share most edges
        # with (their stretch is invisible; their seams would not be).
        piece_area = np.bincount(chart, weights=areas, minlength=count)
        speck = piece_area < min_area * areas.sum()
        border = chart[a] != chart[b]
        if not speck.any() or not border.any():
            break
        ca, cb = chart[a][border], chart[b][border]
        src = np.concatenate([ca, cb])
        dst = np.concatenate([cb, ca])
        shared = coo_matrix((np.ones(len(src)), (src, dst)), shape=(count, count)).tocsr()
        shared.sum_duplicates()
        target = np.asarray(shared.argmax(axis=1)).ravel()
        movable = speck & (np.asarray(shared.sum(axis=1)).ravel() > 0)
        # Merge the smallest specks first: a speck never joins another speck that also moves.
        movable &= ~(movable[target] & (piece_area[target] < piece_area))
        if not movable.any():
            break
        piece_label = np.zeros(count, np.int64)
        piece_label[chart] = label
        new_piece_label = np.where(movable, piece_label[target], piece_label)
        label = new_piece_label[chart]
    same = label[a] == label[b]
    graph = coo_matrix((np.ones(int(same.sum())), (a[same], b[same])), shape=(f, f))
    count, chart = connected_components(graph, directed=False)
    return Charts(direction=label.astype(np.int64), chart=chart.astype(np.int64), directions=directions, count=count)


def chart_basis(direction: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): right and up in the plane facing ``direction``, with u x v = direction (unmirrored
    seen from outside) and v as close to ``up`` as the plane allows."""
    n = np.asarray(direction, dtype=np.float64)
    n = n / np.linalg.norm(n)
    up = np.asarray(up, dtype=np.float64)
    v = up - n * float(up @ n)
    if np.linalg.norm(v) < 1e-6:  # looking straight up or down: "up" on the plane is the stage's back
        back = np.roll(up, 1)  # Y-up: -> Z... any axis orthogonal to up, fixed per stage
        v = back - n * float(back @ n)
    v = v / np.linalg.norm(v)
    u = np.cross(v, n)
    return u, v
