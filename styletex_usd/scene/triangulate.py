"""Polygon soup -> triangles, without USD types.

Convex faces (the overwhelming majority in real assets) are fanned in bulk with numpy; only the faces
whose corners actually turn the wrong way are ear-clipped, one at a time, in their best-fit plane.
Every triangle keeps the authored polygon's rotational sense unless ``flip`` is set, and records
which authored face-vertex each of its corners came from (``corner_face_vertex``) and which face it
came from (``triangle_face``), exactly as ``MeshData`` documents them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class TopologyError(ValueError):
    """The authored topology cannot describe a mesh (the message says what is wrong, in one line)."""


@dataclass
class Triangulation:
    triangles: np.ndarray  # (F, 3) int64 point indices
    corner_face_vertex: np.ndarray  # (F, 3) int64 indices into faceVertexIndices
    triangle_face: np.ndarray  # (F,) int64 authored face index
    concave_faces: int  # how many faces needed ear clipping: concave ones a fan cannot tile


def check_topology(counts: np.ndarray, indices: np.ndarray, point_count: int) -> None:
    """Raise TopologyError when faceVertexCounts/faceVertexIndices cannot form a mesh."""
    if counts.size and int(counts.min()) < 3:
        bad = int(np.argmax(counts < 3))
        raise TopologyError(f"face {bad} has {int(counts[bad])} vertices (a face needs at least 3)")
    total = int(counts.sum())
    if total != indices.size:
        raise TopologyError(f"faceVertexCounts sum to {total} but faceVertexIndices holds {indices.size}")
    if indices.size and (int(indices.min()) < 0 or int(indices.max()) >= point_count):
        bad = int(indices.max()) if int(indices.max()) >= point_count else int(indices.min())
        raise TopologyError(f"faceVertexIndices holds {bad}, outside the {point_count} points")


def triangulate(counts: np.ndarray, indices: np.ndarray, points: np.ndarray, *, flip: bool = False) -> Triangulation:
    """Triangulate the polygons (``counts``, ``indices``) over ``points`` (V, 3).

    ``flip`` reverses every triangle's winding (leftHanded orientation, mirrored transforms).
    Raises TopologyError for counts < 3, counts not summing to the index count, indices out of range.
    """
    counts = np.asarray(counts, dtype=np.int64).reshape(-1)
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    check_topology(counts, indices, points.shape[0])
    face_count = counts.size
    if face_count == 0:
        empty = np.zeros((0, 3), dtype=np.int64)
        return Triangulation(empty, empty.copy(), np.zeros(0, dtype=np.int64), 0)

    first = int(counts[0])
    uniform = first if (counts == first).all() else 0
    if uniform:
        # Every face has the same size (all triangles, all quads): the fan is one broadcast.
        faces = np.arange(face_count, dtype=np.int64)
        offsets = faces * first
        tri_start = faces * (first - 2)
        tri_face = np.repeat(faces, first - 2)
        cfv = (offsets[:, None, None] + _fan_template(first)).reshape(-1, 3)
    else:
        offsets = np.zeros(face_count, dtype=np.int64)
        np.cumsum(counts[:-1], out=offsets[1:])
        # Fan every face from its first corner: triangle k of face f is (o, o+k+1, o+k+2).
        tri_per_face = counts - 2
        tri_face = np.repeat(np.arange(face_count, dtype=np.int64), tri_per_face)
        tri_start = np.zeros(face_count, dtype=np.int64)
        np.cumsum(tri_per_face[:-1], out=tri_start[1:])
        k = np.arange(tri_face.size, dtype=np.int64) - tri_start[tri_face]
        base = offsets[tri_face]
        cfv = np.stack([base, base + k + 1, base + k + 2], axis=1)
    concave = _fan_invalid(counts, indices, points, offsets, uniform=uniform)

    # Concave faces: replace their fan triangles (same count, same slots) by ear-clipped ones.
    for face in np.flatnonzero(concave):
        o, n = int(offsets[face]), int(counts[face])
        local = ear_clip(points[indices[o : o + n]])
        s = int(tri_start[face])
        cfv[s : s + n - 2] = local + o

    if flip:
        cfv = cfv[:, [0, 2, 1]]
    return Triangulation(
        triangles=indices[cfv], corner_face_vertex=cfv, triangle_face=tri_face, concave_faces=int(concave.sum())
    )


_FANS: dict[int, np.ndarray] = {}


def _fan_template(n: int) -> np.ndarray:
    fan = _FANS.get(n)
    if fan is None:
        fan = _FANS[n] = _fan(n)
    return fan


def _fan_invalid(
    counts: np.ndarray, indices: np.ndarray, points: np.ndarray, offsets: np.ndarray, *, uniform: int
) -> np.ndarray:
    """Boolean per face: True where the fan from the first corner would not tile the face, so it
    must be ear-clipped. Triangles never; quads by their diagonal; larger faces by their corners."""
    if uniform == 3:
        return np.zeros(counts.size, dtype=bool)
    if uniform == 4:
        return _quad_fan_invalid(points[indices].reshape(-1, 4, 3))
    invalid = np.zeros(counts.size, dtype=bool)
    quads = np.flatnonzero(counts == 4)
    if quads.size:
        corners = points[indices[offsets[quads][:, None] + np.arange(4)]]
        invalid[quads] = _quad_fan_invalid(corners)
    if int(counts.max()) > 4:
        invalid |= _concave_faces(counts, indices, points, offsets, minimum=5)
    return invalid


def _quad_fan_invalid(corners: np.ndarray) -> np.ndarray:
    """(F, 4, 3) quads -> True where the diagonal 0-2 lies outside the quad.

    The fan (0 1 2), (0 2 3) is valid exactly when its two triangles face the same way:
    n1 . n2 >= 0 with n1 = x * u, n2 = u * y (x = p1 - p0, u = p2 - p0, y = p3 - p0). By the
    Binet-Cauchy identity that is (x.u)(u.y) - (x.y)(u.u): four dot products, no cross products.
    """
    edges = corners[:, 1:] - corners[:, :1]  # x, u, y as rows
    gram = edges @ edges.transpose(0, 2, 1)  # all their dot products in one batched product
    xx, xu, xy = gram[:, 0, 0], gram[:, 0, 1], gram[:, 0, 2]
    uu, uy, yy = gram[:, 1, 1], gram[:, 1, 2], gram[:, 2, 2]
    dot = xu * uy - xy * uu
    # Tolerance relative to the quad's size, so that flat (collinear) corners are not "invalid".
    return dot < -1e-12 * uu * (xx + yy)


def _concave_faces(
    counts: np.ndarray, indices: np.ndarray, points: np.ndarray, offsets: np.ndarray, minimum: int = 4
) -> np.ndarray:
    """Boolean per face: True when some corner turns against the face's Newell normal.

    Triangles are never concave. A corner whose turn is zero (collinear) is not concave: a fan over
    it stays inside the polygon. Written with plain slicing rather than np.cross/np.linalg.norm:
    for the many small meshes of a set-dressing scene the per-call overhead is what costs.
    """
    concave = np.zeros(counts.size, dtype=bool)
    big = np.flatnonzero(counts >= minimum)
    if big.size == 0:
        return concave
    # Work only on the corners of faces with more than three vertices.
    big_counts = counts[big]
    corner_face = np.repeat(np.arange(big.size), big_counts)
    corner_start = np.zeros(big.size, dtype=np.int64)
    np.cumsum(big_counts[:-1], out=corner_start[1:])
    local = np.arange(corner_face.size) - corner_start[corner_face]
    n = big_counts[corner_face]
    base = offsets[big][corner_face]
    p = points[indices[base + local]]
    p_next = points[indices[base + (local + 1) % n]]
    p_prev = points[indices[base + (local - 1) % n]]
    # Newell normal per face: sum of cross(p_i, p_{i+1}), robust for non-planar polygons.
    normal = np.add.reduceat(_cross(p, p_next), corner_start, axis=0)[corner_face]
    e_in = p - p_prev
    e_out = p_next - p
    dot = (_cross(e_in, e_out) * normal).sum(axis=1)
    # Scale-aware tolerance so that float noise on collinear corners does not count as concave.
    scale2 = (e_in * e_in).sum(1) * (e_out * e_out).sum(1) * (normal * normal).sum(1)
    bad_corner = (dot < 0.0) & (dot * dot > 1e-18 * scale2)
    if not bad_corner.any():
        return concave
    concave[big[np.unique(corner_face[bad_corner])]] = True
    return concave


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def ear_clip(polygon: np.ndarray) -> np.ndarray:
    """Triangulate one simple polygon (n, 3) given in order; returns (n-2, 3) local corner indices.

    The polygon is projected onto its best-fit plane (Newell normal), where it winds
    counter-clockwise; ears are cut in that plane so every triangle keeps the polygon's winding.
    A polygon with no valid ear left (self-intersecting, degenerate) is finished by the
    least-bad choice, so the result always has n-2 triangles.
    """
    n = polygon.shape[0]
    normal = np.cross(polygon, np.roll(polygon, -1, axis=0)).sum(axis=0)
    length = np.linalg.norm(normal)
    if length == 0.0:
        return _fan(n)
    normal /= length
    # An orthonormal basis (u, v) with u x v = normal: the polygon is counter-clockwise in it.
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    centred = polygon - polygon.mean(axis=0)
    xy = np.stack([centred @ u, centred @ v], axis=1)
    extent = float(np.abs(xy).max()) or 1.0
    eps = 1e-12 * extent * extent

    remaining = list(range(n))
    out: list[tuple[int, int, int]] = []
    while len(remaining) > 3:
        m = len(remaining)
        best, best_turn = None, -np.inf
        for j in range(m):
            a, b, c = remaining[j - 1], remaining[j], remaining[(j + 1) % m]
            turn = _cross2(xy[a], xy[b], xy[c])
            if turn <= eps:
                continue  # reflex or flat: not an ear
            if not _any_inside(xy, remaining, a, b, c, eps):
                best = j
                break
            if turn > best_turn:
                best_turn = turn
        if best is None:
            # No clean ear (self-intersecting or degenerate input): cut the most convex corner,
            # or failing that the first one, so the output still covers every corner.
            best = 0
            if best_turn > -np.inf:
                best = max(
                    range(m), key=lambda j: _cross2(xy[remaining[j - 1]], xy[remaining[j]], xy[remaining[(j + 1) % m]])
                )
        a, b, c = remaining[best - 1], remaining[best], remaining[(best + 1) % m]
        out.append((a, b, c))
        del remaining[best]
    out.append((remaining[0], remaining[1], remaining[2]))
    return np.asarray(out, dtype=np.int64)


def _fan(n: int) -> np.ndarray:
    k = np.arange(n - 2, dtype=np.int64)
    return np.stack([np.zeros_like(k), k + 1, k + 2], axis=1)


def _cross2(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]))


def _any_inside(xy: np.ndarray, remaining: list[int], a: int, b: int, c: int, eps: float) -> bool:
    """Whether a remaining vertex (other than a, b, c) lies inside or on triangle (a, b, c)."""
    others = [i for i in remaining if i not in (a, b, c)]
    if not others:
        return False
    p = xy[others]
    pa, pb, pc = xy[a], xy[b], xy[c]

    def side(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        return (p1[0] - p0[0]) * (p[:, 1] - p0[1]) - (p1[1] - p0[1]) * (p[:, 0] - p0[0])

    s0, s1, s2 = side(pa, pb), side(pb, pc), side(pc, pa)
    inside = (s0 >= -eps) & (s1 >= -eps) & (s2 >= -eps)
    # A vertex at the same position as a triangle corner (a polygon touching itself) is not "inside".
    same = (np.abs(p - pa).sum(1) <= eps) | (np.abs(p - pb).sum(1) <= eps) | (np.abs(p - pc).sum(1) <= eps)
    return bool(np.any(inside & ~same))
