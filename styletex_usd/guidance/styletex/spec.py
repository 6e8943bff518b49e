"""Which model components the StyleTex guidance uses: the ``[guidance.styletex.models]`` preset table.

Each field is a Hugging Face repo id ("org/repo") or a local folder holding that repo's own file
layout. The defaults are the authors' release (docs/method.md, "The authors' release defaults"),
except SD1.5's id: ``runwayml/stable-diffusion-v1-5`` was withdrawn from the hub and its files now live
at ``stable-diffusion-v1-5/stable-diffusion-v1-5``; either id is accepted and each stands in for the
other when only one is present (``REPO_ALIASES``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from ...errors import UsageError

SD15_ID = "stable-diffusion-v1-5/stable-diffusion-v1-5"
SD15_WITHDRAWN_ID = "runwayml/stable-diffusion-v1-5"

# Repos holding identical files under two ids: looked up in order when the named one is absent.
REPO_ALIASES: dict[str, tuple[str, ...]] = {
    SD15_ID: (SD15_WITHDRAWN_ID,),
    SD15_WITHDRAWN_ID: (SD15_ID,),
}


@dataclass(frozen=True)
class ModelSpec:
    """Model ids (or local folders) of every component; built from the preset table."""

    sd15: str = SD15_ID
    controlnet_normal: str = "lllyasviel/control_v11p_sd15_normalbae"
    controlnet_depth: str = "lllyasviel/control_v11f1p_sd15_depth"
    ip_adapter: str = "h94/IP-Adapter"
    ip_adapter_weight: str = "models/ip-adapter_sd15.safetensors"  # file inside the ip_adapter repo
    image_encoder_subfolder: str = "models/image_encoder"  # folder inside the ip_adapter repo
    odcr_text: str = "laion/CLIP-ViT-H-14-laion2B-s32B-b79K"

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> ModelSpec:
        d = dict(d or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise UsageError(
                f"preset field 'guidance.styletex.models.{unknown[0]}' is unknown; use one of "
                f"{', '.join(sorted(known))}."
            )
        for key, value in d.items():
            if not isinstance(value, str) or not value.strip():
                raise UsageError(
                    f"preset field 'guidance.styletex.models.{key}' must be a non-empty string "
                    "(a hub repo id 'org/repo' or a local folder)."
                )
        validate_tables({"models": d})
        return cls(**{k: v.strip() for k, v in d.items()})

    def to_dict(self) -> dict[str, str]:
        return asdict(self)

    def repo_ids(self) -> list[str]:
        """The distinct repos (or folders) this spec needs, in a stable order."""
        seen: list[str] = []
        for value in (self.sd15, self.controlnet_normal, self.controlnet_depth, self.ip_adapter, self.odcr_text):
            if value not in seen:
                seen.append(value)
        return seen


def validate_tables(tables: dict[str, Any]) -> None:
    """Check ``models`` and ``style_layers`` of ``[guidance.styletex]`` against
    ``schemas/models.schema.json``; UsageError naming the first failing preset field."""
    import json

    import jsonschema

    from ...paths import SCHEMAS_DIR

    schema = json.loads((SCHEMAS_DIR / "models.schema.json").read_text(encoding="utf-8"))
    wanted = {k: tables[k] for k in ("models", "style_layers") if k in tables}
    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(wanted), key=lambda e: list(e.absolute_path))
    if errors:
        err = errors[0]
        where = ".".join(str(p) for p in err.absolute_path)
        raise UsageError(f"preset field 'guidance.styletex.{where}': {err.message}; see schemas/models.schema.json.")
