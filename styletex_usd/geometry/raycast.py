"""Ray-cast each camera's G-buffer with Embree (``embreex``), once per object.

Embree works in float32, so the scene is built relative to the bounding-sphere centre: an object far
from the world origin keeps its precision. Hit positions are rebuilt in float64 from the hit
triangle's vertices and the barycentrics, not from the ray length.

Barycentric convention: ``GBuffer.barycentric[..., 0]`` (u) weighs the triangle's corner 1 and
``[..., 1]`` (v) weighs corner 2; corner 0 gets ``1 - u - v`` (Embree's convention, pinned by a test).
"""

from __future__ import annotations

import numpy as np

from ..datatypes import MeshData
from .gbuffer import Camera, GBuffer


def _embree():
    try:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
    except ImportError as exc:  # pragma: no cover - embreex is a hard dependency
        raise ImportError(
            f"embreex (Embree ray casting) cannot be imported ({exc}); reinstall it: pip install embreex"
        ) from None
    return rtcore_scene, TriangleMesh


class RayCaster:
    """An Embree scene for one mesh, reusable for any number of cameras."""

    def __init__(self, mesh: MeshData):
        rtcore_scene, TriangleMesh = _embree()
        self.mesh = mesh
        self.points = np.asarray(mesh.points, dtype=np.float64)
        self.triangles = np.asarray(mesh.triangles, dtype=np.int64)
        self.centre, _ = mesh.bounding_sphere()
        self.scene = rtcore_scene.EmbreeScene()
        vertices = np.ascontiguousarray(self.points - self.centre, dtype=np.float32)
        TriangleMesh(self.scene, vertices, np.ascontiguousarray(self.triangles, dtype=np.int32))
        a, b, c = (self.points[self.triangles[:, k]] for k in range(3))
        # Per-triangle origin (relative to the centre, float64) and edges: a hit is rebuilt with
        # three gathers instead of nine.
        self.corner0 = a - self.centre
        self.edge1, self.edge2 = b - a, c - a
        normals = np.cross(self.edge1, self.edge2)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        self.face_normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
        self.uv_corners = None
        if mesh.uv is not None:
            uv = np.asarray(mesh.uv.corners, dtype=np.float32)
            self.uv_corners = (uv[:, 0], uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0])

    def intersect(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-space rays -> (triangle index or -1, (N, 2) float32 barycentric u, v; 0 on misses)."""
        rel = np.ascontiguousarray(origins - self.centre, dtype=np.float32)
        dirs = np.ascontiguousarray(directions, dtype=np.float32)
        hits = self.scene.run(rel, dirs, output=1)
        prim = np.asarray(hits["primID"], dtype=np.int64)
        prim[np.asarray(hits["geomID"]) < 0] = -1
        bary = np.stack([hits["u"], hits["v"]], axis=-1).astype(np.float32, copy=False)
        bary[prim < 0] = 0.0
        return prim, bary

    def gbuffer(self, camera: Camera) -> GBuffer:
        h, w = camera.height, camera.width
        n_pix = h * w
        dirs = camera.ray_directions().reshape(-1, 3)
        origins = np.broadcast_to(np.asarray(camera.eye, dtype=np.float64), dirs.shape)
        prim, bary = self.intersect(origins, dirs)
        pix = np.flatnonzero(prim >= 0)
        idx = prim[pix]
        u = bary[pix, 0:1].astype(np.float64)
        v = bary[pix, 1:2].astype(np.float64)
        # float64 relative to the centre, shifted back at the end: precise far from the origin too.
        rel = self.corner0[idx] + u * self.edge1[idx] + v * self.edge2[idx]
        pos = rel + self.centre

        normal = self.face_normals[idx]
        facing_away = np.einsum("ij,ij->i", normal, dirs[pix]) > 0.0
        normal[facing_away] *= -1.0

        world_to_cam = camera.world_to_camera()
        rot = world_to_cam[:3, :3]
        forward = -rot[2]  # the viewing axis in world space
        eye_rel = np.asarray(camera.eye, dtype=np.float64) - self.centre

        def scatter(values: np.ndarray, channels: int) -> np.ndarray:
            out = np.zeros((n_pix, channels) if channels else n_pix, dtype=np.float32)
            out[pix] = values
            return out

        depth = scatter((rel - eye_rel) @ forward, 0)
        triangle = np.full(n_pix, -1, dtype=np.int64)
        triangle[pix] = idx
        uv = None
        if self.uv_corners is not None:
            uv0, du, dv = self.uv_corners
            u32, v32 = u.astype(np.float32), v.astype(np.float32)
            uv = scatter(uv0[idx] + u32 * du[idx] + v32 * dv[idx], 2).reshape(h, w, 2)
        return GBuffer(
            camera=camera,
            mask=(prim >= 0).reshape(h, w),
            triangle=triangle.reshape(h, w),
            barycentric=bary.reshape(h, w, 2),
            position=scatter(pos, 3).reshape(h, w, 3),
            normal_world=scatter(normal, 3).reshape(h, w, 3),
            normal_view=scatter(normal @ rot.T, 3).reshape(h, w, 3),
            depth=depth.reshape(h, w),
            uv=uv,
        )


def cast_gbuffers(mesh: MeshData, cameras: list[Camera]) -> list[GBuffer]:
    """One G-buffer per camera (see ``geometry/gbuffer.py`` for every field's convention)."""
    if not cameras:
        return []
    caster = RayCaster(mesh)
    return [caster.gbuffer(camera) for camera in cameras]
