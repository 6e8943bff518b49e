"""Pipeline configuration: the dataclasses a preset fills, and loading presets from ``pipelines/``.

A preset is a TOML file under ``pipelines/`` (a named configuration instance, nerfstudio-style),
validated against ``schemas/preset.schema.json``. The field and guidance tables are passed as-is to
the chosen field / guidance, whose own Config dataclass (beside its class) reads them: that keeps the
guidance peers independent of each other and of this module.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, TypeVar

from .errors import InputError, UsageError
from .paths import PIPELINES_DIR, SCHEMAS_DIR

C = TypeVar("C")

#: ``--uv-repack`` / ``[bake] uv_repack``.
UV_REPACK_CHOICES = ("auto", "never", "always")


@dataclass(frozen=True)
class RenderConfig:
    """How views of an object are sampled (the authors' release: fovy 25-45 deg, elevation -20..45)."""

    views: int = 12  # ray-cast once per object and reused every iteration
    batch: int = 1  # views rendered per iteration
    fovy_deg: tuple[float, float] = (25.0, 45.0)
    elevation_deg: tuple[float, float] = (-20.0, 45.0)
    # Camera distance as a multiple of the bounding-sphere radius, chosen so the object fills the view.
    distance_factor: float = 1.0
    background: float = 1.0  # white, as in the release


@dataclass(frozen=True)
class OptimizeConfig:
    iterations: int = 300
    lr: float = 0.005  # paper: Adam lr 0.005
    betas: tuple[float, float] = (0.9, 0.99)
    eps: float = 1e-15


@dataclass(frozen=True)
class BakeConfig:
    """How textures are sized and baked. Every object's texture is sized to one texel density for
    the whole scene (``geometry/texel_density.py``): ``resolution`` is the texel budget the default
    density is derived from (``resolution``^2 per object on average, shared out by surface area),
    and each texture is the power of two between ``min_resolution`` and ``max_resolution`` that
    reaches the density."""

    resolution: int = 1024
    padding: int = 8  # texels of gutter dilation around every UV island
    formats: tuple[str, ...] = ("png",)  # of "png", "exr", "tx" (tiled, MIP-mapped: io/images.py)
    # The file the material reads: "auto" is the PNG when written, else the EXR, else the .tx.
    material_texture: str = "auto"
    min_resolution: int = 64  # the smallest texture side (a tiny prop gets more than the density)
    max_resolution: int = 4096  # the largest side of one texture (one UDIM tile, one repeat)
    # Authored UVs packed anew into a new UV set: "auto" when they use less than ``repack_below`` of
    # their square or would need more than ``max_resolution``; "always"; "never".
    uv_repack: str = "auto"
    repack_below: float = 0.15
    # A surface too large for ``max_resolution`` at the density (a ground plane) repeats one
    # tileable painting that covers this many style-image widths (painting guidances).
    tile_styles: float = 2.0


@dataclass(frozen=True)
class PipelineConfig:
    name: str
    description: str = ""
    render: RenderConfig = field(default_factory=RenderConfig)
    optimize: OptimizeConfig = field(default_factory=OptimizeConfig)
    bake: BakeConfig = field(default_factory=BakeConfig)
    field_type: str = "uv_pyramid"
    field_options: dict[str, Any] = field(default_factory=dict)
    guidance: str = "embedded"
    guidance_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = ""  # the preset file it came from

    def with_overrides(
        self,
        *,
        resolution: int | None = None,
        iterations: int | None = None,
        formats: tuple[str, ...] | None = None,
        guidance: str | None = None,
        uv_repack: str | None = None,
    ) -> PipelineConfig:
        cfg = self
        if uv_repack is not None:
            if uv_repack not in UV_REPACK_CHOICES:
                raise UsageError(f"--uv-repack {uv_repack}: choose one of {', '.join(UV_REPACK_CHOICES)}.")
            cfg = replace(cfg, bake=replace(cfg.bake, uv_repack=uv_repack))
        if resolution is not None:
            if resolution < 8 or resolution > 16384:
                raise UsageError(f"--resolution {resolution} is out of range: use 8 to 16384 texels.")
            cfg = replace(cfg, bake=replace(cfg.bake, resolution=resolution))
        if iterations is not None:
            if iterations < 0:
                raise UsageError(f"--iterations {iterations} is negative: use 0 or more.")
            cfg = replace(cfg, optimize=replace(cfg.optimize, iterations=iterations))
        if formats is not None:
            cfg = replace(cfg, bake=replace(cfg.bake, formats=formats))
        if guidance is not None:
            check_guidance_name(guidance)
            cfg = replace(cfg, guidance=guidance)
        bake = cfg.bake
        if not 8 <= bake.min_resolution <= bake.max_resolution:
            raise UsageError(
                f"preset {cfg.name}: bake.min_resolution = {bake.min_resolution} and bake.max_resolution = "
                f"{bake.max_resolution}: give 8 <= min_resolution <= max_resolution."
            )
        wanted = cfg.bake.material_texture
        if wanted != "auto" and wanted not in cfg.bake.formats:
            raise UsageError(
                f"preset {cfg.name}: bake.material_texture = {wanted!r} but only {', '.join(cfg.bake.formats)} "
                f"textures are written; add {wanted!r} to bake.formats (--format tx writes png and tx)."
            )
        return cfg

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(asdict(self)))


def available_presets() -> list[str]:
    return sorted(p.stem for p in PIPELINES_DIR.glob("*.toml"))


def load_preset(name_or_path: str) -> PipelineConfig:
    """Load a preset by name (``pipelines/NAME.toml``) or by path to a TOML file."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = PIPELINES_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        raise UsageError(
            f"--preset {name_or_path}: no such preset; choose one of {', '.join(available_presets())} "
            f"or give the path of a .toml file."
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"@{path}@: cannot read preset: {exc}") from None
    if not is_shipped_preset(path):  # a shipped one is validated by the tests, not at every start
        validate_with_schema(data, "preset.schema.json", what=f"preset @{path}@")
    return _from_dict(data, source=str(path))


def is_shipped_preset(path: Path) -> bool:
    """Whether ``path`` is one of the package's own ``pipelines/*.toml``. Validating those at every
    load would import jsonschema (about 0.1 s) into every command; the tests validate each one."""
    return path.suffix == ".toml" and path.resolve().parent == PIPELINES_DIR.resolve()


def _from_dict(data: dict[str, Any], source: str) -> PipelineConfig:
    def section(cls: type, table: dict[str, Any]) -> Any:
        known = {f.name for f in fields(cls)}
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items() if k in known}
        return cls(**values)

    field_table = dict(data.get("field", {}))
    guidance_table = dict(data.get("guidance", {}))
    guidance_name = guidance_table.pop("name", "embedded")
    return PipelineConfig(
        name=data["name"],
        description=data.get("description", ""),
        render=section(RenderConfig, data.get("render", {})),
        optimize=section(OptimizeConfig, data.get("optimize", {})),
        bake=section(BakeConfig, data.get("bake", {})),
        field_type=field_table.pop("type", "uv_pyramid"),
        field_options=field_table,
        guidance=guidance_name,
        guidance_options={k: v for k, v in guidance_table.items() if isinstance(v, dict)},
        source=source,
    )


def load_schema(schema_name: str) -> dict[str, Any]:
    return json.loads((SCHEMAS_DIR / schema_name).read_text(encoding="utf-8"))


def guidance_choices() -> list[str]:
    """The guidance names a preset (and so ``--guidance``) may give: the preset schema's, which a
    test keeps equal to the guidance registry's. Read without importing any guidance."""
    return list(load_schema("preset.schema.json")["properties"]["guidance"]["properties"]["name"]["enum"])


def check_guidance_name(name: str) -> None:
    choices = guidance_choices()
    if name not in choices:
        raise UsageError(f"--guidance {name}: unknown guidance; choose one of {', '.join(choices)}.")


def validate_with_schema(data: Any, schema_name: str, what: str) -> None:
    """Validate ``data`` against ``schemas/<schema_name>``; the error names the failing field."""
    import jsonschema

    schema = load_schema(schema_name)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        err = errors[0]
        where = "/".join(str(p) for p in err.absolute_path) or "(top level)"
        raise InputError(f"{what}: field '{where}': {err.message}")


def config_from_options(cls: type[C], options: dict[str, Any], *, where: str) -> C:
    """A plug-in's Config dataclass from its preset table (``[field]``, ``[guidance.embedded]``):
    ``cls(**options)`` with TOML lists turned into tuples. An unknown key or a value the dataclass
    refuses is a UsageError that names ``where`` (e.g. 'preset [field] (type = "uv_pyramid")')."""
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(options) - known)
    if unknown:
        raise UsageError(f"{where}: unknown option '{unknown[0]}'; known options are {', '.join(sorted(known))}.")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise UsageError(f"{where}: {exc}") from None
