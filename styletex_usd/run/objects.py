"""Step 5 for one object: its content key, its earlier result when that still stands (resume), else
UVs -> (cameras -> G-buffers -> optimised field -> bake, or a painting) -> the written textures."""

from __future__ import annotations

import time
from pathlib import Path

from .. import __version__
from ..config import PipelineConfig
from ..datatypes import MeshData
from ..errors import MeshError, StyleTexError
from ..parallel import one_thread
from ..results import ObjectResult
from .prepared import PreparedRun
from .reporting import Reporter, SilentReporter


def stylize_object(
    run: PreparedRun, mesh: MeshData, reporter: Reporter | None = None, *, index: int = 0
) -> ObjectResult:
    """Step 5 for one object, resumable: its earlier result when that is still valid (same key,
    textures present), else textured now. The result is saved in the object's folder and returned.
    Takes only the prepared run and the object, so a worker process can call it; it computes on one
    thread, so its bytes do not depend on the machine or the process."""
    from ..geometry.clean import clean_mesh, validate_mesh

    reporter = reporter or SilentReporter()
    guidance = run.load_guidance()
    setting = run.settings[mesh.prim_path]
    style_key = (setting.style_path, setting.content_prompt)
    folder = run.object_folder(mesh.prim_path)
    seed = run.options.seed
    key = object_key_of(run, mesh)
    previous = reusable_result(run, mesh, key)
    if previous is not None:
        reporter.object_started(index, len(run.objects), mesh.prim_path, 0)
        reporter.object_finished(previous)
        return previous
    steps = 0 if guidance.paints_texture else run.config.optimize.iterations
    reporter.object_started(index, len(run.objects), mesh.prim_path, steps)
    t0 = time.perf_counter()
    try:
        with one_thread():
            validate_mesh(mesh)
            mesh = clean_mesh(mesh)  # drops zero-area / duplicate triangles, warns about non-manifold edges
            result = texture_object(
                mesh,
                run.style_feature(style_key),
                setting.prompts,
                run.config,
                guidance,
                folder=folder,
                key=key,
                seed=object_seed(seed, mesh.prim_path),
                reporter=reporter,
                style_scale=run.style_scale,
                base_color=base_color_of(run, mesh),
                scene_look=run.scene_look,
            )
        result.style = str(setting.style_path)
        result.material = run.materials[mesh.prim_path]
    except StyleTexError as exc:
        # One object failing does not stop the scene: record it and go on.
        result = failed_result(run, mesh, key, str(exc))
    result.seconds = time.perf_counter() - t0
    result.save(folder)
    reporter.object_finished(result)
    return result


def object_key_of(run: PreparedRun, mesh: MeshData) -> str:
    """The content key of one object's result in this run (``object_key``)."""
    from ..object_key import object_key

    setting = run.settings[mesh.prim_path]
    style = run.styles[(setting.style_path, setting.content_prompt)]
    guidance = run.load_guidance()
    identity = guidance.identity()
    if guidance.paints_texture:
        # A painting depends on the scene-wide scale and, with an albedo guide, on the prim's old look
        # and on what the whole scene looked like (the scene-wide look map).
        base = base_color_of(run, mesh)
        look = run.scene_look.identity if run.scene_look is not None else None
        painting = {"style_scale": run.style_scale, "base_color": base and base.identity, "scene_look": look}
        identity = {**identity, "painting": painting}
    return object_key(mesh, style, setting.prompts, run.config, identity, seed=run.options.seed, version=__version__)


def base_color_of(run: PreparedRun, mesh: MeshData):
    """What the prim showed before (``scene.base_color``), when the guidance paints with it; read
    once per process and object. Its colours are per triangle of ``mesh``: a cleaned mesh (fewer
    triangles, ``clean_mesh``) gets them read for its own triangles."""
    if not run.load_guidance().needs_base_color():
        return None
    cache = run.local.base_colors
    key = (mesh.prim_path, mesh.triangle_count)
    if key not in cache:
        from ..scene.base_color import read_base_color

        cache[key] = read_base_color(run.stage(), mesh, run.options.time)
    return cache[key]


def reusable_result(run: PreparedRun, mesh: MeshData, key: str) -> ObjectResult | None:
    """The object's earlier result when it can stand (same key, succeeded, its files present), marked
    ``cached``; None when the object must be textured (always with ``--force``)."""
    folder = run.object_folder(mesh.prim_path)
    previous = None if run.options.force else ObjectResult.load(folder)
    if (
        previous is not None
        and previous.key == key
        and previous.status == "ok"
        and all(Path(t).is_file() for t in previous.texture)
        and (previous.uv_values is None or (folder / previous.uv_values).is_file())
    ):
        previous.cached = True
        previous.material = run.materials[mesh.prim_path]  # where this version's layer puts it
        return previous
    return None


def failed_result(run: PreparedRun, mesh: MeshData, key: str, error: str) -> ObjectResult:
    setting = run.settings[mesh.prim_path]
    return ObjectResult(
        prim=mesh.prim_path,
        name=mesh.name,
        key=key,
        status="failed",
        error=error,
        guidance=run.load_guidance().name,
        style=str(setting.style_path),
        prompt=setting.prompts.prompt,
    )


def unreadable_results(run: PreparedRun, reporter: Reporter | None = None) -> list[ObjectResult]:
    """A failed result (with no object folder: nothing was computed) per mesh the scan refused."""
    reporter = reporter or SilentReporter()
    results = []
    for prim_path, error in run.invalid:
        failed = ObjectResult(
            prim=prim_path,
            name=prim_path.rsplit("/", 1)[-1],
            key="",
            status="failed",
            error=error,
            guidance=run.config.guidance,
        )
        reporter.object_finished(failed)
        results.append(failed)
    return results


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
    style_scale: float = 1.0,
    base_color=None,
    scene_look=None,
) -> ObjectResult:
    """Optimise and bake (or, for a painting guidance, paint) one object's texture into ``folder``;
    return its (unsaved) result."""
    import numpy as np

    from ..geometry.uv_unwrap import ensure_uvs, facevarying_st
    from ..io.images import write_texture

    mesh = ensure_uvs(mesh)
    if guidance.paints_texture:
        from ..guidance.base import PaintRequest

        request = PaintRequest(
            mesh=mesh,
            style_feature=style_feature,
            resolution=config.bake.resolution,
            padding=config.bake.padding,
            style_scale=style_scale,
            seed=seed,
            base_color=base_color,
            scene_look=scene_look,
        )
        painted = guidance.paint(request)
        rgb, steps, nonfinite = painted.rgb, 0, 0
    else:
        rgb, steps, nonfinite = optimize_and_bake(mesh, style_feature, prompts, config, guidance, seed, reporter)

    textures = []
    for fmt in config.bake.formats:
        path = folder / f"basecolor.{fmt}"
        write_texture(path, rgb, fmt)
        textures.append(str(path.resolve()))
    uv_values = None
    if mesh.uv.source == "xatlas":
        uv_values = "st.npy"
        from ..io.atomic import atomic_path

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
        iterations=steps,
        nonfinite_steps=nonfinite,
        warnings=list(mesh.warnings),
    )


def optimize_and_bake(mesh, style_feature, prompts, config: PipelineConfig, guidance, seed: int, reporter):
    """Cameras -> G-buffers -> an optimised texture field -> its baked texture: (rgb, steps,
    non-finite steps)."""
    from ..bake import bake_texture
    from ..fields.registry import build_field
    from ..geometry.cameras import orbit_cameras
    from ..geometry.raycast import cast_gbuffers
    from ..optimize import optimize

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
    return rgb, stats.steps, stats.nonfinite_steps


def object_seed(seed: int, prim_path: str) -> int:
    """A per-object seed that depends only on the run seed and the prim, not on order or sharding."""
    import hashlib

    digest = hashlib.sha256(f"{seed}:{prim_path}".encode()).digest()
    return int.from_bytes(digest[:4], "little")
