"""Ray-cast G-buffers checked against hand computations on analytic meshes."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _meshes import mesh_from, unit_quad, uv_sphere

from styletex_usd.bake import sample_texture
from styletex_usd.geometry.gbuffer import Camera
from styletex_usd.geometry.raycast import RayCaster, cast_gbuffers


def front_camera(distance=4.0, size=64, fovy=40.0, offset=(0.0, 0.0, 0.0)):
    offset = np.asarray(offset, dtype=np.float64)
    return Camera(
        eye=offset + [0.0, 0.0, distance],
        target=offset.copy(),
        up=np.array([0.0, 1.0, 0.0]),
        fovy_deg=fovy,
        width=size,
        height=size,
    )


def test_quad_facing_camera_matches_hand_computation():
    cam = front_camera(distance=4.0, size=64, fovy=40.0)
    (g,) = cast_gbuffers(unit_quad(), [cam])
    # The quad spans |x|,|y| <= 1 at distance 4: pixels whose ray hits inside it are foreground.
    dirs = cam.ray_directions()
    t = 4.0 / -dirs[..., 2]
    hit_xy = dirs[..., :2] * t[..., None]
    expected = (np.abs(hit_xy) < 1.0).all(axis=-1)
    inner = (np.abs(hit_xy) < 0.98).all(axis=-1) | ~(np.abs(hit_xy) < 1.02).all(axis=-1)
    assert np.array_equal(g.mask[inner], expected[inner])  # edges within 2% may go either way
    # Depth is the distance along the view axis: 4 everywhere on a plane facing the camera
    # (the ray length would grow towards the corners).
    np.testing.assert_allclose(g.depth[g.mask], 4.0, atol=1e-5)
    assert (g.depth[~g.mask] == 0).all()
    assert np.abs(g.normal_view[g.mask] - np.array([0.0, 0.0, 1.0])).max() <= 1e-6
    assert np.abs(g.normal_world[g.mask] - np.array([0.0, 0.0, 1.0])).max() <= 1e-6
    np.testing.assert_allclose(g.position[g.mask][:, :2], hit_xy[g.mask], atol=1e-5)
    np.testing.assert_allclose(g.position[g.mask][:, 2], 0.0, atol=1e-6)
    assert (g.triangle[~g.mask] == -1).all() and set(np.unique(g.triangle[g.mask])) == {0, 1}


def test_normals_flip_to_face_the_camera_from_behind():
    cam = Camera(
        eye=np.array([0.0, 0.0, -4.0]),
        target=np.zeros(3),
        up=np.array([0.0, 1.0, 0.0]),
        fovy_deg=40.0,
        width=32,
        height=32,
    )
    (g,) = cast_gbuffers(unit_quad(), [cam])
    assert g.mask.any()
    assert np.abs(g.normal_world[g.mask] - np.array([0.0, 0.0, -1.0])).max() <= 1e-6
    assert np.abs(g.normal_view[g.mask] - np.array([0.0, 0.0, 1.0])).max() <= 1e-6


def test_barycentric_convention_u_weighs_corner1_v_corner2():
    pts = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    mesh = mesh_from(pts, [[0, 1, 2]])
    caster = RayCaster(mesh)
    rng = np.random.default_rng(0)
    w = rng.dirichlet([1.0, 1.0, 1.0], size=200)
    targets = w @ pts
    origins = targets + [0.0, 0.0, 3.0]
    prim, bary = caster.intersect(origins, np.tile([0.0, 0.0, -1.0], (200, 1)))
    assert (prim == 0).all()
    np.testing.assert_allclose(bary, w[:, 1:], atol=1e-5)


def test_uv_interpolation_matches_the_analytic_plane():
    cam = front_camera(distance=3.0, size=48, fovy=50.0)
    (g,) = cast_gbuffers(unit_quad(), [cam])
    pos = g.position[g.mask]
    expected = (pos[:, :2] + 1.0) / 2.0  # st = ((x + 1) / 2, (y + 1) / 2)
    np.testing.assert_allclose(g.uv[g.mask], expected, atol=1e-5)


def test_no_uv_gives_none():
    (g,) = cast_gbuffers(unit_quad(with_uv=False), [front_camera()])
    assert g.uv is None


def test_sphere_depth_is_smallest_at_the_centre_pixel():
    size = 65
    cam = front_camera(distance=5.0, size=size, fovy=40.0)
    (g,) = cast_gbuffers(uv_sphere(32, 64), [cam])
    centre = (size // 2, size // 2)
    assert g.mask[centre]
    fg = g.depth[g.mask]
    assert g.depth[centre] == pytest.approx(fg.min(), abs=1e-6)
    # A faceted sphere of radius 1: the nearest surface is within the chord sag of 5 - 1.
    assert 4.0 - 1e-6 <= g.depth[centre] <= 4.0 + 0.01
    # Camera-space normals of a sphere point back at the camera at the centre.
    assert g.normal_view[centre][2] > 0.99


def test_far_from_origin_keeps_precision():
    offset = (1.0e6, -2.0e6, 3.0e5)
    cam = front_camera(distance=3.0, size=32, fovy=50.0, offset=offset)
    (g,) = cast_gbuffers(unit_quad(offset=offset), [cam])
    assert g.mask.sum() > 100
    np.testing.assert_allclose(g.depth[g.mask], 3.0, atol=1e-4)
    # UVs come from the barycentrics, not from the (float32) world position: exact to float32.
    dirs = cam.ray_directions()[g.mask]
    rel_xy = dirs[:, :2] * (3.0 / -dirs[:, 2:3])
    np.testing.assert_allclose(g.uv[g.mask], (rel_xy + 1.0) / 2.0, atol=1e-4)


def test_texture_orientation_top_left_texel_lands_top_left():
    """A red top-left texel block must appear at the quad's world top-left (USD st, row 0 = top)."""
    res = 16
    texture = np.full((res, res, 3), 0.5, dtype=np.float32)
    texture[:4, :4] = [1.0, 0.0, 0.0]  # rows 0..3 = the top of the image (t near 1), cols 0..3 = left
    size = 64
    cam = front_camera(distance=3.0, size=size, fovy=50.0)
    (g,) = cast_gbuffers(unit_quad(), [cam])

    def pixel_nearest(x, y):
        d = np.linalg.norm(g.position[..., :2] - [x, y], axis=-1) + np.where(g.mask, 0.0, 1e9)
        return np.unravel_index(np.argmin(d), d.shape)

    top_left = pixel_nearest(-0.8, 0.8)  # world top-left seen from +Z with +Y up
    bottom_right = pixel_nearest(0.8, -0.8)
    assert top_left[0] < size // 2 and top_left[1] < size // 2  # and it is the image's top-left
    colors = sample_texture(torch.from_numpy(texture), torch.from_numpy(g.uv)).numpy()
    np.testing.assert_allclose(colors[top_left], [1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(colors[bottom_right], [0.5, 0.5, 0.5], atol=1e-6)
    # The same lookup through grid_sample (what a UV-space field may use) agrees.
    grid = torch.from_numpy(np.stack([2 * g.uv[..., 0] - 1, 1 - 2 * g.uv[..., 1]], axis=-1))[None]
    img = torch.from_numpy(texture).permute(2, 0, 1)[None]
    ref = (
        torch.nn.functional.grid_sample(img, grid, mode="bilinear", align_corners=False, padding_mode="border")[0]
        .permute(1, 2, 0)
        .numpy()
    )
    # (Away from the image border, where "repeat" and grid_sample's "border" differ by design.)
    interior = g.mask & (np.abs(g.uv - 0.5) < 0.5 - 0.5 / res).all(axis=-1)
    assert interior.sum() > 1000
    np.testing.assert_allclose(colors[interior], ref[interior], atol=1e-5)
