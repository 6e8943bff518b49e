"""render_views: the field is queried at foreground pixels only and scattered over the background."""

from __future__ import annotations

import torch
from _analytic_views import sphere_views

from styletex_usd.fields.uv_pyramid import UVPyramidConfig, UVPyramidField
from styletex_usd.render import ViewBank, render_views


class CountingField(UVPyramidField):
    def forward(self, positions, uv):
        self.calls += uv.shape[0]
        return super().forward(positions, uv)


def test_views_hold_the_field_on_foreground_and_background_elsewhere():
    mesh, gbs = sphere_views(count=3, resolution=24)
    field = CountingField(UVPyramidConfig(base_resolution=4, max_resolution=16, init_noise=0.5), seed=0)
    bank = ViewBank.from_gbuffers(gbs, mesh)
    field.calls = 0
    views = render_views(field, bank, [2, 0], background=0.25)
    assert views.rgb.shape == (2, 3, 24, 24)
    assert field.calls == int(gbs[2].mask.sum() + gbs[0].mask.sum())
    for b, i in enumerate([2, 0]):
        m = torch.from_numpy(gbs[i].mask)
        expected = field(None, torch.from_numpy(gbs[i].uv[gbs[i].mask])).detach()
        torch.testing.assert_close(views.rgb[b].permute(1, 2, 0)[m], expected)
        assert bool((views.rgb[b][:, ~m] == 0.25).all())
        assert torch.equal(views.mask[b, 0].bool(), m)
        torch.testing.assert_close(views.depth[b, 0], torch.from_numpy(gbs[i].depth))


def test_positions_are_normalised_to_the_bounding_sphere():
    mesh, gbs = sphere_views(count=1, resolution=16)
    bank = ViewBank.from_gbuffers(gbs, mesh)
    centre, radius = mesh.bounding_sphere()
    expected = (gbs[0].position[gbs[0].mask] - centre) / radius
    torch.testing.assert_close(bank.positions, torch.tensor(expected, dtype=torch.float32))


def test_rendering_is_differentiable():
    mesh, gbs = sphere_views(count=2, resolution=16)
    field = UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=8), seed=0)
    views = render_views(field, ViewBank.from_gbuffers(gbs, mesh), [1], 1.0)
    views.rgb.mean().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in field.parameters())
