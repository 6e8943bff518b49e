"""Jobs for the worker-pool tests. They run in spawned worker processes, which import them by name
(the tests folder is on the path a spawned process inherits), so they live in a module, not a test."""

from __future__ import annotations

import os
import signal
import time

#: Set to True by a test in its own process: a forked worker would see it, a spawned one does not.
PARENT_ONLY = False


def setup(arg):
    if arg == "fail":
        from styletex_usd.errors import ModelError

        raise ModelError("model <x> is missing; fetch it with `styletex-usd models fetch`.")
    return {"arg": arg, "pid": os.getpid()}


def work(state, job, emit):
    """``job`` is (name, value): what to do."""
    import torch

    name, value = job
    emit(("started", name, os.getpid()))
    if name == "raise":
        raise ValueError(f"bad value\n{value}")
    if name == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if name == "sleep":
        time.sleep(value)
    if name == "write":  # a file written the atomic way, then a long wait inside the write
        from styletex_usd.io.atomic import atomic_path

        with atomic_path(value) as tmp:
            tmp.write_bytes(b"partial")
            time.sleep(60)
    return {
        "name": name,
        "pid": os.getpid(),
        "threads": torch.get_num_threads(),
        "env": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "parent_only": PARENT_ONLY,
        "setup": state["arg"],
    }
