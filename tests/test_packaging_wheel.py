"""The package as users get it: a wheel built from the sources, installed into a fresh virtual
environment that cannot see the checkout's sources, run from an unrelated folder.

The wheel must carry every module (and not the benchmarks' measures and test scenes, which stay in the
checkout), the shipped presets (``pipelines/``), the JSON schemas and the
StyleTexAPI USD plugin (``schemas/``), found through ``importlib.resources``; ``inspect`` and
``stylize --preset preview`` (a shipped preset by name, cut to 2 iterations) must work there.

How the fresh environment gets its dependencies: a ``.pth`` file pointing at this test run's own
site-packages, then ``pip install --no-deps`` of the wheel. A real resolve would download and
unpack about 2 GB (torch, usd-core, OpenImageIO, pymeshlab, embree) for every run, minutes of CI
for nothing this test checks: the question here is what the wheel holds and whether the installed
package finds its data, not whether PyPI serves our dependencies (``pip install -e .`` in the test
command resolves those already). The ``.pth`` path is appended after the fresh environment's own
site-packages, so the installed wheel, not the checkout, is what ``import styletex_usd`` finds;
a ``.pth`` line adds a folder to ``sys.path`` without running the ``.pth`` files in it, so the
editable install's import hook stays inactive (the test asserts where everything was found).
Building and installing take a few seconds; the two commands most of the rest.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from _paths import EXAMPLES_DIR, REPO_ROOT

pytestmark = pytest.mark.slow

# What a wheel is built from: the project metadata, the package, and the data folders mapped into it.
SOURCES = ("pyproject.toml", "README.md", "styletex_usd", "pipelines", "schemas")


def _run(args: list[str], *, cwd: Path, env: dict[str, str] | None = None, timeout: float = 300):
    result = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, f"{args}\n{result.stdout}\n{result.stderr}"
    return result


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"  # a copy: building writes build/ and *.egg-info beside the sources
    src.mkdir()
    for name in SOURCES:
        path = REPO_ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(path, src / name)
    dist = root / "dist"
    # No build isolation: the build backend (setuptools, a test dependency) is already here, and an
    # isolated build would download it for every run.
    _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", dist, src],
        cwd=root,
    )
    (wheel,) = dist.glob("styletex_usd-*.whl")

    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=root)
    python = venv / "bin" / "python"
    purelib = Path(
        _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root).stdout.strip()
    )
    (purelib / "styletex-test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run(
        [sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", "--no-index", wheel], cwd=root
    )

    work = root / "elsewhere"  # an unrelated folder holding only the user's own files
    shutil.copytree(EXAMPLES_DIR / "scenes" / "market", work / "market")
    shutil.copy2(EXAMPLES_DIR / "styles" / "ink.png", work / "ink.png")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return {"wheel": wheel, "venv": venv, "python": python, "purelib": purelib, "work": work, "env": env}


def test_the_wheel_holds_every_module_preset_and_schema(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    expected = {p.relative_to(REPO_ROOT).as_posix() for p in (REPO_ROOT / "styletex_usd").rglob("*.py")}
    for folder in ("pipelines", "schemas"):
        for path in (REPO_ROOT / folder).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts:
                expected.add(f"styletex_usd/{path.relative_to(REPO_ROOT).as_posix()}")
    missing = sorted(expected - names)
    assert not missing, (
        f"not in the wheel: {missing}; list new packages under [tool.setuptools] packages and their data "
        "files under [tool.setuptools.package-data] in pyproject.toml"
    )
    assert "styletex_usd/pipelines/preview.toml" in names
    # The benchmarks' measures and test scenes stay in the checkout: a run needs none of them.
    beside = sorted(n for n in names if n.startswith(("styletex_usd/evaluate/", "benchmarks/", "tests/")))
    assert not beside, f"the wheel carries what only the benchmarks and tests use: {beside}"
    assert "styletex_usd/schemas/StyleTexAPI/plugInfo.json" in names


def test_the_installed_package_finds_its_data_inside_the_environment(installed):
    probe = (
        "import json, sys, styletex_usd\n"
        "from styletex_usd import paths\n"
        "from styletex_usd.config import available_presets\n"
        "from styletex_usd.scene.schema import register_schema\n"
        "from importlib.util import find_spec\n"
        "print(json.dumps({'package': styletex_usd.__file__, 'pipelines': str(paths.PIPELINES_DIR),\n"
        "    'schemas': str(paths.SCHEMAS_DIR), 'presets': available_presets(), 'plugin': register_schema(),\n"
        "    'path': sys.path, 'evaluate': find_spec('styletex_usd.evaluate') is not None,\n"
        "    'benchmarks': find_spec('benchmarks') is not None}))\n"
    )
    result = _run([installed["python"], "-c", probe], cwd=installed["work"], env=installed["env"])
    found = json.loads(result.stdout)
    inside = installed["purelib"].resolve()
    for key in ("package", "pipelines", "schemas"):
        assert Path(found[key]).resolve().is_relative_to(inside), (key, found[key])
    assert {"preview", "default", "styletex-sd15"} <= set(found["presets"])
    assert found["plugin"] is True  # StyleTexAPI registered from the installed plugInfo.json
    # Installed without the measures: the stylize run below works without them.
    assert found["evaluate"] is False and found["benchmarks"] is False
    sources = {REPO_ROOT.resolve(), (REPO_ROOT / "styletex_usd").resolve()}
    entries = [(installed["work"] / p).resolve() for p in found["path"]]  # "" is the probe's own folder
    assert not any(entry in sources for entry in entries)


def test_inspect_and_stylize_run_from_an_unrelated_folder(installed):
    work, env = installed["work"], installed["env"]
    exe = installed["venv"] / "bin" / "styletex-usd"
    # A per-prim prompt through the StyleTexAPI schema, in the user's own override layer.
    (work / "shot.usda").write_text(
        '#usda 1.0\n(\n    defaultPrim = "Market"\n    subLayers = [@./market/market.usda@]\n)\n\n'
        'over "Market"\n{\n    over "Crate" (prepend apiSchemas = ["StyleTexAPI"])\n    {\n'
        '        string styletex:prompt = "an old tea crate"\n    }\n}\n'
    )
    report = json.loads(_run([exe, "inspect", "shot.usda", "--style", "ink.png", "--json"], cwd=work, env=env).stdout)
    prompts = {o["prim"]: o["prompt"] for o in report["objects"]}
    assert prompts["/Market/Crate/Crate"] == "an old tea crate"
    assert "/Market/Apples/Apple_01/Apple" in prompts

    unknown = subprocess.run(
        [exe, "stylize", "shot.usda", "--style", "ink.png", "--preset", "nosuch"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert unknown.returncode == 2 and "choose one of default, preview" in unknown.stderr, unknown.stderr

    args = ["stylize", "shot.usda", "--style", "ink.png", "--preset", "preview", "--iterations", "2"]
    args += ["--resolution", "32", "--prim", "/Market/Crate/*", "--prim", "/Market/Apples/*", "-o", "out"]
    summary = json.loads(_run([exe, *args, "--json", "--quiet"], cwd=work, env=env).stdout)
    assert summary["preset"] == "preview" and summary["failed"] == []
    assert {o["prim"] for o in summary["objects"]} == {"/Market/Crate/Crate", "/Market/Apples/Apple_01/Apple"}
    for obj in summary["objects"]:
        assert all(Path(t).is_file() and Path(t).resolve().is_relative_to(work.resolve()) for t in obj["texture"])
    assert Path(summary["output_layer"]) == (work / "out" / "shot.styletex.usda").resolve()
