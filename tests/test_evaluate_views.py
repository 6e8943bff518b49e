"""Held-out views: never a training camera, the object framed, the texture the right way up; and
the triplanar baseline blends as a hand-made one does."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import unit_quad, uv_sphere

from benchmarks.evaluate.methods import corner_normals, triplanar, triplanar_width
from benchmarks.evaluate.views import framed_camera, held_out_cameras, render_views, scene_camera
from styletex_usd.config import RenderConfig
from styletex_usd.geometry.cameras import orbit_cameras
from styletex_usd.run import object_seed


def test_the_texture_shows_the_right_way_up():
    """Row 0 of a texture is its top (t = 1): seen from the front with Y up, the red top half of the
    texture is the top of the view."""
    quad = unit_quad()  # st (0, 0) at the bottom-left, facing +Z
    texture = np.zeros((32, 32, 3), dtype=np.float32)
    texture[:16, :, 0] = 1.0  # top rows red
    texture[16:, :, 2] = 1.0  # bottom rows blue
    texture[:, :16, 1] = 0.5  # left columns a little green
    camera = framed_camera(quad.points, np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), 35.0, 64)
    (view,) = render_views([quad], [texture], [camera])
    rows = np.nonzero(view.mask.any(axis=1))[0]
    top, bottom = view.image[rows[2]], view.image[rows[-3]]
    assert top[view.mask[rows[2]], 0].mean() > 0.9 and bottom[view.mask[rows[-3]], 2].mean() > 0.9
    cols = np.nonzero(view.mask.any(axis=0))[0]
    assert view.image[:, cols[2]][view.mask[:, cols[2]], 1].mean() > 0.4  # left is left
    assert view.image[:, cols[-3]][view.mask[:, cols[-3]], 1].mean() < 0.1


def test_held_out_cameras_are_not_training_cameras_and_frame_the_object():
    sphere = uv_sphere(with_uv=True)
    training = orbit_cameras(sphere, RenderConfig(views=8), 64, seed=object_seed(0, sphere.prim_path))
    held_out = held_out_cameras(sphere, 4, 64, seed=0)
    assert len(held_out) == 4
    for camera in held_out:
        direction = (camera.eye - camera.target) / np.linalg.norm(camera.eye - camera.target)
        for seen in training:
            other = (seen.eye - seen.target) / np.linalg.norm(seen.eye - seen.target)
            assert direction @ other < 0.999
    texture = np.full((8, 8, 3), 0.5, dtype=np.float32)
    for view in render_views([sphere], [texture], held_out, supersample=2):
        rows, cols = np.nonzero(view.mask)
        # The object fills the frame: it spans most of the view, and never touches its border.
        assert rows.max() - rows.min() > 0.85 * 64 and cols.max() - cols.min() > 0.85 * 64
        assert rows.min() > 0 and cols.min() > 0 and rows.max() < 63 and cols.max() < 63


def test_a_scene_view_shows_every_object_with_its_own_texture():
    left, right = unit_quad(offset=(-1.5, 0.0, 0.0)), unit_quad(offset=(1.5, 0.0, 0.0))
    red, blue = np.zeros((4, 4, 3), np.float32), np.zeros((4, 4, 3), np.float32)
    red[..., 0], blue[..., 2] = 1.0, 1.0
    camera = scene_camera([left, right], 64, azimuth=0.0, elevation=0.0)
    (view,) = render_views([left, right], [red, blue], [camera])
    half = view.mask[:, :32]
    assert view.image[:, :32][half, 0].mean() > 0.99 and view.image[:, 32:][view.mask[:, 32:], 2].mean() > 0.99


def test_triplanar_blends_with_fourth_power_weights():
    style = np.zeros((4, 4, 3), dtype=np.float32)
    style[..., 0] = 1.0
    points = np.zeros((3, 3))
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0] / np.sqrt(2.0)])
    colours = triplanar(points, normals, style, 1.0, "Y")
    assert np.allclose(colours, [[1.0, 0.0, 0.0]] * 3)  # the weights sum to one
    # One projection per axis: a style that differs along its width tells them apart.
    stripes = np.zeros((2, 2, 3), dtype=np.float32)
    stripes[:, 1] = 1.0  # right half white
    points = np.array([[0.0, 0.0, 0.75], [0.75, 0.0, 0.0], [0.75, 0.0, 0.75]])
    x_facing, z_facing = np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]])
    assert triplanar(points[:1], x_facing, stripes, 1.0, "Y")[0, 0] > 0.99  # sees z
    assert triplanar(points[1:2], z_facing, stripes, 1.0, "Y")[0, 0] > 0.99  # sees x
    # Between the two: the z projection (white at x = 0.75) weighs sin^4 / (cos^4 + sin^4), the x
    # projection (black at z = 0.25) the rest.
    diagonal = np.array([[np.cos(0.3), 0.0, np.sin(0.3)]])
    weights = np.abs(diagonal[0]) ** 4 / (np.abs(diagonal[0]) ** 4).sum()
    blended = triplanar(np.array([[0.75, 0.0, 0.25]]), diagonal, stripes, 1.0, "Y")[0, 0]
    assert blended == pytest.approx(weights[2], abs=1e-6)


def test_shading_normals_are_smooth_on_a_sphere_and_sharp_on_a_box():
    sphere = uv_sphere()
    normals = corner_normals(sphere)
    positions = sphere.points[sphere.triangles]
    radial = positions / np.linalg.norm(positions, axis=2, keepdims=True)
    assert np.einsum("fkd,fkd->fk", normals, radial).min() > 0.99  # the sphere's true normals
    from benchmarks.evaluate.authoring import box

    corners, _, indices, _ = box(1.0, (0.0, 0.0, 0.0))
    quads = np.array(indices).reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    from _meshes import mesh_from

    box = mesh_from(corners, tris)
    normals = np.abs(corner_normals(box))
    assert np.allclose(normals.max(axis=2), 1.0)  # every corner keeps its face's axis normal
    assert triplanar_width([box]) == pytest.approx(np.sqrt(3.0))
