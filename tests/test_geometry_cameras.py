"""Orbit cameras: deterministic, around the bounding sphere, respecting the stage up axis."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import unit_quad, uv_sphere

from styletex_usd.config import RenderConfig
from styletex_usd.geometry.cameras import orbit_cameras
from styletex_usd.geometry.raycast import cast_gbuffers


def _angles(cam, centre, up):
    d = (cam.eye - centre) / np.linalg.norm(cam.eye - centre)
    elevation = np.degrees(np.arcsin(np.clip(d @ up, -1, 1)))
    return elevation


@pytest.mark.parametrize("up_axis", ["Y", "Z"])
def test_cameras_orbit_the_bounding_sphere(up_axis):
    mesh = uv_sphere(8, 16, radius=2.0)
    mesh.points = mesh.points + [5.0, -3.0, 1.0]
    mesh.up_axis = up_axis
    cfg = RenderConfig(views=12, fovy_deg=(25.0, 45.0), elevation_deg=(-20.0, 45.0), distance_factor=1.0)
    cams = orbit_cameras(mesh, cfg, 64, seed=3)
    centre, radius = mesh.bounding_sphere()
    up = np.array([0, 1, 0]) if up_axis == "Y" else np.array([0, 0, 1])
    assert len(cams) == 12
    elevations = []
    for cam in cams:
        assert cam.width == cam.height == 64
        assert np.allclose(cam.target, centre) and np.array_equal(cam.up, up)
        assert 25.0 <= cam.fovy_deg <= 45.0
        # The sphere just fills the view: distance * sin(fovy / 2) == radius.
        dist = np.linalg.norm(cam.eye - centre)
        assert dist * np.sin(np.radians(cam.fovy_deg) / 2) == pytest.approx(radius, rel=1e-9)
        elevations.append(_angles(cam, centre, up))
    elevations = np.array(elevations)
    assert elevations.min() >= -20.0 - 1e-9 and elevations.max() <= 45.0 + 1e-9
    # Stratified: one view in each of the 12 elevation bands, so one looks down from near the top.
    bands = np.floor((elevations + 20.0) / (65.0 / 12)).astype(int)
    assert sorted(bands.tolist()) == list(range(12))
    # Azimuths evenly spaced: consecutive horizontal directions 30 degrees apart.
    horiz = []
    for cam in cams:
        d = cam.eye - centre
        d = d - (d @ up) * up
        horiz.append(d / np.linalg.norm(d))
    for a, b in zip(horiz, horiz[1:] + horiz[:1], strict=True):
        assert np.degrees(np.arccos(np.clip(a @ b, -1, 1))) == pytest.approx(30.0, abs=1e-6)


def test_same_seed_same_cameras_other_seed_other_cameras():
    mesh = unit_quad()
    cfg = RenderConfig(views=6)
    a = orbit_cameras(mesh, cfg, 32, seed=7)
    b = orbit_cameras(mesh, cfg, 32, seed=7)
    c = orbit_cameras(mesh, cfg, 32, seed=8)
    assert all(np.array_equal(x.eye, y.eye) and x.fovy_deg == y.fovy_deg for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x.eye, y.eye) for x, y in zip(a, c, strict=True))


def test_every_view_sees_the_object_and_it_fills_the_frame():
    mesh = uv_sphere(12, 24)
    cams = orbit_cameras(mesh, RenderConfig(views=8), 48, seed=0)
    for g in cast_gbuffers(mesh, cams):
        rows, _cols = np.nonzero(g.mask)
        # Tangent to the vertical field of view: the object spans (almost) the whole height.
        assert rows.max() - rows.min() >= 48 * 0.8


def test_zero_views_and_single_fov():
    mesh = unit_quad()
    assert orbit_cameras(mesh, RenderConfig(views=0), 32, seed=0) == []
    cams = orbit_cameras(mesh, RenderConfig(views=3, fovy_deg=(30.0, 30.0)), 32, seed=0)
    assert {c.fovy_deg for c in cams} == {30.0}
