"""The quilting guidance: the weights-free default, a peer of the others that paints each texture
directly from the style image (``painter.py``) instead of guiding an optimised field.

It copies the style's structure rather than matching its statistics: strokes, tiles, grout and
dots are the style image's own pixels, at one world scale across the scene (``style_scale``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import PipelineConfig, config_from_options
from ..guidance.base import Guidance, Painted, PaintRequest
from ..guidance.registry import GUIDANCES
from .config import PainterConfig
from .uniqueness import StyleUniqueness, analyse_style

#: Bumped whenever the painter's output for the same inputs changes (cached results are then redone).
#: 2: the subject guard, the scene-wide look guide (``looks.py``) and tone balance towards it.
PAINTER_VERSION = 2


@dataclass(frozen=True)
class PaintStyle:
    """The quilting guidance's style feature: the image and what it shows once (``uniqueness``)."""

    image: np.ndarray
    uniqueness: StyleUniqueness | None


@GUIDANCES.register("quilting")
class QuiltingGuidance(Guidance):
    paints_texture = True
    render_resolution = 0  # renders nothing

    def __init__(self, config: PainterConfig | None = None) -> None:
        self.config = config or PainterConfig()
        self._look_maps: dict[tuple[str, int], Any] = {}

    @staticmethod
    def painter_config(config: PipelineConfig) -> PainterConfig:
        options = config.guidance_options.get("quilting", {})
        return config_from_options(PainterConfig, options, where="preset [guidance.quilting]")

    @classmethod
    def from_config(cls, config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None):
        return cls(cls.painter_config(config))

    @classmethod
    def wants_scene_look(cls, config: PipelineConfig) -> bool:
        return cls.painter_config(config).content_guide == "albedo"

    def describe(self) -> str:
        guide = self.config.content_guide
        if guide == "albedo" and self.config.colors == "objects":
            guide = "albedo (each object's old look: lightness mapped scene-wide onto the style's, its own colours)"
        elif guide == "albedo":
            guide = "albedo (each object's old look, mapped scene-wide onto the style's tones and hues)"
        guard = "; what the style shows once is not copied" if self.config.subject_guard else ""
        return (
            "quilting (weights-free, CPU): the style image's own patches painted onto each object per "
            f"chart at one world scale; content guide: {guide}{guard}"
        )

    def identity(self) -> dict[str, Any]:
        return {"name": "quilting", "version": PAINTER_VERSION, "config": asdict(self.config)}

    def encode_style(self, style):
        # The painter copies the image itself; what it shows once is found here, once per style.
        uniqueness = analyse_style(style.image) if self.config.subject_guard else None
        return PaintStyle(np.asarray(style.image, np.float32), uniqueness)

    def start_object(self, prompts, style_feature, seed: int) -> None:
        pass  # nothing per object: ``paint`` takes everything it needs

    def step(self, views, step: int, total_steps: int):
        raise RuntimeError("the quilting guidance paints textures (paint); it has no optimisation step")

    def needs_base_color(self) -> bool:
        return self.config.content_guide == "albedo"

    def look_map(self, scene_look, style: PaintStyle):
        """The scene-to-style map of one style (``looks.LookMap``), built once per scene and style."""
        from .looks import LookMap

        key = (scene_look.identity, id(style))
        if key not in self._look_maps:
            self._look_maps = {k: v for k, v in self._look_maps.items() if k[0] == scene_look.identity}
            own_hue = self.config.colors == "objects"
            look_map = LookMap.build(scene_look, style.image, strength=self.config.look_strength, own_hue=own_hue)
            self._look_maps[key] = (style, look_map)
        return self._look_maps[key][1]

    def paint(self, request: PaintRequest) -> Painted:
        from .guides import shading_guide
        from .looks import LookGuide, scene_look
        from .painter import paint_texture  # the FFT and max-flow machinery: only when painting

        style = request.style_feature
        if not isinstance(style, PaintStyle):  # an image, as callers outside a run may give
            style = PaintStyle(np.asarray(style, np.float32), None)
        guide = None
        look = request.scene_look
        if self.config.content_guide == "albedo" and request.base_color is not None:
            if look is None:  # painted outside a run: the object is its own scene
                look = scene_look([(request.mesh, request.base_color)])
            if not look.flat:  # a scene of one flat colour gives no guide: the style's own mix
                guide = LookGuide(self.look_map(look, style), request.base_color)
        elif self.config.content_guide == "shading":
            guide = shading_guide(request.mesh)
        painting = paint_texture(
            request.mesh,
            style.image,
            style_scale=request.style_scale,
            resolution=request.resolution,
            padding=request.padding,
            config=self.config,
            seed=request.seed,
            guide=guide,
            uniqueness=style.uniqueness,
            texture_layout=request.layout,
        )
        return Painted(painting.rgb, painting.stats, painting.tiles)
