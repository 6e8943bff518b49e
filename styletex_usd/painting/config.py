"""The quilting painter's settings: the ``[guidance.quilting]`` table of a preset.

Kept apart from ``painter.py`` so that reading a preset (``stylize --check``, ``plan``) costs no
import of the painter's FFT and max-flow machinery.
"""

from __future__ import annotations

from dataclasses import dataclass

from .charts import chart_directions

CONTENT_GUIDES = ("none", "albedo", "shading")
COLOR_MODES = ("objects", "painting")  # colours.py


@dataclass(frozen=True)
class PainterConfig:
    """The ``[guidance.quilting]`` table of a preset."""

    directions: int = 14  # chart directions: 6, 14 or 26 (charts.py)
    # The style is painted at most this many pixels across its width (it is shrunk first when larger):
    # the cost of quilting grows with the style's area, and finer detail than this rarely reaches a
    # texel of a scene's texture anyway.
    style_pixels: int = 256
    # Painting pixels per texel, at most: below 1 the painting is read magnified (bilinear) on objects
    # whose texels are finer than the style's own pixels would need, for a cost that falls with its
    # square (preview: 0.5).
    texel_fraction: float = 1.0
    block: float = 0.25  # quilting block side, as a fraction of the style image's width
    overlap: float = 0.25  # of the block
    tolerance: float = 0.1  # blocks within (1 + tolerance) of the best match are drawn at random
    feather: int = 1  # pixels blended across each quilting cut
    balance: float = 2.0  # tone balance of quilting: keeps the style's mix of marks and ground
    seam_band: float = 0.25  # half-width of the band where chart borders are cut, in blocks
    chart_tolerance: float = 0.1  # cosine a triangle gives up to join its neighbours' chart
    content_guide: str = "albedo"  # "none", "albedo" or "shading": what steers dark and light marks
    guide_weight: float = 2.0  # weight of the guide against matching the neighbours
    # Never copy what the style image shows once (its subject): blocks and continued copies that
    # would hold a window without a near twin are refused (uniqueness.py, guard.py).
    subject_guard: bool = True
    # How far the look guide spreads the objects' tones over the style's range (1: the scene's darkest
    # surface asks for the style's darkest tone; less keeps every object nearer the style's own mix).
    look_strength: float = 1.0
    # Uniform usage: a source place copied before costs this share of a good match more per copy. Off:
    # an object that asks for the style's rarest tone has to reuse the few places that have it.
    usage: float = 0.0
    # Under a colour guide, quilt the style's brushwork with its tones set aside and let the object's
    # look move the tone it was copied with (brushwork.py): every place of the style can then serve
    # every object.
    brushwork: bool = True
    # Even coverage of the style by the blocks copied (quilting.QuiltConfig.coverage); with the
    # brushwork split it no longer fights the look guide, since any place serves any tone.
    coverage: float = 0.0
    # With the brushwork split, each texel's tone is the style's own where its brushwork came from,
    # moved by the object's look (its old colour mapped onto the style, less where the scene's median
    # look goes): this share of that move in a* and b* ...
    look_tone: float = 1.0
    # ... and this share in lightness (what keeps a prop's old pattern, a checker or planks, legible).
    look_lightness: float = 1.0
    # Whose colours the objects wear (colours.py): "objects", each its own hue under the painting's
    # brushwork and lightness, or "painting", the painting's palette (look_tone applies to it alone).
    colors: str = "objects"

    def __post_init__(self) -> None:
        chart_directions(self.directions)  # raises on a count it does not know
        if not 0.0 < self.block <= 1.0:
            raise ValueError(f"block = {self.block}: give a fraction of the style width in (0, 1]")
        if not 0.0 < self.overlap < 0.5:
            raise ValueError(f"overlap = {self.overlap}: give a fraction of the block in (0, 0.5)")
        if self.style_pixels < 16:
            raise ValueError(f"style_pixels = {self.style_pixels}: give 16 or more")
        if not 0.0 < self.texel_fraction <= 1.0:
            raise ValueError(f"texel_fraction = {self.texel_fraction}: give a fraction in (0, 1]")
        if self.seam_band < 0:
            raise ValueError(f"seam_band = {self.seam_band}: give 0 (hard chart borders) or more")
        if self.content_guide not in CONTENT_GUIDES:
            raise ValueError(f"content_guide = {self.content_guide!r}: choose one of {', '.join(CONTENT_GUIDES)}")
        if self.guide_weight < 0:
            raise ValueError(f"guide_weight = {self.guide_weight}: give 0 or more")
        if not 0.0 <= self.look_strength <= 1.0:
            raise ValueError(f"look_strength = {self.look_strength}: give a fraction in [0, 1]")
        if not 0.0 <= self.look_lightness <= 1.0:
            raise ValueError(f"look_lightness = {self.look_lightness}: give a fraction in [0, 1]")
        if not 0.0 <= self.look_tone <= 1.0:
            raise ValueError(f"look_tone = {self.look_tone}: give a fraction in [0, 1]")
        if self.colors not in COLOR_MODES:
            raise ValueError(f"colors = {self.colors!r}: choose one of {', '.join(COLOR_MODES)}")
        if self.coverage < 0:
            raise ValueError(f"coverage = {self.coverage}: give 0 (no coverage term) or more")
        if self.usage < 0:
            raise ValueError(f"usage = {self.usage}: give 0 (no usage term) or more")
