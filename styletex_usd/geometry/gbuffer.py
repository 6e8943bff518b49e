"""Cameras and per-view G-buffers.

Geometry is fixed while a texture is optimised, so every view's surface samples are ray-cast once
and reused at every iteration; rendering a view is then only a lookup of the texture field.

Conventions (stated once, used everywhere):
- Camera space is OpenGL/USD's: right-handed, the camera looks down -Z, +Y is up, +X is right.
- Image rows go top to bottom: pixel (row 0, col 0) is the top-left of the picture.
- ``depth`` is the positive distance along the viewing axis (-z in camera space), 0 on background.
- ``normal_view`` is the unit surface normal in camera space, turned to face the camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    eye: np.ndarray  # (3,) world space
    target: np.ndarray  # (3,)
    up: np.ndarray  # (3,) world up (the stage's upAxis)
    fovy_deg: float
    width: int
    height: int

    def world_to_camera(self) -> np.ndarray:
        """4x4 matrix taking world points (column vectors) to camera space."""
        forward = self.target - self.eye
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        if np.linalg.norm(right) < 1e-8:  # looking straight along up: pick any right vector
            right = np.cross(forward, np.array([1.0, 0.0, 0.0]))
            if np.linalg.norm(right) < 1e-8:
                right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
        right = right / np.linalg.norm(right)
        true_up = np.cross(right, forward)
        rot = np.stack([right, true_up, -forward])  # rows: camera axes in world space
        mat = np.eye(4)
        mat[:3, :3] = rot
        mat[:3, 3] = -rot @ self.eye
        return mat

    def ray_directions(self) -> np.ndarray:
        """(H, W, 3) unit world-space directions through pixel centres."""
        aspect = self.width / self.height
        tan_half = np.tan(np.radians(self.fovy_deg) / 2.0)
        cols = (np.arange(self.width) + 0.5) / self.width * 2.0 - 1.0
        rows = 1.0 - (np.arange(self.height) + 0.5) / self.height * 2.0
        x = cols[None, :] * tan_half * aspect
        y = rows[:, None] * tan_half
        dirs_cam = np.stack(np.broadcast_arrays(x, y, -np.ones_like(x * y)), axis=-1)
        cam_to_world = np.linalg.inv(self.world_to_camera())[:3, :3]
        dirs = dirs_cam @ cam_to_world.T
        return dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)


@dataclass
class GBuffer:
    """What one view sees of a mesh. Arrays are (H, W, ...) numpy, background where ``mask`` is 0."""

    camera: Camera
    mask: np.ndarray  # (H, W) bool
    triangle: np.ndarray  # (H, W) int64, -1 on background
    barycentric: np.ndarray  # (H, W, 2) float32 (u, v) of the hit in its triangle
    position: np.ndarray  # (H, W, 3) float32 world space
    normal_world: np.ndarray  # (H, W, 3) float32, facing the camera
    normal_view: np.ndarray  # (H, W, 3) float32, camera space, facing the camera
    depth: np.ndarray  # (H, W) float32
    uv: np.ndarray | None  # (H, W, 2) float32 USD st, or None when the mesh has no UVs yet

    @property
    def resolution(self) -> tuple[int, int]:
        return self.mask.shape[0], self.mask.shape[1]
