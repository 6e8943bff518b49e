"""Stylize one scene: the library call behind ``styletex-usd stylize``.

Reads top to bottom as the steps of the method:

1. load the preset and check the options;
2. open the stage (read-only) and find every mesh to texture;
3. load each distinct style image once and resolve every object's prompts;
4. build the guidance and encode each style once (ODCR for StyleTex), shared by all its objects;
5. per object: UVs -> cameras -> G-buffers -> optimise a texture field -> bake -> write textures,
   skipping objects whose result already exists (resume);
6. write the output layer over the untouched input, and the preview sheets when asked.

Nothing here parses arguments or prints: the CLI does that, through ``Reporter``.
"""

from __future__ import annotations

import fnmatch
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from . import __version__
from .config import PipelineConfig, load_preset
from .errors import InputError, MeshError, StyleTexError, UsageError
from .naming import prim_slug
from .results import ObjectResult, RunSummary, SkipRecord

OBJECTS_DIR = "objects"


class Reporter(Protocol):
    """What the run tells the outside world; the CLI implements it with Rich or plain lines."""

    def info(self, message: str) -> None: ...
    def warn(self, message: str) -> None: ...
    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None: ...
    def object_step(self, step: int, total: int, stats: dict[str, float]) -> None: ...
    def object_finished(self, result: ObjectResult) -> None: ...


class SilentReporter:
    def info(self, message: str) -> None:
        pass

    def warn(self, message: str) -> None:
        pass

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        pass

    def object_step(self, step: int, total: int, stats: dict[str, float]) -> None:
        pass

    def object_finished(self, result: ObjectResult) -> None:
        pass


@dataclass
class StylizeOptions:
    scene: Path
    output_dir: Path
    style: Path | None = None  # the default style image
    style_overrides: list[tuple[str, Path]] = field(default_factory=list)  # (prim glob, image)
    style_content: str = ""  # y_ref of the default style image
    style_prompt: str | None = None  # the {style} words of the prompt template
    prompt_template: str = "{name}, {style}"
    preset: str = "default"
    resolution: int | None = None
    iterations: int | None = None
    formats: tuple[str, ...] | None = None
    guidance: str | None = None
    include: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    uv_name: str | None = None
    time: float | None = None
    seed: int = 0
    force: bool = False
    preview: bool = False
    models_dir: Path | None = None
    device: str = "auto"
    # Farm tasks: restrict the run to these prims and name the layer after the task.
    only_prims: list[str] | None = None
    layer_path: Path | None = None


def output_layer_path(options: StylizeOptions) -> Path:
    if options.layer_path is not None:
        return options.layer_path
    return options.output_dir / f"{options.scene.stem}.styletex.usda"


def stylize(options: StylizeOptions, reporter: Reporter | None = None) -> RunSummary:
    from .geometry.clean import clean_mesh, validate_mesh
    from .guidance.registry import build_guidance
    from .io.images import load_style_image
    from .io.outdir import prepare_output_dir
    from .object_key import object_key
    from .scene.extract import scan_stage
    from .scene.prompts import resolve_object_settings
    from .scene.stage_io import open_stage
    from .scene.write_layer import LayerInfo, material_path_for, write_output_layer

    reporter = reporter or SilentReporter()
    started = time.perf_counter()

    # 1. Preset and options.
    config = load_preset(options.preset).with_overrides(
        resolution=options.resolution,
        iterations=options.iterations,
        formats=options.formats,
        guidance=options.guidance,
    )
    if options.style is None and not options.style_overrides:
        raise UsageError("--style is required: give the reference style image, e.g. --style ink.png.")

    # 2. Stage and objects. The input is opened read-only and never saved.
    stage = open_stage(options.scene)
    scan = scan_stage(
        stage, include=options.include, exclude=options.exclude, uv_name=options.uv_name, time=options.time
    )
    for warning in scan.warnings:
        reporter.warn(warning)
    objects = scan.objects
    if options.only_prims is not None:
        wanted = set(options.only_prims)
        objects = [m for m in objects if m.prim_path in wanted]
    if not objects and not getattr(scan, "invalid", []):
        reasons = sorted({reason.split(":")[0] for _, reason in scan.skipped})
        raise InputError(
            f"@{options.scene}@: no mesh to texture"
            + (f" ({len(scan.skipped)} prims skipped: {', '.join(reasons)})" if scan.skipped else "")
            + "; check --prim/--exclude, or run `styletex-usd inspect` on the scene."
        )

    # 3. Styles and prompts, per object. Each distinct image is loaded once.
    settings = resolve_object_settings(
        stage,
        objects,
        default_style=options.style,
        style_overrides=options.style_overrides,
        default_content=options.style_content,
        prompt_template=options.prompt_template,
        style_prompt=options.style_prompt,
    )
    style_keys = sorted({(s.style_path, s.content_prompt) for s in settings.values()})
    styles = {key: load_style_image(key[0], key[1]) for key in style_keys}

    # 4. Guidance, and one style feature per distinct style.
    guidance = build_guidance(
        config,
        models_dir=options.models_dir,
        device=options.device,
        cache_dir=options.output_dir / ".styletex" / "cache",
    )
    reporter.info(f"guidance: {guidance.describe()}")
    # Only now, with the inputs and models known good, is anything written.
    layer_path = output_layer_path(options)
    prepare_output_dir(options.output_dir, options.scene, layer_path, force=options.force)
    features = {key: guidance.encode_style(style) for key, style in styles.items()}

    # 5. One texture per object, resumable.
    results: list[ObjectResult] = []
    for index, mesh in enumerate(objects):
        setting = settings[mesh.prim_path]
        style_key = (setting.style_path, setting.content_prompt)
        folder = options.output_dir / OBJECTS_DIR / prim_slug(mesh.prim_path)
        key = object_key(
            mesh,
            styles[style_key],
            setting.prompts,
            config,
            guidance.identity(),
            seed=options.seed,
            version=__version__,
        )
        previous = None if options.force else ObjectResult.load(folder)
        if (
            previous is not None
            and previous.key == key
            and previous.status == "ok"
            and all(Path(t).is_file() for t in previous.texture)
            and (previous.uv_values is None or (folder / previous.uv_values).is_file())
        ):
            previous.cached = True
            previous.material = material_path_for(stage, mesh.prim_path)  # where this version's layer puts it
            reporter.object_started(index, len(objects), mesh.prim_path, 0)
            reporter.object_finished(previous)
            results.append(previous)
            continue
        reporter.object_started(index, len(objects), mesh.prim_path, config.optimize.iterations)
        t0 = time.perf_counter()
        try:
            validate_mesh(mesh)
            mesh = clean_mesh(mesh)  # drops zero-area / duplicate triangles, warns about non-manifold edges
            result = texture_object(
                mesh,
                features[style_key],
                setting.prompts,
                config,
                guidance,
                folder=folder,
                key=key,
                seed=object_seed(options.seed, mesh.prim_path),
                reporter=reporter,
            )
            result.style = str(setting.style_path)
            result.material = material_path_for(stage, mesh.prim_path)
        except StyleTexError as exc:
            # One object failing does not stop the scene: record it and go on.
            result = ObjectResult(
                prim=mesh.prim_path,
                name=mesh.name,
                key=key,
                status="failed",
                error=str(exc),
                guidance=guidance.name,
                style=str(setting.style_path),
                prompt=setting.prompts.prompt,
            )
        result.seconds = time.perf_counter() - t0
        result.save(folder)
        reporter.object_finished(result)
        results.append(result)

    # Meshes the scan could not read (bad topology, NaN points) fail on their own; the rest go on.
    for prim_path, error in getattr(scan, "invalid", []):
        if options.only_prims is None or prim_path in options.only_prims:
            failed = ObjectResult(
                prim=prim_path,
                name=prim_path.rsplit("/", 1)[-1],
                key="",
                status="failed",
                error=error,
                guidance=guidance.name,
            )
            reporter.object_finished(failed)
            results.append(failed)

    # 6. The output layer over the untouched input, then previews.
    write_output_layer(
        stage, options.scene, layer_path, results, info=LayerInfo(guidance=guidance.name, preset=config.name)
    )
    summary = RunSummary(
        output_layer=str(layer_path.resolve()),
        guidance=guidance.name,
        guidance_description=guidance.describe(),
        preset=config.name,
        objects=results,
        skipped=[SkipRecord(p, r) for p, r in scan.skipped],
    )
    if options.preview:
        from .preview import write_previews

        summary.preview = write_previews(layer_path, objects, results, options.output_dir / "preview")
    summary.seconds = time.perf_counter() - started
    return summary


def texture_object(
    mesh,
    style_feature,
    prompts,
    config: PipelineConfig,
    guidance,
    *,
    folder: Path,
    key: str,
    seed: int,
    reporter: Reporter,
) -> ObjectResult:
    """Optimise and bake one object's texture into ``folder``; return its (unsaved) result."""
    import numpy as np

    from .bake import bake_texture
    from .fields.registry import build_field
    from .geometry.cameras import orbit_cameras
    from .geometry.raycast import cast_gbuffers
    from .geometry.uv_unwrap import ensure_uvs, facevarying_st
    from .io.images import write_texture
    from .optimize import optimize

    mesh = ensure_uvs(mesh)
    cameras = orbit_cameras(mesh, config.render, guidance.render_resolution, seed=seed)
    gbuffers = cast_gbuffers(mesh, cameras)
    texture_field = build_field(config.field_type, config.field_options, seed=seed)
    guidance.start_object(prompts, style_feature, seed=seed)
    try:
        stats = optimize(texture_field, guidance, gbuffers, mesh, config, seed=seed, on_step=reporter.object_step)
    finally:
        guidance.end_object()
    if stats.nonfinite_steps == stats.steps and stats.steps > 0:
        raise MeshError(
            f"<{mesh.prim_path}>: every optimisation step was NaN/Inf; try --preset preview or another --seed."
        )
    rgb = bake_texture(texture_field, mesh, config.bake.resolution, config.bake.padding)
    del gbuffers, texture_field  # per-object memory is freed before the next object

    textures = []
    for fmt in config.bake.formats:
        path = folder / f"basecolor.{fmt}"
        write_texture(path, rgb, fmt)
        textures.append(str(path.resolve()))
    uv_values = None
    if mesh.uv.source == "xatlas":
        uv_values = "st.npy"
        from .io.atomic import atomic_path

        with atomic_path(folder / uv_values) as tmp:
            np.save(tmp, facevarying_st(mesh).astype(np.float32), allow_pickle=False)
    return ObjectResult(
        prim=mesh.prim_path,
        name=mesh.name,
        key=key,
        status="ok",
        texture=textures,
        material_texture=config.bake.material_texture,
        uv=mesh.uv.source,
        uv_primvar=mesh.uv.name,
        uv_values=uv_values,
        bind_targets=list(mesh.instance_roots) if mesh.instanced else [mesh.prim_path],
        subsets=[s.path for s in mesh.subsets if s.family == "materialBind"],
        prompt=prompts.prompt,
        guidance=guidance.name,
        iterations=stats.steps,
        nonfinite_steps=stats.nonfinite_steps,
        warnings=list(mesh.warnings),
    )


def object_seed(seed: int, prim_path: str) -> int:
    """A per-object seed that depends only on the run seed and the prim, not on order or sharding."""
    import hashlib

    digest = hashlib.sha256(f"{seed}:{prim_path}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def matches_any(path: str, patterns: list[str]) -> bool:
    return any(fnmatch.fnmatchcase(path, p) for p in patterns)
