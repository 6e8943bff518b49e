"""Small analytic meshes for the geometry, bake and ray-cast tests (built in numpy, no USD)."""

from __future__ import annotations

import numpy as np

from styletex_usd.datatypes import MeshData, UVSet


def mesh_from(
    points,
    triangles,
    *,
    uv_corners=None,
    prim_path="/World/Test",
    up_axis="Y",
    face_vertex_count=None,
    corner_face_vertex=None,
    triangle_face=None,
) -> MeshData:
    points = np.asarray(points, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    f = len(triangles)
    if corner_face_vertex is None:  # every triangle its own polygon
        corner_face_vertex = np.arange(3 * f, dtype=np.int64).reshape(f, 3)
    if triangle_face is None:
        triangle_face = np.arange(f, dtype=np.int64)
    if face_vertex_count is None:
        face_vertex_count = int(np.asarray(corner_face_vertex).max()) + 1 if f else 0
    uv = None
    if uv_corners is not None:
        uv = UVSet(
            name="st",
            interpolation="faceVarying",
            corners=np.asarray(uv_corners, dtype=np.float32),
            source="existing:st",
        )
    return MeshData(
        prim_path=prim_path,
        name=prim_path.rsplit("/", 1)[-1],
        points=points,
        triangles=triangles,
        corner_face_vertex=np.asarray(corner_face_vertex, dtype=np.int64),
        triangle_face=np.asarray(triangle_face, dtype=np.int64),
        face_vertex_count=face_vertex_count,
        uv=uv,
        up_axis=up_axis,
    )


def unit_quad(z: float = 0.0, *, with_uv: bool = True, offset=(0.0, 0.0, 0.0)) -> MeshData:
    """The square [-1, 1]^2 at height z facing +Z, one authored quad (face-vertices 0..3) split into
    two triangles; st = ((x + 1) / 2, (y + 1) / 2): (0, 0) bottom-left .. (1, 1) top-right."""
    pts = np.array([[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]], dtype=np.float64) + np.asarray(offset)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    st = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)
    return mesh_from(
        pts,
        tris,
        uv_corners=st[tris] if with_uv else None,
        corner_face_vertex=tris.copy(),
        triangle_face=np.array([0, 0]),
        face_vertex_count=4,
    )


def uv_sphere(rings: int = 24, segments: int = 48, radius: float = 1.0, *, with_uv: bool = False) -> MeshData:
    """A closed latitude-longitude sphere, outward counter-clockwise triangles, each its own polygon."""
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    body = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    points = np.concatenate([[[0, 1, 0]], body, [[0, -1, 0]]]) * radius
    top, bottom = 0, len(points) - 1

    def ring(r: int, s: int) -> int:
        return 1 + r * segments + (s % segments)

    tris = []
    for s in range(segments):
        tris.append([top, ring(0, s + 1), ring(0, s)])
        tris.append([bottom, ring(rings - 2, s), ring(rings - 2, s + 1)])
    for r in range(rings - 2):
        for s in range(segments):
            a, b, c, d = ring(r, s), ring(r, s + 1), ring(r + 1, s + 1), ring(r + 1, s)
            tris.append([a, b, c])
            tris.append([a, c, d])
    tris = np.array(tris)
    # Orient outward (check with the centroid direction).
    pts = points[tris]
    n = np.cross(pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0])
    flip = np.einsum("ij,ij->i", n, pts.mean(axis=1)) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    mesh = mesh_from(points, tris)
    if with_uv:
        from styletex_usd.geometry.uv_unwrap import ensure_uvs

        mesh = ensure_uvs(mesh)
    return mesh


def shifted_quad(offset: float = 0.0, side: float = 1.0):
    """``unit_quad`` scaled to ``side`` and moved ``offset`` along x."""
    mesh = unit_quad()
    mesh.points = mesh.points * (side / 2.0) + np.array([offset, 0.0, 0.0])
    return mesh
