"""``build_guidance``: ``--guidance`` name -> a Guidance peer."""

from __future__ import annotations

from pathlib import Path

from ..config import PipelineConfig, config_from_options
from ..errors import UsageError
from .base import Guidance

GUIDANCE_NAMES = ("embedded", "styletex")


def build_guidance(
    config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None
) -> Guidance:
    if config.guidance == "embedded":
        from .embedded import EmbeddedConfig, EmbeddedGuidance

        options = config.guidance_options.get("embedded", {})
        cfg = config_from_options(EmbeddedConfig, options, where="preset [guidance.embedded]")
        return EmbeddedGuidance(cfg, device=device)
    if config.guidance == "styletex":
        # Imported lazily: diffusers and friends are an optional extra.
        from .styletex.guidance import StyleTexGuidance

        return StyleTexGuidance.from_config(config, models_dir=models_dir, device=device, cache_dir=cache_dir)
    raise UsageError(f"--guidance {config.guidance}: unknown guidance; choose one of {', '.join(GUIDANCE_NAMES)}.")
