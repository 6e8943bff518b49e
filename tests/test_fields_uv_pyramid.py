"""UV pyramid: texture() agrees with forward, st orientation, and the field registry's errors."""

from __future__ import annotations

import pytest
import torch

from styletex_usd.errors import UsageError
from styletex_usd.fields.registry import build_field
from styletex_usd.fields.uv_pyramid import UVPyramidConfig, UVPyramidField


def texel_centres(r: int) -> torch.Tensor:
    c = (torch.arange(r, dtype=torch.float32) + 0.5) / r
    t, s = torch.meshgrid(1 - c, c, indexing="ij")
    return torch.stack([s, t], -1).reshape(-1, 2)


def test_texture_equals_forward_at_texel_centres():
    field = UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=32, init_noise=0.5), seed=2)
    for r in (32, 20):
        tex = field.texture(r)
        fwd = field(None, texel_centres(r)).reshape(r, r, 3)
        torch.testing.assert_close(tex, fwd.detach())


def test_texture_equals_upsampled_sum_of_levels():
    # Independent reference: F.interpolate of each level to the top resolution, summed, sigmoid.
    cfg = UVPyramidConfig(base_resolution=4, max_resolution=32, init_noise=0.5)
    field = UVPyramidField(cfg, seed=4)
    ref = sum(
        torch.nn.functional.interpolate(level.detach(), size=(32, 32), mode="bilinear", align_corners=False)
        for level in field.levels
    )
    ref = torch.sigmoid(ref[0].permute(1, 2, 0) @ field.to_rgb.t())  # parameter color basis -> RGB
    torch.testing.assert_close(field.texture(32), ref, atol=1e-5, rtol=1e-5)


def test_st_origin_is_the_bottom_left_texel():
    field = UVPyramidField(UVPyramidConfig(base_resolution=8, max_resolution=8, init_noise=0.0), seed=0)
    logits = torch.full((8, 8, 3), -6.0)
    logits[7, 0, 0] = 6.0  # red channel, last row (bottom), first column (left)
    with torch.no_grad():
        field.levels[0].copy_(torch.linalg.solve(field.to_rgb, logits.reshape(-1, 3).t()).reshape(1, 3, 8, 8))
    tex = field.texture(8)
    assert tex[7, 0, 0] > 0.99 and tex[0, 0, 0] < 0.01
    at_origin = field(None, torch.tensor([[0.5 / 8, 0.5 / 8]]))[0]
    assert at_origin[0] > 0.99 and at_origin[1] < 0.01


def test_levels_and_init_color():
    cfg = UVPyramidConfig(base_resolution=8, max_resolution=100, init_noise=0.0, init_color=(0.2, 0.5, 0.7))
    assert cfg.level_resolutions() == [8, 16, 32, 64, 100]
    tex = UVPyramidField(cfg, seed=0).texture(16)
    torch.testing.assert_close(tex[3, 5], torch.tensor([0.2, 0.5, 0.7]))


def test_st_outside_the_unit_square_wraps_like_a_repeat_texture():
    field = UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=16, init_noise=0.5), seed=1)
    uv = torch.tensor([[0.3, 0.8], [0.1, 0.45]])
    torch.testing.assert_close(field(None, uv + torch.tensor([1.0, -2.0])), field(None, uv))


def test_build_field_types_and_errors():
    assert isinstance(build_field("uv_pyramid", {"max_resolution": 64}, seed=0), UVPyramidField)
    assert build_field("hash_grid", {"levels": 2, "log2_table_size": 8}, seed=0).config.levels == 2
    with pytest.raises(UsageError, match=r"\[field\].*unknown option 'max_res'"):
        build_field("uv_pyramid", {"max_res": 64}, seed=0)
    with pytest.raises(UsageError, match=r"\[field\] type \"voxels\".*uv_pyramid, hash_grid"):
        build_field("voxels", {}, seed=0)
    with pytest.raises(UsageError, match=r"\[field\]"):
        build_field("uv_pyramid", {"interpolation": "nearest"}, seed=0)


def test_volume_levels_make_color_depend_on_position_and_defer_to_the_baker():
    cfg = UVPyramidConfig(base_resolution=4, max_resolution=8, init_noise=0.5, volume_max_resolution=8)
    field = UVPyramidField(cfg, seed=0)
    assert [v.shape[-1] for v in field.volumes] == [4, 8] and field.texture(8) is None
    uv = torch.tensor([[0.3, 0.3], [0.3, 0.3]])
    pos = torch.tensor([[-0.5, 0.2, 0.1], [0.6, -0.4, 0.3]])
    rgb = field(pos, uv)
    assert not torch.allclose(rgb[0], rgb[1])
    # Independent reference: trilinear interpolation by hand at a voxel-centre-aligned point.
    with torch.no_grad():
        for level in field.levels:
            level.zero_()
        field.volumes[1].zero_()
        field.volumes[0].zero_()
        field.volumes[0][0, :, 1, 2, 3] = torch.linalg.solve(field.to_rgb, torch.tensor([1.0, 2.0, 3.0]))
    centre = torch.tensor([[(3 + 0.5) / 4 * 2 - 1, (2 + 0.5) / 4 * 2 - 1, (1 + 0.5) / 4 * 2 - 1]])
    torch.testing.assert_close(field(centre, uv[:1]), torch.sigmoid(torch.tensor([[1.0, 2.0, 3.0]])))
    field(pos, uv).sum().backward()
    assert field.volumes[0].grad is not None


def test_chroma_scale_keeps_the_init_color_and_damps_hue_steps():
    cfg = UVPyramidConfig(
        base_resolution=4, max_resolution=4, init_noise=0.0, init_color=(0.3, 0.6, 0.2), chroma_scale=0.25
    )
    field = UVPyramidField(cfg, seed=0)
    torch.testing.assert_close(field.texture(4)[1, 2], torch.tensor([0.3, 0.6, 0.2]))
    # A unit step on each parameter axis: the grey axis moves all channels alike, chroma axes 4x less.
    grey, chroma = field.to_rgb[:, 0], field.to_rgb[:, 1]
    torch.testing.assert_close(grey, torch.full((3,), 3**-0.5))
    assert float(chroma.norm()) == pytest.approx(0.25)
