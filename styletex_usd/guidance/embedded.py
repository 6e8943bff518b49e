"""The embedded guidance: a weights-free style loss that runs anywhere, on a CPU in seconds.

Each step compares the rendered views with the style image through distributions, never pixel to
pixel: at every level of a blurred pyramid, random color patches taken from the foreground of the
views are matched to the style's patches of the same level by a sliced Wasserstein distance (random
unit directions, redrawn every step), and a 1x1 term matches the color histogram (the palette's
proportions). Coarse levels carry the layout of color masses, fine levels the brush and grain;
the finest level uses dilated patches so a 5x5 patch sees a 9x9 neighbourhood, enough to tell an
elongated stroke from a dot. A share of the projection directions (``oriented_share``) are
elongated oriented ridge/edge filters rather than random ones: matching the distribution of
those responses is what turns round blotches into long strokes. Multi-view consistency comes
from the single shared texture field.

Text prompts are recorded but not used: there is no language or diffusion model here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F

from ..config import PipelineConfig, config_from_options
from ..devices import resolve_device
from .base import Guidance, GuidanceStep, ObjectPrompts, RenderedViews, StyleReference
from .patch_stats import (
    color_basis,
    oriented_directions,
    pyramid,
    random_directions,
    sample_patches,
    separable_directions,
    sliced_wasserstein,
)
from .registry import GUIDANCES

VERSION = 1  # bump when the loss changes in a way that changes results (cache keys use it)


@dataclass(frozen=True)
class EmbeddedConfig:
    render_resolution: int = 256  # the resolution the loss sees
    # Views are rendered this many times larger and box-filtered down before the loss: every texel
    # under a pixel then gets a gradient (no aliasing, far less speckle on fine texture levels).
    supersample: int = 2
    levels: int = 4  # pyramid levels: full, 1/2, 1/4, 1/8 resolution
    patch_size: int = 5
    # Dilation of the patch per level (finest first); the last value repeats for further levels.
    dilations: tuple[int, ...] = (2, 1)
    level_weights: tuple[float, ...] = (1.0,)  # finest first; the last value repeats
    patches: int = 4096  # foreground patches drawn from the views per level and step
    style_patches: int = 16384  # style patches kept per level (drawn once per style)
    directions: int = 64  # random projection directions per level, redrawn every step
    # Share of those directions that are elongated oriented ridge/edge filters instead of random
    # spatial filters: they see a stroke's length and direction, which random filters barely do.
    oriented_share: float = 0.0
    color_weight: float = 4.0  # the 1x1 (palette) sliced Wasserstein term
    color_samples: int = 4096  # foreground pixels it sees per step (all of them when fewer)
    tv_weight: float = 0.0  # optional smoothness prior over foreground pixels
    # Patch directions take their color part along the style's principal color axes; this share
    # of the largest axis is added to every axis so off-palette hues are still pushed back.
    color_floor: float = 0.1
    # The style image's shorter side is resized to style_scale * render_resolution before its
    # patches are taken: it sets how large the style's strokes appear in the views.
    style_scale: float = 1.0
    seed: int = 0  # draws the style's patch sets (so a style encodes the same in every run)

    def __post_init__(self) -> None:
        if self.levels < 1 or self.patch_size < 1 or self.patch_size % 2 == 0:
            raise ValueError("need levels >= 1 and an odd patch_size >= 1")
        if self.supersample < 1:
            raise ValueError("supersample must be >= 1")
        if self.render_resolution < 16 or self.style_scale <= 0:
            raise ValueError("need render_resolution >= 16 and style_scale > 0")
        if not self.dilations or min(self.dilations) < 1 or not self.level_weights:
            raise ValueError("dilations (each >= 1) and level_weights must not be empty")

    def dilation(self, level: int) -> int:
        return self.dilations[min(level, len(self.dilations) - 1)]

    def level_weight(self, level: int) -> float:
        return self.level_weights[min(level, len(self.level_weights) - 1)]


@dataclass
class StylePatchSets:
    """A style's precomputed statistics: per pyramid level, a fixed random set of patches."""

    sha256: str
    levels: list[torch.Tensor]  # (S_l, 3 * k * k) per level
    colors: torch.Tensor  # (S, 3)
    basis: torch.Tensor  # (3, 3) color directions shaped like the style's color spread
    size: tuple[int, int] = (0, 0)  # (H, W) the style was resized to


@dataclass
class _ObjectState:
    style: StylePatchSets
    gen: torch.Generator
    prompts: ObjectPrompts
    log: dict[str, float] = field(default_factory=dict)


@GUIDANCES.register("embedded")
class EmbeddedGuidance(Guidance):
    def __init__(self, config: EmbeddedConfig | None = None, *, device: str | torch.device | None = "cpu"):
        self.config = config or EmbeddedConfig()
        # What the optimiser renders; the loss box-filters it back to config.render_resolution.
        self.render_resolution = self.config.render_resolution * self.config.supersample
        self.device = resolve_device(device)
        self._object: _ObjectState | None = None

    @classmethod
    def from_config(
        cls, config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None
    ) -> EmbeddedGuidance:
        options = config.guidance_options.get(cls.name, {})
        return cls(config_from_options(EmbeddedConfig, options, where="preset [guidance.embedded]"), device=device)

    # -- Guidance interface -------------------------------------------------------------------
    def describe(self) -> str:
        return (
            "embedded (weights-free multi-scale patch sliced-Wasserstein style loss; "
            "no diffusion model, text prompts are recorded but not used)"
        )

    def identity(self) -> dict[str, Any]:
        return {"name": self.name, "version": VERSION, "config": asdict(self.config)}

    def encode_style(self, style: StyleReference) -> StylePatchSets:
        cfg = self.config
        image = torch.as_tensor(style.image, dtype=torch.float32).permute(2, 0, 1)[None].contiguous()
        image = image[:, :3].clamp(0, 1)
        h, w = image.shape[-2:]
        scale = cfg.style_scale * cfg.render_resolution / min(h, w)
        size = (max(8, round(h * scale)), max(8, round(w * scale)))
        if size != (h, w):
            image = F.interpolate(image, size=size, mode="bilinear", align_corners=False, antialias=True).clamp(0, 1)
        image = image.to(self.device)
        gen = torch.Generator().manual_seed(_seed_from(style.sha256, cfg.seed))
        imgs, _ = pyramid(image, cfg.levels)
        levels = [
            sample_patches(img, None, cfg.patch_size, cfg.dilation(i), cfg.style_patches, gen)
            for i, img in enumerate(imgs)
        ]
        colors = sample_patches(image, None, 1, 1, cfg.color_samples * 2, gen)
        basis = color_basis(colors, cfg.color_floor)
        return StylePatchSets(sha256=style.sha256, levels=levels, colors=colors, basis=basis, size=size)

    def start_object(self, prompts: ObjectPrompts, style_feature: StylePatchSets, seed: int) -> None:
        self._object = _ObjectState(style=style_feature, gen=torch.Generator().manual_seed(int(seed)), prompts=prompts)

    def step(self, views: RenderedViews, step: int, total_steps: int) -> GuidanceStep:
        if self._object is None:
            raise RuntimeError("EmbeddedGuidance.step called before start_object")
        return GuidanceStep(*self.loss(views.rgb, views.mask, self._object.style, self._object.gen))

    def base_color(self) -> torch.Tensor | None:
        """The current style's mean color: the optimiser starts fields there (optional hook)."""
        if self._object is None:
            return None
        return self._object.style.colors.mean(dim=0).cpu()

    def end_object(self) -> None:
        self._object = None

    # -- the loss ------------------------------------------------------------------------------
    def loss(
        self, rgb: torch.Tensor, mask: torch.Tensor | None, style: StylePatchSets, gen: torch.Generator
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """Style loss of images (B, 3, H, W) against ``style``; only foreground patches count."""
        cfg = self.config
        total = rgb.sum() * 0.0  # keeps the graph when no patch is usable
        rgb, mask = downsample(rgb, mask, rgb.shape[-1] // cfg.render_resolution)
        stats: dict[str, float] = {}
        imgs, masks = pyramid(rgb, cfg.levels, mask)
        for level, img in enumerate(imgs):
            if level >= len(style.levels) or cfg.level_weight(level) == 0:
                continue
            ours = sample_patches(
                img, None if masks is None else masks[level], cfg.patch_size, cfg.dilation(level), cfg.patches, gen
            )
            if ours.shape[0] < 16:  # too little foreground at this scale to say anything
                continue
            n_oriented = round(cfg.directions * cfg.oriented_share)
            dirs = separable_directions(cfg.patch_size, style.basis, cfg.directions - n_oriented, gen, rgb.device)
            if n_oriented > 0:
                dirs = torch.cat(
                    [
                        dirs,
                        oriented_directions(
                            cfg.patch_size, cfg.dilation(level), style.basis, n_oriented, gen, rgb.device
                        ),
                    ],
                    dim=1,
                )
            sw = sliced_wasserstein(ours, style.levels[level], dirs, gen)
            stats[f"sw{level}"] = float(sw.detach())
            total = total + cfg.level_weight(level) * sw
        if cfg.color_weight > 0:
            ours = sample_patches(rgb, mask, 1, 1, cfg.color_samples, gen)
            if ours.shape[0] >= 16:
                dirs = torch.cat([torch.eye(3, device=rgb.device), random_directions(3, 13, gen, rgb.device)], dim=1)
                sw = sliced_wasserstein(ours, style.colors, dirs, gen)
                stats["color"] = float(sw.detach())
                total = total + cfg.color_weight * sw
        if cfg.tv_weight > 0:
            m = torch.ones_like(rgb[:, :1]) if mask is None else mask
            dx = (rgb[..., :, 1:] - rgb[..., :, :-1]).abs() * (m[..., :, 1:] * m[..., :, :-1])
            dy = (rgb[..., 1:, :] - rgb[..., :-1, :]).abs() * (m[..., 1:, :] * m[..., :-1, :])
            tv = (dx.sum() + dy.sum()) / m.sum().clamp_min(1.0)
            stats["tv"] = float(tv.detach())
            total = total + cfg.tv_weight * tv
        return total, stats


def downsample(rgb: torch.Tensor, mask: torch.Tensor | None, factor: int) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Box-filter supersampled views; a pixel stays foreground only if all its sub-pixels are."""
    if factor <= 1:
        return rgb, mask
    rgb = F.avg_pool2d(rgb, factor)
    if mask is not None:
        mask = -F.max_pool2d(-mask, factor)
    return rgb, mask


def _seed_from(sha256: str, seed: int) -> int:
    try:
        base = int(sha256[:8], 16)
    except ValueError:
        base = 0
    return (base ^ int(seed)) & 0x7FFFFFFF
