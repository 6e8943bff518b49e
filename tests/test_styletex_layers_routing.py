"""Style tokens reach exactly the paper's 13 cross-attentions, a masked-out sample sees no IP-Adapter
term at all, and the dict form expands to the right diffusers layer names."""

from __future__ import annotations

import pytest
import torch

pytest.importorskip("diffusers")

from styletex_usd.errors import UsageError
from styletex_usd.guidance.styletex.ip_adapter import (
    STYLETEX_LAYER_SCALES,
    StyleAttnProcessor,
    expand_layer_scales,
)

# Written out by hand from method.md's list (diffusers naming), not derived from the code under test.
PAPER_13 = sorted(
    [
        "down_blocks.1.attentions.0.transformer_blocks.0.attn2.processor",
        "down_blocks.2.attentions.0.transformer_blocks.0.attn2.processor",
        "down_blocks.2.attentions.1.transformer_blocks.0.attn2.processor",
        "mid_block.attentions.0.transformer_blocks.0.attn2.processor",
        "up_blocks.1.attentions.0.transformer_blocks.0.attn2.processor",
        "up_blocks.1.attentions.1.transformer_blocks.0.attn2.processor",
        "up_blocks.1.attentions.2.transformer_blocks.0.attn2.processor",
        "up_blocks.2.attentions.0.transformer_blocks.0.attn2.processor",
        "up_blocks.2.attentions.1.transformer_blocks.0.attn2.processor",
        "up_blocks.2.attentions.2.transformer_blocks.0.attn2.processor",
        "up_blocks.3.attentions.0.transformer_blocks.0.attn2.processor",
        "up_blocks.3.attentions.1.transformer_blocks.0.attn2.processor",
        "up_blocks.3.attentions.2.transformer_blocks.0.attn2.processor",
    ]
)
UNSTYLED_3 = sorted(
    [
        "down_blocks.0.attentions.0.transformer_blocks.0.attn2.processor",
        "down_blocks.0.attentions.1.transformer_blocks.0.attn2.processor",
        "down_blocks.1.attentions.1.transformer_blocks.0.attn2.processor",
    ]
)


@pytest.fixture
def style(tiny_components):
    injector = tiny_components.style
    saved = injector.layer_scales()
    yield injector
    for name, proc in injector.processors.items():  # leave the session fixture as it was
        proc.scale = saved[name]


def test_tiny_unet_has_sd15_cross_attention_structure(tiny_components):
    names = sorted(tiny_components.style.layer_names)
    assert names == sorted(PAPER_13 + UNSTYLED_3)


def test_default_and_preset_dict_select_the_paper_13(style):
    assert sorted(style.styled_layers()) == PAPER_13
    style.set_layer_scales({"down": {"block_2": 1}, "mid": 1, "up": {"block_1": 1}})  # InstantStyle's set
    assert len(style.styled_layers()) == 6
    style.set_layer_scales(STYLETEX_LAYER_SCALES)
    assert sorted(style.styled_layers()) == PAPER_13


def test_dict_expansion_rules():
    names = PAPER_13 + UNSTYLED_3
    scales = expand_layer_scales(names, {"down": {"block_1": [0.5, 0]}, "up": {"block_3": [1, 0, 2]}})
    assert scales["down_blocks.1.attentions.0.transformer_blocks.0.attn2.processor"] == 0.5
    assert scales["down_blocks.1.attentions.1.transformer_blocks.0.attn2.processor"] == 0.0
    assert scales["up_blocks.3.attentions.2.transformer_blocks.0.attn2.processor"] == 2.0
    assert scales["mid_block.attentions.0.transformer_blocks.0.attn2.processor"] == 0.0  # unlisted -> 0
    assert set(expand_layer_scales(names, 0.7).values()) == {0.7}
    with pytest.raises(UsageError, match=r"style_layers\.down\.block_1"):
        expand_layer_scales(names, {"down": {"block_1": [1, 1, 1]}})
    with pytest.raises(UsageError, match=r"style_layers\.sideways"):
        expand_layer_scales(names, {"sideways": 1})
    with pytest.raises(UsageError, match=r"style_layers\.up\.block_0"):
        expand_layer_scales(names, {"up": {"block_0": 1}})  # up_blocks.0 has no cross-attention


def _attn2_inputs(unet, tokens_dim, batch=2, seed=0):
    """Identical hidden states and text context for every cross-attention (per its width)."""
    gen = torch.Generator().manual_seed(seed)
    out = {}
    for name in unet.attn_processors:
        if not name.endswith("attn2.processor"):
            continue
        attn = unet.get_submodule(name[: -len(".processor")])
        hidden = torch.randn(batch, 16, attn.to_q.in_features, generator=gen)
        context = torch.randn(batch, 77, attn.to_k.in_features, generator=gen)
        out[name] = (attn, hidden, context)
    return out


def test_changing_f_s_changes_exactly_the_styled_layers(tiny_components, style):
    dim = style.image_embed_dim
    gen = torch.Generator().manual_seed(1)
    tokens_a = style.tokens(torch.randn(2, dim, generator=gen))
    tokens_b = style.tokens(torch.randn(2, dim, generator=gen))
    mask = torch.ones(2)
    changed = []
    with torch.no_grad():
        for name, (attn, hidden, context) in _attn2_inputs(tiny_components.unet, dim).items():
            out_a = attn(hidden, encoder_hidden_states=context, style_tokens=tokens_a, style_mask=mask)
            out_b = attn(hidden, encoder_hidden_states=context, style_tokens=tokens_b, style_mask=mask)
            if not torch.equal(out_a, out_b):
                changed.append(name)
    assert sorted(changed) == PAPER_13


def test_masked_sample_equals_plain_text_attention_exactly(tiny_components, style):
    from diffusers.models.attention_processor import AttnProcessor2_0

    dim = style.image_embed_dim
    tokens = style.tokens(torch.randn(3, dim, generator=torch.Generator().manual_seed(2)))
    mask = torch.tensor([0.0, 1.0, 0.0])
    plain = AttnProcessor2_0()
    with torch.no_grad():
        for name, (attn, hidden, context) in _attn2_inputs(tiny_components.unet, dim, batch=3).items():
            styled = attn(hidden, encoder_hidden_states=context, style_tokens=tokens, style_mask=mask)
            reference = plain(attn, hidden, context)  # diffusers' stock text-only attention
            assert torch.equal(styled[0], reference[0]) and torch.equal(styled[2], reference[2]), name
            if name in PAPER_13:
                assert not torch.allclose(styled[1], reference[1]), name
            else:
                assert torch.equal(styled[1], reference[1]), name


def test_style_term_matches_an_independent_ip_adapter_formula(tiny_components, style):
    """out = to_out(softmax(qK^T/sqrt d)V + s * softmax(qK_ip^T/sqrt d)V_ip), per head, by hand."""
    name = PAPER_13[0]
    attn = tiny_components.unet.get_submodule(name[: -len(".processor")])
    proc: StyleAttnProcessor = attn.processor
    gen = torch.Generator().manual_seed(3)
    hidden = torch.randn(1, 5, attn.to_q.in_features, generator=gen)
    context = torch.randn(1, 7, attn.to_k.in_features, generator=gen)
    tokens = torch.randn(1, 4, attn.to_k.in_features, generator=gen)

    def heads_attention(q, k, v):
        h = attn.heads
        d = q.shape[-1] // h
        q, k, v = (x.view(x.shape[0], x.shape[1], h, d).permute(0, 2, 1, 3) for x in (q, k, v))
        w = torch.softmax(q @ k.transpose(-1, -2) / d**0.5, dim=-1)
        return (w @ v).permute(0, 2, 1, 3).reshape(q.shape[0], -1, h * d)

    with torch.no_grad():
        q = attn.to_q(hidden)
        text = heads_attention(q, attn.to_k(context), attn.to_v(context))
        ip = heads_attention(q, proc.to_k_ip(tokens), proc.to_v_ip(tokens))
        expected = attn.to_out[0](text + 0.5 * ip)
        old = proc.scale
        proc.scale = 0.5
        got = attn(hidden, encoder_hidden_states=context, style_tokens=tokens, style_mask=torch.ones(1))
        proc.scale = old
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-6)


def test_whole_unet_masked_samples_match_a_call_without_tokens(tiny_components):
    """Batching uncond / y / y_ref / y+style in one call: the unstyled samples equal the no-IP run."""
    c = tiny_components
    gen = torch.Generator().manual_seed(4)
    x = torch.randn(4, 4, 8, 8, generator=gen)
    text = torch.randn(4, 77, c.unet.config.cross_attention_dim, generator=gen)
    tokens = c.style.tokens(torch.randn(4, c.style.image_embed_dim, generator=gen))
    with torch.no_grad():
        mixed = c.unet(
            x,
            500,
            encoder_hidden_states=text,
            cross_attention_kwargs={"style_tokens": tokens, "style_mask": torch.tensor([0.0, 0.0, 0.0, 1.0])},
        ).sample
        plain = c.unet(x, 500, encoder_hidden_states=text).sample
    assert torch.equal(mixed[:3], plain[:3])
    assert not torch.allclose(mixed[3], plain[3])


def test_paper_preset_layer_table_is_valid_data_for_the_13_layers(style):
    import tomllib

    from styletex_usd.guidance.styletex.spec import ModelSpec, validate_tables
    from styletex_usd.paths import PIPELINES_DIR

    preset = PIPELINES_DIR / "styletex-sd15.toml"
    if not preset.is_file():
        pytest.skip("pipelines/styletex-sd15.toml not present")
    table = tomllib.loads(preset.read_text(encoding="utf-8"))["guidance"]["styletex"]
    validate_tables(table)  # schemas/models.schema.json
    assert ModelSpec.from_dict(table["models"]) == ModelSpec()
    style.set_layer_scales(table["style_layers"])
    assert sorted(style.styled_layers()) == PAPER_13
    with pytest.raises(UsageError, match=r"guidance\.styletex\.style_layers"):
        validate_tables({"style_layers": {"down": {"blk": 1}}})


def test_expansion_covers_every_transformer_block_of_an_attention():
    """UNets with several transformer blocks per attention (transformer_layers_per_block > 1) get the
    attention's scale on each of them."""
    names = [f"down_blocks.1.attentions.{a}.transformer_blocks.{t}.attn2.processor" for a in (0, 1) for t in (0, 1)]
    names += ["mid_block.attentions.0.transformer_blocks.0.attn2.processor"]
    scales = expand_layer_scales(names, {"down": {"block_1": [1, 0]}, "mid": 0.5})
    assert [scales[n] for n in names] == [1.0, 1.0, 0.0, 0.0, 0.5]
