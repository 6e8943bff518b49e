"""Held-out views of textured objects: albedo only, from cameras no optimisation ever saw.

A stylize run trains on ``orbit_cameras(mesh, ..., seed=object_seed(seed, prim))``. The held-out
cameras come from the same orbit (azimuths spread evenly over 360 degrees from a random offset,
stratified elevations) drawn with another seed (``object_seed(seed, "held-out:" + prim)``), in
another count and with a fixed field of view, so no held-out view repeats a training view. Each is
then moved along its viewing direction until the object just fills the frame (a tight fit on the
object's points, where the training orbit frames the bounding sphere and leaves long objects small).

Rendering is a ray-cast G-buffer (``geometry.raycast``) and a bilinear lookup of the baked texture at
each hit's UV (``bake.sample_texture``, row 0 = the top of the image, repeat wrap): the albedo a
renderer would show under flat white light, with no shading to hide or fake structure. With
``supersample`` s > 1 each pixel averages s x s rays, and only pixels all of whose rays hit the object
are in the mask (no pixel mixes background into the measures).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from styletex_usd.bake import sample_texture
from styletex_usd.config import RenderConfig
from styletex_usd.datatypes import MeshData
from styletex_usd.geometry.cameras import orbit_cameras, orbit_direction, up_vector
from styletex_usd.geometry.gbuffer import Camera
from styletex_usd.geometry.raycast import cast_gbuffers
from styletex_usd.run import object_seed

HELD_OUT_FOVY = 35.0
HELD_OUT_ELEVATION = (-10.0, 45.0)
MARGIN = 0.04  # of the half-view left empty around the object


@dataclass
class View:
    """One rendered view: albedo (H, W, 3) float32 sRGB, row 0 = top, and where the object is."""

    image: np.ndarray
    mask: np.ndarray  # (H, W) bool
    camera: Camera


def held_out_cameras(mesh: MeshData, count: int, size: int, *, seed: int = 0) -> list[Camera]:
    """``count`` square cameras of ``size`` pixels around ``mesh``, never among its training views,
    each framing the object tightly."""
    render_cfg = RenderConfig(views=count, fovy_deg=(HELD_OUT_FOVY, HELD_OUT_FOVY), elevation_deg=HELD_OUT_ELEVATION)
    orbit = orbit_cameras(mesh, render_cfg, size, seed=object_seed(seed, "held-out:" + mesh.prim_path))
    points = used_points([mesh])
    return [framed_camera(points, camera.eye - camera.target, camera.up, camera.fovy_deg, size) for camera in orbit]


def scene_camera(meshes: list[MeshData], size: int, *, azimuth: float = 30.0, elevation: float = 25.0) -> Camera:
    """One camera framing every object of ``meshes`` (in their world placement)."""
    up_axis = meshes[0].up_axis
    return framed_camera(
        used_points(meshes), orbit_direction(azimuth, elevation, up_axis), up_vector(up_axis), HELD_OUT_FOVY, size
    )


def used_points(meshes: list[MeshData]) -> np.ndarray:
    return np.concatenate([m.points[np.unique(m.triangles)] for m in meshes])


def framed_camera(
    points: np.ndarray, direction: np.ndarray, up: np.ndarray, fovy_deg: float, size: int, margin: float = MARGIN
) -> Camera:
    """The contact sheets' tight framing (``preview.framed_camera``) for any ``direction`` length."""
    from styletex_usd.preview import framed_camera as fit

    direction = np.asarray(direction, dtype=np.float64)
    return fit(points, direction / np.linalg.norm(direction), up, fovy_deg, size, margin)


@dataclass
class ViewGeometry:
    """What one (supersampled) view sees of its meshes, whatever their textures: per ray the hit
    triangle (-1: background) and its barycentrics. Cast once, shaded with any texture."""

    camera: Camera
    supersample: int
    triangle: np.ndarray  # (H s, W s) int32 into the merged triangles
    barycentric: np.ndarray  # (H s, W s, 2) float32, weights of corners 1 and 2
    owner: np.ndarray  # (F,) which of the meshes each merged triangle belongs to


def cast_views(meshes: list[MeshData], cameras: list[Camera], *, supersample: int = 1) -> list[ViewGeometry]:
    """The meshes seen together by each camera (one mesh: its views alone; several: a scene)."""
    merged, owner = _merge(meshes)
    s = max(1, int(supersample))
    big = [
        Camera(eye=c.eye, target=c.target, up=c.up, fovy_deg=c.fovy_deg, width=c.width * s, height=c.height * s)
        for c in cameras
    ]
    return [
        ViewGeometry(camera, s, g.triangle.astype(np.int32), g.barycentric, owner)
        for camera, g in zip(cameras, cast_gbuffers(replace(merged, uv=None), big), strict=True)
    ]


def shade(geometry: ViewGeometry, corners: list[np.ndarray], textures: list[np.ndarray]) -> View:
    """The albedo view: each hit's UV from ``corners`` (per mesh, (F, 3, 2)), its texture looked up
    there, s x s rays averaged per pixel; the mask keeps the pixels all of whose rays hit."""
    hit = geometry.triangle >= 0
    tri = geometry.triangle[hit]
    bary = geometry.barycentric[hit]
    all_corners = np.concatenate([np.asarray(c, dtype=np.float32) for c in corners])
    c = all_corners[tri]
    uv = c[:, 0] + bary[:, 0:1] * (c[:, 1] - c[:, 0]) + bary[:, 1:2] * (c[:, 2] - c[:, 0])
    values = np.empty((tri.size, 3), dtype=np.float32)
    owner = geometry.owner[tri]
    for index, texture in enumerate(textures):
        mine = owner == index
        if mine.any():
            values[mine] = sample_texture(np.asarray(texture, dtype=np.float32), uv[mine])
    colour = np.zeros((*hit.shape, 3), dtype=np.float32)
    colour[hit] = values
    s, h, w = geometry.supersample, geometry.camera.height, geometry.camera.width
    image = colour.reshape(h, s, w, s, 3).mean(axis=(1, 3))
    mask = hit.reshape(h, s, w, s).all(axis=(1, 3))
    return View(image=image.astype(np.float32), mask=mask, camera=geometry.camera)


def render_views(
    meshes: list[MeshData], textures: list[np.ndarray], cameras: list[Camera], *, supersample: int = 1
) -> list[View]:
    """Albedo views of the meshes (each with its UVs and its (R, R, 3) texture) seen together by each
    camera: ``cast_views`` then ``shade``."""
    corners = [m.uv.corners for m in meshes]
    return [shade(g, corners, textures) for g in cast_views(meshes, cameras, supersample=supersample)]


def _merge(meshes: list[MeshData]) -> tuple[MeshData, np.ndarray]:
    """One mesh of all of them and, per triangle, which mesh it came from."""
    if len(meshes) == 1:
        return meshes[0], np.zeros(meshes[0].triangle_count, dtype=np.int64)
    points, triangles, owner = [], [], []
    offset = 0
    for index, mesh in enumerate(meshes):
        points.append(mesh.points)
        triangles.append(mesh.triangles + offset)
        owner.append(np.full(mesh.triangle_count, index))
        offset += len(mesh.points)
    triangles = np.concatenate(triangles)
    merged = MeshData(
        prim_path="/scene",
        name="scene",
        points=np.concatenate(points),
        triangles=triangles,
        corner_face_vertex=np.zeros_like(triangles),
        triangle_face=np.arange(len(triangles)),
        face_vertex_count=0,
        up_axis=meshes[0].up_axis,
    )
    return merged, np.concatenate(owner)
