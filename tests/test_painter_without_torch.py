"""A default run of the painter (the default guidance) never loads torch, in the command's process or
in its worker processes: the painter computes with numpy alone, and torch's import costs every process
2-3 s of CPU and some 200 MiB. Torch is made unimportable for the run (a ``sitecustomize`` on its
``PYTHONPATH``, which the worker processes inherit), so any import of it fails the run. Where torch is
loaded inside a one-thread block (``--preview`` draws with the baker's sampler), it computes on one
thread all the same."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from _farm_scene import PREVIEW, STYLE_IMAGE, run_cli, write_scene

# Every process that starts with it on its path (the command and each worker) says so, then refuses torch.
NO_TORCH = """\
import os
import sys

with open(os.environ["NO_TORCH_PIDS"], "a") as pids:
    pids.write(f"{os.getpid()}\\n")


class _NoTorch:
    def find_spec(self, name, path=None, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ImportError(f"{name} imported by a run that must not need it")
        return None


sys.meta_path.insert(0, _NoTorch())
"""


@pytest.mark.slow  # a real run with two worker processes
def test_a_painter_run_with_workers_imports_no_torch(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(NO_TORCH)
    pids = tmp_path / "pids.txt"
    path = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH")) if p)
    env = {"PYTHONPATH": path, "NO_TORCH_PIDS": str(pids)}
    probe = subprocess.run([sys.executable, "-c", "import torch"], env=dict(os.environ, **env), capture_output=True)
    assert probe.returncode != 0 and b"must not need it" in probe.stderr  # the blocker works
    pids.unlink()

    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel"])
    args = ["stylize", scene, "--style", STYLE_IMAGE, *PREVIEW, "-o", tmp_path / "out", "--json", "--workers", "2"]
    done = run_cli(args, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["guidance"] == "quilting"
    assert [o["status"] for o in summary["objects"]] == ["ok", "ok"], done.stderr
    # The command, its two workers (and multiprocessing's resource tracker) all ran without torch.
    assert len(set(pids.read_text().split())) >= 3, pids.read_text()


def test_torch_loaded_inside_a_one_thread_block_computes_on_one_thread():
    code = (
        "import os, sys\n"
        "from styletex_usd.parallel import one_thread\n"
        "assert 'torch' not in sys.modules\n"
        "with one_thread():\n"
        "    import torch\n"
        "    inside = torch.get_num_threads()\n"
        "print(inside, torch.get_num_threads(), os.environ.get('OMP_NUM_THREADS'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    # One thread inside, still one after (torch keeps what it loaded with), the environment as it was.
    assert done.stdout.split() == ["1", "1", "None"], done.stdout


def test_a_guidance_on_a_gpu_is_not_on_the_cpu_and_one_without_a_device_is():
    import torch

    from styletex_usd.painting.guidance import QuiltingGuidance

    guidance = QuiltingGuidance()
    assert guidance.computes_on_cpu()  # the class default, the CPU
    guidance.device = torch.device("cuda", 0)
    assert not guidance.computes_on_cpu()  # so its objects are computed in the command's process
    guidance.device = torch.device("cpu")
    assert guidance.computes_on_cpu()
