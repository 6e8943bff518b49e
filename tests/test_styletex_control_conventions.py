"""Control-image conventions: BAE normal colors and near-bright depth, on analytically ray-cast shapes."""

from __future__ import annotations

import numpy as np
import torch

from styletex_usd.geometry.gbuffer import Camera
from styletex_usd.guidance.styletex.control import control_images, depth_control, normal_control


def camera(res=33) -> Camera:
    # At the origin looking down world -Z with +Y up: camera space == world space (OpenGL axes).
    return Camera(
        eye=np.zeros(3),
        target=np.array([0.0, 0.0, -1.0]),
        up=np.array([0.0, 1.0, 0.0]),
        fovy_deg=40.0,
        width=res,
        height=res,
    )


def cast_sphere(cam: Camera, centre=(0.0, 0.0, -4.0), radius=1.0):
    """Analytic ray/sphere hits -> (normal_view, depth, mask) tensors shaped like RenderedViews."""
    dirs = cam.ray_directions()
    c = np.asarray(centre)
    b = dirs @ c
    disc = b**2 - (c @ c - radius**2)
    hit = disc > 0
    dist = np.where(hit, b - np.sqrt(np.maximum(disc, 0)), 0.0)
    points = dirs * dist[..., None]
    normals = np.where(hit[..., None], (points - c) / radius, 0.0)
    depth = np.where(hit, -points[..., 2], 0.0)  # distance along the view axis (-z)
    return as_views(normals, depth, hit)


def cast_plane(cam: Camera, z=-3.0):
    dirs = cam.ray_directions()
    dist = z / dirs[..., 2]
    points = dirs * dist[..., None]
    hit = (np.abs(points[..., 0]) < 0.5) & (np.abs(points[..., 1]) < 0.5)
    normals = np.where(hit[..., None], np.array([0.0, 0.0, 1.0]), 0.0)
    depth = np.where(hit, -points[..., 2], 0.0)
    return as_views(normals, depth, hit)


def as_views(normals, depth, hit):
    n = torch.from_numpy(normals).float().permute(2, 0, 1)[None]
    d = torch.from_numpy(depth).float()[None, None]
    m = torch.from_numpy(hit).float()[None, None]
    return n, d, m


def test_plane_facing_the_camera_is_uniform_blue_and_flat():
    n, d, m = cast_plane(camera())
    normal = normal_control(n, m)
    depth = depth_control(d, m)
    fg = m[0, 0] > 0
    assert fg.sum() > 20
    for ch, want in enumerate((0.5, 0.5, 1.0)):
        torch.testing.assert_close(normal[0, ch][fg], torch.full_like(normal[0, ch][fg], want))
    values = depth[0, 0][fg]
    assert torch.allclose(values, values[0]) and values[0] > 0  # constant, and not the background


def test_sphere_left_right_top_bottom_colors_follow_bae():
    res = 65
    n, _d, m = cast_sphere(camera(res))
    img = normal_control(n, m)[0]
    mid = res // 2
    cols = torch.nonzero(m[0, 0, mid] > 0).flatten()
    rows = torch.nonzero(m[0, 0, :, mid] > 0).flatten()
    left, right = img[:, mid, cols.min()], img[:, mid, cols.max()]
    top, bottom = img[:, rows.min(), mid], img[:, rows.max(), mid]
    centre = img[:, mid, mid]
    # left limb faces screen-left: red high; right limb: red low ("red is left").
    assert left[0] > 0.85 and right[0] < 0.15
    assert abs(left[1] - 0.5) < 0.1 and abs(right[1] - 0.5) < 0.1
    # top faces up: green high ("green is top"); bottom: green low.
    assert top[1] > 0.85 and bottom[1] < 0.15
    # centre faces the camera: blue ("blue is front").
    torch.testing.assert_close(centre, torch.tensor([0.5, 0.5, 1.0]), atol=0.02, rtol=0)
    # background color
    torch.testing.assert_close(img[:, 0, 0], torch.tensor([0.5, 0.5, 1.0]))


def test_sphere_depth_is_near_bright_far_dark_background_zero():
    res = 65
    _n, d, m = cast_sphere(camera(res))
    depth = depth_control(d, m)[0]
    mid = res // 2
    fg = m[0, 0] > 0
    assert depth.shape == (3, res, res)
    torch.testing.assert_close(depth[0], depth[1])
    torch.testing.assert_close(depth[0], depth[2])
    assert depth[0, mid, mid] == torch.max(depth[0][fg]) == 1.0  # nearest point
    assert depth[0][fg].min() == 0.0  # farthest visible point (the limb)
    assert torch.all(depth[:, ~fg] == 0.0)
    # against the independent normalisation: (far - d) / (far - near) over the foreground
    dd = d[0, 0][fg]
    ref = (dd.max() - dd) / (dd.max() - dd.min())
    torch.testing.assert_close(depth[0][fg], ref)


def test_resized_to_render_resolution_in_unit_range():
    n, d, m = cast_sphere(camera(33))
    out = control_images(n, d, m, 64)
    for img in (out.normal, out.depth):
        assert img.shape == (1, 3, 64, 64)
        assert img.min() >= 0 and img.max() <= 1
    same = control_images(n, d, m, 33)
    torch.testing.assert_close(same.normal, normal_control(n, m))


def test_per_view_normalisation_in_a_batch():
    _n1, d1, m1 = cast_sphere(camera(33), centre=(0, 0, -4))
    _n2, d2, m2 = cast_sphere(camera(33), centre=(0, 0, -8))
    depth = depth_control(torch.cat([d1, d2]), torch.cat([m1, m2]))
    # each view reaches 1 at its own nearest point, however far the object is
    assert depth[0].max() == 1.0 and depth[1].max() == 1.0
