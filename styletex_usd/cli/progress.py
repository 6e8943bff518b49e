"""Progress reporting for long runs: Rich bars on a terminal, plain lines in logs, nothing with --quiet.

Both implement ``run.Reporter``. Plain lines are meant for farm logs: one line per object start and
end, and a few progress lines per object (every 25 %), so a log stays short but shows liveness.
"""

from __future__ import annotations

from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..console import Output
from ..results import ObjectResult, RunSummary
from ..run import SilentReporter


class PlainReporter:
    """Objects may be in flight together (worker processes): each line names its object's own
    place in the scene, and steps say which object they belong to."""

    def __init__(self, out: Output) -> None:
        self.out = out
        self._count = 0
        self._last = ""  # the object started last: the one a step without a prim belongs to
        self._index: dict[str, int] = {}  # in-flight prim -> its 1-based place in the scene
        self._next_report: dict[str, float] = {}

    def info(self, message: str) -> None:
        self.out.info(message)

    def warn(self, message: str) -> None:
        self.out.warn(message)

    def _place(self, prim: str) -> str:
        """``[i/n] `` for an object of the scene; nothing for a mesh the scan refused (not counted)."""
        return f"[{self._index[prim]}/{self._count}] " if prim in self._index else ""

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        self._count, self._last = count, prim
        self._index[prim] = index + 1
        self._next_report[prim] = 0.25
        if iterations:
            self.out.info(f"{self._place(prim)}<{prim}>: {iterations} iterations")

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
        label = f"<{prim}> " if prim else ""  # named when objects run side by side
        prim = prim or self._last
        done = (step + 1) / max(total, 1)
        if done >= self._next_report.get(prim, 1.0) and step + 1 < total:
            loss = stats.get("loss")
            tail = f" loss {loss:.4g}" if loss is not None else ""
            self.out.info(f"{self._place(prim)}{label}  step {step + 1}/{total}{tail}")
            while self._next_report[prim] <= done:
                self._next_report[prim] += 0.25

    def object_finished(self, result: ObjectResult) -> None:
        self.out.info(f"{self._place(result.prim)}{_outcome(result)}")
        self._index.pop(result.prim, None)
        self._next_report.pop(result.prim, None)


class RichReporter(PlainReporter):
    """A bar for the objects of the scene, and one per object in flight for its iterations."""

    def __init__(self, out: Output) -> None:
        super().__init__(out)
        self.progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=out.console,
            transient=True,
        )
        self._scene_task = None
        self._object_tasks: dict[str, object] = {}

    def __enter__(self) -> RichReporter:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def info(self, message: str) -> None:
        self.progress.console.print(message, highlight=False, markup=False)

    def warn(self, message: str) -> None:
        self.progress.console.print(f"warning: {message}", style="yellow", highlight=False, markup=False)

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        self._count, self._last = count, prim
        if self._scene_task is None:
            self._scene_task = self.progress.add_task("scene", total=count)
        if prim in self._object_tasks:
            self.progress.remove_task(self._object_tasks.pop(prim))
        self._object_tasks[prim] = self.progress.add_task(f"<{prim}>", total=max(iterations, 1))

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
        task = self._object_tasks.get(prim or self._last)
        if task is not None:
            self.progress.update(task, completed=step + 1, total=total)

    def object_finished(self, result: ObjectResult) -> None:
        if self._scene_task is not None:
            self.progress.advance(self._scene_task)
        task = self._object_tasks.pop(result.prim, None)
        if task is not None:
            self.progress.remove_task(task)
        self.progress.console.print(_outcome(result), highlight=False, markup=False)


class QuietReporter(SilentReporter):
    """--quiet: warnings and failed objects only (they are about the user's data)."""

    def __init__(self, out: Output) -> None:
        self.out = out

    def warn(self, message: str) -> None:
        self.out.warn(message)

    def object_finished(self, result: ObjectResult) -> None:
        if result.status != "ok":
            self.out.warn(_failure_line(result))


def reporter_for(out: Output) -> PlainReporter | QuietReporter:
    """The line-based reporter for ``out``: plain lines, or only warnings and failures with --quiet."""
    return QuietReporter(out) if out.quiet else PlainReporter(out)


def _failure_line(result: ObjectResult) -> str:
    """Errors usually name their prim already; do not say it twice."""
    error = result.error or "failed"
    return error if f"<{result.prim}>" in error else f"<{result.prim}>: {error}"


def _outcome(result: ObjectResult) -> str:
    from ..run.resume import reason_words

    if result.status != "ok":
        return f"FAILED {_failure_line(result)}"
    if result.cached:
        return f"<{result.prim}>: {reason_words(result.reason)}"
    return f"<{result.prim}>: done in {result.seconds:.1f} s ({reason_words(result.reason, result.changed)})"


def _relative(path: Path, folder: Path) -> str:
    """Texture paths shown relative to the output folder (the JSON summary keeps them absolute)."""
    try:
        return str(path.relative_to(folder))
    except ValueError:
        return str(path)


def summary_table(summary: RunSummary) -> Table:
    table = Table(
        title=f"styletex-usd: {len(summary.objects)} objects, guidance {summary.guidance}", title_justify="left"
    )
    # Paths fold rather than being cut: a log must show the whole prim path and texture file.
    table.add_column("prim", overflow="fold")
    table.add_column("status")
    table.add_column("uv")
    table.add_column("s", justify="right")
    table.add_column("texture", overflow="fold")
    outdir = Path(summary.output_layer).parent
    for obj in sorted(summary.objects, key=lambda o: o.prim):
        status = obj.reason if obj.cached else obj.status
        texture = _relative(Path(obj.texture[0]), outdir) if obj.texture else (obj.error or "-")
        table.add_row(obj.prim, status, obj.uv or "-", f"{obj.seconds:.1f}", texture)
    return table


def finish(out: Output, summary: RunSummary, *, json_out: bool) -> int:
    """Print a run's closing summary (one JSON object on stdout, or a table on stderr) and return
    the exit code: 0 when every object succeeded, 1 when some failed. stylize and assemble share it,
    so a farm's assembled run reports exactly like a single-machine one."""
    import json

    from ..errors import EXIT_OK, EXIT_SOME_FAILED
    from ..run.reporting import uv_fallback_lines

    for line in uv_fallback_lines(summary.objects):  # each object's own words are in --json
        out.info(line)
    if json_out:
        out.print_json(json.dumps(summary.to_json(), indent=2))
    elif not out.quiet:
        from .tables import print_table

        print_table(out.console, summary_table(summary))
        out.info(f"output layer: {summary.output_layer}")
        if summary.usdz:
            out.info(f"usdz package: {summary.usdz}")
    return EXIT_SOME_FAILED if summary.failed else EXIT_OK
