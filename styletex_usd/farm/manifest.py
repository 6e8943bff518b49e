"""Plan a scene into farm tasks: ``OUTDIR/manifest.json``.

A manifest lists the scene's objects in the order a single-machine run handles them, and splits them
into tasks balanced by estimated cost (greedy longest-processing-time). Each task carries ``argv``,
the exact command line that runs it (``styletex-usd stylize ... --task MANIFEST:ID``), so any farm
scheduler can submit it as-is. A task writes its objects' folders, its own small layer
``OUTDIR/tasks/<id>.usda`` and a completion record ``OUTDIR/tasks/<id>.json``; ``assemble`` reads
those. Everything in a manifest is plain JSON validated against ``schemas/manifest.schema.json``.
"""

from __future__ import annotations

import hashlib
import heapq
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import __version__
from ..config import validate_with_schema
from ..errors import InputError, UsageError
from ..io.atomic import write_text_atomic
from ..object_key import canonical_json

if TYPE_CHECKING:
    from ..run import PreparedRun

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = 2  # 2: output_dir and output_layer relative to the manifest's folder
#: How a task's argv starts the tool: the interpreter that planned it, ``python -m styletex_usd``.
COMMAND = (sys.executable, "-m", "styletex_usd")
TASKS_DIR = "tasks"
#: stylize options that may differ between the plan and a task's run: they say where models and
#: the result cache are, on which device to run, or whether to redo work, not what the result is.
MACHINE_LOCAL_OPTIONS = ("models", "device", "force", "cache")


@dataclass(frozen=True)
class CostModel:
    """Estimated cost of one object, in triangle-iterations.

    Per iteration an object costs its triangles (rasterising into the cached G-buffers scales with
    them only weakly, but baking and UV work do) plus a fixed pixel cost for rendering and guiding
    the views; per object there is a fixed cost for ray casting the G-buffers and writing, and per
    texel of its sized textures (``geometry.texel_density``: one density for the scene, so a counter
    has many more texels than an apple) the cost of painting or baking it. A painting guidance
    (no iterations) costs its texels alone, which follow the surface area at one density.
    Only the ratios matter: tasks are balanced against each other.
    """

    per_iteration: float = 5_000.0  # triangle-equivalents of rendering + guidance per step
    per_object: float = 250_000.0  # ray casting, texture write
    # Painting a texel took ~11 us at the default preset, a unit above ~16 us (2 cores, CPU).
    per_texel: float = 0.7


def estimate_cost(triangles: int, iterations: int, model: CostModel = CostModel(), *, texels: int = 0) -> float:
    return (
        float(triangles) * iterations
        + model.per_iteration * iterations
        + model.per_object
        + model.per_texel * float(texels)
    )


def object_texels(run: PreparedRun) -> dict[str, int]:
    """Per object of ``run``, the texels of its textures at the run's density, as far as the scan
    tells (``geometry.texel_density.estimate_texels``)."""
    from ..geometry.texel_density import estimate_texels
    from ..guidance.registry import GUIDANCES

    bake = run.config.bake
    tileable = bool(GUIDANCES.find(run.config.guidance).paints_texture)
    out = {}
    for mesh in run.objects:
        estimate = estimate_texels(mesh, repack=bake.uv_repack, repack_below=bake.repack_below, tileable=tileable)
        out[mesh.prim_path] = estimate.texels(
            run.texel_density.value, bake.min_resolution, bake.max_resolution, run.tile_world
        )
    return out


def balance(costs: list[tuple[str, float]], tasks: int) -> list[list[str]]:
    """Greedy longest-processing-time: biggest object first onto the least-loaded task.

    Deterministic: ties between objects break on the prim path, ties between tasks on the task
    index. Returns ``min(tasks, len(costs))`` non-empty groups, each in the input order.
    """
    if tasks < 1:
        raise UsageError(f"--tasks {tasks}: give 1 or more tasks.")
    count = min(tasks, len(costs))
    order = {prim: i for i, (prim, _) in enumerate(costs)}
    heap = [(0.0, index) for index in range(count)]
    groups: list[list[str]] = [[] for _ in range(count)]
    for prim, cost in sorted(costs, key=lambda pc: (-pc[1], pc[0])):
        load, index = heapq.heappop(heap)
        groups[index].append(prim)
        heapq.heappush(heap, (load + cost, index))
    return [sorted(group, key=order.__getitem__) for group in groups]


def task_id(index: int) -> str:
    return f"task-{index:04d}"


def task_layer_path(output_dir: Path, tid: str) -> Path:
    return Path(output_dir) / TASKS_DIR / f"{tid}.usda"


def task_record_path(output_dir: Path, tid: str) -> Path:
    return Path(output_dir) / TASKS_DIR / f"{tid}.json"


def cli_options(options) -> dict[str, Any]:
    """The stylize options of a run, as the command line spells them, with absolute paths (a farm
    machine does not share the planner's working directory)."""
    styles = [str(Path(options.style).absolute())] if options.style is not None else []
    styles += [f"{pattern}={Path(image).absolute()}" for pattern, image in options.style_overrides]
    formats = tuple(options.formats) if options.formats else None
    fmt = (
        {("png",): "png", ("exr",): "exr", ("png", "exr"): "both", ("exr", "png"): "both", ("png", "tx"): "tx"}.get(
            formats
        )
        if formats
        else None
    )
    preset = options.preset
    if preset.endswith(".toml"):
        preset = str(Path(preset).absolute())
    return {
        "style": styles,
        "style_content": options.style_content,
        "style_prompt": options.style_prompt,
        "prompt": options.prompt_template,
        "preset": preset,
        "resolution": options.resolution,
        "iterations": options.iterations,
        "format": fmt,
        "guidance": options.guidance,
        "prim": list(options.include),
        "exclude": list(options.exclude),
        "uv": options.uv_name,
        "time": options.time,
        # The variant selections, in the order given: every task and assemble compose the same stage.
        "variant": list(options.variants),
        "seed": options.seed,
        "force": bool(options.force),
        "models": str(Path(options.models_dir).absolute()) if options.models_dir else None,
        "device": options.device,
        "style_scale": options.style_scale,
        "content_guide": options.content_guide,
        "colors": options.colors,
        "cache": str(Path(options.cache_dir).absolute()) if options.cache_dir else None,
        "texel_density": options.texel_density,
        "uv_repack": options.uv_repack,
    }


# Option name in the manifest -> flag of ``styletex-usd stylize``.
_FLAGS = {
    "style_content": "--style-content",
    "style_prompt": "--style-prompt",
    "prompt": "--prompt",
    "preset": "--preset",
    "resolution": "--resolution",
    "iterations": "--iterations",
    "format": "--format",
    "guidance": "--guidance",
    "uv": "--uv",
    "time": "--time",
    "seed": "--seed",
    "models": "--models",
    "device": "--device",
    "style_scale": "--style-scale",
    "content_guide": "--content-guide",
    "colors": "--colors",
    "cache": "--cache",
    "texel_density": "--texel-density",
    "uv_repack": "--uv-repack",
}


def task_argv(scene: Path, output_dir: Path, options: dict[str, Any], manifest_path: Path, tid: str) -> list[str]:
    # The planning interpreter, not the ``styletex-usd`` script: a farm node's PATH need not hold it.
    argv = [*COMMAND, "stylize", str(scene)]
    for style in options["style"]:
        argv += ["--style", style]
    for name, flag in _FLAGS.items():
        value = options.get(name)
        # None is "not given"; an empty string is passed as given (an empty --prompt is a choice),
        # except the style content, whose default is the empty string.
        if value is not None and not (name == "style_content" and value == ""):
            argv += [flag, repr(value) if isinstance(value, float) else str(value)]
    for pattern in options["prim"]:
        argv += ["--prim", pattern]
    for pattern in options["exclude"]:
        argv += ["--exclude", pattern]
    for selection in options.get("variant", []):
        argv += ["--variant", selection]
    if options.get("force"):
        argv.append("--force")
    argv += ["-o", str(output_dir), "--task", f"{manifest_path}:{tid}"]
    return argv


def plan(options, tasks: int, *, cost_model: CostModel = CostModel(), reporter=None) -> dict[str, Any]:
    """Scan the scene and write ``OUTDIR/manifest.json``; returns the manifest.

    The run is prepared as ``stylize`` prepares it, short of loading models, so a farm submission
    fails now, once, on what every task would fail on (the scene, the preset, a style image, the
    output folder) rather than in hundreds of jobs.
    """
    from ..run import absolute_options, prepare_run

    run = prepare_run(absolute_options(options), reporter, load_guidance=False)
    return write_plan(run, tasks, cost_model=cost_model)


def write_plan(run: PreparedRun, tasks: int, *, cost_model: CostModel = CostModel()) -> dict[str, Any]:
    """Split a prepared run into ``tasks`` balanced tasks and write its manifest; returns it."""
    from ..guidance.registry import GUIDANCES

    options = run.options
    # A painting guidance optimises nothing: its cost is its texels (and the fixed per-object cost).
    iterations = 0 if GUIDANCES.find(run.config.guidance).paints_texture else run.config.optimize.iterations
    texels = object_texels(run)
    costs = [
        (m.prim_path, estimate_cost(m.triangle_count, iterations, cost_model, texels=texels[m.prim_path]))
        for m in run.objects
    ]
    costs += [(prim, estimate_cost(0, 0, cost_model)) for prim, _ in run.invalid]
    cost_of = dict(costs)
    manifest_path = options.output_dir / MANIFEST_FILE
    cli = cli_options(options)
    task_list = []
    for index, group in enumerate(balance(costs, tasks)):
        tid = task_id(index)
        task_list.append(
            {
                "id": tid,
                "objects": group,
                "argv": task_argv(options.scene, options.output_dir, cli, manifest_path, tid),
                "cost": round(sum(cost_of[p] for p in group), 3),
                "layer": f"{TASKS_DIR}/{tid}.usda",
            }
        )
    manifest = {
        "format": MANIFEST_FORMAT,
        "version": __version__,
        "scene": str(options.scene),
        # Where the planned folder reaches the scene: assemble finds it there when the share holding
        # both is mounted elsewhere. The folder itself is the manifest's (``output_dir_of``).
        "scene_relative": _relative(options.scene, options.output_dir),
        "output_dir": ".",
        "output_layer": _relative(run.layer_path, options.output_dir),
        "options": cli,
        "objects": [prim for prim, _ in costs],
        "skipped": [{"prim": p, "reason": r} for p, r in run.skipped],
        # Settled here over the whole scene; every task derives the same (``run.choose_style_scale``).
        "style_scale": {"value": run.style_scale, "source": run.style_scale_source},
        # Likewise what the whole scene showed before (the albedo guide's scene-wide look).
        "scene_look": run.scene_look.summary() if run.scene_look is not None else None,
        # Settled here over the whole scene too (``run.texel_density_of``).
        "texel_density": run.texel_density.to_json(),
        "cost_model": {
            "unit": "triangle-iterations",
            "per_iteration": cost_model.per_iteration,
            "per_object": cost_model.per_object,
            "per_texel": cost_model.per_texel,
            "iterations": iterations,
        },
        "tasks": task_list,
    }
    validate_manifest(manifest, manifest_path)
    write_text_atomic(manifest_path, json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
    return manifest


def _relative(path: Path, folder: Path) -> str:
    return Path(os.path.relpath(Path(path).absolute(), Path(folder).absolute())).as_posix()


def output_dir_of(manifest_path: Path) -> Path:
    """The output folder of a plan: the folder its manifest is in, wherever the share is mounted
    (the manifest records every path inside it relative to itself)."""
    return Path(manifest_path).absolute().parent


def output_layer_of(manifest: dict[str, Any], manifest_path: Path) -> Path:
    return output_dir_of(manifest_path) / manifest["output_layer"]


def scene_of(manifest: dict[str, Any], manifest_path: Path) -> Path:
    """The plan's scene: at its planned path, else where the planned folder reached it (a share
    holding both, mounted elsewhere here)."""
    planned = Path(manifest["scene"])
    moved = output_dir_of(manifest_path) / manifest.get("scene_relative", "")
    return moved.resolve() if not planned.is_file() and manifest.get("scene_relative") and moved.is_file() else planned


def validate_manifest(manifest: Any, path: Path) -> None:
    """Schema first (names the failing field), then what a schema cannot say."""
    validate_with_schema(manifest, "manifest.schema.json", what=f"manifest @{path}@")
    ids = [t["id"] for t in manifest["tasks"]]
    if len(set(ids)) != len(ids):
        raise InputError(f"manifest @{path}@: field 'tasks': task ids are not unique; plan again.")
    listed = set(manifest["objects"])
    seen: set[str] = set()
    for task in manifest["tasks"]:
        for prim in task["objects"]:
            if prim in seen or prim not in listed:
                raise InputError(
                    f"manifest @{path}@: field 'tasks/{task['id']}/objects': <{prim}> is "
                    "in two tasks or not in 'objects'; plan again."
                )
            seen.add(prim)
    if seen != listed:
        missing = sorted(listed - seen)
        raise InputError(f"manifest @{path}@: field 'tasks': <{missing[0]}> is in no task; plan again.")


def load_manifest(path: Path) -> dict[str, Any]:
    path = Path(path)
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"manifest @{path}@ does not exist; write it with `styletex-usd plan`.") from None
    except (OSError, ValueError) as exc:
        raise InputError(
            f"manifest @{path}@ is not readable JSON ({exc}); write it again with `styletex-usd plan`."
        ) from None
    validate_manifest(manifest, path)
    return manifest


def manifest_digest(manifest: dict[str, Any]) -> str:
    """Identity of a plan: task records made for another plan are not taken for this one's."""
    return hashlib.sha256(canonical_json(manifest).encode("utf-8")).hexdigest()


def find_task(manifest: dict[str, Any], tid: str, path: Path) -> dict[str, Any]:
    for task in manifest["tasks"]:
        if task["id"] == tid:
            return task
    ids = [t["id"] for t in manifest["tasks"]]
    raise UsageError(f"--task {path}:{tid}: no such task in the manifest; its tasks are {ids[0]} to {ids[-1]}.")


def parse_task_ref(value: str) -> tuple[Path, str]:
    """``MANIFEST:ID`` (the manifest path may itself hold ':')."""
    path, sep, tid = value.rpartition(":")
    if not sep or not path or not tid:
        raise UsageError(f"--task {value}: give MANIFEST:ID, e.g. --task out/manifest.json:task-0000.")
    return Path(path), tid
