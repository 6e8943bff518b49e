"""Content guides: a luminance per surface point that says where the style's dark and light marks go.

``albedo``: what the prim showed before restyling (``datatypes.BaseColor``: its material's diffuse
colour or texture, or its displayColor). ``shading``: its own geometry lit from one fixed direction
(above, in front and to the side, as a key light), so form reads through the style even where the
old look was one flat colour.
"""

from __future__ import annotations

import numpy as np

from ..colour import luminance
from ..datatypes import MeshData
from ..geometry.cameras import up_vector
from .charts import face_normals, welded_triangles


def albedo_guide(base_color):
    """The guide of a ``BaseColor``: its luminance at each point."""

    def guide(triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        return luminance(base_color.color_at(triangle, barycentric))

    return guide


def key_light(up_axis: str) -> np.ndarray:
    """The fixed light direction of the shading guide: mostly from above, a little from the front
    and the right of the stage."""
    up = up_vector(up_axis)
    front = np.array([0.0, -1.0, 0.0]) if up_axis.upper() == "Z" else np.array([0.0, 0.0, 1.0])
    right = np.cross(up, front) * -1.0
    light = 1.0 * up + 0.5 * front + 0.35 * right
    return light / np.linalg.norm(light)


def shading_guide(mesh: MeshData):
    """Half-Lambert shading (0.5 + 0.5 n.l, never black) with smooth normals: area-weighted vertex
    normals over the welded mesh, interpolated across each triangle."""
    welded = welded_triangles(mesh.points, mesh.triangles)
    normals, areas = face_normals(mesh.points, mesh.triangles)
    vertex = np.zeros((int(welded.max()) + 1 if welded.size else 0, 3))
    for k in range(3):
        np.add.at(vertex, welded[:, k], normals * areas[:, None])
    vertex /= np.maximum(np.linalg.norm(vertex, axis=1, keepdims=True), 1e-30)
    light = key_light(mesh.up_axis)

    def guide(triangle: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        b = np.asarray(barycentric, np.float64)
        w = np.stack([1.0 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]], axis=1)
        n = np.einsum("nk,nkd->nd", w, vertex[welded[triangle]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        return 0.5 + 0.5 * (n @ light)

    return guide
