"""Tiny hand-made USD scenes and CLI helpers for the farm, resume and bad-input tests.

Runs use ``FAST``: a trivial preset (``TINY_PRESET`` below: 2 iterations, 32^2 textures, 4 views of
32^2 and a small patch budget for the embedded guidance), written once per test session to a
temporary folder, so each object takes about a second of CPU; every stage of the pipeline still runs.
``PREVIEW`` is the shipped ``preview`` preset cut to ``--iterations 2 --resolution 32``.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

from benchmarks.evaluate.authoring import box, define_mesh, new_stage

REPO_ROOT = Path(__file__).resolve().parents[1]
STYLE_IMAGE = REPO_ROOT / "examples" / "styles" / "ink.png"
PREVIEW = ["--preset", "preview", "--iterations", "2", "--resolution", "32"]


def add_box(stage, path: str, *, size: float = 1.0, offset=(0.0, 0.0, 0.0), uvs: bool = True):
    """A cube of side ``size`` centred on ``offset``, each face in its cell of a 3 x 2 atlas (or no UVs)."""
    points, counts, indices, st = box(size, offset)
    return define_mesh(stage, path, points, counts, indices, st if uvs else None)


def write_scene(path: Path, names: list[str] | None = None, *, uvs_every: int = 2) -> Path:
    """A Y-up scene with one box per name under /World (every ``uvs_every``-th box has no UVs)."""
    names = names or ["Crate", "Barrel", "Lamp"]
    stage = new_stage(path, meters_per_unit=0.01)
    for index, name in enumerate(names):
        add_box(
            stage,
            f"/World/{name}",
            size=1.0 + 0.25 * index,
            offset=(2.0 * index, 0.0, 0.0),
            uvs=(index % uvs_every) != 1,
        )
    stage.GetRootLayer().Save()
    return path


def styletex_exe() -> list[str]:
    exe = Path(sys.executable).with_name("styletex-usd")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "styletex_usd.cli.main"]


def run_cli(
    args: list[str], *, cwd: Path | None = None, timeout: float = 120, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """``styletex-usd ARGS`` in a subprocess (a real process: exit codes and streams as a farm sees
    them); ``env`` adds to this process's environment."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", **(env or {}))
    return subprocess.run(
        [*styletex_exe(), *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def invoke(args: list[str]):
    """``styletex-usd ARGS`` in this process (faster), through typer's test runner.

    Wholly in this process: the objects too (``--workers 1`` unless the test gives ``--workers`` or
    ``STYLETEX_WORKERS``), so what a test patches here is what runs, and no run pays for starting
    worker processes. The worker processes are tested through real commands (``run_cli``)."""
    from typer.testing import CliRunner

    from styletex_usd.cli.main import app

    args = [str(a) for a in args]
    env = {} if "--workers" in args or "STYLETEX_WORKERS" in os.environ else {"STYLETEX_WORKERS": "1"}
    return CliRunner().invoke(app, args, env=env)


def assert_every_final_file_is_whole(out: Path) -> None:
    """Every final file under ``out`` reads whole: images decode to a square power-of-two texture
    (of the size the object's result records, when it has one), JSON parses, layers open."""
    import OpenImageIO as oiio

    for path in out.rglob("*"):
        if not path.is_file() or path.name.startswith(".tmp-"):
            continue  # temporaries are never taken for final files (and are swept on the next run)
        if path.name.startswith("basecolor."):
            image = oiio.ImageInput.open(str(path))
            assert image is not None, f"{path} is not a readable image"
            pixels = image.read_image()
            image.close()
            assert pixels is not None, path
            side = pixels.shape[0]
            assert pixels.shape[:2] == (side, side) and side >= 8 and side & (side - 1) == 0, path
            record = path.parent / "result.json"
            if record.is_file() and (json.loads(record.read_text()).get("texels") or {}).get("layout") == "single":
                assert side == json.loads(record.read_text())["texels"]["size"], path
        elif path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".usda":
            from pxr import Sdf

            assert Sdf.Layer.FindOrOpen(str(path)) is not None, path


def tree_digest(folder: Path, *, skip: tuple[str, ...] = ()) -> dict[str, str]:
    """sha256 of every file under ``folder`` by relative path."""
    out = {}
    for path in sorted(Path(folder).rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.is_file() and not any(rel.startswith(s) for s in skip):
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def textures(folder: Path) -> dict[str, str]:
    return {k: v for k, v in tree_digest(folder).items() if k.startswith("objects/") and "basecolor" in k}


def summary_without_timing(text: str) -> dict:
    data = json.loads(text)
    for obj in data["objects"]:
        obj.pop("seconds", None)
        obj.pop("cached", None)  # how a result came about, not what it is:
        obj.pop("reason", None)
        obj.pop("changed", None)
    return data


TINY_PRESET = """\
# The trivial preset of the farm tests and the scale benchmark: every stage runs, in a fraction of a
# second per object (the numbers only make the embedded guidance's work small).
name = "farm-tiny"
description = "Farm tests: 4 small views, a small patch budget."

[render]
views = 4
batch = 1

[optimize]
iterations = 2
lr = 0.05

[bake]
resolution = 32
padding = 2
formats = ["png"]
min_resolution = 16
max_resolution = 128

[field]
type = "uv_pyramid"
base_resolution = 4
max_resolution = 32

[guidance]
name = "embedded"

[guidance.embedded]
render_resolution = 32
supersample = 1
levels = 2
patches = 128
style_patches = 512
directions = 8
color_samples = 512
"""


def tiny_preset(folder: Path) -> Path:
    path = Path(folder) / "farm-tiny.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(TINY_PRESET)
    return path


def _session_preset() -> Path:
    import atexit
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="styletex-farm-tests-"))
    atexit.register(shutil.rmtree, folder, True)
    return tiny_preset(folder)


FAST = ["--preset", str(_session_preset())]
