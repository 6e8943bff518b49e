"""The optimisation loop: convergence with a trivial guidance, NaN handling, determinism."""

from __future__ import annotations

import math

import torch
from _analytic_views import sphere_views

from styletex_usd.config import OptimizeConfig, PipelineConfig, RenderConfig
from styletex_usd.fields.uv_pyramid import UVPyramidConfig, UVPyramidField
from styletex_usd.guidance.base import Guidance, GuidanceStep

TARGET = torch.tensor([0.8, 0.3, 0.1])


class ConstantColorGuidance(Guidance):
    """MSE of the foreground pixels to one color; optionally NaN on chosen steps."""

    name = "test-constant"
    render_resolution = 24

    def __init__(self, nan_steps=()):
        self.nan_steps = set(nan_steps)
        self.seen_batches = []

    def describe(self):
        return "test"

    def identity(self):
        return {}

    def encode_style(self, style):
        return None

    def start_object(self, prompts, style_feature, seed):
        pass

    def step(self, views, step, total_steps):
        self.seen_batches.append(views.rgb.shape[0])
        m = views.mask.bool().expand_as(views.rgb)
        loss = ((views.rgb - TARGET.view(1, 3, 1, 1)) ** 2)[m].mean()
        if step in self.nan_steps:
            loss = loss * float("nan")
        return GuidanceStep(loss, {"extra": 1.0})


def config(iterations, batch=2, lr=0.05):
    return PipelineConfig(
        name="t", render=RenderConfig(views=4, batch=batch), optimize=OptimizeConfig(iterations=iterations, lr=lr)
    )


def small_field(seed=0):
    return UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=16, init_noise=0.3), seed=seed)


def run(field, guidance, iterations, seed=0, **kw):
    from styletex_usd.optimize import optimize

    mesh, gbs = sphere_views(count=4, resolution=24)
    steps = []
    stats = optimize(
        field,
        guidance,
        gbs,
        mesh,
        config(iterations, **kw),
        seed=seed,
        on_step=lambda s, t, d: steps.append((s, t, d)),
    )
    return stats, steps


def test_rendered_color_converges_to_the_guidance_target():
    field = small_field()
    stats, steps = run(field, ConstantColorGuidance(), 120)
    assert stats.steps == 120 and stats.nonfinite_steps == 0 and stats.final_loss < 1e-3
    assert [s for s, _, _ in steps] == list(range(1, 121)) and steps[-1][1] == 120
    assert steps[-1][2]["extra"] == 1.0 and "loss" in steps[-1][2]
    _mesh, gbs = sphere_views(count=1, resolution=24)
    colors = field(None, torch.from_numpy(gbs[0].uv[gbs[0].mask])).detach()
    torch.testing.assert_close(colors.mean(0), TARGET, atol=0.03, rtol=0)


def test_batch_comes_from_the_render_config():
    guidance = ConstantColorGuidance()
    run(small_field(), guidance, 3, batch=3)
    assert guidance.seen_batches == [3, 3, 3]


def test_nan_step_is_counted_and_leaves_the_field_unchanged():
    field = small_field()
    before = [p.detach().clone() for p in field.parameters()]
    stats, steps = run(field, ConstantColorGuidance(nan_steps={0}), 1)
    assert stats.nonfinite_steps == 1 and math.isnan(stats.final_loss)
    assert math.isnan(steps[0][2]["loss"]) and steps[0][2]["nonfinite"] == 1.0
    assert all(torch.equal(a, b) for a, b in zip(before, field.parameters(), strict=True))


def test_nan_in_the_middle_skips_only_that_update():
    stats, _ = run(small_field(), ConstantColorGuidance(nan_steps={2, 5}), 10)
    assert stats.nonfinite_steps == 2 and math.isfinite(stats.final_loss)


def test_zero_iterations_leave_the_field_at_its_init():
    field = small_field(seed=3)
    before = [p.detach().clone() for p in field.parameters()]
    stats, steps = run(field, ConstantColorGuidance(), 0)
    assert stats.steps == 0 and stats.nonfinite_steps == 0 and steps == []
    assert all(torch.equal(a, b) for a, b in zip(before, field.parameters(), strict=True))


def test_same_seed_gives_bit_identical_parameters():
    a, b, c = small_field(), small_field(), small_field()
    run(a, ConstantColorGuidance(), 15, seed=7, batch=1)
    run(b, ConstantColorGuidance(), 15, seed=7, batch=1)
    run(c, ConstantColorGuidance(), 15, seed=8, batch=1)
    assert all(torch.equal(x, y) for x, y in zip(a.parameters(), b.parameters(), strict=True))
    assert not all(torch.equal(x, y) for x, y in zip(a.parameters(), c.parameters(), strict=True))


class BaseColorGuidance(ConstantColorGuidance):
    def base_color(self):
        return torch.tensor([0.2, 0.7, 0.4])


def test_a_guidance_base_color_sets_the_field_start_color():
    field = UVPyramidField(UVPyramidConfig(base_resolution=4, max_resolution=16, init_noise=0.0), seed=0)
    run(field, BaseColorGuidance(), 0)
    torch.testing.assert_close(field.texture(8).mean((0, 1)), torch.tensor([0.2, 0.7, 0.4]), atol=1e-4, rtol=0)


def test_hash_grid_base_color():
    from styletex_usd.fields.hash_grid import HashGridConfig, HashGridField

    field = HashGridField(HashGridConfig(levels=2, log2_table_size=8, hidden_width=8), seed=0)
    field.set_base_color(torch.tensor([0.2, 0.7, 0.4]))
    with torch.no_grad():
        field.mlp[-1].weight.zero_()  # output layer ignores features: the output is its bias alone
    rgb = field(torch.zeros((2, 3)), None)
    torch.testing.assert_close(rgb, torch.tensor([[0.2, 0.7, 0.4]] * 2), atol=1e-5, rtol=0)
