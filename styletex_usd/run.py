"""Stylize one scene: the library call behind ``styletex-usd stylize``, and the set-up every other
front end (``plan``, a farm task, the executors) shares.

Reads top to bottom as the steps of the method:

``prepare_run`` (what every front end shares):

1. load the preset and check the options;
2. open the stage (read-only) and find every mesh to texture;
3. resolve each object's style and prompts, and load each distinct style image once;
4. build the guidance (its models are checked before anything is written), prepare the output
   folder, and encode each style once (ODCR for StyleTex), shared by all its objects;

then ``stylize_object`` per object (``texture_objects``: side by side in worker processes with
``--workers``, each object on one thread, so the bytes never depend on it) and ``finish_run``:

5. UVs -> cameras -> G-buffers -> optimise a texture field -> bake -> write textures
   (``texture_object``), skipping objects whose result already exists (resume);
6. write the output layer over the untouched input, and the preview sheets when asked.

The stage is scanned once per command. Nothing here parses arguments or prints: the CLI does that,
through ``Reporter``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from . import __version__
from .config import PipelineConfig, load_preset
from .datatypes import MeshData, StyleReference
from .devices import check_device
from .errors import InputError, MeshError, StyleTexError, UsageError
from .naming import prim_slug
from .parallel import Lost, default_workers, one_thread, run_jobs
from .results import ObjectResult, RunSummary, SkipRecord

if TYPE_CHECKING:
    from .guidance.base import Guidance
    from .scene.prompts import ObjectSettings

#: A distinct style: the image and the content prompt ODCR removes from it.
StyleKey = tuple[Path, str]

OBJECTS_DIR = "objects"
#: A worker process is replaced by a fresh one after this many objects. Per-object memory is freed
#: (a worker's resident size measured flat over 20 objects), so this only bounds what a long-lived
#: process could accumulate over a large scene, at the cost of one start-up per that many objects.
OBJECTS_PER_WORKER = 100


class Reporter(Protocol):
    """What the run tells the outside world; the CLI implements it with Rich or plain lines."""

    def info(self, message: str) -> None: ...
    def warn(self, message: str) -> None: ...
    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None: ...
    # ``prim`` names the object when several are in flight (worker processes); None: the last started.
    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None: ...
    def object_finished(self, result: ObjectResult) -> None: ...


class SilentReporter:
    def info(self, message: str) -> None:
        pass

    def warn(self, message: str) -> None:
        pass

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        pass

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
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
    # Worker processes texturing objects side by side (None: the CPU cores); 1 computes every
    # object in this process. Results are the same bytes for any value.
    workers: int | None = None
    # The world-space width the style image covers on every object (stage units); None: the median
    # object size of the scene (``choose_style_scale``). Used by painting guidances.
    style_scale: float | None = None
    # What steers where a painted style's dark and light marks go ("none", "albedo", "shading");
    # None: the preset's.
    content_guide: str | None = None
    # Farm tasks: restrict the run to these prims and name the layer after the task.
    only_prims: list[str] | None = None
    layer_path: Path | None = None


def absolute_options(options: StylizeOptions) -> StylizeOptions:
    """Paths made absolute: a task, a worker process or a farm machine does not share the working
    directory of the process that planned the run."""
    return replace(
        options,
        scene=Path(options.scene).absolute(),
        output_dir=Path(options.output_dir).absolute(),
        style=Path(options.style).absolute() if options.style is not None else None,
        style_overrides=[(p, Path(i).absolute()) for p, i in options.style_overrides],
        models_dir=Path(options.models_dir).absolute() if options.models_dir else None,
    )


def output_layer_path(options: StylizeOptions) -> Path:
    if options.layer_path is not None:
        return options.layer_path
    return options.output_dir / f"{options.scene.stem}.styletex.usda"


class _ProcessState:
    """What a prepared run holds that belongs to one process: the open stage, the built guidance and
    the encoded styles. Shared by a run and the task runs cut from it; never pickled."""

    def __init__(self, stage: Any = None) -> None:
        self.stage = stage
        self.guidance: Guidance | None = None
        self.features: dict[StyleKey, Any] = {}
        self.base_colors: dict[str, Any] = {}  # per prim, for painting guidances


@dataclass
class PreparedRun:
    """Everything a run settles before its first object. All of it is plain data, so a worker
    process can take a prepared run and texture objects with ``stylize_object``; the stage, the
    guidance and the style features stay in the process that made them (a worker builds its own)."""

    options: StylizeOptions
    config: PipelineConfig
    layer_path: Path
    objects: list[MeshData]  # what this run textures, in scan order
    invalid: list[tuple[str, str]]  # meshes the scan could not read: (prim, one-line error)
    skipped: list[tuple[str, str]]  # prims not textured: (prim, reason)
    settings: dict[str, ObjectSettings]  # per prim: style image, content prompt, prompts
    styles: dict[StyleKey, StyleReference]  # each distinct style, loaded once
    materials: dict[str, str]  # per prim: the Material path the output layer binds
    # The style image's world-space width on every object, and where it came from.
    style_scale: float = 1.0
    style_scale_source: str = ""
    local: _ProcessState = field(default_factory=_ProcessState, repr=False, compare=False)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["local"] = _ProcessState()
        return state

    @property
    def output_dir(self) -> Path:
        return self.options.output_dir

    def object_folder(self, prim_path: str) -> Path:
        return self.output_dir / OBJECTS_DIR / prim_slug(prim_path)

    def load_guidance(self) -> Guidance:
        """The guidance of this run, built (models located and loaded) on the first call here."""
        if self.local.guidance is None:
            from .guidance.registry import build_guidance

            self.local.guidance = build_guidance(
                self.config,
                models_dir=self.options.models_dir,
                device=self.options.device,
                cache_dir=self.output_dir / ".styletex" / "cache",
            )
        return self.local.guidance

    def style_feature(self, key: StyleKey) -> Any:
        """The guidance's feature of one style, encoded once per process."""
        if key not in self.local.features:
            guidance = self.load_guidance()
            with one_thread():  # the same feature on any machine (see parallel.py)
                self.local.features[key] = guidance.encode_style(self.styles[key])
        return self.local.features[key]

    def stage(self):
        """The input stage, opened read-only (once per process)."""
        if self.local.stage is None:
            from .scene.stage_io import open_stage

            self.local.stage = open_stage(self.options.scene)
        return self.local.stage

    def for_task(self, prims: list[str], layer_path: Path) -> PreparedRun:
        """The part of this run that one farm task textures, writing its own ``layer_path``.
        It shares this run's process state, so tasks run here share one guidance."""
        wanted = set(prims)
        objects = [m for m in self.objects if m.prim_path in wanted]
        settings = {m.prim_path: self.settings[m.prim_path] for m in objects}
        used = {(s.style_path, s.content_prompt) for s in settings.values()}
        return replace(
            self,
            options=replace(self.options, only_prims=list(prims), layer_path=layer_path, preview=False),
            layer_path=layer_path,
            objects=objects,
            invalid=[(p, e) for p, e in self.invalid if p in wanted],
            settings=settings,
            styles={k: v for k, v in self.styles.items() if k in used},
            materials={p: m for p, m in self.materials.items() if p in wanted},
        )


def check_options(options: StylizeOptions) -> PipelineConfig:
    """Step 1: the preset with the command line's overrides, and the options checked, before the
    scene is even opened."""
    config = load_preset(options.preset).with_overrides(
        resolution=options.resolution,
        iterations=options.iterations,
        formats=options.formats,
        guidance=options.guidance,
    )
    check_device(options.device)
    if options.workers is not None and options.workers < 1:
        raise UsageError(f"--workers {options.workers}: give 1 or more worker processes (1 computes in this process).")
    if options.style is None and not options.style_overrides:
        raise UsageError("--style is required: give the reference style image, e.g. --style ink.png.")
    if options.style_scale is not None and not (options.style_scale > 0 and options.style_scale < float("inf")):
        raise UsageError(
            f"--style-scale {options.style_scale}: give the style image's width in scene units, a positive "
            "number (e.g. --style-scale 0.5), or leave it out for the median object size."
        )
    if options.content_guide is not None:
        config = with_content_guide(config, options.content_guide)
    return config


def with_content_guide(config: PipelineConfig, guide: str) -> PipelineConfig:
    """The preset with ``--content-guide`` applied: an option of the painting guidance only."""
    from .painting.painter import CONTENT_GUIDES

    if guide not in CONTENT_GUIDES:
        raise UsageError(f"--content-guide {guide}: choose one of {', '.join(CONTENT_GUIDES)}.")
    if config.guidance != "quilting":
        if guide == "none":
            return config
        raise UsageError(
            f"--content-guide {guide}: only the quilting guidance paints with a content guide, but this run "
            f"uses --guidance {config.guidance}; add --guidance quilting or leave --content-guide out."
        )
    options = dict(config.guidance_options)
    options["quilting"] = {**options.get("quilting", {}), "content_guide": guide}
    return replace(config, guidance_options=options)


def choose_style_scale(objects: list[MeshData], given: float | None) -> tuple[float, str]:
    """(scale, where it came from): ``--style-scale``, else the median size (largest bounding-box
    side) of the objects to texture, so the style image covers about one typical object and a
    counter shows the same marks as the apple on it, only more of them."""
    import numpy as np

    if given is not None:
        return float(given), "--style-scale"
    sizes = []
    for mesh in objects:
        used = mesh.points[np.unique(mesh.triangles)] if mesh.triangles.size else mesh.points
        if len(used):
            sizes.append(float(np.ptp(used, axis=0).max()))
    sizes = [s for s in sizes if s > 0 and np.isfinite(s)]
    if not sizes:
        return 1.0, "no object has a size: one scene unit"
    return float(np.median(sizes)), f"median size of the {len(sizes)} objects"


def prepare_run(
    options: StylizeOptions, reporter: Reporter | None = None, *, load_guidance: bool = True
) -> PreparedRun:
    """Steps 1-4 of a run, shared by ``stylize``, ``plan``, a farm task and the executors: options ->
    preset -> scan -> per-object settings -> styles -> (guidance) -> output folder.

    ``load_guidance=False`` (a planner, an executor's driver) checks everything but the models: the
    guidance is then built where the objects are textured. Nothing is written before every input and
    the models are known good.
    """
    from .io.images import load_style_image
    from .io.outdir import prepare_output_dir
    from .scene.extract import scan_stage
    from .scene.prompts import resolve_object_settings
    from .scene.stage_io import open_stage
    from .scene.write_layer import material_path_for

    reporter = reporter or SilentReporter()

    # 1. Preset and options.
    config = check_options(options)

    # 2. Stage and objects. The input is opened read-only and never saved.
    stage = open_stage(options.scene)
    scan = scan_stage(
        stage, include=options.include, exclude=options.exclude, uv_name=options.uv_name, time=options.time
    )
    for warning in scan.warnings:
        reporter.warn(warning)
    objects, invalid = scan.objects, scan.invalid
    # Settled over every object of the scan, before a farm task keeps its own: every task of a plan
    # then paints at the scale a one-machine run would.
    style_scale, style_scale_source = choose_style_scale(objects, options.style_scale)
    if options.only_prims is not None:
        wanted = set(options.only_prims)
        objects = [m for m in objects if m.prim_path in wanted]
        invalid = [(p, e) for p, e in invalid if p in wanted]
    if not objects and not scan.invalid:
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
    run = PreparedRun(
        options=options,
        config=config,
        layer_path=output_layer_path(options),
        objects=objects,
        invalid=invalid,
        skipped=scan.skipped,
        settings=settings,
        styles={key: load_style_image(key[0], key[1]) for key in style_keys},
        materials={m.prim_path: material_path_for(stage, m.prim_path) for m in objects},
        style_scale=style_scale,
        style_scale_source=style_scale_source,
        local=_ProcessState(stage),
    )
    reporter.info(f"style scale: {style_scale:.4g} scene units per style image width ({style_scale_source})")

    # 4. The guidance (its models are checked before anything is written), the output folder, and
    # one style feature per distinct style.
    if load_guidance:
        reporter.info(f"guidance: {run.load_guidance().describe()}")
    prepare_output_dir(options.output_dir, options.scene, run.layer_path, force=options.force)
    if load_guidance:
        for key in run.styles:
            run.style_feature(key)
    return run


def stylize(options: StylizeOptions, reporter: Reporter | None = None) -> RunSummary:
    """Texture every mesh of ``options.scene`` and write the output layer; returns the summary."""
    started = time.perf_counter()
    run = prepare_run(options, reporter)
    summary = finish_run(run, texture_objects(run, reporter))
    summary.seconds = time.perf_counter() - started
    return summary


def texture_objects(run: PreparedRun, reporter: Reporter | None = None) -> list[ObjectResult]:
    """Step 5 for every object of the run, in scene order, then a failed result for each mesh the
    scan could not read (those fail alone; the rest of the scene goes on).

    Objects are textured side by side in ``object_workers(run)`` worker processes, or one after
    another in this process when that is 1; each object computes on one thread either way, so the
    bytes are the same."""
    reporter = reporter or SilentReporter()
    workers = object_workers(run)
    if workers > 1:
        results = texture_in_workers(run, reporter, workers)
    else:
        results = [stylize_object(run, mesh, reporter, index=i) for i, mesh in enumerate(run.objects)]
    return results + unreadable_results(run, reporter)


def object_workers(run: PreparedRun) -> int:
    """How many worker processes texture this run's objects: ``--workers`` (default: the CPU cores)
    for a guidance that computes on the CPU and allows it; 1 (this process) for any other."""
    guidance = run.load_guidance()
    if not guidance.runs_in_workers or guidance.device.type != "cpu":
        return 1
    return run.options.workers or default_workers()


def stylize_object(
    run: PreparedRun, mesh: MeshData, reporter: Reporter | None = None, *, index: int = 0
) -> ObjectResult:
    """Step 5 for one object, resumable: its earlier result when that is still valid (same key,
    textures present), else textured now. The result is saved in the object's folder and returned.
    Takes only the prepared run and the object, so a worker process can call it; it computes on one
    thread, so its bytes do not depend on the machine or the process."""
    from .geometry.clean import clean_mesh, validate_mesh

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
    from .object_key import object_key

    setting = run.settings[mesh.prim_path]
    style = run.styles[(setting.style_path, setting.content_prompt)]
    guidance = run.load_guidance()
    identity = guidance.identity()
    if guidance.paints_texture:
        # A painting depends on the scene-wide scale and, with an albedo guide, on the prim's old look.
        base = base_color_of(run, mesh)
        identity = {**identity, "painting": {"style_scale": run.style_scale, "base_color": base and base.identity}}
    return object_key(mesh, style, setting.prompts, run.config, identity, seed=run.options.seed, version=__version__)


def base_color_of(run: PreparedRun, mesh: MeshData):
    """What the prim showed before (``scene.base_color``), when the guidance paints with it; read
    once per process and object."""
    if not run.load_guidance().needs_base_color():
        return None
    cache = run.local.base_colors
    if mesh.prim_path not in cache:
        from .scene.base_color import read_base_color

        cache[mesh.prim_path] = read_base_color(run.stage(), mesh, run.options.time)
    return cache[mesh.prim_path]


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


def texture_in_workers(run: PreparedRun, reporter: Reporter, workers: int) -> list[ObjectResult]:
    """Every object of the run through up to ``workers`` worker processes (``parallel.run_jobs``):
    up-to-date objects are reused here, the others go to the workers largest first (the scene
    finishes sooner), and results come back in scene order. A worker that dies or raises fails only
    its object; Ctrl-C stops every worker and sweeps the temporaries of the objects in flight."""
    from .io.atomic import sweep_temporaries

    count = len(run.objects)
    results: list[ObjectResult | None] = [None] * count
    keys = {}
    todo = []
    for index, mesh in enumerate(run.objects):
        keys[index] = object_key_of(run, mesh)
        earlier = reusable_result(run, mesh, keys[index])
        if earlier is None:
            todo.append(index)
        else:
            reporter.object_started(index, count, mesh.prim_path, 0)
            reporter.object_finished(earlier)
            results[index] = earlier
    if len(todo) <= 1:  # not worth a process
        for index in todo:
            results[index] = stylize_object(run, run.objects[index], reporter, index=index)
        return results
    todo.sort(key=lambda i: (-run.objects[i].triangle_count, i))

    def on_event(job: int, event: tuple) -> None:
        index = todo[job]
        kind, *args = event
        if kind == "started":
            reporter.object_started(index, count, *args)
        elif kind == "step":
            reporter.object_step(*args, prim=run.objects[index].prim_path)
        elif kind == "info":
            reporter.info(*args)
        elif kind == "warn":
            reporter.warn(*args)

    def on_done(job: int, outcome: ObjectResult | Lost) -> None:
        index = todo[job]
        if isinstance(outcome, Lost):
            if isinstance(outcome.error, StyleTexError):
                raise outcome.error  # what stops a run in this process stops it here too
            outcome = lost_result(run, run.objects[index], keys[index], outcome)
        reporter.object_finished(outcome)
        results[index] = outcome

    def on_abandon(jobs: list[int]) -> None:
        for job in jobs:
            folder = run.object_folder(run.objects[todo[job]].prim_path)
            if folder.is_dir():
                sweep_temporaries(folder)

    run_jobs(
        [(index, run.objects[index]) for index in todo],
        _object_in_worker,
        workers=min(workers, len(todo)),
        setup=_worker_setup,
        setup_arg=replace(run, objects=[], invalid=[], skipped=[]),  # each worker gets its object alone
        on_event=on_event,
        on_done=on_done,
        on_abandon=on_abandon,
        max_jobs_per_worker=OBJECTS_PER_WORKER,
    )
    return results


def lost_result(run: PreparedRun, mesh: MeshData, key: str, lost: Lost) -> ObjectResult:
    """The saved failed result of an object whose worker process ended without finishing it."""
    from .io.atomic import sweep_temporaries

    if lost.error is not None:  # it raised: a bug
        error = (
            f"<{mesh.prim_path}>: internal error in its worker process: {lost.reason.removeprefix('raised ')} "
            "(rerun with --workers 1 --debug for the traceback and report it)"
        )
    else:
        error = (
            f"<{mesh.prim_path}>: its worker process {lost.reason} while texturing it; run the same "
            "command again to retry it (--workers 1 computes it in this process)."
        )
    folder = run.object_folder(mesh.prim_path)
    if folder.is_dir():
        sweep_temporaries(folder)
    result = failed_result(run, mesh, key, error)
    result.save(folder)
    return result


def _worker_setup(run: PreparedRun) -> PreparedRun:
    """In a worker process, before its first object: its own guidance and style features, as
    ``prepare_run`` makes them in the run's process."""
    for key in run.styles:
        run.style_feature(key)
    return run


def _object_in_worker(run: PreparedRun, job: tuple[int, MeshData], emit) -> ObjectResult:
    index, mesh = job
    return stylize_object(run, mesh, _EventReporter(emit), index=index)


class _EventReporter:
    """A worker's reporter: sends the object's start, a step every tenth of the way, and messages to
    the run's process, which reports them (its finish comes back with the result)."""

    def __init__(self, emit) -> None:
        self.emit = emit
        self.tenth = 0

    def info(self, message: str) -> None:
        self.emit(("info", message))

    def warn(self, message: str) -> None:
        self.emit(("warn", message))

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        self.tenth = 0
        self.emit(("started", prim, iterations))

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
        tenth = (step + 1) * 10 // max(total, 1)
        if tenth > self.tenth or step + 1 == total:
            self.tenth = tenth
            self.emit(("step", step, total, dict(stats)))

    def object_finished(self, result: ObjectResult) -> None:
        pass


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


def finish_run(run: PreparedRun, results: list[ObjectResult]) -> RunSummary:
    """Step 6: the output layer over the untouched input, the summary, and the previews if asked."""
    from .scene.write_layer import LayerInfo, write_output_layer

    guidance = run.load_guidance()
    write_output_layer(
        run.stage(),
        run.options.scene,
        run.layer_path,
        results,
        info=LayerInfo(guidance=guidance.name, preset=run.config.name),
    )
    summary = RunSummary(
        output_layer=str(run.layer_path.resolve()),
        guidance=guidance.name,
        guidance_description=guidance.describe(),
        preset=run.config.name,
        objects=results,
        skipped=[SkipRecord(p, r) for p, r in run.skipped],
        style_scale=run.style_scale,
        style_scale_source=run.style_scale_source,
    )
    if run.options.preview:
        summary.preview = write_run_previews(run, Path(summary.output_layer), results)
    return summary


def write_run_previews(run: PreparedRun, layer_path: Path, results: list[ObjectResult]) -> list[str]:
    from .preview import write_previews

    styles = {}
    for prim, setting in run.settings.items():
        styles[prim] = run.styles[(setting.style_path, setting.content_prompt)].image
    with one_thread():  # previews are outputs too: the same bytes on any machine
        return write_previews(layer_path, run.objects, results, run.output_dir / "preview", styles=styles)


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
) -> ObjectResult:
    """Optimise and bake (or, for a painting guidance, paint) one object's texture into ``folder``;
    return its (unsaved) result."""
    import numpy as np

    from .geometry.uv_unwrap import ensure_uvs, facevarying_st
    from .io.images import write_texture

    mesh = ensure_uvs(mesh)
    if guidance.paints_texture:
        from .guidance.base import PaintRequest

        request = PaintRequest(
            mesh=mesh,
            style_feature=style_feature,
            resolution=config.bake.resolution,
            padding=config.bake.padding,
            style_scale=style_scale,
            seed=seed,
            base_color=base_color,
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
        iterations=steps,
        nonfinite_steps=nonfinite,
        warnings=list(mesh.warnings),
    )


def optimize_and_bake(mesh, style_feature, prompts, config: PipelineConfig, guidance, seed: int, reporter):
    """Cameras -> G-buffers -> an optimised texture field -> its baked texture: (rgb, steps,
    non-finite steps)."""
    from .bake import bake_texture
    from .fields.registry import build_field
    from .geometry.cameras import orbit_cameras
    from .geometry.raycast import cast_gbuffers
    from .optimize import optimize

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
