"""The guidance interface: what the optimiser asks of a guidance, and nothing more.

A guidance turns rendered views of a texture field into a loss whose gradient improves the texture.
The embedded (weights-free) guidance and the StyleTex diffusion guidance are peers behind it. A
guidance may instead paint the texture itself (``paints_texture``: the quilting painter), when what
it does is copy the style rather than score views: the run then asks it for the texture through
``paint`` and optimises nothing.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from ..datatypes import MeshData, ObjectPrompts, StyleReference

if TYPE_CHECKING:
    import torch

    from ..config import PipelineConfig


class _CPUByDefault:
    """The class-level default of ``Guidance.device``: the CPU, with torch imported on first read
    (a painting guidance's run never needs torch). An instance's own ``device`` takes precedence."""

    def __get__(self, instance, owner=None):
        import torch

        return torch.device("cpu")


@dataclass
class RenderedViews:
    """A batch of rendered views. Only ``rgb`` carries gradients (geometry is fixed)."""

    rgb: torch.Tensor  # (B, 3, H, W) in [0, 1], composited over the background color
    mask: torch.Tensor  # (B, 1, H, W) float in {0, 1}
    depth: torch.Tensor  # (B, 1, H, W) distance along the view axis, 0 on background
    normal_view: torch.Tensor  # (B, 3, H, W) camera-space unit normals (OpenGL axes), 0 on background


@dataclass
class PaintRequest:
    """One object to paint: what a painting guidance's ``paint`` gets."""

    mesh: MeshData  # with UVs
    style_feature: Any  # what ``encode_style`` returned for the object's style
    resolution: int  # texture side, texels
    padding: int  # gutter texels
    style_scale: float  # world units (stage units) the style image's width covers, scene-wide
    seed: int
    base_color: Any = None  # ``datatypes.BaseColor``: what the prim showed, when ``needs_base_color``
    scene_look: Any = None  # ``painting.looks.SceneLook``: what the whole scene showed (``wants_scene_look``)
    # ``geometry.texture_layout.TextureLayout``: the textures to paint (one per UDIM tile, each at its
    # own size; "tiled": one repeating texture); None: one ``resolution``^2 texture through ``mesh.uv``.
    layout: Any = None


@dataclass
class Painted:
    rgb: Any  # (R, R, 3) float32 sRGB numpy array, row 0 = top, gutters padded
    stats: dict[str, float] = field(default_factory=dict)  # recorded in the object's result
    tiles: list[Any] | None = None  # every texture of the request's layout, in its order; None: [rgb]


@dataclass
class GuidanceStep:
    loss: torch.Tensor  # scalar; ``loss.backward()`` puts the guidance's gradient on the field
    stats: dict[str, float] = field(default_factory=dict)  # for logs (e.g. "t", "nonfinite")


class Guidance(ABC):
    """A guidance peer. Registered with ``@GUIDANCES.register(name)`` (``guidance/registry.py``),
    built from a preset with :meth:`from_config`; the optimiser uses nothing but what is declared
    here, so every optional behaviour has a default."""

    #: Registry name, used by ``--guidance`` and recorded in summaries (set by the registry).
    name: ClassVar[str]

    #: Square render resolution this guidance wants the views in.
    render_resolution: int = 256

    #: Where the guidance computes; the optimiser trains the field there. Set from ``--device``.
    device: torch.device = _CPUByDefault()

    #: Whether objects may be textured side by side in worker processes (``--workers``), each
    #: building its own copy of this guidance; a guidance with large models says no, and one on a
    #: GPU always computes in the run's own process.
    runs_in_workers: ClassVar[bool] = True

    #: Whether this guidance paints each texture itself (``paint``) instead of guiding the optimiser
    #: (``step``); a painter's ``step`` is never called.
    paints_texture: ClassVar[bool] = False

    def computes_on_cpu(self) -> bool:
        """Whether ``device`` is the CPU. A guidance that never set one has the class default, the
        CPU, and is answered without importing torch."""
        device = self.__dict__.get("device")
        return device is None or device.type == "cpu"

    @classmethod
    def from_config(
        cls, config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None
    ) -> Guidance:
        """Build from the preset (``config.guidance_options[name]``), loading any models it needs
        from ``models_dir`` onto ``device``; ``cache_dir`` is where it may keep per-style caches."""
        raise NotImplementedError(f"the {cls.__name__} guidance is not built from a preset")

    @abstractmethod
    def describe(self) -> str:
        """One line for the CLI saying plainly what guidance runs (and on which models)."""

    @abstractmethod
    def identity(self) -> dict[str, Any]:
        """Everything about this guidance that changes results (config, model ids): cache keys use it."""

    @abstractmethod
    def encode_style(self, style: StyleReference) -> Any:
        """Compute the style feature of one reference image (ODCR for StyleTex). Called once per
        distinct style per run and shared by every object that uses it."""

    @abstractmethod
    def start_object(self, prompts: ObjectPrompts, style_feature: Any, seed: int) -> None:
        """Prepare for one object (text embeddings, schedules). Called before its first step."""

    @abstractmethod
    def step(self, views: RenderedViews, step: int, total_steps: int) -> GuidanceStep:
        """The loss for one iteration."""

    def base_color(self) -> torch.Tensor | None:
        """The (3,) sRGB color the field should start from (the current style's dominant one), so
        that surfaces no view sees do not keep the initial grey; None leaves the field as built."""
        return None

    def paint(self, request: PaintRequest) -> Painted:
        """The texture of one object, for a guidance that ``paints_texture``."""
        raise NotImplementedError(f"the {self.name} guidance guides an optimised field; it does not paint")

    def needs_base_color(self) -> bool:
        """Whether ``paint`` wants what each prim showed before (its ``PaintRequest.base_color``)."""
        return False

    @classmethod
    def wants_scene_look(cls, config: PipelineConfig) -> bool:
        """Whether a run with this preset settles what the whole scene showed before
        (``PaintRequest.scene_look``), over the whole scan, before objects are split up. A class
        method: a planner asks it without building the guidance."""
        return False

    def end_object(self) -> None:  # noqa: B027 - optional hook: most guidances hold no per-object state
        """Free per-object state (called after the last step)."""
