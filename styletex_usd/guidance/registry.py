"""The guidance registry: ``--guidance`` / the preset's ``[guidance] name`` -> a Guidance peer.

A guidance registers itself with ``@GUIDANCES.register("name")`` on its class and builds itself
from the preset in ``from_config``. Its module is listed here so that the first lookup imports it.
"""

from __future__ import annotations

from pathlib import Path

from ..config import PipelineConfig
from ..plugins import Registry
from .base import Guidance

GUIDANCES: Registry[type[Guidance]] = Registry(
    "guidance",
    option="--guidance {name}",
    # The default (weights-free painter) first, then the optimised guidances.
    modules={
        "quilting": "styletex_usd.painting.guidance",
        "embedded": "styletex_usd.guidance.embedded",
        "styletex": "styletex_usd.guidance.styletex.guidance",
    },
)


def build_guidance(
    config: PipelineConfig, *, models_dir: Path | None, device: str, cache_dir: Path | None
) -> Guidance:
    guidance = GUIDANCES.find(config.guidance)
    return guidance.from_config(config, models_dir=models_dir, device=device, cache_dir=cache_dir)
