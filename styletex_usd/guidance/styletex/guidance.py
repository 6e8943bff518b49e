"""``StyleTexGuidance``: the paper's guidance (ODCR style + depth/normal ControlNets + ISM) behind the
``Guidance`` interface.

Per iteration (``step``): VAE-encode the rendered views (with grad), DDIM-invert them to x_s and x_t
with the empty prompt / no style / no ControlNet (``ism.py``), evaluate the four conditions at x_t in
ONE UNet + ControlNet call, combine them (paper Eq. 7-8) and return the ISM surrogate loss whose
gradient flows through the VAE encoder and the renderer into the texture field.

The maths is in ``ism.py`` (pure, tested with a toy predictor); this class only binds the
``predict(x, t, conds)`` callable to the models and keeps the per-object state (text embeddings,
style tokens, the seeded generator). Models are loaded by ``models.load_components``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F

from ...config import PipelineConfig
from ...errors import UsageError
from ..base import Guidance, GuidanceStep, ObjectPrompts, RenderedViews, StyleReference
from ..registry import GUIDANCES
from .control import ControlImages, control_images
from .ism import CONDITIONS, IsmConfig, ism_loss, ism_update, schedule

# Keys of [guidance.styletex] that other parts read: the models table (spec.py) and the style layer
# set (ip_adapter.py's diffusers-dict form).
PASSTHROUGH_KEYS = ("models", "style_layers")
ISM_TOP_KEYS = ("lambda_cfg", "lambda_style", "grad_scale")


@dataclass(frozen=True)
class StyleTexConfig:
    """``[guidance.styletex]`` of the preset (all numbers are data; defaults = the paper / release)."""

    render_resolution: int = 512  # SD1.5's native size -> 64x64x4 latents (release: 512x512)
    # "auto": fp32 on CPU; on CUDA bf16 where supported, else fp16 (models.resolve_dtype; the release
    # used fp16 weights and hid the resulting NaNs with nan_to_num); or "fp32" / "fp16" / "bf16".
    dtype: str = "auto"
    # ControlNet conditioning scales [normal, depth]: 0.6 each, then 0.2 each once the step is past
    # control_switch_step (release: condition_scales, condition_scales_anneal, control_anneal_start_step
    # 700, applied when global_step > 700).
    control_scales: tuple[float, float] = (0.6, 0.6)
    control_scales_late: tuple[float, float] = (0.2, 0.2)
    control_switch_step: int = 700
    negative_prompt: str = ""  # the "unconditional" prompt: empty, as LucidDreamer's inversion uses
    channels_last: bool = True  # on CUDA only: faster convolutions
    ism: IsmConfig = field(default_factory=IsmConfig)

    @classmethod
    def from_options(cls, options: dict[str, Any]) -> StyleTexConfig:
        """Read the preset table; ``lambda_cfg``/``lambda_style``/``grad_scale``/``ism_target`` may sit
        at the top level (where the method's weights read naturally) and the schedule under
        ``[guidance.styletex.ism]``."""
        options = dict(options)
        for key in PASSTHROUGH_KEYS:
            options.pop(key, None)
        ism_table = dict(options.pop("ism", {}) or {})
        for key in ISM_TOP_KEYS:
            if key in options:
                ism_table[key] = options.pop(key)
        if "ism_target" in options:
            ism_table["target"] = options.pop("ism_target")
        known = {f.name for f in fields(cls)} - {"ism"}
        unknown = sorted(set(options) - known)
        if unknown:
            allowed = sorted(known | set(PASSTHROUGH_KEYS) | set(ISM_TOP_KEYS) | {"ism", "ism_target"})
            raise UsageError(
                f"preset field 'guidance.styletex.{unknown[0]}' is unknown; use one of {', '.join(allowed)}."
            )
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
        for key in ("control_scales", "control_scales_late"):
            if key in values and len(values[key]) != 2:
                raise UsageError(f"preset field 'guidance.styletex.{key}' needs two numbers: [normal, depth].")
        if "dtype" in values and values["dtype"] not in ("auto", "fp32", "fp16", "bf16"):
            raise UsageError(
                f"preset field 'guidance.styletex.dtype' = {values['dtype']!r}: use auto, fp32, fp16 or bf16."
            )
        return cls(ism=IsmConfig.from_dict(ism_table), **values)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def resolve_models_dir(models_dir: Path | None) -> Path | None:
    """``--models DIR``, else ``$STYLETEX_MODELS``, else None (= the Hugging Face cache)."""
    if models_dir is not None:
        return Path(models_dir)
    env = os.environ.get("STYLETEX_MODELS")
    return Path(env) if env else None


@GUIDANCES.register("styletex")
class StyleTexGuidance(Guidance):
    # Several GiB of models: loaded once, in the run's process, not once per worker.
    runs_in_workers = False

    def __init__(
        self, components, spec, config: StyleTexConfig, *, style_layers: Any = None, cache_dir: Path | None = None
    ) -> None:
        self.components = components
        self.spec = spec
        self.config = config
        self.render_resolution = int(config.render_resolution)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.device = torch.device(components.device)
        self.dtype = components.dtype
        self.style_layers = style_layers
        if style_layers is not None:
            components.style.set_layer_scales(style_layers)
        self.alphas_cumprod = components.scheduler.alphas_cumprod.to(self.device, torch.float32)
        self.vae_scale = float(getattr(components.vae.config, "scaling_factor", 0.18215))
        for module in self._modules():
            module.requires_grad_(False)
            module.eval()
        if self.device.type == "cuda" and config.channels_last:
            for module in (components.unet, *components.controlnets, components.vae):
                module.to(memory_format=torch.channels_last)
        self._text_cache: dict[str, torch.Tensor] = {}
        self._object: _ObjectState | None = None

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_config(
        cls, config: PipelineConfig, *, models_dir: Path | None, device: str = "auto", cache_dir: Path | None = None
    ) -> StyleTexGuidance:
        from .models import load_components
        from .spec import ModelSpec

        options = dict(config.guidance_options.get(cls.name, {}))
        spec = ModelSpec.from_dict(options.get("models", {}))
        cfg = StyleTexConfig.from_options(options)
        components = load_components(spec, models_dir=resolve_models_dir(models_dir), device=device, dtype=cfg.dtype)
        return cls(components, spec, cfg, style_layers=options.get("style_layers"), cache_dir=cache_dir)

    def _modules(self):
        c = self.components
        return [
            c.unet,
            c.vae,
            c.text_encoder,
            *c.controlnets,
            c.image_encoder,
            c.odcr_text_encoder,
            c.style.image_proj,
        ]

    # -- Guidance interface --------------------------------------------------------------------
    def describe(self) -> str:
        s = self.spec
        dtype = str(self.dtype).replace("torch.", "")
        return (
            f"StyleTex ISM: {s.sd15} + ControlNets {s.controlnet_normal}, {s.controlnet_depth} + "
            f"IP-Adapter {s.ip_adapter} ({s.ip_adapter_weight}) + ODCR {s.odcr_text}; "
            f"{self.device.type} {dtype}, {self.render_resolution}px"
        )

    def identity(self) -> dict[str, Any]:
        return {
            "guidance": self.name,
            "models": self.spec.to_dict(),
            # the loader's identity of the weights actually loaded (ids or random size + seed, dtype)
            "weights": dict(self.components.identity),
            "options": self.config.to_dict(),
            "style_layers": self.components.style.layer_scales(),
        }

    def encode_style(self, style: StyleReference) -> torch.Tensor:
        """The ODCR style feature f_s (1, D), computed once per (image, content prompt) and cached on
        disk by content hash (``odcr.style_feature_cached``)."""
        from .odcr import style_feature_cached

        return style_feature_cached(self.components, style, cache_dir=self.cache_dir)

    def start_object(self, prompts: ObjectPrompts, style_feature: Any, seed: int) -> None:
        embeddings = {
            "uncond": self.text_embedding(self.config.negative_prompt),
            "y": self.text_embedding(prompts.prompt),
            "y_ref": self.text_embedding(prompts.content_prompt),
        }
        embeddings["style"] = embeddings["y"]  # the style sample is y's text + the style tokens
        embeddings["invert"] = embeddings["uncond"]
        with torch.no_grad():
            feature = torch.as_tensor(style_feature).to(self.device).reshape(1, -1)
            tokens = self.components.style.tokens(feature).to(self.dtype)
        self._object = _ObjectState(
            embeddings=embeddings, style_tokens=tokens, generator=torch.Generator().manual_seed(int(seed))
        )

    def end_object(self) -> None:
        self._object = None

    def text_embedding(self, text: str) -> torch.Tensor:
        """(1, 77, C) CLIP text-encoder hidden states, cached per text (objects share them)."""
        if text not in self._text_cache:
            c = self.components
            ids = c.tokenizer(
                text,
                padding="max_length",
                max_length=c.tokenizer.model_max_length,
                truncation=True,
                return_tensors="pt",
            ).input_ids.to(self.device)
            with torch.no_grad():
                self._text_cache[text] = c.text_encoder(ids)[0].to(self.dtype)
        return self._text_cache[text]

    def control_scales(self, step: int) -> tuple[float, float]:
        late = step > self.config.control_switch_step
        return tuple(self.config.control_scales_late if late else self.config.control_scales)

    def step(self, views: RenderedViews, step: int, total_steps: int) -> GuidanceStep:
        state = self._object
        if state is None:
            raise RuntimeError("StyleTexGuidance.step called before start_object")
        cfg = self.config
        res = self.render_resolution
        rgb = views.rgb.to(self.device)
        if rgb.shape[-1] != res or rgb.shape[-2] != res:
            rgb = F.interpolate(rgb, size=(res, res), mode="bilinear", align_corners=False, antialias=True)
        control = control_images(
            views.normal_view.to(self.device), views.depth.to(self.device), views.mask.to(self.device), res
        )
        x0 = self.encode_latents(rgb, state.generator)
        timesteps = schedule(step, cfg.ism, state.generator)
        noise = torch.randn(x0.shape, generator=state.generator).to(self.device) if cfg.ism.start_noise else None
        predict = self._predictor(state, control, self.control_scales(step))
        update = ism_update(x0.detach().float(), timesteps, predict, self.alphas_cumprod, cfg.ism, noise=noise)
        stats = {
            "t": float(timesteps.t),
            "s": float(timesteps.s),
            "delta_t": float(timesteps.delta_t),
            "w": update.weight,
        }
        grad = update.grad
        if not bool(torch.isfinite(grad).all()):
            # Never papered over (the release's nan_to_num): the loss is NaN, so the optimiser skips
            # the update and counts the step (optimize.py); its graph still carries an exactly-zero
            # gradient, so even a caller that steps anyway leaves the field untouched. Reported as
            # "grad_nonfinite" (not "nonfinite", the optimiser's running count, which this would
            # overwrite in the merged step stats).
            stats["grad_nonfinite"] = 1.0
            loss = (x0 * 0.0).sum() + torch.tensor(math.nan, device=x0.device)
            return GuidanceStep(loss=loss, stats=stats)
        loss = ism_loss(x0.float(), grad)
        stats["grad_norm"] = float(grad.norm())
        return GuidanceStep(loss=loss, stats=stats)

    # -- pieces ----------------------------------------------------------------------------------
    def autocast(self):
        if self.device.type == "cuda" and self.dtype in (torch.float16, torch.bfloat16):
            return torch.autocast("cuda", dtype=self.dtype)
        return nullcontext()

    def encode_latents(self, rgb: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """x0 = VAE-encode(rgb * 2 - 1) * scaling_factor, WITH grad (a seeded sample of the posterior,
        as the release's ``latent_dist.sample()``)."""
        vae = self.components.vae
        image = (rgb * 2.0 - 1.0).to(self.dtype)
        if self.device.type == "cuda" and self.config.channels_last:
            image = image.contiguous(memory_format=torch.channels_last)
        with self.autocast():
            dist = vae.encode(image).latent_dist
        mean, std = dist.mean.float(), dist.std.float()
        eps = torch.randn(mean.shape, generator=generator).to(mean.device)
        return (mean + std * eps) * self.vae_scale

    def _predictor(self, state: _ObjectState, control: ControlImages, scales: Sequence[float]):
        c = self.components
        control_inputs = [control.normal.to(self.dtype), control.depth.to(self.dtype)]

        def predict(x: torch.Tensor, t: int, conds: Sequence[str]) -> torch.Tensor:
            n, batch = len(conds), x.shape[0]
            xb = x.to(self.dtype).repeat(n, 1, 1, 1)
            emb = torch.cat([state.embeddings[name].expand(batch, -1, -1) for name in conds])
            tt = torch.full((n * batch,), int(t), device=self.device, dtype=torch.long)
            kwargs: dict[str, Any] = {}
            down = mid = None
            if tuple(conds) != ("invert",):
                mask = torch.tensor([1.0 if name == "style" else 0.0 for name in conds], device=self.device)
                kwargs["cross_attention_kwargs"] = {
                    "style_tokens": state.style_tokens.expand(n * batch, -1, -1),
                    "style_mask": mask.repeat_interleave(batch),
                }
                with self.autocast():
                    for net, image, scale in zip(c.controlnets, control_inputs, scales, strict=True):
                        d, m = net(
                            xb,
                            tt,
                            encoder_hidden_states=emb,
                            controlnet_cond=image.repeat(n, 1, 1, 1),
                            conditioning_scale=float(scale),
                            return_dict=False,
                        )
                        down = list(d) if down is None else [a + b for a, b in zip(down, d, strict=True)]
                        mid = m if mid is None else mid + m
            with self.autocast():
                out = c.unet(
                    xb,
                    tt,
                    encoder_hidden_states=emb,
                    down_block_additional_residuals=down,
                    mid_block_additional_residual=mid,
                    return_dict=False,
                    **kwargs,
                )[0]
            return out.float().view(n, batch, *x.shape[1:])

        return predict


@dataclass
class _ObjectState:
    embeddings: dict[str, torch.Tensor]
    style_tokens: torch.Tensor
    generator: torch.Generator


__all__ = ["CONDITIONS", "StyleTexConfig", "StyleTexGuidance", "resolve_models_dir"]
