"""UVs in tile units for a surface too large for one texture at the scene's density (a ground plane):
one tileable painting ``tile_world`` scene units wide is repeated over it (wrap "repeat").

Every authored polygon is projected on the plane of the direction nearest its normal, among 14 world
directions (the 6 axes and the 8 cube diagonals: no face is more than about 35 degrees off its plane,
so marks stretch by at most about 1.2x), with that plane's upright, unmirrored basis (seen from
outside, s points right and t up, as close to the stage's up axis as the plane allows). The st of a
point is its plane coordinates divided by ``tile_world``: one unit of st is one repeat of the
texture, so the painting's marks keep their world size on the whole surface. Directions are world
directions: on a ground plane the marks run the same way as on the props.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..datatypes import MeshData
from .cameras import up_vector


def tile_directions() -> np.ndarray:
    """(14, 3) unit directions: the 6 axes and the 8 cube diagonals."""
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    diagonals = np.array(list(itertools.product((1.0, -1.0), repeat=3))) / np.sqrt(3.0)
    return np.concatenate([axes, diagonals])


def plane_basis(direction: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, t) of the plane facing ``direction``: s x t = direction (unmirrored from outside), t as
    close to ``up`` as the plane allows (any fixed choice on a plane facing up or down)."""
    d = np.asarray(direction, np.float64)
    right = np.cross(up, d)
    if np.linalg.norm(right) < 1e-9:  # facing straight up or down: s along the first other axis
        other = np.eye(3)[int(np.argmin(np.abs(up)))]
        right = other - np.dot(other, d) * d
    right /= np.linalg.norm(right)
    return right, np.cross(d, right)


def world_tile_uvs(mesh: MeshData, tile_world: float) -> np.ndarray:
    """(F, 3, 2) float32 st of every triangle corner, in repeats of a ``tile_world``-wide texture
    (see the module docstring). The triangles of one authored polygon share its plane, so an
    authored faceVarying st holds the set exactly."""
    points = np.asarray(mesh.points, np.float64)
    tris = np.asarray(mesh.triangles, np.int64)
    corners = points[tris]  # (F, 3, 3)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    faces = np.asarray(mesh.triangle_face, np.int64)
    _, polygon = np.unique(faces, return_inverse=True)
    polygon = polygon.reshape(-1)
    normal = np.zeros((int(polygon.max()) + 1 if len(polygon) else 0, 3))
    np.add.at(normal, polygon, cross)  # area-weighted: a polygon faces where most of it faces
    directions = tile_directions()
    chosen = np.argmax(normal @ directions.T, axis=1)[polygon]  # (F,)
    up = up_vector(mesh.up_axis)
    st = np.zeros((len(tris), 3, 2))
    for index, direction in enumerate(directions):
        mine = chosen == index
        if not mine.any():
            continue
        s_axis, t_axis = plane_basis(direction, up)
        values = np.stack([corners[mine] @ s_axis, corners[mine] @ t_axis], axis=-1) / float(tile_world)
        # Whole repeats off: the same look, and small numbers for float32.
        st[mine] = values - np.floor(values.reshape(-1, 2).min(axis=0))
    return st.astype(np.float32)
