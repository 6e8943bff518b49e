"""The quilting guidance: the weights-free default, a peer of the others that paints each texture
directly from the style image (``painter.py``) instead of guiding an optimised field.

It copies the style's structure rather than matching its statistics: strokes, tiles, grout and
dots are the style image's own pixels, at one world scale across the scene (``style_scale``).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..config import PipelineConfig, config_from_options
from ..guidance.base import Guidance, Painted, PaintRequest
from ..guidance.registry import GUIDANCES
from .painter import PainterConfig, paint_texture

#: Bumped whenever the painter's output for the same inputs changes (cached results are then redone).
PAINTER_VERSION = 1


@GUIDANCES.register("quilting")
class QuiltingGuidance(Guidance):
    paints_texture = True
    render_resolution = 0  # renders nothing

    def __init__(self, config: PainterConfig | None = None) -> None:
        self.config = config or PainterConfig()

    @classmethod
    def from_config(cls, config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None):
        options = config.guidance_options.get("quilting", {})
        return cls(config_from_options(PainterConfig, options, where="preset [guidance.quilting]"))

    def describe(self) -> str:
        guide = self.config.content_guide
        return (
            "quilting (weights-free, CPU): the style image's own patches painted onto each object per "
            f"chart at one world scale; content guide: {guide}"
        )

    def identity(self) -> dict[str, Any]:
        return {"name": "quilting", "version": PAINTER_VERSION, "config": asdict(self.config)}

    def encode_style(self, style):
        return style.image  # the painter copies the image itself

    def start_object(self, prompts, style_feature, seed: int) -> None:
        pass  # nothing per object: ``paint`` takes everything it needs

    def step(self, views, step: int, total_steps: int):
        raise RuntimeError("the quilting guidance paints textures (paint); it has no optimisation step")

    def needs_base_color(self) -> bool:
        return self.config.content_guide == "albedo"

    def paint(self, request: PaintRequest) -> Painted:
        from .guides import albedo_guide, shading_guide

        guide = None
        if self.config.content_guide == "albedo" and request.base_color is not None:
            guide = albedo_guide(request.base_color)
        elif self.config.content_guide == "shading":
            guide = shading_guide(request.mesh)
        painting = paint_texture(
            request.mesh,
            request.style_feature,
            style_scale=request.style_scale,
            resolution=request.resolution,
            padding=request.padding,
            config=self.config,
            seed=request.seed,
            guide=guide,
            texture_layout=request.layout,
        )
        return Painted(painting.rgb, painting.stats, painting.tiles)
