"""The worker pool (``styletex_usd.parallel``): jobs run in spawned processes with one thread each;
a job that raises or whose process is killed is lost alone; a setup error is raised in the parent;
an interrupt stops every worker, whose atomic writes leave no temporary; a worker whose parent dies
exits by itself. The jobs are in ``_worker_jobs.py`` (a spawned process imports them by name)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import _worker_jobs
import pytest

from styletex_usd.errors import ModelError
from styletex_usd.parallel import Lost, one_thread, run_jobs

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def run(jobs, *, workers=2, setup_arg="s", on_event=None, **kwargs):
    """(outcomes by job, events by job) of ``run_jobs`` over ``jobs``."""
    outcomes: dict[int, object] = {}
    events: dict[int, list] = {}

    def record(index, event):
        events.setdefault(index, []).append(event)
        if on_event is not None:
            on_event(index, event)

    run_jobs(
        jobs,
        _worker_jobs.work,
        workers=workers,
        setup=_worker_jobs.setup,
        setup_arg=setup_arg,
        on_event=record,
        on_done=outcomes.__setitem__,
        **kwargs,
    )
    return outcomes, events


def gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")  # a zombie has exited; only its parent's reaping is pending


def test_jobs_run_in_spawned_processes_with_one_thread(monkeypatch):
    monkeypatch.setattr(_worker_jobs, "PARENT_ONLY", True)  # a forked worker would inherit this
    before = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    outcomes, events = run([("ok", i) for i in range(5)], workers=2, setup_arg="shared")
    assert sorted(outcomes) == list(range(5))
    results = list(outcomes.values())
    assert {r["name"] for r in results} == {"ok"} and {r["setup"] for r in results} == {"shared"}
    assert {r["threads"] for r in results} == {1}
    assert all(r["env"] == dict.fromkeys(r["env"], "1") for r in results)
    assert not any(r["parent_only"] for r in results)  # spawned, not forked
    pids = {r["pid"] for r in results}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    assert all(events[i] == [("started", "ok", outcomes[i]["pid"])] for i in range(5))
    assert {k: os.environ.get(k) for k in before} == before  # the parent's environment is left as it was


def test_a_job_that_raises_or_is_killed_is_lost_alone():
    jobs = [("ok", 0), ("raise", "on two lines"), ("ok", 2), ("kill", 3), ("ok", 4), ("ok", 5)]
    outcomes, _ = run(jobs, workers=2)
    assert sorted(outcomes) == list(range(6))
    raised, killed = outcomes[1], outcomes[3]
    assert isinstance(raised, Lost) and isinstance(raised.error, ValueError)
    assert raised.reason == "raised ValueError: bad value on two lines"
    assert isinstance(killed, Lost) and killed.error is None
    assert killed.reason.startswith("was killed by SIGKILL")
    assert all(outcomes[i]["name"] == "ok" for i in (0, 2, 4, 5))


def test_a_setup_error_is_raised_here_and_no_worker_is_left():
    started = []
    with pytest.raises(ModelError, match="fetch it with"):
        run([("ok", 0), ("ok", 1)], setup_arg="fail", on_event=lambda i, e: started.append(e))
    assert not started
    assert not _workers()


def test_an_interrupt_stops_every_worker_and_leaves_no_temporary(tmp_path):
    targets = [tmp_path / "a" / "basecolor.png", tmp_path / "b" / "basecolor.png"]
    started: dict[int, int] = {}
    abandoned: list[list[int]] = []

    def on_event(index, event):
        started[index] = event[2]
        if len(started) == 2:
            time.sleep(0.5)  # both inside their write
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run([("write", t) for t in targets], on_event=on_event, on_abandon=abandoned.append)
    assert sorted(abandoned[0]) == [0, 1]
    assert all(gone(pid) for pid in started.values())
    for target in targets:  # the workers unwound: their temporaries are deleted, no target was written
        assert not target.exists() and not list(target.parent.glob(".tmp-*"))


def test_workers_are_replaced_after_max_jobs():
    outcomes, _ = run([("ok", i) for i in range(4)], workers=1, max_jobs_per_worker=2)
    pids = [outcomes[i]["pid"] for i in range(4)]
    assert pids[0] == pids[1] != pids[2] == pids[3]


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the worker through /proc")
def test_a_worker_whose_parent_is_killed_exits(tmp_path):
    pid_file = tmp_path / "worker.pid"
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import _worker_jobs
        from styletex_usd.parallel import run_jobs

        def on_event(index, event):
            open({str(pid_file)!r}, "w").write(str(event[2]))

        run_jobs([("sleep", 120)], _worker_jobs.work, workers=1, setup=_worker_jobs.setup, setup_arg="s",
                 on_event=on_event, on_done=lambda i, r: None)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 120
        while not (pid_file.is_file() and pid_file.read_text()):
            assert parent.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        worker = int(pid_file.read_text())
        parent.kill()
    finally:
        parent.wait(timeout=30)
    deadline = time.monotonic() + 10
    while not gone(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert gone(worker)


def test_one_thread_restores_the_thread_count():
    import torch

    before = torch.get_num_threads()
    with one_thread():
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def _workers() -> list[int]:
    """Live worker processes of this process (through /proc; empty where there is none)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == os.getpid() and fields[0] not in ("Z", "X") and b"spawn_main" in cmdline:
            found.append(int(stat.parent.name))
    return found


def test_one_thread_also_limits_numpy_blas(tmp_path):
    """A matrix product large enough for OpenBLAS to split: inside ``one_thread`` at two BLAS threads
    it gives the bytes of a process started with one (two threads give other bytes here)."""
    from threadpoolctl import threadpool_limits

    script = textwrap.dedent(
        """
        import hashlib, sys
        import numpy as np
        r = np.random.default_rng(0)
        a = r.standard_normal((700, 513)).astype(np.float32)
        b = r.standard_normal((513, 901)).astype(np.float32)

        def digest():
            return hashlib.sha256((a @ b).tobytes() + np.linalg.svd(a[:200, :200])[1].tobytes()).hexdigest()
        """
    )
    single = subprocess.run(
        [sys.executable, "-c", script + "print(digest())"],
        env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1"),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    namespace: dict = {}
    exec(script, namespace)
    with threadpool_limits(limits=2), one_thread():
        assert namespace["digest"]() == single
