"""Per-object results and the run summary: the JSON contract scripts and farms rely on.

Every object's outcome is written as ``objects/<slug>/result.json`` (atomically, last, after its
textures), so a rerun can tell a finished object from one that was in flight, and ``assemble`` can
rebuild the output layer from results alone, bit-identical to a single-machine run.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .io.atomic import write_text_atomic

RESULT_FILE = "result.json"
RESULT_SCHEMA_VERSION = 1


@dataclass
class ObjectResult:
    prim: str
    name: str
    key: str  # content hash of everything that determines the result
    status: str  # "ok" | "failed"
    # One path per written format: absolute in memory; in result.json relative to the object's
    # folder (``save``/``load``), so the output folder can be copied, moved and synced.
    texture: list[str] = field(default_factory=list)
    # Which of them the material reads ("png", "exr", "tx"); "auto" or None: the PNG, else the EXR.
    material_texture: str | None = None
    material: str | None = None  # the Material prim path the output layer binds
    uv: str | None = None  # "existing:<name>" or "xatlas"
    uv_primvar: str | None = None  # the primvar the material's reader reads
    # Relative (to the object folder) path of the faceVarying st values to author, for xatlas UVs.
    uv_values: str | None = None
    bind_targets: list[str] = field(default_factory=list)  # prims that get the binding
    subsets: list[str] = field(default_factory=list)  # materialBind subsets that get the binding too
    prompt: str = ""
    style: str = ""  # style image path
    guidance: str = ""
    seconds: float = 0.0
    iterations: int = 0
    nonfinite_steps: int = 0
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    cached: bool = False  # not computed by this run: reused from the output folder or the cache
    # Why the run computed it or not (``run.resume``): "reused", "cache", "new", "forced", "failed",
    # "missing", or the first changed part of the key ("mesh", "uvs", "style", ...); and every part
    # that changed since the earlier result.
    reason: str = "new"
    changed: list[str] = field(default_factory=list)
    key_inputs: dict[str, str] = field(default_factory=dict)  # digest of each part of the key
    # How its texture was sized (``geometry.texture_layout.TextureLayout.describe``): size, achieved
    # texel density, what capped it, the layout ("single", "udim", "tiled") and where its UVs came from.
    texels: dict[str, Any] | None = None
    # Whether the texture carries the old look's cut-out alpha (its fourth channel), which the
    # material's opacity then reads in place of the old texture's.
    alpha: bool = False
    # The inputs of its old look that could not be read (``datatypes.UnreadableInput.to_json``: prim,
    # material, input, path, reason); it was painted from the rest of its look. --strict fails on any.
    unreadable: list[dict[str, str]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["version"] = RESULT_SCHEMA_VERSION
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ObjectResult:
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in data.items() if k in known})

    def save(self, folder: Path) -> None:
        data = self.to_json()
        data["texture"] = [_relative_to(t, folder) for t in self.texture]
        write_text_atomic(folder / RESULT_FILE, json.dumps(data, indent=2, sort_keys=True))

    @classmethod
    def load(cls, folder: Path) -> ObjectResult | None:
        path = folder / RESULT_FILE
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(data, dict) or data.get("version") != RESULT_SCHEMA_VERSION:
            return None
        result = cls.from_json(data)
        # An object's textures are in its folder: a path recorded absolute (by an earlier version, or
        # in a folder since copied or moved) is read by its name there, never from another folder.
        result.texture = [str(Path(folder, Path(t).name if Path(t).is_absolute() else t)) for t in result.texture]
        return result


def _relative_to(path: str, folder: Path) -> str:
    import os

    return Path(os.path.relpath(Path(path).absolute(), Path(folder).absolute())).as_posix()


def results_digest(results: list[ObjectResult]) -> str:
    """One sha256 of what an output layer is made from: each object's prim, status, content key and
    material. The layer records it, so ``stylize --check`` can tell whether the layer on disk is the
    one this scene's results give, without writing another."""
    import hashlib

    rows = sorted([r.prim, r.status, r.key if r.status == "ok" else "", r.material or ""] for r in results)
    return hashlib.sha256(json.dumps(rows, separators=(",", ":")).encode("utf-8")).hexdigest()


@dataclass
class SkipRecord:
    prim: str
    reason: str


@dataclass
class RunSummary:
    output_layer: str
    guidance: str
    guidance_description: str
    preset: str
    objects: list[ObjectResult]
    skipped: list[SkipRecord]
    seconds: float = 0.0
    preview: list[str] = field(default_factory=list)
    usdz: str | None = None  # the packaged scene, with --usdz
    style_scale: float | None = None  # the style image's world width on every object (stage units)
    style_scale_source: str = ""
    scene_look: dict[str, Any] | None = None  # what the scene showed before, summarised (albedo guide)
    texel_density: dict[str, Any] | None = None  # value (texels per scene unit), per_metre, source
    # The --variant selections the scene was composed with: {"prim", "set", "name"} per prim and set.
    variants: list[dict[str, str]] = field(default_factory=list)
    # Per mesh and materialBind subset: what its new material cannot carry of the old look
    # (``scene.write_layer.not_carried``).
    not_carried: dict[str, list[str]] = field(default_factory=dict)

    @property
    def failed(self) -> list[str]:
        return [o.prim for o in self.objects if o.status != "ok"]

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object. Deterministic for a given set of results (sorted by prim)."""
        from . import __version__

        objects = sorted(self.objects, key=lambda o: o.prim)
        return {
            "version": __version__,  # the build that wrote it (the layer records it too)
            "output_layer": self.output_layer,
            "guidance": self.guidance,
            "guidance_description": self.guidance_description,
            "preset": self.preset,
            "style_scale": {"value": self.style_scale, "source": self.style_scale_source},
            "scene_look": self.scene_look,
            "texel_density": self.texel_density,
            "variants": self.variants,
            "objects": [
                {
                    "prim": o.prim,
                    "texture": o.texture,
                    "material": o.material,
                    "uv": o.uv,
                    "seconds": round(o.seconds, 3),
                    "status": o.status,
                    "cached": o.cached,
                    "reason": o.reason,
                    "changed": o.changed,
                    "prompt": o.prompt,
                    "style": o.style,
                    "error": o.error,
                    "warnings": o.warnings,
                    "unreadable": o.unreadable,
                    "nonfinite_steps": o.nonfinite_steps,
                    "texels": o.texels,
                    "uv_primvar": o.uv_primvar,
                    "bind_targets": sorted(o.bind_targets),
                    "not_carried": {p: self.not_carried[p] for p in [o.prim, *o.subsets] if p in self.not_carried},
                }
                for o in objects
            ],
            "failed": sorted(self.failed),
            "skipped": [asdict(s) for s in sorted(self.skipped, key=lambda s: s.prim)],
            "preview": self.preview,
            "usdz": self.usdz,
        }
