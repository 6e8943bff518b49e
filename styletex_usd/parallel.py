"""Independent jobs in worker processes, and the one-thread rule that makes results not depend on
how many cores compute them.

Torch splits a CPU reduction across its intra-op threads (and OpenBLAS a matrix product), and which
thread adds which part first depends on the thread count and on scheduling: the same inputs then
give results that differ in the last bits, run to run and machine to machine. ``one_thread()``
computes with a single thread (torch, BLAS, OpenMP), where every sum is taken in one fixed order; the
run wraps each object and each style encoding in it, in this process and in workers alike, so the
same inputs give the same bytes on any machine. Parallelism comes from processes instead:
``run_jobs`` hands jobs to ``spawn`` worker processes (never ``fork``: a forked torch/OpenMP runtime
can hang), each started with one thread for OpenMP, MKL and OpenBLAS, one job at a time per worker.

A worker that dies (killed, out of memory) or raises loses only the job it held: it is reported as
``Lost`` and a fresh worker takes the next job. When the parent stops early (Ctrl-C, an error), every
worker is interrupted and joined (or killed after a grace period) before the exception goes on, and
``on_abandon`` is told which jobs were in flight so their partial files can be swept. A worker whose
parent has died exits by itself. Nothing here knows what a job is: ``work`` and ``setup`` are
module-level functions, pickled by reference.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

#: Thread counts a worker's numerical libraries read when they load.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: How long interrupted workers get to unwind (delete their temporaries) before they are killed.
STOP_GRACE_S = 10.0
#: A worker that dies before its first job this many times in a row means workers cannot start.
MAX_START_FAILURES = 3


def default_workers() -> int:
    """The CPU cores this process may use (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on every system
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Compute with one thread inside the block: torch's intra-op threads, and the BLAS and OpenMP
    libraries numpy and scipy loaded (OpenBLAS splits a matrix product by thread count too). The
    earlier counts are restored.

    Torch is not imported here: a run whose guidance does not compute with torch (the painter) then
    never pays its import (2-3 s of CPU and some 200 MiB in every process and worker). Loaded, it is
    limited; loaded inside the block (a module imported there that computes with it), it starts with
    one thread, as it reads ``OMP_NUM_THREADS`` when it loads, and keeps it."""
    from threadpoolctl import threadpool_limits

    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else 1
    if before != 1:
        torch.set_num_threads(1)
    saved_omp = os.environ.get("OMP_NUM_THREADS")
    if torch is None:
        os.environ["OMP_NUM_THREADS"] = "1"
    try:
        with threadpool_limits(limits=1):
            yield
    finally:
        if torch is None:
            if saved_omp is None:
                os.environ.pop("OMP_NUM_THREADS", None)
            else:
                os.environ["OMP_NUM_THREADS"] = saved_omp
        if before != 1:
            torch.set_num_threads(before)


@dataclass
class Lost:
    """A job whose worker ended without its result: ``reason`` says how, in words that follow "its
    worker process ..."; ``error`` is the exception it raised, when it raised one (else None)."""

    reason: str
    error: BaseException | None = None


class WorkerStartError(RuntimeError):
    """Worker processes could not be started (each one died or failed before its first job)."""


def run_jobs(
    jobs: Sequence[Any],
    work: Callable[[Any, Any, Callable[[Any], None]], Any],
    *,
    workers: int,
    setup: Callable[[Any], Any],
    setup_arg: Any,
    on_event: Callable[[int, Any], None],
    on_done: Callable[[int, Any], None],
    on_abandon: Callable[[list[int]], None] | None = None,
    max_jobs_per_worker: int | None = None,
) -> None:
    """Run ``work(state, jobs[i], emit)`` for every job in up to ``workers`` spawn processes, where
    ``state = setup(setup_arg)`` once per worker. Jobs are handed out in order, one per worker at a
    time. In this process, ``on_event(i, event)`` receives what the job passed to ``emit`` and
    ``on_done(i, result)`` its result, or a ``Lost``. A worker is replaced by a fresh one after
    ``max_jobs_per_worker`` jobs (bounding what a long-lived process accumulates).

    If a worker's ``setup`` raises, that exception is raised here. Any exception here (Ctrl-C
    included) stops every worker first, then ``on_abandon`` gets the jobs that were in flight.
    """
    pool = _Pool(workers, setup, setup_arg, work, max_jobs_per_worker)
    try:
        pool.run(list(jobs), on_event, on_done)
    except BaseException:
        in_flight = pool.stop(interrupt=True)
        if on_abandon is not None and in_flight:
            on_abandon(in_flight)
        raise
    pool.stop(interrupt=False)


class _Worker:
    def __init__(self, process, conn) -> None:
        self.process = process
        self.conn = conn
        self.ready = False  # set up, waiting for a job
        self.job: int | None = None
        self.done = 0  # jobs finished
        self.retiring = False  # told to exit after its last job


class _Pool:
    def __init__(self, workers, setup, setup_arg, work, max_jobs_per_worker) -> None:
        import multiprocessing

        self.context = multiprocessing.get_context("spawn")
        self.size = max(1, int(workers))
        self.setup, self.setup_arg, self.work = setup, setup_arg, work
        self.max_jobs = max_jobs_per_worker
        self.workers: list[_Worker] = []
        self.start_failures = 0

    # -- the parent's loop ---------------------------------------------------------------------
    def run(self, jobs: list[Any], on_event, on_done) -> None:
        from multiprocessing.connection import wait

        pending = deque(range(len(jobs)))
        while pending or any(w.job is not None for w in self.workers):
            self._top_up(len(pending))
            waitables = {}
            for worker in self.workers:
                waitables[worker.conn] = worker
                waitables[worker.process.sentinel] = worker
            for ready in wait(list(waitables)):
                worker = waitables[ready]
                if worker not in self.workers:
                    continue  # its connection and sentinel were both ready: handled once
                if ready is worker.conn:
                    self._receive(worker, jobs, pending, on_event, on_done)
                else:
                    self._ended(worker, jobs, pending, on_event, on_done)

    def _top_up(self, pending: int) -> None:
        """Start workers until every pending job has one (at most ``size`` in all)."""
        active = [w for w in self.workers if not w.retiring]
        idle = sum(1 for w in active if w.job is None)
        for _ in range(min(self.size - len(active), pending - idle)):
            self._start()

    def _start(self) -> None:
        parent, child = self.context.Pipe(duplex=True)
        process = self.context.Process(
            target=_worker_main,
            args=(child, os.getpid(), self.setup, self.setup_arg, self.work),
            name="styletex-usd worker",
            daemon=True,
        )
        with _worker_environment():
            process.start()
        child.close()
        self.workers.append(_Worker(process, parent))

    def _receive(self, worker: _Worker, jobs, pending, on_event, on_done) -> None:
        while worker in self.workers and worker.conn.poll():
            try:
                message = worker.conn.recv()
            except (EOFError, OSError):
                self._ended(worker, jobs, pending, on_event, on_done)
                return
            self._handle(worker, message, jobs, pending, on_event, on_done)

    def _handle(self, worker: _Worker, message, jobs, pending, on_event, on_done) -> None:
        kind = message[0]
        if kind == "ready":
            worker.ready = True
            self.start_failures = 0
        elif kind == "setup-failed":
            self._retire(worker)
            raise _setup_error(message[1], message[2])
        elif kind == "event":
            on_event(message[1], message[2])
            return
        elif kind in ("done", "failed"):
            index, worker.job = message[1], None
            worker.done += 1
            on_done(index, message[2] if kind == "done" else Lost(f"raised {message[2]}", message[3]))
            if kind == "failed" or (self.max_jobs is not None and worker.done >= self.max_jobs):
                self._retire(worker)  # a worker that raised is not trusted with another job
                return
        if worker.ready and worker.job is None and not worker.retiring and pending:
            worker.job = pending.popleft()
            worker.conn.send((worker.job, jobs[worker.job]))
        elif worker.ready and worker.job is None and not pending:
            self._retire(worker)

    def _ended(self, worker: _Worker, jobs, pending, on_event, on_done) -> None:
        """The worker's process has ended (or its pipe closed): take what it sent, then its job is lost."""
        with contextlib.suppress(EOFError, OSError):
            while worker.job is not None and worker.conn.poll():
                self._handle(worker, worker.conn.recv(), jobs, pending, on_event, on_done)
        if worker not in self.workers:
            return
        worker.process.join(timeout=5)
        self.workers.remove(worker)
        worker.conn.close()
        if worker.job is not None:
            index, worker.job = worker.job, None
            on_done(index, Lost(_exit_words(worker.process.exitcode)))
        elif not worker.retiring and worker.done == 0:
            self.start_failures += 1
            if self.start_failures >= MAX_START_FAILURES:
                raise WorkerStartError(
                    f"worker processes {_exit_words(worker.process.exitcode)} before their first object, "
                    f"{MAX_START_FAILURES} times; run with --workers 1 to compute in this process."
                )

    def _retire(self, worker: _Worker) -> None:
        if not worker.retiring:
            worker.retiring = True
            with contextlib.suppress(OSError):
                worker.conn.send(None)

    # -- stopping --------------------------------------------------------------------------------
    def stop(self, *, interrupt: bool) -> list[int]:
        """End every worker; returns the jobs that were still in flight. ``interrupt``: they are
        told with SIGINT (they unwind, removing their temporaries), else they finish and exit."""
        in_flight = [w.job for w in self.workers if w.job is not None]
        with _sigint_ignored():
            for worker in self.workers:
                # A worker still setting up has no reason to finish that: it is interrupted too.
                if (interrupt or not worker.ready) and worker.process.is_alive():
                    with contextlib.suppress(OSError):
                        os.kill(worker.process.pid, signal.SIGINT)
                self._retire(worker)
            deadline = time.monotonic() + STOP_GRACE_S
            for worker in self.workers:
                worker.process.join(timeout=max(0.0, deadline - time.monotonic()))
            for worker in self.workers:
                if worker.process.is_alive():
                    worker.process.kill()
                    worker.process.join(timeout=5)
                worker.conn.close()
            self.workers.clear()
        return in_flight


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """While a worker starts: one thread for its numerical libraries, and SIGINT blocked so that a
    Ctrl-C during its start-up waits for the handler it installs (the parent gets its own copy
    once this returns)."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    block = hasattr(signal, "pthread_sigmask")
    if block:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if block:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """A second Ctrl-C while workers are being stopped must not leave some of them running."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _exit_words(exitcode: int | None) -> str:
    if exitcode is None:
        return "did not exit"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"was killed by {name}" + (" (out of memory?)" if name == "SIGKILL" else "")
    if exitcode == 130:
        return "was interrupted"
    return f"exited with code {exitcode}"


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def _picklable(exc: BaseException) -> BaseException | None:
    import pickle

    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any exception that does not survive pickling is sent as text
        return None
    return exc


def _setup_error(description: str, error: BaseException | None) -> BaseException:
    if error is not None:
        return error
    return WorkerStartError(f"a worker process could not set up: {description}")


# -- in the worker process -------------------------------------------------------------------------
def _worker_main(conn, parent_pid: int, setup, setup_arg, work) -> None:
    signal.signal(signal.SIGINT, _first_interrupt)
    try:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        _exit_with_parent(parent_pid)
        try:
            state = setup(setup_arg)
        except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
            conn.send(("setup-failed", _describe(exc), _picklable(exc)))
            return
        conn.send(("ready",))
        while True:
            try:
                message = conn.recv()
            except EOFError:
                return
            if message is None:
                return
            index, job = message

            def emit(event, index=index) -> None:
                conn.send(("event", index, event))

            try:
                result = work(state, job, emit)
            except Exception as exc:  # noqa: BLE001 - fails this job only; the parent decides
                conn.send(("failed", index, _describe(exc), _picklable(exc)))
                return
            conn.send(("done", index, result))
    except KeyboardInterrupt:
        raise SystemExit(130) from None
    except (BrokenPipeError, ConnectionResetError):
        return  # the parent is gone


def _first_interrupt(signum, frame) -> None:
    """The first SIGINT unwinds the worker (atomic writes delete their temporaries); later ones
    are ignored, so that unwinding is not itself cut short."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _exit_with_parent(parent_pid: int) -> None:
    """A worker whose parent died (SIGKILL leaves no chance to stop it) exits within a second."""

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="parent watch", daemon=True).start()
