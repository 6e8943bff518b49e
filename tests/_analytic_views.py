"""A unit sphere with analytic UVs and G-buffers from an exact ray-sphere intersection.

Lets the field / optimiser / guidance tests run without the geometry modules (UV unwrap, Embree).
"""

from __future__ import annotations

import numpy as np

from styletex_usd.datatypes import MeshData, UVSet
from styletex_usd.geometry.gbuffer import Camera, GBuffer


def sphere_mesh(rings: int = 12, segments: int = 24) -> MeshData:
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    pts = [[np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)] for t in theta for p in phi]
    tris = []
    for r in range(rings):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            tris += [[a, c, b], [b, c, d]]
    tris = np.array(tris, np.int64)
    n = len(tris)
    return MeshData(
        prim_path="/World/Sphere",
        name="Sphere",
        points=np.array(pts, np.float64),
        triangles=tris,
        corner_face_vertex=np.arange(n * 3).reshape(n, 3),
        triangle_face=np.arange(n),
        face_vertex_count=n * 3,
        uv=UVSet("st", "faceVarying", np.zeros((n, 3, 2), np.float32), "existing:st"),
    )


def orbit(count: int, resolution: int, distance: float = 3.2, fovy: float = 40.0, seed: int = 0) -> list[Camera]:
    rng = np.random.default_rng(seed)
    cams = []
    for i in range(count):
        az = 2 * np.pi * i / count
        el = np.radians(rng.uniform(-20, 40))
        eye = distance * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
        cams.append(
            Camera(
                eye=eye,
                target=np.zeros(3),
                up=np.array([0.0, 1.0, 0.0]),
                fovy_deg=fovy,
                width=resolution,
                height=resolution,
            )
        )
    return cams


def sphere_gbuffer(camera: Camera) -> GBuffer:
    d = camera.ray_directions()
    o = camera.eye
    b = d @ o
    c = o @ o - 1.0
    disc = b * b - c
    hit = disc > 0
    dist = np.where(hit, -b - np.sqrt(np.maximum(disc, 0)), 0.0)
    p = o + d * dist[..., None]
    n = p.copy()
    w2c = camera.world_to_camera()
    n_view = n @ w2c[:3, :3].T
    depth = -(p @ w2c[:3, :3].T + w2c[:3, 3])[..., 2]
    s = (np.arctan2(p[..., 2], p[..., 0]) / (2 * np.pi)) % 1.0
    t = 1.0 - np.arccos(np.clip(p[..., 1], -1, 1)) / np.pi
    zero = ~hit
    uv = np.stack([s, t], -1)
    for arr in (p, n, n_view, uv):
        arr[zero] = 0
    depth[zero] = 0
    return GBuffer(
        camera=camera,
        mask=hit,
        triangle=np.where(hit, 0, -1).astype(np.int64),
        barycentric=np.zeros((*hit.shape, 2), np.float32),
        position=p.astype(np.float32),
        normal_world=n.astype(np.float32),
        normal_view=n_view.astype(np.float32),
        depth=depth.astype(np.float32),
        uv=uv.astype(np.float32),
    )


def sphere_views(count: int = 4, resolution: int = 64, seed: int = 0) -> tuple[MeshData, list[GBuffer]]:
    return sphere_mesh(), [sphere_gbuffer(c) for c in orbit(count, resolution, seed=seed)]
