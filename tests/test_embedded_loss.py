"""The embedded weights-free style loss: ~0 on the style's own distribution, large on flat grey,
foreground-only, and it pulls an optimised image's palette towards the style's."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _procedural_styles import as_reference, ink_strokes, mosaic

from styletex_usd.config import PipelineConfig
from styletex_usd.errors import UsageError
from styletex_usd.fields.uv_pyramid import UVPyramidConfig, UVPyramidField
from styletex_usd.guidance.base import ObjectPrompts, RenderedViews
from styletex_usd.guidance.embedded import EmbeddedConfig, EmbeddedGuidance
from styletex_usd.guidance.registry import build_guidance

PROMPTS = ObjectPrompts("thing", "a thing, ink style", "")
SMALL = EmbeddedConfig(
    render_resolution=64, levels=3, patches=1024, style_patches=4096, directions=32, color_samples=2048
)


def encoded(image, config=SMALL, seed=0):
    g = EmbeddedGuidance(config)
    feature = g.encode_style(as_reference(image))
    g.start_object(PROMPTS, feature, seed=seed)
    return g, feature


def to_views(image: np.ndarray, mask: np.ndarray | None = None) -> RenderedViews:
    rgb = torch.tensor(image, dtype=torch.float32).permute(2, 0, 1)[None]
    m = torch.ones_like(rgb[:, :1]) if mask is None else torch.tensor(mask, dtype=torch.float32)[None, None]
    return RenderedViews(rgb=rgb, mask=m, depth=m.clone(), normal_view=torch.zeros_like(rgb))


def color_histogram_distance(a: np.ndarray, b: np.ndarray, bins: int = 4) -> float:
    """Independent palette measures: L1 distance of coarse 3-D color histograms plus the per-channel
    1-D Wasserstein distances (scipy), which see the histogram's shape, not only its mean."""
    from scipy.stats import wasserstein_distance

    ha = np.histogramdd(a.reshape(-1, 3), bins=bins, range=[(0, 1)] * 3)[0].ravel()
    hb = np.histogramdd(b.reshape(-1, 3), bins=bins, range=[(0, 1)] * 3)[0].ravel()
    l1 = float(np.abs(ha / ha.sum() - hb / hb.sum()).sum())
    w1 = sum(wasserstein_distance(a[..., c].ravel(), b[..., c].ravel()) for c in range(3))
    return l1 + 4.0 * w1


def test_style_against_itself_is_near_zero_and_flat_grey_is_far():
    style = ink_strokes(64, seed=1)
    g, _ = encoded(style)
    same = float(g.step(to_views(style), 0, 1).loss)
    grey = float(g.step(to_views(np.full_like(style, 0.5)), 0, 1).loss)
    assert grey > 20 * same and grey > 0.01


def test_a_different_crop_of_the_same_style_scores_close_to_the_style():
    big = mosaic(128, tile=8, seed=2)
    g, _ = encoded(big[:, :64].copy(), EmbeddedConfig(**{**SMALL.__dict__, "style_scale": 1.0}))
    other_crop = float(g.step(to_views(big[:64, 64:]), 0, 1).loss)
    ink = float(g.step(to_views(ink_strokes(64)), 0, 1).loss)
    assert ink > 5 * other_crop


def test_only_foreground_counts():
    style = mosaic(64, tile=8)
    g, _ = encoded(style)
    mask = np.zeros((64, 64))
    mask[8:56, 8:56] = 1
    view = ink_strokes(64)
    outside_changed = view.copy()
    outside_changed[mask == 0] = [1.0, 0.0, 1.0]
    a = g.loss(to_views(view, mask).rgb, to_views(view, mask).mask, g._object.style, torch.Generator().manual_seed(3))[
        0
    ]
    b = g.loss(
        to_views(outside_changed, mask).rgb,
        to_views(outside_changed, mask).mask,
        g._object.style,
        torch.Generator().manual_seed(3),
    )[0]
    assert float(a) == pytest.approx(float(b), rel=1e-6)


def test_empty_foreground_gives_a_zero_loss_with_a_graph():
    g, _ = encoded(mosaic(64))
    rgb = torch.full((1, 3, 64, 64), 0.5, requires_grad=True)
    step = g.step(
        RenderedViews(
            rgb=rgb,
            mask=torch.zeros(1, 1, 64, 64),
            depth=torch.zeros(1, 1, 64, 64),
            normal_view=torch.zeros(1, 3, 64, 64),
        ),
        0,
        1,
    )
    assert float(step.loss.detach()) == 0.0
    step.loss.backward()


def optimise_2d(style, steps, seed=0):
    g, feature = encoded(style, seed=seed)
    field = UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=64), seed=seed)
    r = 64
    c = (torch.arange(r) + 0.5) / r
    t, s = torch.meshgrid(1 - c, c, indexing="ij")
    uv = torch.stack([s, t], -1).reshape(-1, 2)
    opt = torch.optim.Adam(field.parameters(), lr=0.05)
    fixed = torch.Generator().manual_seed(99)  # the same projections before/after for the comparison
    init = field(None, uv).t().reshape(1, 3, r, r).detach()
    before = float(g.loss(init, None, feature, torch.Generator().manual_seed(99))[0])
    for i in range(steps):
        img = field(None, uv).t().reshape(1, 3, r, r)
        loss = g.step(to_views_t(img), i, steps).loss
        opt.zero_grad()
        loss.backward()
        opt.step()
    final = field(None, uv).t().reshape(1, 3, r, r).detach()
    after = float(g.loss(final, None, feature, fixed)[0])
    return init[0].permute(1, 2, 0).numpy(), final[0].permute(1, 2, 0).numpy(), before, after


def to_views_t(img):
    m = torch.ones_like(img[:, :1])
    return RenderedViews(rgb=img, mask=m, depth=m, normal_view=torch.zeros_like(img))


@pytest.fixture(scope="module")
def optimised_mosaic():
    style = mosaic(64, tile=8, seed=4)
    return (style, *optimise_2d(style, 40))


def test_optimising_a_uv_pyramid_lowers_the_loss_and_moves_the_palette_to_the_style(optimised_mosaic):
    style, init, final, before, after = optimised_mosaic
    assert after < 0.3 * before
    assert color_histogram_distance(final, style) < 0.7 * color_histogram_distance(init, style)


def test_the_style_is_not_pasted(optimised_mosaic):
    # A distribution loss has no notion of where a patch was: the optimised image is not the style.
    style, _, final, _, _ = optimised_mosaic
    assert np.abs(final - style).mean() > 0.1


def test_encode_style_is_deterministic_per_image():
    style = ink_strokes(64)
    _, a = encoded(style)
    _, b = encoded(style)
    assert all(torch.equal(x, y) for x, y in zip(a.levels, b.levels, strict=True))


def test_registry_builds_embedded_and_rejects_unknowns():
    cfg = PipelineConfig(name="t", guidance="embedded", guidance_options={"embedded": {"render_resolution": 96}})
    g = build_guidance(cfg, models_dir=None, device="cpu", cache_dir=None)
    assert (
        isinstance(g, EmbeddedGuidance) and g.render_resolution == 96 * g.config.supersample and g.name == "embedded"
    )
    assert "no diffusion model" in g.describe() and "weights-free" in g.describe()
    assert g.identity()["config"]["render_resolution"] == 96
    with pytest.raises(UsageError, match=r"--guidance magic.*embedded, styletex"):
        build_guidance(PipelineConfig(name="t", guidance="magic"), models_dir=None, device="cpu", cache_dir=None)
    bad = PipelineConfig(name="t", guidance_options={"embedded": {"pach_size": 3}})
    with pytest.raises(UsageError, match=r"\[guidance.embedded\].*'pach_size'"):
        build_guidance(bad, models_dir=None, device="cpu", cache_dir=None)


def test_presets_load_and_build():
    from styletex_usd.config import load_preset
    from styletex_usd.fields.registry import build_field

    for name in ("preview", "default"):
        # The presets paint with quilting; their field and embedded tables serve --guidance embedded.
        cfg = load_preset(name)
        assert cfg.guidance == "quilting" and cfg.field_type == "uv_pyramid"
        assert build_guidance(cfg, models_dir=None, device="cpu", cache_dir=None).paints_texture
        cfg = cfg.with_overrides(guidance="embedded")
        build_field(cfg.field_type, cfg.field_options, seed=0)
        assert isinstance(build_guidance(cfg, models_dir=None, device="cpu", cache_dir=None), EmbeddedGuidance)
    assert load_preset("preview").bake.resolution <= 512


def test_supersampled_views_are_box_filtered_back_to_the_loss_resolution():
    style, view = ink_strokes(64, seed=1), mosaic(64, tile=8)
    plain = EmbeddedGuidance(EmbeddedConfig(**{**SMALL.__dict__, "supersample": 1}))
    double = EmbeddedGuidance(EmbeddedConfig(**{**SMALL.__dict__, "supersample": 2}))
    assert double.render_resolution == 128 and plain.render_resolution == 64
    feature = plain.encode_style(as_reference(style))
    big = np.repeat(np.repeat(view, 2, 0), 2, 1)
    a = plain.loss(to_views(view).rgb, to_views(view).mask, feature, torch.Generator().manual_seed(5))[0]
    b = double.loss(to_views(big).rgb, to_views(big).mask, feature, torch.Generator().manual_seed(5))[0]
    assert float(a) == pytest.approx(float(b), rel=1e-5)


def test_oriented_directions_are_unit_and_elongated_along_their_angle():
    from styletex_usd.guidance.patch_stats import oriented_directions

    gen = torch.Generator().manual_seed(0)
    dirs = oriented_directions(7, 1, torch.eye(3), 64, gen, torch.device("cpu"))
    assert dirs.shape == (3 * 49, 64)
    assert torch.allclose(dirs.norm(dim=0), torch.ones(64), atol=1e-5)
    # The spatial part (summed over color) must be anisotropic: its energy's second-moment matrix
    # over tap offsets has clearly unequal eigenvalues (a round blob filter would not).
    r = torch.arange(7, dtype=torch.float32) - 3
    y, x = torch.meshgrid(r, r, indexing="ij")
    coords = torch.stack([x.reshape(-1), y.reshape(-1)], dim=1)
    ratios = []
    for j in range(64):
        energy = dirs[:, j].reshape(3, 49).pow(2).sum(0)
        w = energy / energy.sum()
        mean = (w[:, None] * coords).sum(0)
        c = coords - mean
        cov = (w[:, None, None] * c[:, :, None] * c[:, None, :]).sum(0)
        ev = torch.linalg.eigvalsh(cov)
        ratios.append(float(ev[1] / ev[0].clamp_min(1e-6)))
    assert np.median(ratios) > 2.0


def test_oriented_share_changes_the_loss_and_keeps_it_near_zero_on_the_style_itself():
    style = ink_strokes(64, seed=1)
    cfg = EmbeddedConfig(**{**SMALL.__dict__, "oriented_share": 0.75})
    g, _ = encoded(style, cfg)
    same = float(g.step(to_views(style), 0, 1).loss)
    grey = float(g.step(to_views(np.full_like(style, 0.5)), 0, 1).loss)
    assert grey > 20 * same and grey > 0.01
