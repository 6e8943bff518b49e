"""Step 5 for one object: its content key, its earlier result when that still stands (resume), else
UVs -> (cameras -> G-buffers -> optimised field -> bake, or a painting) -> the written textures."""

from __future__ import annotations

import time
from pathlib import Path

from ..config import PipelineConfig
from ..datatypes import MeshData
from ..errors import MeshError, StyleTexError
from ..parallel import one_thread
from ..results import ObjectResult
from .prepared import PreparedRun
from .reporting import Reporter, SilentReporter
from .resume import base_color_of, cut_out_of, decide, key_inputs_of, old_look_of, publish, reuse


def stylize_object(
    run: PreparedRun, mesh: MeshData, reporter: Reporter | None = None, *, index: int = 0
) -> ObjectResult:
    """Step 5 for one object, resumable: its earlier result when that is still valid (same key,
    textures present), else the shared cache's (``--cache``), else textured now (and added to the
    cache). The result, with why it was computed or not, is saved in the object's folder and
    returned. Takes only the prepared run and the object, so a worker process can call it; it
    computes on one thread, so its bytes do not depend on the machine or the process."""
    from ..geometry.clean import clean_mesh, validate_mesh

    reporter = reporter or SilentReporter()
    decision = decide(run, mesh)
    if not decision.computes:
        earlier = reuse(run, mesh, decision)
        if earlier is not None:
            reporter.object_started(index, len(run.objects), mesh.prim_path, 0)
            say_unreadable(earlier, old_look_of(run, mesh), reporter)
            reporter.object_finished(earlier)
            return earlier
        decision = decide(run, mesh, cache="skip")  # the cache entry went away or was damaged
    guidance = run.load_guidance()
    setting = run.settings[mesh.prim_path]
    style_key = (setting.style_path, setting.content_prompt)
    folder = run.object_folder(mesh.prim_path)
    seed = run.options.seed
    key = decision.key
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
                cut_out=cut_out_of(run, mesh),
                texel_density=run.texel_density.value,
                tile_world=run.tile_world,
                uv_names=run.uv_names.get(mesh.prim_path),
                scene_look=run.scene_look,
            )
        result.style = str(setting.style_path)
        result.material = run.materials[mesh.prim_path]
    except StyleTexError as exc:
        # One object failing does not stop the scene: record it and go on.
        result = failed_result(run, mesh, key, str(exc))
    result.seconds = time.perf_counter() - t0
    result.reason, result.changed, result.key_inputs = decision.reason, decision.changed, decision.inputs
    say_unreadable(result, old_look_of(run, mesh), reporter)
    result.save(folder)
    publish(run, mesh, result, reporter)
    reporter.object_finished(result)
    return result


def say_unreadable(result: ObjectResult, look, reporter: Reporter) -> None:
    """Warn of every input of the object's old look that could not be read, and record them in its
    result (``unreadable``, and a line each in ``warnings``, as ``--json`` shows them). From the
    look read in this run: a reused or cached result may come from a scene whose paths differ."""
    from ..datatypes import UnreadableInput

    stale = {UnreadableInput(**problem).message() for problem in result.unreadable}
    result.warnings = [line for line in result.warnings if line not in stale]
    result.unreadable = [problem.to_json() for problem in look.unreadable]
    for line in [problem.message() for problem in look.unreadable]:
        reporter.warn(line)
        if line not in result.warnings:
            result.warnings.append(line)


def object_key_of(run: PreparedRun, mesh: MeshData) -> str:
    """The content key of one object's result in this run (``object_key``)."""
    from ..object_key import key_of

    return key_of(key_inputs_of(run, mesh))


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
    cut_out=None,
    texel_density: float = 1.0,
    tile_world: float = 1.0,
    uv_names: tuple[str, str] | None = None,
    scene_look=None,
) -> ObjectResult:
    """Optimise and bake (or, for a painting guidance, paint) one object's texture(s) into
    ``folder``, sized to ``texel_density`` (``texels.layout_object``); return its (unsaved) result.
    ``base_color`` is the old look a painting guides by, ``cut_out`` the old look whose alpha the
    texture carries (either may be None)."""
    from .texels import carry_alpha, layout_object, new_uv_primvar, save_new_uvs, write_textures

    mesh, layout = layout_object(
        mesh, config, density=texel_density, tileable=guidance.paints_texture, tile_world=tile_world
    )
    if guidance.paints_texture:
        from ..guidance.base import PaintRequest

        request = PaintRequest(
            mesh=mesh,
            style_feature=style_feature,
            resolution=layout.tiles[0].side,
            padding=config.bake.padding,
            style_scale=style_scale,
            seed=seed,
            base_color=base_color,
            layout=layout,
            scene_look=scene_look,
        )
        painted = guidance.paint(request)
        images, steps, nonfinite = painted.tiles or [painted.rgb], 0, 0
    else:
        images, steps, nonfinite = optimize_and_bake(
            mesh, style_feature, prompts, config, guidance, seed, reporter, layout=layout
        )

    images = carry_alpha(mesh, layout, images, cut_out if cut_out is not None else base_color, config.bake.padding)
    textures = write_textures(folder, layout, images, config.bake.formats)
    uv_values = save_new_uvs(folder, mesh)
    return ObjectResult(
        prim=mesh.prim_path,
        name=mesh.name,
        key=key,
        status="ok",
        texture=textures,
        material_texture=config.bake.material_texture,
        uv=mesh.uv.source,
        uv_primvar=new_uv_primvar(mesh, uv_names),
        uv_values=uv_values,
        texels=layout.describe(),
        alpha=any(image.shape[-1] == 4 for image in images),
        bind_targets=list(mesh.instance_roots) if mesh.instanced else [mesh.prim_path],
        subsets=[s.path for s in mesh.subsets if s.family == "materialBind"],
        prompt=prompts.prompt,
        guidance=guidance.name,
        iterations=steps,
        nonfinite_steps=nonfinite,
        warnings=list(mesh.warnings),
    )


def optimize_and_bake(
    mesh, style_feature, prompts, config: PipelineConfig, guidance, seed: int, reporter, *, layout=None
):
    """Cameras -> G-buffers -> an optimised texture field -> its baked texture(s), one per texture of
    ``layout`` (None: one ``config.bake.resolution``^2 texture): (images, steps, non-finite steps).
    A UDIM set trains its field on its tiles packed into one square (``texels.field_mesh``)."""
    from ..bake import bake_layout
    from ..fields.registry import build_field
    from ..geometry.cameras import orbit_cameras
    from ..geometry.raycast import cast_gbuffers
    from ..geometry.texture_layout import single_layout
    from ..optimize import optimize
    from .texels import field_mesh, field_options

    layout = layout or single_layout(mesh, config.bake.resolution)
    trained = field_mesh(mesh, layout)
    cameras = orbit_cameras(trained, config.render, guidance.render_resolution, seed=seed)
    gbuffers = cast_gbuffers(trained, cameras)
    texture_field = build_field(config.field_type, field_options(config, layout), seed=seed)
    guidance.start_object(prompts, style_feature, seed=seed)
    try:
        stats = optimize(texture_field, guidance, gbuffers, trained, config, seed=seed, on_step=reporter.object_step)
    finally:
        guidance.end_object()
    if stats.nonfinite_steps == stats.steps and stats.steps > 0:
        raise MeshError(
            f"<{mesh.prim_path}>: every optimisation step was NaN/Inf; try --preset preview or another --seed."
        )
    images = bake_layout(texture_field, mesh, layout, config.bake.padding, field_uv=trained.uv.corners)
    del gbuffers, texture_field  # per-object memory is freed before the next object
    return images, stats.steps, stats.nonfinite_steps


def object_seed(seed: int, prim_path: str) -> int:
    """A per-object seed that depends only on the run seed and the prim, not on order or sharding."""
    import hashlib

    digest = hashlib.sha256(f"{seed}:{prim_path}".encode()).digest()
    return int.from_bytes(digest[:4], "little")
