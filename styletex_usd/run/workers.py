"""Step 5 for every object of a run: in this process, or side by side in worker processes
(``parallel.run_jobs``), each object on one thread either way, so the bytes are the same."""

from __future__ import annotations

from dataclasses import replace

from ..datatypes import MeshData
from ..errors import StyleTexError
from ..parallel import Lost, default_workers, run_jobs
from ..results import ObjectResult
from .objects import failed_result, stylize_object, unreadable_results
from .prepared import PreparedRun
from .reporting import Reporter, SilentReporter
from .resume import Decision, decide, reuse

#: A worker process is replaced by a fresh one after this many objects. Per-object memory is freed
#: (a worker's resident size measured flat over 20 objects), so this only bounds what a long-lived
#: process could accumulate over a large scene, at the cost of one start-up per that many objects.
OBJECTS_PER_WORKER = 100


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
    if not guidance.runs_in_workers or not guidance.computes_on_cpu():
        return 1
    return run.options.workers or default_workers()


def texture_in_workers(run: PreparedRun, reporter: Reporter, workers: int) -> list[ObjectResult]:
    """Every object of the run through up to ``workers`` worker processes (``parallel.run_jobs``):
    up-to-date objects are reused (or taken from the cache) here, the others go to the workers
    largest first (the scene
    finishes sooner), and results come back in scene order. A worker that dies or raises fails only
    its object; Ctrl-C stops every worker and sweeps the temporaries of the objects in flight."""
    from ..io.atomic import sweep_temporaries

    count = len(run.objects)
    results: list[ObjectResult | None] = [None] * count
    decisions = {}
    todo = []
    for index, mesh in enumerate(run.objects):
        decisions[index] = decide(run, mesh)
        earlier = None if decisions[index].computes else reuse(run, mesh, decisions[index])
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
            outcome = lost_result(run, run.objects[index], decisions[index], outcome)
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


def lost_result(run: PreparedRun, mesh: MeshData, decision: Decision, lost: Lost) -> ObjectResult:
    """The saved failed result of an object whose worker process ended without finishing it."""
    from ..io.atomic import sweep_temporaries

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
    result = failed_result(run, mesh, decision.key, error)
    result.reason, result.changed, result.key_inputs = decision.reason, decision.changed, decision.inputs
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
