"""Baking: conservative coverage, padded gutters, analytic surface fields, UV-space fields, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _meshes import unit_quad, uv_sphere

from styletex_usd.bake import bake_texture, normalize_positions, sample_texture
from styletex_usd.fields.base import TextureField
from styletex_usd.uv_raster import pad_gutters, rasterize_uv, to_texel_space


class PositionField(TextureField):
    """color = (p + 1) / 2 of the normalised position: an analytic surface field."""

    def forward(self, positions, uv):
        return (positions + 1.0) / 2.0


class ImageField(TextureField):
    needs_uv = True

    def __init__(self, image):
        super().__init__()
        self.image = torch.as_tensor(image)

    def forward(self, positions, uv):
        return sample_texture(self.image, uv)

    def texture(self, resolution):
        return self.image


class CountingField(PositionField):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def forward(self, positions, uv):
        self.calls += 1
        assert not torch.is_grad_enabled()
        return super().forward(positions, uv)


@pytest.fixture(scope="module")
def sphere():
    return uv_sphere(10, 20, with_uv=True)


def _random_surface_points(mesh, per_triangle, rng):
    f = mesh.triangle_count
    w = rng.dirichlet([1.0, 1.0, 1.0], size=(f, per_triangle))  # (F, K, 3)
    st = np.einsum("fkc,fcd->fkd", w, mesh.uv.corners.astype(np.float64)).reshape(-1, 2)
    pts = np.einsum("fkc,fcd->fkd", w, mesh.points[mesh.triangles]).reshape(-1, 3)
    return st, pts


def test_conservative_coverage_every_bilinear_tap_is_written(sphere):
    res = 64
    raster = rasterize_uv(sphere.uv.corners, res)
    rng = np.random.default_rng(1)
    st, _ = _random_surface_points(sphere, 64, rng)
    # Add the exact corners and edge midpoints: the hardest places.
    corners = sphere.uv.corners.reshape(-1, 2).astype(np.float64)
    mids = ((sphere.uv.corners + np.roll(sphere.uv.corners, 1, axis=1)) / 2).reshape(-1, 2)
    st = np.concatenate([st, corners, mids])
    x = st[:, 0] * res - 0.5
    y = (1.0 - st[:, 1]) * res - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    for dy in (0, 1):
        for dx in (0, 1):
            weight = np.abs((1 - dx) - (x - x0)) * np.abs((1 - dy) - (y - y0))
            taps = weight > 0
            rows, cols = (y0 + dy)[taps] % res, (x0 + dx)[taps] % res
            assert raster.covered[rows, cols].all()
    # ...yet it is not the whole texture (xatlas leaves gutters).
    assert 0.3 < raster.covered.mean() < 0.98


def test_covered_texels_hold_the_field_at_the_nearest_surface_point(sphere):
    res = 128
    tex = bake_texture(PositionField(), sphere, res, padding=0)
    raster = rasterize_uv(sphere.uv.corners, res)
    # Texels whose centre is inside a triangle: the value is exactly the field there.
    inside = raster.inside
    tri = raster.triangle[inside]
    b = raster.barycentric[inside].astype(np.float64)
    w = np.stack([1 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]], axis=-1)
    pts = np.einsum("nc,ncd->nd", w, sphere.points[sphere.triangles[tri]])
    expected = np.clip((normalize_positions(sphere, pts) + 1) / 2, 0, 1)
    np.testing.assert_allclose(tex[inside], expected, atol=1e-5)
    # And those barycentrics really reproduce the texel centre's st (independent check).
    rows, cols = np.nonzero(inside)
    centre_st = np.stack([(cols + 0.5) / res, 1 - (rows + 0.5) / res], axis=-1)
    st = np.einsum("nc,ncd->nd", w, sphere.uv.corners[tri].astype(np.float64))
    np.testing.assert_allclose(st, centre_st, atol=1e-5)


def test_bilinear_lookups_on_the_surface_match_the_field(sphere):
    """What a renderer sees: the baked texture, sampled at random surface points, is close to the
    field there (no black or foreign texels bleeding in at seams)."""
    res = 256
    tex = bake_texture(PositionField(), sphere, res, padding=4)
    st, pts = _random_surface_points(sphere, 16, np.random.default_rng(2))
    got = sample_texture(tex, st)
    want = (normalize_positions(sphere, pts) + 1) / 2
    err = np.abs(got - want).max(axis=1)
    # A texel spans ~1/50 of the radius here; the field's slope is 1/2 per radius unit.
    assert np.percentile(err, 99) < 0.03 and err.max() < 0.08


def test_padding_fills_gutters_with_the_nearest_island_color(sphere):
    res, padding = 64, 3
    tex = bake_texture(
        ImageField(torch.rand(res, res, 3, generator=torch.Generator().manual_seed(0))), sphere, res, padding
    )
    raster = rasterize_uv(sphere.uv.corners, res)
    covered = raster.covered
    from scipy.ndimage import distance_transform_edt

    dist, (rr, cc) = distance_transform_edt(~covered, return_indices=True)
    near = ~covered & (dist <= padding)
    np.testing.assert_array_equal(tex[near], tex[rr[near], cc[near]])
    assert np.isfinite(tex).all() and tex.min() >= 0 and tex.max() <= 1
    # Beyond the padding the texture is still filled (push-pull), not left black.
    far = ~covered & (dist > padding)
    if far.any():
        assert (tex[far].sum(axis=1) > 0).all()


def test_uv_space_field_image_is_used_directly_on_covered_texels():
    quad = unit_quad()
    res = 32
    image = torch.rand(res, res, 3, generator=torch.Generator().manual_seed(1))
    tex = bake_texture(ImageField(image), quad, res, padding=2)
    # The quad's UVs cover the whole square: every texel is the field's own texel.
    np.testing.assert_array_equal(tex, image.numpy())


def test_bake_is_deterministic_and_queries_without_grad(sphere):
    field = CountingField()
    a = bake_texture(field, sphere, 64, 2)
    b = bake_texture(field, sphere, 64, 2)
    assert field.calls >= 2
    assert a.shape == (64, 64, 3) and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)


def test_orientation_top_of_image_is_high_t():
    """Row 0 is t = 1: a field red where st's t > 0.75 bakes red into the top rows."""

    class TopRed(TextureField):
        def forward(self, positions, uv):
            red = (uv[:, 1:2] > 0.75).float()
            return torch.cat([red, torch.zeros_like(red), 1 - red], dim=1)

    tex = bake_texture(TopRed(), unit_quad(), 16, 0)
    assert (tex[:4, :, 0] == 1).all() and (tex[4:, :, 0] == 0).all()


def test_pad_gutters_with_nothing_covered_is_grey():
    out = pad_gutters(np.zeros((4, 4, 3), np.float32), np.zeros((4, 4), bool), 2)
    assert (out == 0.5).all()


def test_rasterizer_texel_space_convention():
    # st (0, 1) is the top-left corner of texel (0, 0): its centre sits at (X, Y) = (0, 0).
    pts = to_texel_space(np.array([[0.5 / 8, 1 - 0.5 / 8]]), 8)
    np.testing.assert_allclose(pts, [[0.0, 0.0]])


def test_sample_texture_matches_grid_sample_inside_and_is_differentiable():
    g = torch.Generator().manual_seed(3)
    tex = torch.rand(8, 12, 3, generator=g, requires_grad=True)
    uv = torch.rand(500, 2, generator=g) * 0.8 + 0.1
    ours = sample_texture(tex, uv)
    grid = torch.stack([2 * uv[:, 0] - 1, 1 - 2 * uv[:, 1]], dim=-1)[None, None]
    ref = torch.nn.functional.grid_sample(tex.permute(2, 0, 1)[None], grid, align_corners=False)
    torch.testing.assert_close(ours, ref[0, :, 0].T)
    ours.sum().backward()
    assert tex.grad is not None and tex.grad.sum().item() == pytest.approx(500 * 3, rel=1e-5)
    # Clamp mode equals grid_sample's border padding everywhere.
    uv_out = torch.rand(300, 2, generator=g) * 1.6 - 0.3
    grid = torch.stack([2 * uv_out[:, 0] - 1, 1 - 2 * uv_out[:, 1]], dim=-1)[None, None]
    ref = torch.nn.functional.grid_sample(
        tex.detach().permute(2, 0, 1)[None], grid, align_corners=False, padding_mode="border"
    )
    torch.testing.assert_close(sample_texture(tex.detach(), uv_out, wrap="clamp"), ref[0, :, 0].T)
    # Repeat mode is periodic.
    torch.testing.assert_close(
        sample_texture(tex.detach(), uv_out), sample_texture(tex.detach(), uv_out + 1.0), atol=1e-5, rtol=0
    )


def test_normalize_positions_unit_ball_numpy_and_torch(sphere):
    p = normalize_positions(sphere, sphere.points)
    assert p.dtype == np.float32
    assert np.linalg.norm(p, axis=1).max() == pytest.approx(1.0, abs=1e-6)
    t = normalize_positions(sphere, torch.from_numpy(sphere.points.astype(np.float32)))
    np.testing.assert_allclose(t.numpy(), p, atol=1e-6)
