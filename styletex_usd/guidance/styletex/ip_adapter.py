"""IP-Adapter style injection with per-layer scales and a per-sample on/off switch.

The plain SD1.5 IP-Adapter (Ye et al. 2023) adds, to every UNet cross-attention, a second attention
over a few "image tokens": ``out = to_out(attn(q, K_text, V_text) + scale * attn(q, K_ip, V_ip))`` with
``K_ip = to_k_ip(tokens)``, ``V_ip = to_v_ip(tokens)``, and tokens = LayerNorm(Linear(f)).reshape(n, C)
from an image feature f (here the ODCR style feature f_s).

StyleTex injects the tokens only in 13 of SD1.5's 16 cross-attentions (docs/method.md, "Style
layers"); every other cross-attention runs exactly the plain text attention. The set is data: the
diffusers ``set_ip_adapter_scale`` dict form, read from the preset's ``[guidance.styletex.style_layers]``.

One UNet call batches samples that want the style and samples that must not see it (ISM's uncond / y /
y_ref / y+style), so the caller passes ``style_mask`` (B,): a sample with mask 0 gets no IP-Adapter term
at all, bit-identical to a UNet without the adapter; a mask value in between scales the term.

The processor is our own; it follows the computation of diffusers' ``AttnProcessor2_0`` for the text
path so that outputs match the stock UNet exactly. Weight file keys follow the released
``ip-adapter_sd15.safetensors``: ``image_proj.proj.{weight,bias}``, ``image_proj.norm.{weight,bias}``,
and ``ip_adapter.<k>.to_{k,v}_ip.weight`` where ``k = 2*i + 1`` for the i-th cross-attention in the
UNet's ``attn_processors`` order (the original numbering counted self- and cross-attention modules
alike, so cross-attentions got the odd numbers).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from ...errors import ModelError, UsageError

N_TOKENS = 4  # the plain SD1.5 IP-Adapter's image tokens

# The paper's 13 layers in diffusers' dict form (docs/method.md, "Style layers"): unlisted blocks -> 0.
STYLETEX_LAYER_SCALES: dict[str, Any] = {
    "down": {"block_0": [0, 0], "block_1": [1, 0], "block_2": [1, 1]},
    "mid": 1,
    "up": {"block_1": [1, 1, 1], "block_2": [1, 1, 1], "block_3": [1, 1, 1]},
}

_LAYER_RE = re.compile(
    r"^(?:(?P<part>down|up)_blocks\.(?P<block>\d+)|(?P<mid>mid_block))\.attentions\.(?P<attn>\d+)\."
)


class _SelfAttnProcessor:
    """diffusers' stock processor for self-attention, told to expect the style kwargs and ignore them
    (otherwise diffusers logs 'cross_attention_kwargs ... will be ignored' on every call)."""

    def __init__(self) -> None:
        from diffusers.models.attention_processor import AttnProcessor2_0

        self._inner = AttnProcessor2_0()

    def __call__(
        self,
        attn,
        hidden_states,
        encoder_hidden_states=None,
        attention_mask=None,
        temb=None,
        style_tokens=None,
        style_mask=None,
        **kwargs,
    ):
        return self._inner(attn, hidden_states, encoder_hidden_states, attention_mask, temb)


class StyleAttnProcessor(nn.Module):
    """Cross-attention = text attention + scale * style_mask[b] * attention over the style tokens."""

    def __init__(self, cross_attention_dim: int, inner_dim: int) -> None:
        super().__init__()
        self.to_k_ip = nn.Linear(cross_attention_dim, inner_dim, bias=False)
        self.to_v_ip = nn.Linear(cross_attention_dim, inner_dim, bias=False)
        self.scale = 0.0

    def __call__(
        self,
        attn,
        hidden_states,
        encoder_hidden_states=None,
        attention_mask=None,
        temb=None,
        style_tokens=None,
        style_mask=None,
        **kwargs,
    ):
        residual = hidden_states
        if attn.spatial_norm is not None:
            hidden_states = attn.spatial_norm(hidden_states, temb)
        input_ndim = hidden_states.ndim
        if input_ndim == 4:
            batch, channel, height, width = hidden_states.shape
            hidden_states = hidden_states.view(batch, channel, height * width).transpose(1, 2)
        context = hidden_states if encoder_hidden_states is None else encoder_hidden_states
        batch, seq_len = context.shape[0], context.shape[1]
        if attention_mask is not None:
            attention_mask = attn.prepare_attention_mask(attention_mask, seq_len, batch)
            attention_mask = attention_mask.view(batch, attn.heads, -1, attention_mask.shape[-1])
        if attn.group_norm is not None:
            hidden_states = attn.group_norm(hidden_states.transpose(1, 2)).transpose(1, 2)

        query = attn.to_q(hidden_states)
        if encoder_hidden_states is not None and attn.norm_cross:
            context = attn.norm_encoder_hidden_states(context)
        key, value = attn.to_k(context), attn.to_v(context)
        head_dim = key.shape[-1] // attn.heads
        query = query.view(batch, -1, attn.heads, head_dim).transpose(1, 2)
        key = key.view(batch, -1, attn.heads, head_dim).transpose(1, 2)
        value = value.view(batch, -1, attn.heads, head_dim).transpose(1, 2)
        if attn.norm_q is not None:
            query = attn.norm_q(query)
        if attn.norm_k is not None:
            key = attn.norm_k(key)
        out = F.scaled_dot_product_attention(
            query, key, value, attn_mask=attention_mask, dropout_p=0.0, is_causal=False
        )
        out = out.transpose(1, 2).reshape(batch, -1, attn.heads * head_dim).to(query.dtype)

        out = self._add_style(out, query, style_tokens, style_mask, attn.heads, head_dim)

        out = attn.to_out[1](attn.to_out[0](out))
        if input_ndim == 4:
            out = out.transpose(-1, -2).reshape(batch, channel, height, width)
        if attn.residual_connection:
            out = out + residual
        return out / attn.rescale_output_factor

    def _add_style(self, out, query, tokens, mask, heads, head_dim):
        if tokens is None or self.scale == 0.0:
            return out
        batch = out.shape[0]
        if tokens.shape[0] == 1 and batch > 1:
            tokens = tokens.expand(batch, -1, -1)
        if tokens.shape[0] != batch:
            raise ValueError(f"style_tokens batch {tokens.shape[0]} does not match the UNet batch {batch}")
        # The style term is computed for the whole batch (4 tokens: cheap next to the 77-token text
        # attention) and selected per row with torch.where, so a row with mask 0 is bit-identical to the
        # text-only output, and no device->host sync (nonzero) stalls a GPU inside the UNet.
        if mask is None:
            mask = torch.ones(batch, device=out.device)
        mask = mask.to(device=out.device).reshape(-1)
        if mask.shape[0] != batch:
            raise ValueError(f"style_mask has {mask.shape[0]} entries for a UNet batch of {batch}")
        tok = tokens.to(query.dtype)
        k_ip = self.to_k_ip(tok).view(batch, -1, heads, head_dim).transpose(1, 2)
        v_ip = self.to_v_ip(tok).view(batch, -1, heads, head_dim).transpose(1, 2)
        ip = F.scaled_dot_product_attention(query, k_ip, v_ip, dropout_p=0.0, is_causal=False)
        ip = ip.transpose(1, 2).reshape(batch, -1, heads * head_dim).to(out.dtype)
        weights = (mask * self.scale).to(out.dtype).view(-1, 1, 1)
        return torch.where(weights != 0, out + weights * ip, out)


def cross_attention_layers(unet) -> list[tuple[str, int, int]]:
    """(processor name, cross_attention_dim, inner_dim) of every cross-attention, in the UNet's
    ``attn_processors`` order (the order the IP-Adapter weight numbering follows)."""
    layers = []
    for name in unet.attn_processors:
        if not name.endswith("attn2.processor"):
            continue
        module = unet.get_submodule(name[: -len(".processor")])
        layers.append((name, module.to_k.in_features, module.to_q.out_features))
    return layers


def ip_weight_key(index: int, which: str) -> str:
    """The weight-file key of the index-th cross-attention's ``to_k_ip``/``to_v_ip``."""
    return f"ip_adapter.{2 * index + 1}.{which}.weight"


class StyleInjector:
    """Owns the image projection and the style processors attached to one UNet."""

    def __init__(self, unet, image_proj: nn.Module, processors: dict[str, StyleAttnProcessor]) -> None:
        self.unet = unet
        self.image_proj = image_proj
        self.processors = processors
        self.layer_names: list[str] = list(processors)
        try:
            self.set_layer_scales(STYLETEX_LAYER_SCALES)
        except UsageError:
            # Not SD1.5's block structure: plain IP-Adapter behaviour until the preset's table is set
            # (which then names any mismatch).
            self.set_layer_scales(1.0)

    # -- building -------------------------------------------------------------------------------
    @classmethod
    def attach(cls, unet, weights: Mapping[str, torch.Tensor], *, source: str = "IP-Adapter weights") -> StyleInjector:
        """Install style processors on ``unet`` and load the adapter ``weights`` (file keys)."""
        from diffusers.models.embeddings import ImageProjection

        layers = cross_attention_layers(unet)
        proj_w = _required(weights, "image_proj.proj.weight", source)
        cross_dim = layers[0][1] if layers else 0
        if proj_w.ndim != 2 or proj_w.shape[0] % max(cross_dim, 1) != 0:
            raise ModelError(
                f"@{source}@: image_proj.proj.weight has shape {tuple(proj_w.shape)}, which does "
                f"not fit the UNet's cross_attention_dim {cross_dim}; use the IP-Adapter made for "
                "this UNet."
            )
        n_tokens = proj_w.shape[0] // cross_dim
        image_proj = ImageProjection(
            image_embed_dim=proj_w.shape[1], cross_attention_dim=cross_dim, num_image_text_embeds=n_tokens
        )
        _load(
            image_proj,
            {
                "image_embeds.weight": proj_w,
                "image_embeds.bias": _required(weights, "image_proj.proj.bias", source),
                "norm.weight": _required(weights, "image_proj.norm.weight", source),
                "norm.bias": _required(weights, "image_proj.norm.bias", source),
            },
            source,
        )
        procs: dict[str, Any] = {}
        style_procs: dict[str, StyleAttnProcessor] = {}
        cross = {name: (i, c, d) for i, (name, c, d) in enumerate(layers)}
        for name in unet.attn_processors:
            if name not in cross:
                procs[name] = _SelfAttnProcessor()
                continue
            index, c_dim, inner = cross[name]
            proc = StyleAttnProcessor(c_dim, inner)
            _load(
                proc,
                {
                    "to_k_ip.weight": _required(weights, ip_weight_key(index, "to_k_ip"), source),
                    "to_v_ip.weight": _required(weights, ip_weight_key(index, "to_v_ip"), source),
                },
                source,
                what=name,
            )
            procs[name] = proc
            style_procs[name] = proc
        param = next(unet.parameters())
        image_proj.to(device=param.device, dtype=param.dtype)
        for proc in style_procs.values():
            proc.to(device=param.device, dtype=param.dtype)
        unet.set_attn_processor(procs)
        return cls(unet, image_proj, style_procs)

    @staticmethod
    def random_weights(
        unet, image_embed_dim: int, *, n_tokens: int = N_TOKENS, seed: int = 0, std: float = 0.02
    ) -> dict[str, torch.Tensor]:
        """Seeded random adapter weights in the weight-file layout (for tiny/full random components)."""
        gen = torch.Generator().manual_seed(seed)
        layers = cross_attention_layers(unet)
        cross_dim = layers[0][1]
        out = {
            "image_proj.proj.weight": torch.randn(n_tokens * cross_dim, image_embed_dim, generator=gen) * std,
            "image_proj.proj.bias": torch.randn(n_tokens * cross_dim, generator=gen) * std,
            "image_proj.norm.weight": 1.0 + torch.randn(cross_dim, generator=gen) * std,
            "image_proj.norm.bias": torch.randn(cross_dim, generator=gen) * std,
        }
        for i, (_, c_dim, inner) in enumerate(layers):
            # A larger scale than the projection so the style term is visible in tests.
            out[ip_weight_key(i, "to_k_ip")] = torch.randn(inner, c_dim, generator=gen) / c_dim**0.5
            out[ip_weight_key(i, "to_v_ip")] = torch.randn(inner, c_dim, generator=gen) / c_dim**0.5
        return out

    # -- use ------------------------------------------------------------------------------------
    def set_layer_scales(self, scales: Any) -> None:
        """Set every cross-attention's style scale from the diffusers dict form; unlisted -> 0."""
        expanded = expand_layer_scales(self.layer_names, scales)
        for name, proc in self.processors.items():
            proc.scale = float(expanded[name])

    def layer_scales(self) -> dict[str, float]:
        return {name: proc.scale for name, proc in self.processors.items()}

    def styled_layers(self) -> list[str]:
        return [name for name, proc in self.processors.items() if proc.scale != 0.0]

    def tokens(self, image_embeds: torch.Tensor) -> torch.Tensor:
        """(B, D) image feature (ODCR f_s) -> (B, n_tokens, cross_attention_dim) style tokens."""
        weight = self.image_proj.image_embeds.weight
        return self.image_proj(image_embeds.to(device=weight.device, dtype=weight.dtype))

    @property
    def n_tokens(self) -> int:
        return self.image_proj.num_image_text_embeds

    @property
    def image_embed_dim(self) -> int:
        return self.image_proj.image_embeds.in_features


def expand_layer_scales(layer_names: list[str], scales: Any, *, field: str = "style_layers") -> dict[str, float]:
    """Expand the dict form (``{"down": {"block_1": [1, 0]}, "mid": 1, "up": {...}}``, or one number
    for every layer) to a scale per cross-attention processor name. ``"block_i": [a, b]`` gives
    attentions.0 scale a and attentions.1 scale b; ``"block_i": s`` gives all of that block's
    attentions s. Unlisted blocks get 0. Errors name the preset field."""
    structure: dict[tuple[str, int], set[int]] = {}
    parsed: dict[str, tuple[str, int, int]] = {}
    for name in layer_names:
        m = _LAYER_RE.match(name)
        if m is None:
            raise ValueError(f"unexpected cross-attention processor name {name!r}")
        part, block = ("mid", 0) if m.group("mid") else (m.group("part"), int(m.group("block")))
        attn = int(m.group("attn"))
        structure.setdefault((part, block), set()).add(attn)
        parsed[name] = (part, block, attn)

    if _is_number(scales):
        return {name: float(scales) for name in layer_names}
    if not isinstance(scales, Mapping):
        raise UsageError(f"preset field '{field}' must be a number or a table with down/mid/up; got {scales!r}.")
    unknown = sorted(set(scales) - {"down", "mid", "up"})
    if unknown:
        raise UsageError(f"preset field '{field}.{unknown[0]}' is unknown; use down, mid and up.")

    per_attention: dict[tuple[str, int, int], float] = {}
    for part in ("down", "up"):
        table = scales.get(part, 0)
        blocks = sorted(b for (p, b) in structure if p == part)
        if _is_number(table):
            for b in blocks:
                for a in structure[(part, b)]:
                    per_attention[(part, b, a)] = float(table)
            continue
        if not isinstance(table, Mapping):
            raise UsageError(f"preset field '{field}.{part}' must be a number or a table of block_N.")
        for key, value in table.items():
            m = re.fullmatch(r"block_(\d+)", key)
            if m is None:
                raise UsageError(f"preset field '{field}.{part}.{key}' is unknown; name blocks block_0, block_1, ...")
            b = int(m.group(1))
            attentions = sorted(structure.get((part, b), set()))
            where = f"{field}.{part}.{key}"
            if _is_number(value):
                if not attentions and float(value) != 0.0:
                    raise UsageError(
                        f"preset field '{where}': {part}_blocks.{b} has no cross-attention; remove it or set 0."
                    )
                for a in attentions:
                    per_attention[(part, b, a)] = float(value)
            elif isinstance(value, list) and all(_is_number(v) for v in value):
                if len(value) != len(attentions) and not (not attentions and not any(value)):
                    raise UsageError(
                        f"preset field '{where}' has {len(value)} values but {part}_blocks.{b} "
                        f"has {len(attentions)} cross-attentions; give one per attention."
                    )
                for a, v in zip(attentions, value, strict=True):
                    per_attention[(part, b, a)] = float(v)
            else:
                raise UsageError(f"preset field '{where}' must be a number or a list of numbers.")
    mid = scales.get("mid", 0)
    if isinstance(mid, list) and len(mid) == 1 and _is_number(mid[0]):
        mid = mid[0]
    if not _is_number(mid):
        raise UsageError(f"preset field '{field}.mid' must be a number.")
    for a in structure.get(("mid", 0), set()):
        per_attention[("mid", 0, a)] = float(mid)
    return {name: per_attention.get(parsed[name], 0.0) for name in layer_names}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _required(weights: Mapping[str, torch.Tensor], key: str, source: str) -> torch.Tensor:
    if key not in weights:
        raise ModelError(
            f"@{source}@ has no tensor '{key}': it is not a plain SD1.5 IP-Adapter for this "
            "UNet; use h94/IP-Adapter models/ip-adapter_sd15.safetensors."
        )
    return weights[key]


def _load(module: nn.Module, state: dict[str, torch.Tensor], source: str, what: str = "image_proj") -> None:
    own = module.state_dict()
    for key, tensor in state.items():
        if tuple(own[key].shape) != tuple(tensor.shape):
            raise ModelError(
                f"@{source}@: {what} {key} has shape {tuple(tensor.shape)}, expected "
                f"{tuple(own[key].shape)}; use the IP-Adapter made for this UNet."
            )
    module.load_state_dict({k: v.to(own[k].dtype) for k, v in state.items()})
