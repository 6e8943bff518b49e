"""Run a plan's tasks: one at a time in this process (``local``) or as Ray remote functions (``ray``).

The driver prepares the run once (``run.prepare_run``: one scan of the scene), writes the plan, and
hands every task its part of the prepared run (``PreparedRun.for_task``, plain data); a task textures
its objects with ``run.stylize_object``, writes its own layer and its completion record, and the
driver assembles the results into the same output a single-machine run writes. A farm scheduler runs
the same tasks through each task's ``argv`` instead (``styletex-usd stylize ... --task MANIFEST:ID``,
``run_task``), which prepares the task's part of the run on the farm machine.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import InputError, StyleTexError, UsageError
from ..io.atomic import sweep_temporaries, write_text_atomic
from ..naming import prim_slug
from ..results import RunSummary
from ..run import PreparedRun, absolute_options
from . import EXECUTORS
from .manifest import (
    MACHINE_LOCAL_OPTIONS,
    MANIFEST_FILE,
    cli_options,
    find_task,
    load_manifest,
    manifest_digest,
    output_dir_of,
    scene_of,
    task_layer_path,
    task_record_path,
    write_plan,
)


def run_task(options, manifest_path: Path, tid: str, reporter=None) -> RunSummary:
    """Run one task of a plan from its argv: ``options`` must be the plan's (the argv gives exactly
    those). The task's part of the run is prepared here, on the machine that runs it."""
    from ..run import prepare_run

    manifest_path = Path(manifest_path).absolute()
    manifest = load_manifest(manifest_path)
    task = find_task(manifest, tid, manifest_path)
    options = absolute_options(options)
    _check_same_plan(options, manifest, manifest_path)
    output_dir = output_dir_of(manifest_path)
    # This task alone writes these folders, so their leftovers are its own to sweep.
    for prim in task["objects"]:
        folder = output_dir / "objects" / prim_slug(prim)
        if folder.is_dir():
            sweep_temporaries(folder)
    run = prepare_run(
        replace(
            options,
            output_dir=output_dir,
            only_prims=list(task["objects"]),
            layer_path=task_layer_path(output_dir, tid),
            preview=False,
        ),
        reporter,
    )
    return run_prepared_task(run, manifest, tid, reporter)


def run_prepared_task(run: PreparedRun, manifest: dict[str, Any], tid: str, reporter=None) -> RunSummary:
    """Texture the objects of task ``tid`` (``run`` is the task's part of the plan's run), write the
    task's layer, then its completion record."""
    from ..run import finish_run, texture_objects

    task = find_task(manifest, tid, run.output_dir / MANIFEST_FILE)
    summary = finish_run(run, texture_objects(run, reporter))
    done = {o.prim: o.key for o in summary.objects}
    absent = [p for p in task["objects"] if p not in done]
    if absent:
        raise InputError(
            f"@{manifest['scene']}@ has changed since the plan: <{absent[0]}> is no "
            f"longer a mesh to texture; plan again with `styletex-usd plan`."
        )
    record = {
        "manifest": manifest_digest(manifest),
        "task": tid,
        "guidance": summary.guidance,
        "guidance_description": summary.guidance_description,
        "preset": summary.preset,
        "objects": done,
        "failed": summary.failed,
        # Meshes the scan refused have no object folder (nothing was computed): their failed
        # result lives here, so assemble reports them as a single run does.
        "unreadable": {o.prim: o.to_json() for o in summary.objects if not o.key},
    }
    # Written last: its presence says every object of the task has its final result.json.
    write_text_atomic(task_record_path(run.output_dir, tid), json.dumps(record, indent=2, sort_keys=True))
    return summary


def task_runs(run: PreparedRun, manifest: dict[str, Any]) -> list[tuple[str, PreparedRun]]:
    """(task id, the task's part of ``run``) for every task of the plan."""
    return [(t["id"], run.for_task(t["objects"], task_layer_path(run.output_dir, t["id"]))) for t in manifest["tasks"]]


def _check_same_plan(options, manifest: dict[str, Any], manifest_path: Path) -> None:
    scene = scene_of(manifest, manifest_path)
    if Path(options.scene).resolve() != scene.resolve():
        raise UsageError(
            f"--task {manifest_path}: the plan is for @{scene}@, not "
            f"@{options.scene}@; run the task's argv from the manifest as it is."
        )
    output_dir = output_dir_of(manifest_path)
    if Path(options.output_dir).resolve() != output_dir.resolve():
        raise UsageError(
            f"--task {manifest_path}: the plan writes to -o @{output_dir}@ (the manifest's folder), "
            f"not @{options.output_dir}@; run the task's argv from the manifest as it is."
        )
    given = cli_options(options)
    for name, planned in manifest["options"].items():
        if name not in MACHINE_LOCAL_OPTIONS and given.get(name) != planned:
            flag = "--" + name.replace("_", "-")
            raise UsageError(
                f"--task {manifest_path}: {flag} is {given.get(name)!r} here but "
                f"{planned!r} in the plan; run the task's argv from the manifest as it is."
            )


@dataclass
class LocalExecutor:
    """Every task in turn, in this process: the reference the distributed engines must equal."""

    def slots(self) -> int:
        return 1

    def run_tasks(self, run: PreparedRun, manifest: dict[str, Any], reporter=None) -> None:
        guidance = run.load_guidance()  # one guidance (and one encoding per style) for every task
        if reporter is not None:
            reporter.info(f"guidance: {guidance.describe()}")
        for tid, task_run in task_runs(run, manifest):
            run_prepared_task(task_run, manifest, tid, reporter)
            if reporter is not None:
                reporter.info(f"task {tid} finished")

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


@dataclass
class RayExecutor:
    """Each task as a Ray remote function (one CPU each).

    With no ``address`` a private local Ray instance is started, bound to the loopback interface
    with no dashboard, and shut down on exit; with one, the driver joins that cluster (every node
    must see the scene, style images and OUTDIR at the same paths, as on any farm).
    """

    address: str | None = None
    num_cpus: int = 2
    _started: bool = False

    def __enter__(self) -> RayExecutor:
        try:
            import ray
        except ImportError:
            raise UsageError("--executor ray needs Ray: pip install 'styletex-usd[ray]'.") from None
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
            else:
                # "local": a fresh private instance, never some other cluster found on the machine.
                ray.init(
                    address="local",
                    num_cpus=self.num_cpus,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                    log_to_driver=False,
                    configure_logging=False,
                )
            self._started = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False

    def slots(self) -> int:
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))

    def run_tasks(self, run: PreparedRun, manifest: dict[str, Any], reporter=None) -> None:
        import ray

        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        # A task has one CPU of Ray's: its objects are textured in its own process, one after another
        # (each on one thread, as everywhere, so the bytes equal a single-process run's).
        pending = {
            remote.remote(replace(task_run, options=replace(task_run.options, workers=1)), manifest, tid): tid
            for tid, task_run in task_runs(run, manifest)
        }
        errors = []
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            tid = pending.pop(ready[0])
            try:
                ray.get(ready[0])
            except ray.exceptions.RayTaskError as exc:
                cause = getattr(exc, "cause", None)
                errors.append(cause if isinstance(cause, StyleTexError) else exc)
                continue
            if reporter is not None:
                reporter.info(f"task {tid} finished")
        if errors:
            first = errors[0]
            if isinstance(first, StyleTexError):
                raise first
            raise RuntimeError(f"a Ray task failed: {first}")


def _ray_task(run: PreparedRun, manifest: dict[str, Any], tid: str) -> str:
    run_prepared_task(run, manifest, tid, None)
    return tid


def make_executor(name: str, *, address: str | None = None) -> LocalExecutor | RayExecutor:
    if name == "local":
        if address:
            raise UsageError("--address is for --executor ray; drop it or add --executor ray.")
        return LocalExecutor()
    if name == "ray":
        return RayExecutor(address=address)
    raise UsageError(f"--executor {name}: choose one of {', '.join(EXECUTORS)}.")


def run_planned(
    options, *, executor: str, address: str | None = None, tasks: int | None = None, reporter=None
) -> RunSummary:
    """Prepare ``options`` once, plan it into tasks, run them on ``executor`` and assemble: the same
    output (layer bytes, textures, summary) as ``run.stylize(options)``."""
    from ..run import prepare_run, write_run_previews
    from .assemble import assemble

    options = absolute_options(options)
    with make_executor(executor, address=address) as engine:
        count = tasks if tasks is not None else engine.slots()
        run = prepare_run(options, reporter, load_guidance=False)
        manifest = write_plan(run, count)
        engine.run_tasks(run, manifest, reporter)
    summary = assemble(options.output_dir / MANIFEST_FILE)
    if options.preview:
        summary.preview = write_run_previews(run, Path(summary.output_layer), summary.objects)
    return summary
