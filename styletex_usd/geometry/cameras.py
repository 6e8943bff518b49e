"""Cameras orbiting an object's bounding sphere.

Views are spread so that a few of them see the whole object: azimuths evenly over 360 degrees (one
seeded random offset), elevations stratified over ``render_cfg.elevation_deg`` in a seeded random
order (so elevation does not follow azimuth), fovy drawn within ``render_cfg.fovy_deg``. The camera
distance makes the bounding sphere just fill the view: ``radius / sin(fovy / 2) * distance_factor``.

Both sides of flat objects: the default elevation range (-20..45 degrees) looks at a horizontal plate
from below as well as above, and a full azimuth circle sees both faces of a vertical one; nothing
else is done for double-sided meshes. The highest stratum always holds a view (the top of the range),
so some view looks down at the object.
"""

from __future__ import annotations

import numpy as np

from ..config import RenderConfig
from ..datatypes import MeshData
from .gbuffer import Camera


def up_vector(up_axis: str) -> np.ndarray:
    if up_axis.upper() == "Z":
        return np.array([0.0, 0.0, 1.0])
    return np.array([0.0, 1.0, 0.0])


def orbit_direction(azimuth_deg: float, elevation_deg: float, up_axis: str) -> np.ndarray:
    """Unit vector from the centre to the eye. Azimuth 0 is the stage's front (+Z for Y-up, -Y for
    Z-up, as cameras conventionally face those stages), turning counter-clockwise seen from above."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    horizontal, vertical = np.cos(el), np.sin(el)
    if up_axis.upper() == "Z":
        return np.array([horizontal * np.sin(az), -horizontal * np.cos(az), vertical])
    return np.array([horizontal * np.sin(az), vertical, horizontal * np.cos(az)])


def camera_distance(radius: float, fovy_deg: float, distance_factor: float) -> float:
    """Distance at which a sphere of ``radius`` is tangent to the vertical field of view."""
    return radius / np.sin(np.radians(fovy_deg) / 2.0) * distance_factor


def orbit_cameras(mesh: MeshData, render_cfg: RenderConfig, resolution: int, *, seed: int) -> list[Camera]:
    """``render_cfg.views`` square cameras of ``resolution`` pixels around the mesh; same seed, same
    cameras."""
    count = int(render_cfg.views)
    if count <= 0:
        return []
    rng = np.random.default_rng(seed)
    centre, radius = mesh.bounding_sphere()
    radius = max(radius, 1e-9)
    up = up_vector(mesh.up_axis)

    azimuths = (rng.uniform(0.0, 360.0 / count) + 360.0 * np.arange(count) / count) % 360.0
    el_lo, el_hi = sorted(float(e) for e in render_cfg.elevation_deg)
    strata = rng.permutation(count)
    jitter = rng.uniform(0.0, 1.0, size=count)
    elevations = el_lo + (el_hi - el_lo) * (strata + jitter) / count
    fov_lo, fov_hi = sorted(float(f) for f in render_cfg.fovy_deg)
    fovys = rng.uniform(fov_lo, fov_hi, size=count) if fov_hi > fov_lo else np.full(count, fov_lo)

    cameras = []
    for az, el, fovy in zip(azimuths, elevations, fovys, strict=True):
        distance = camera_distance(radius, float(fovy), render_cfg.distance_factor)
        eye = centre + distance * orbit_direction(float(az), float(el), mesh.up_axis)
        cameras.append(
            Camera(
                eye=eye,
                target=np.array(centre, dtype=np.float64),
                up=up,
                fovy_deg=float(fovy),
                width=int(resolution),
                height=int(resolution),
            )
        )
    return cameras
