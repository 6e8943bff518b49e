"""ISM maths against hand-written references (toy noise predictor, explicit DDIM formulas)."""

from __future__ import annotations

import math

import pytest
import torch

from styletex_usd.errors import UsageError
from styletex_usd.guidance.styletex.ism import (
    IsmConfig,
    Timesteps,
    ism_loss,
    ism_update,
    schedule,
)

COND_OFFSET = {"invert": 0.0, "uncond": 0.1, "y": 0.3, "y_ref": -0.2, "style": 0.7}
A, B = 0.5, 0.25


def sd_alphas_cumprod() -> torch.Tensor:
    """SD1.5's scaled-linear beta schedule (0.00085 -> 0.012, 1000 steps), written out here."""
    betas = torch.linspace(0.00085**0.5, 0.012**0.5, 1000, dtype=torch.float64) ** 2
    return torch.cumprod(1.0 - betas, dim=0)


class ToyPredictor:
    """eps = A * x + B * t / 1000 + c[cond], with a call log."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, tuple[str, ...]]] = []

    def __call__(self, x, t, conds):
        self.calls.append((t, tuple(conds)))
        return torch.stack([A * x + B * t / 1000 + COND_OFFSET[c] for c in conds])


def toy_eps(x, t, cond):
    return A * x + B * t / 1000 + COND_OFFSET[cond]


def reference_update(x0, noise, t, s, abar, *, lambda_cfg, lambda_style, grad_scale, target_kind):
    """Independent re-derivation: DDIM inversion by the textbook formula, written from scratch."""
    a0 = abar[0].item()
    x = math.sqrt(a0) * x0 + math.sqrt(1 - a0) * noise
    # jumps 0 -> 200 -> 400 ... -> s
    cur = 0
    starts = []
    while cur < s:
        nxt = min(cur + 200, s)
        e = toy_eps(x, cur, "invert")
        starts.append((cur, e))
        ac, an = abar[cur].item(), abar[nxt].item()
        pred_x0 = (x - math.sqrt(1 - ac) * e) / math.sqrt(ac)
        x = math.sqrt(an) * pred_x0 + math.sqrt(1 - an) * e
        cur = nxt
    x_s = x
    e_s = toy_eps(x_s, s, "invert")
    a_s, a_t = abar[s].item(), abar[t].item()
    x_t = math.sqrt(a_t) * (x_s - math.sqrt(1 - a_s) * e_s) / math.sqrt(a_s) + math.sqrt(1 - a_t) * e_s
    e_u, e_y, e_r, e_st = (toy_eps(x_t, t, c) for c in ("uncond", "y", "y_ref", "style"))
    target = e_s if target_kind == "lucid" or not starts else starts[-1][1]
    delta = (e_u - target) + lambda_cfg * (e_y - e_r) + lambda_style * (e_st - e_u)
    w = math.sqrt((1 - a_t) / a_t)
    return x_s, x_t, delta, w, grad_scale * w * delta


@pytest.mark.parametrize(
    "t,s,target", [(480, 430, "lucid"), (900, 800, "lucid"), (60, 0, "lucid"), (700, 650, "release")]
)
def test_one_update_matches_hand_written_reference(t, s, target):
    gen = torch.Generator().manual_seed(3)
    x0 = torch.randn(2, 4, 8, 8, generator=gen, dtype=torch.float64)
    noise = torch.randn(2, 4, 8, 8, generator=gen, dtype=torch.float64)
    abar = sd_alphas_cumprod()
    cfg = IsmConfig(target=target, lambda_cfg=7.5, lambda_style=7.5, grad_scale=0.1)
    predictor = ToyPredictor()
    out = ism_update(x0, Timesteps(t=t, s=s, delta_t=t - s, warm_up_rate=0.0), predictor, abar, cfg, noise=noise)
    ref_xs, ref_xt, ref_delta, ref_w, ref_grad = reference_update(
        x0, noise, t, s, abar, lambda_cfg=7.5, lambda_style=7.5, grad_scale=0.1, target_kind=target
    )
    torch.testing.assert_close(out.x_s, ref_xs)
    torch.testing.assert_close(out.x_t, ref_xt)
    torch.testing.assert_close(out.delta, ref_delta)
    assert out.weight == pytest.approx(ref_w)
    torch.testing.assert_close(out.grad, ref_grad)
    # Inversion used the empty-prompt model only, then ONE call for the four conditions at t.
    inversion_calls = [c for c in predictor.calls if c[1] == ("invert",)]
    assert len(inversion_calls) == math.ceil(s / 200) + 1
    assert predictor.calls[-1] == (t, ("uncond", "y", "y_ref", "style"))
    assert len(predictor.calls) == len(inversion_calls) + 1


def test_release_target_differs_from_lucid_when_there_are_jumps():
    gen = torch.Generator().manual_seed(0)
    x0 = torch.randn(1, 4, 4, 4, generator=gen, dtype=torch.float64)
    noise = torch.randn(1, 4, 4, 4, generator=gen, dtype=torch.float64)
    abar = sd_alphas_cumprod()
    ts = Timesteps(t=700, s=650, delta_t=50, warm_up_rate=0.0)
    lucid = ism_update(x0, ts, ToyPredictor(), abar, IsmConfig(target="lucid"), noise=noise)
    release = ism_update(x0, ts, ToyPredictor(), abar, IsmConfig(target="release"), noise=noise)
    assert not torch.allclose(lucid.target, release.target)
    torch.testing.assert_close(lucid.x_t, release.x_t)


def test_zero_lambdas_leave_only_the_interval_term():
    gen = torch.Generator().manual_seed(1)
    x0 = torch.randn(1, 4, 4, 4, generator=gen, dtype=torch.float64)
    abar = sd_alphas_cumprod()
    cfg = IsmConfig(lambda_cfg=0.0, lambda_style=0.0, start_noise=False)
    out = ism_update(x0, Timesteps(t=300, s=250, delta_t=50, warm_up_rate=0.0), ToyPredictor(), abar, cfg)
    torch.testing.assert_close(out.delta, out.eps["uncond"] - out.target)


def test_loss_gradient_equals_grad_over_batch():
    x0 = torch.randn(3, 4, 4, 4, dtype=torch.float64, requires_grad=True)
    grad = torch.randn(3, 4, 4, 4, dtype=torch.float64)
    loss = ism_loss(x0, grad)
    loss.backward()
    torch.testing.assert_close(x0.grad, grad / 3)
    assert loss.item() == pytest.approx(0.5 * (grad**2).sum().item() / 3)


def reference_schedule(step, draw_high):
    rate = 1 - min(step / 1500, 1)
    delta = 50 + math.ceil(rate * (100 - 50))
    high = 500 + int(480 * rate)
    return rate, delta, high


@pytest.mark.parametrize("step", [0, 1, 750, 1499, 1500, 2400])
def test_schedule_follows_method_md(step):
    cfg = IsmConfig()
    rate, delta, high = reference_schedule(step, None)
    seen = []
    gen = torch.Generator().manual_seed(step)
    for _ in range(300):
        ts = schedule(step, cfg, gen)
        assert ts.warm_up_rate == pytest.approx(rate)
        assert ts.delta_t == delta
        assert 20 <= ts.t < high
        assert ts.s == max(ts.t - delta, 0)
        seen.append(ts.t)
    # the draws spread over the allowed range (not a constant)
    assert max(seen) - min(seen) > (high - 20) // 2


def test_schedule_values_at_pinned_steps():
    cfg = IsmConfig()
    assert schedule(0, cfg, torch.Generator().manual_seed(0)).delta_t == 100
    assert schedule(750, cfg, torch.Generator().manual_seed(0)).delta_t == 75
    assert schedule(1500, cfg, torch.Generator().manual_seed(0)).delta_t == 50
    # same seed, same draw: no global RNG
    a = schedule(10, cfg, torch.Generator().manual_seed(5))
    torch.manual_seed(123)
    b = schedule(10, cfg, torch.Generator().manual_seed(5))
    assert a == b


def test_config_rejects_unknown_keys_and_targets():
    with pytest.raises(UsageError, match="unknown key 'lamda_cfg'"):
        IsmConfig.from_dict({"lamda_cfg": 7.5})
    with pytest.raises(UsageError, match="target"):
        IsmConfig(target="sds")
