"""``stylize --workers N`` as a user and a farm see it: a worker killed mid-object fails that object
alone (exit 1, a FAILED line, the rest written and bound, a rerun redoes only it); Ctrl-C stops every
worker and leaves no partial file, and the run resumes; ``--workers`` is checked like any option.
Every run here is a real process, signals included."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _farm_scene import (
    FAST,
    STYLE_IMAGE,
    assert_every_final_file_is_whole,
    invoke,
    run_cli,
    styletex_exe,
    write_scene,
)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(sys.platform == "win32" or not Path("/proc").is_dir(), reason="POSIX signals, /proc"),
]

# The smallest scenes that show each fault: two objects in flight, one on each worker, when the
# signal lands, and (for a killed worker) one more that the run still finishes after it; every object
# left is computed again by the rerun, at these iterations.
NAMES = ["Crate", "Barrel", "Lamp"]
BOTH_IN_FLIGHT = NAMES[:2]
# Enough iterations that an object takes seconds, so a signal lands while both workers compute.
ARGS = [*FAST, "--iterations", "100", "--seed", "5", "--workers", "2"]


def worker_pids(parent: int) -> set[int]:
    """The live worker processes of ``parent`` (multiprocessing's spawned children)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == parent and fields[0] not in ("Z", "X") and b"spawn_main" in cmdline:
            found.add(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Run:
    """A ``stylize`` process whose progress lines are read as they come."""

    def __init__(self, scene: Path, out: Path, *, new_session: bool = False) -> None:
        command = [*styletex_exe(), "stylize", str(scene), "--style", str(STYLE_IMAGE), *ARGS, "-o", str(out)]
        self.process = subprocess.Popen(
            [*command, "--json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
            start_new_session=new_session,
            # As from a terminal: a test run started in the background (a non-interactive shell's
            # `cmd &`) ignores SIGINT, and the command would inherit that and never see the Ctrl-C.
            preexec_fn=_sigint_default,
        )
        self.lines: list[str] = []

    def wait_for_started(self, count: int) -> list[str]:
        """Read progress until ``count`` objects have started; returns their prims."""
        started = []
        deadline = time.monotonic() + 180
        while len(started) < count:
            assert time.monotonic() < deadline, "objects did not start in time"
            line = self.process.stderr.readline()
            assert line, "the run ended early:\n" + "".join(self.lines)
            self.lines.append(line)
            if line.rstrip().endswith(": 100 iterations"):
                started.append(line.split("<", 1)[1].split(">", 1)[0])
        return started

    def finish(self, timeout: float = 180) -> tuple[int, str, str]:
        out, err = self.process.communicate(timeout=timeout)
        return self.process.returncode, out, "".join(self.lines) + err


def test_a_killed_worker_fails_only_its_object_and_a_rerun_redoes_only_it(tmp_path):
    scene = write_scene(tmp_path / "scene" / "shot.usda", NAMES)
    out = tmp_path / "out"
    run = Run(scene, out)
    try:
        in_flight = run.wait_for_started(2)
        workers = worker_pids(run.process.pid)
        assert len(workers) == 2
        os.kill(min(workers), signal.SIGKILL)  # as the kernel's OOM killer would
        code, stdout, stderr = run.finish()
    finally:
        if run.process.poll() is None:
            run.process.kill()
    assert code == 1, stderr
    summary = json.loads(stdout)
    assert len(summary["failed"]) == 1 and summary["failed"][0] in in_flight
    lost = summary["failed"][0]
    record = next(o for o in summary["objects"] if o["prim"] == lost)
    assert record["error"].startswith(f"<{lost}>: its worker process was killed by SIGKILL")
    assert f"FAILED <{lost}>: its worker process was killed by SIGKILL" in stderr
    assert sorted(o["prim"] for o in summary["objects"] if o["status"] == "ok") == sorted(
        f"/World/{n}" for n in NAMES if f"/World/{n}" != lost
    )
    assert (out / "shot.styletex.usda").is_file()  # the others are written and bound
    assert not list(out.rglob(".tmp-*"))
    assert_every_final_file_is_whole(out)

    rerun = run_cli(["stylize", scene, "--style", STYLE_IMAGE, *ARGS, "-o", out, "--json"], timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    cached = {o["prim"]: o["cached"] for o in json.loads(rerun.stdout)["objects"]}
    assert cached == {f"/World/{n}": f"/World/{n}" != lost for n in NAMES}


@pytest.mark.parametrize("target", ["group", "parent"])
def test_ctrl_c_stops_every_worker_leaves_no_partial_file_and_resumes(tmp_path, target):
    """``group``: a terminal's Ctrl-C, SIGINT to every process of the job; ``parent``: ``kill -INT``
    of the command alone, which must pass it on to its workers."""
    scene = write_scene(tmp_path / "scene" / "shot.usda", BOTH_IN_FLIGHT)
    out = tmp_path / "out"
    run = Run(scene, out, new_session=True)
    try:
        run.wait_for_started(2)
        workers = worker_pids(run.process.pid)
        assert len(workers) == 2
        if target == "group":
            os.killpg(run.process.pid, signal.SIGINT)
        else:
            os.kill(run.process.pid, signal.SIGINT)
        code, _, stderr = run.finish(timeout=60)
    finally:
        if run.process.poll() is None:
            os.killpg(run.process.pid, signal.SIGKILL)
    assert code == 130, stderr
    assert "error: interrupted; finished objects are kept, run the same command again to resume." in stderr
    assert "Traceback" not in stderr
    assert not any(alive(pid) for pid in workers)
    assert not (out / "shot.styletex.usda").exists()
    assert not list(out.rglob(".tmp-*"))  # no partial file, not even a temporary
    assert_every_final_file_is_whole(out)
    finished = {json.loads(p.read_text())["prim"] for p in out.glob("objects/*/result.json")}

    rerun = run_cli(["stylize", scene, "--style", STYLE_IMAGE, *ARGS, "-o", out, "--json"], timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads(rerun.stdout)
    assert {o["prim"] for o in summary["objects"] if o["cached"]} == finished
    assert all(o["status"] == "ok" for o in summary["objects"])


ZERO = "error: --workers 0: give 1 or more worker processes (1 computes in this process)."


@pytest.mark.parametrize(
    "extra, line",
    [
        (["--workers", "0"], ZERO),
        # A farm node sets its own count for every task it runs (a task's argv carries none).
        ({"STYLETEX_WORKERS": "0"}, ZERO),
        (
            ["--workers", "2", "--executor", "ray"],
            "error: --workers is for runs on this machine; Ray gives each task one CPU: drop --workers.",
        ),
    ],
)
def test_workers_is_checked_before_any_work(tmp_path, monkeypatch, extra, line):
    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate"])
    out = tmp_path / "out"
    if isinstance(extra, dict):
        for name, value in extra.items():
            monkeypatch.setenv(name, value)
        extra = []
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, *extra])
    assert done.exit_code == 2, done.output
    assert [row for row in done.stderr.splitlines() if row.strip()] == [line]
    assert not out.exists()
