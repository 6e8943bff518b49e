"""StyleTexGuidance on tiny random components: one batched UNet call, style routing by mask, ControlNet
scales, text-embedding sharing, NaN reporting, and gradients reaching a texture field."""

from __future__ import annotations

import math

import pytest
import torch

pytest.importorskip("diffusers")

from _analytic_views import sphere_views

from styletex_usd.guidance.base import ObjectPrompts
from styletex_usd.guidance.styletex.control import control_images
from styletex_usd.guidance.styletex.guidance import StyleTexConfig, StyleTexGuidance
from styletex_usd.guidance.styletex.ism import IsmConfig
from styletex_usd.guidance.styletex.spec import ModelSpec

PROMPTS = ObjectPrompts(name="ball", prompt="a ball, ink wash painting", content_prompt="a woman")


@pytest.fixture(autouse=True)
def one_torch_thread():
    """One intra-op thread while this module runs: on the shared 2-core machine, 2-thread OpenMP
    under oversubscription made the tiny UNet ~30x slower (4.6 s vs 0.14 s per call, measured)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def components(tiny_components):
    """Tiny random components saved in the hub layouts and loaded back through the real loader
    (conftest)."""
    return tiny_components


@pytest.fixture(scope="module")
def bank():
    from styletex_usd.render import ViewBank

    mesh, gbuffers = sphere_views(count=2, resolution=64)
    return ViewBank.from_gbuffers(gbuffers, mesh)


def make_guidance(components, **options) -> StyleTexGuidance:
    cfg = StyleTexConfig.from_options({"render_resolution": 64, **options})
    return StyleTexGuidance(components, ModelSpec(), cfg)


def style_feature(components, seed=0):
    dim = components.style.image_embed_dim
    return torch.randn(1, dim, generator=torch.Generator().manual_seed(seed))


def field_and_views(bank, seed=0):
    from styletex_usd.fields.hash_grid import HashGridConfig, HashGridField
    from styletex_usd.render import render_views

    field = HashGridField(HashGridConfig(levels=4, log2_table_size=10, base_resolution=4, hidden_width=16), seed=seed)
    return field, render_views(field, bank, [0], 1.0)


def test_four_conditions_in_one_unet_call_with_style_on_the_fourth(components, bank, monkeypatch):
    guidance = make_guidance(components)
    guidance.start_object(PROMPTS, style_feature(components), seed=1)
    calls, cn_calls = [], []
    unet_forward = components.unet.forward
    cn_forward = components.controlnets[0].forward

    def unet_spy(sample, timestep, *args, **kwargs):
        calls.append(
            {
                "batch": sample.shape[0],
                "t": timestep,
                "kwargs": kwargs.get("cross_attention_kwargs"),
                "control": kwargs.get("down_block_additional_residuals") is not None,
            }
        )
        return unet_forward(sample, timestep, *args, **kwargs)

    def cn_spy(*args, **kwargs):
        cn_calls.append(kwargs["conditioning_scale"])
        return cn_forward(*args, **kwargs)

    monkeypatch.setattr(components.unet, "forward", unet_spy)
    monkeypatch.setattr(components.controlnets[0], "forward", cn_spy)
    _, views = field_and_views(bank)
    out = guidance.step(views, step=0, total_steps=10)
    s = int(out.stats["s"])
    inversion, final = calls[:-1], calls[-1]
    # inversion: empty prompt, style off (no kwargs at all), NO ControlNet, batch of 1
    assert len(inversion) == math.ceil(s / 200) + 1
    assert all(c["batch"] == 1 and c["kwargs"] is None and not c["control"] for c in inversion)
    # the four conditions: one call, batch 4, ControlNet residuals, style mask on the 4th sample only
    assert final["batch"] == 4 and final["control"]
    assert final["kwargs"]["style_mask"].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert final["kwargs"]["style_tokens"].shape[0] == 4
    assert int(final["t"][0]) == int(out.stats["t"])
    assert cn_calls == [0.6]  # one ControlNet call per net, at the early scale
    cn_calls.clear()
    guidance.step(views, step=701, total_steps=800)
    assert cn_calls == [0.2]  # release: 0.2 once past step 700


def test_style_tokens_change_only_the_styled_sample(components, bank):
    guidance = make_guidance(components)
    _, views = field_and_views(bank)
    control = control_images(views.normal_view, views.depth, views.mask, 64)
    x = torch.randn(1, 4, 8, 8, generator=torch.Generator().manual_seed(0))
    outs = []
    for seed in (0, 1):
        guidance.start_object(PROMPTS, style_feature(components, seed), seed=0)
        predict = guidance._predictor(guidance._object, control, (0.6, 0.6))
        with torch.no_grad():
            outs.append(predict(x, 500, ("uncond", "y", "y_ref", "style")))
    a, b = outs
    for i in range(3):  # uncond, y, y_ref: bit-identical whatever the style
        assert torch.equal(a[i], b[i])
    assert not torch.allclose(a[3], b[3])
    assert not torch.allclose(a[1], a[3])  # the style term is not a no-op


def test_text_embeddings_are_encoded_once_per_text(components, monkeypatch):
    guidance = make_guidance(components)
    count = {"n": 0}
    forward = components.text_encoder.forward

    def spy(*args, **kwargs):
        count["n"] += 1
        return forward(*args, **kwargs)

    monkeypatch.setattr(components.text_encoder, "forward", spy)
    guidance.start_object(PROMPTS, style_feature(components), seed=0)
    assert count["n"] == 3  # empty prompt, y, y_ref
    other = ObjectPrompts(name="box", prompt="a box, ink wash painting", content_prompt="a woman")
    guidance.start_object(other, style_feature(components), seed=0)
    assert count["n"] == 4  # only the new y


def test_gradient_reaches_the_hash_grid_field(components, bank):
    guidance = make_guidance(components)
    guidance.start_object(PROMPTS, style_feature(components), seed=3)
    field, views = field_and_views(bank)
    out = guidance.step(views, step=0, total_steps=10)
    assert torch.isfinite(out.loss)
    out.loss.backward()
    grads = [p.grad for p in field.parameters() if p.grad is not None]
    assert grads and any(float(g.abs().sum()) > 0 for g in grads)
    assert all(bool(torch.isfinite(g).all()) for g in grads)
    assert {"t", "s", "delta_t"} <= set(out.stats)
    assert out.stats["s"] == max(out.stats["t"] - out.stats["delta_t"], 0)


def test_same_seed_same_loss(components, bank):
    losses = []
    for _ in range(2):
        guidance = make_guidance(components)
        guidance.start_object(PROMPTS, style_feature(components), seed=7)
        _, views = field_and_views(bank)
        losses.append(float(guidance.step(views, step=5, total_steps=10).loss.detach()))
    assert losses[0] == losses[1]


def test_nonfinite_prediction_is_reported_not_hidden(components, bank, monkeypatch):
    guidance = make_guidance(components)
    guidance.start_object(PROMPTS, style_feature(components), seed=0)
    forward = components.unet.forward

    def nan_unet(*args, **kwargs):
        out = forward(*args, **kwargs)
        return (out[0] * float("nan"),)

    monkeypatch.setattr(components.unet, "forward", nan_unet)
    field, views = field_and_views(bank)
    out = guidance.step(views, step=0, total_steps=10)
    assert out.stats["grad_nonfinite"] == 1.0
    assert not torch.isfinite(out.loss)  # the optimiser skips and counts it
    out.loss.backward()
    assert all(float(p.grad.abs().sum()) == 0 for p in field.parameters() if p.grad is not None)


def test_config_reads_the_preset_table():
    cfg = StyleTexConfig.from_options(
        {
            "lambda_cfg": 5.0,
            "ism_target": "release",
            "grad_scale": 0.2,
            "ism": {"delta_t": 40},
            "control_scales": [0.5, 0.4],
            "models": {},
            "style_layers": {"mid": 1},
        }
    )
    assert cfg.ism == IsmConfig(lambda_cfg=5.0, target="release", grad_scale=0.2, delta_t=40)
    assert cfg.control_scales == (0.5, 0.4)
    from styletex_usd.errors import UsageError

    with pytest.raises(UsageError, match=r"guidance\.styletex\.lamda"):
        StyleTexConfig.from_options({"lamda": 1})


def test_from_config_reads_the_tiny_preset_and_models_root(tiny_models_root, tmp_path, monkeypatch):
    from styletex_usd.config import load_preset

    monkeypatch.setenv("STYLETEX_MODELS", str(tiny_models_root))  # the fallback when --models is absent
    guidance = StyleTexGuidance.from_config(
        load_preset("styletex-tiny"), models_dir=None, device="cpu", cache_dir=tmp_path
    )
    assert guidance.name == "styletex"
    assert guidance.render_resolution == 64
    text = guidance.describe()
    assert "cpu" in text and ModelSpec().sd15 in text and ModelSpec().controlnet_depth in text
    ident = guidance.identity()
    assert ident["models"] == ModelSpec().to_dict()
    assert ident["options"]["ism"]["lambda_cfg"] == 7.5
    assert ident["options"]["control_scales"] == (0.6, 0.6)
    # 13 styled layers by default (the paper's set)
    assert sum(1 for v in ident["style_layers"].values() if v) == 13


def test_paper_preset_numbers():
    from styletex_usd.config import load_preset

    config = load_preset("styletex-sd15")
    options = config.guidance_options["styletex"]
    cfg = StyleTexConfig.from_options(options)
    assert config.guidance == "styletex" and cfg.render_resolution == 512
    assert (config.optimize.iterations, config.optimize.lr, config.optimize.betas, config.optimize.eps) == (
        2500,
        0.005,
        (0.9, 0.99),
        1e-15,
    )
    assert config.field_type == "hash_grid" and config.field_options["levels"] == 16
    assert config.field_options["log2_table_size"] == 19
    assert cfg.ism == IsmConfig()  # the preset spells out the method.md defaults
    assert (cfg.control_scales, cfg.control_scales_late, cfg.control_switch_step) == ((0.6, 0.6), (0.2, 0.2), 700)
    assert ModelSpec.from_dict(options["models"]) == ModelSpec()
