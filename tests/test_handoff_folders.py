"""An output folder travels: copied, moved or synced it still reads and checks as itself; a farm's
share assembles wherever it is mounted; a task's argv runs without the tool on PATH; the build that
wrote an output says its version.

Nothing the run writes (the layer, every ``result.json``, the manifest and the task records) names
the output folder's absolute path; ``--check`` compares the layer a run would write, its paths
included, with the one on disk."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, write_scene
from pxr import Sdf, Usd, UsdGeom, UsdShade

import styletex_usd
from styletex_usd.farm.manifest import COMMAND
from styletex_usd.scene.material_edit import base_color_texture

pytestmark = pytest.mark.slow  # real runs of the tool on two boxes (a second or two each)


def stylize(scene: Path, out: Path, *extra) -> subprocess.CompletedProcess:
    return invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json", "--quiet", *extra])


def check(scene: Path, out: Path):
    return invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--check", "--json"])


def written_text(out: Path) -> dict[str, str]:
    """Every text file the tool wrote under ``out`` (layers, results, manifest, task records)."""
    return {
        p.relative_to(out).as_posix(): p.read_text(encoding="utf-8")
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.suffix in (".usda", ".json")
    }


def base_color_files(layer: Path) -> dict[str, Path]:
    """Per mesh of the composed layer, the file its base colour reads (resolved)."""
    stage = Usd.Stage.Open(str(layer))
    files = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
            asset = base_color_texture(material).GetInput("file").Get()
            files[str(prim.GetPath())] = Path(asset.resolvedPath) if asset.resolvedPath else Path("<unresolved>")
    return files


def sublayer(path: Path) -> str:
    layer = Sdf.Layer.OpenAsAnonymous(str(path))
    return next(iter(layer.subLayerPaths))


def without_venv_on_path() -> dict[str, str]:
    """This environment with no folder holding the ``styletex-usd`` script (nor this Python) on PATH."""
    here = {Path(sys.executable).parent.resolve()}
    keep = [p for p in os.environ.get("PATH", "").split(os.pathsep) if p and Path(p).resolve() not in here]
    keep = [p for p in keep if not (Path(p) / "styletex-usd").exists()]
    return dict(os.environ, PATH=os.pathsep.join(keep) or "/nonexistent", PYTHONUNBUFFERED="1")


@pytest.fixture
def finished(tmp_path) -> tuple[Path, Path]:
    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel"])
    out = tmp_path / "out"
    done = stylize(scene, out)
    assert done.exit_code == 0, done.output
    return scene, out


def test_nothing_written_names_the_output_folder(finished):
    _scene, out = finished
    texts = written_text(out)
    assert "shot.styletex.usda" in texts and any(name.endswith("/result.json") for name in texts)
    for name, text in texts.items():
        assert str(out) not in text and str(out.resolve()) not in text, name
    record = json.loads(next(t for n, t in texts.items() if n.endswith("/result.json")))
    assert record["texture"] == ["basecolor.png"]  # relative to the result's own folder


def test_a_moved_folder_checks_up_to_date_and_recomputes_nothing(finished):
    scene, out = finished
    moved = out.with_name("out_moved")
    layer_bytes = (out / "shot.styletex.usda").read_bytes()
    out.rename(moved)

    checked = check(scene, moved)
    assert checked.exit_code == 0, checked.output
    verdict = json.loads(checked.stdout)
    assert verdict["layer"] == "up to date" and verdict["stale"] == []

    rerun = stylize(scene, moved)
    assert rerun.exit_code == 0, rerun.output
    assert {o["reason"] for o in json.loads(rerun.stdout)["objects"]} == {"reused"}
    assert (moved / "shot.styletex.usda").read_bytes() == layer_bytes
    assert all(
        f.is_file() and f.is_relative_to(moved) for f in base_color_files(moved / "shot.styletex.usda").values()
    )


def test_a_copied_folder_run_again_reads_its_own_textures(finished):
    scene, out = finished
    copy = out.with_name("out2")
    subprocess.run(["cp", "-a", str(out), str(copy)], check=True)
    rerun = stylize(scene, copy)
    assert rerun.exit_code == 0, rerun.output
    assert {o["reason"] for o in json.loads(rerun.stdout)["objects"]} == {"reused"}
    shutil.rmtree(out)  # the original goes: the copy stands alone
    files = base_color_files(copy / "shot.styletex.usda")
    assert len(files) == 2
    for mesh, path in files.items():
        assert path.is_file() and path.resolve().is_relative_to(copy.resolve()), (mesh, path)


def test_check_sees_a_layer_whose_path_to_the_input_would_change(finished, tmp_path):
    scene, out = finished
    elsewhere = tmp_path / "elsewhere" / "deeper" / "shot.usda"
    elsewhere.parent.mkdir(parents=True)
    shutil.copy2(scene, elsewhere)  # the same scene (the same keys) at another path

    checked = check(elsewhere, out)
    assert checked.exit_code == 1, checked.output
    verdict = json.loads(checked.stdout)
    assert verdict["layer"] == "stale" and verdict["stale"] == []  # every object is still up to date

    before = sublayer(out / "shot.styletex.usda")
    rerun = stylize(elsewhere, out)
    assert rerun.exit_code == 0, rerun.output
    after = sublayer(out / "shot.styletex.usda")
    assert (before, after) == ("../scene/shot.usda", "../elsewhere/deeper/shot.usda")
    assert check(elsewhere, out).exit_code == 0


def test_a_task_argv_runs_without_the_tool_on_path_and_the_share_assembles_where_mounted(tmp_path):
    share = tmp_path / "mount_a" / "share"
    scene = write_scene(share / "scene" / "shot.usda", ["Crate", "Barrel"])
    out = share / "out"
    planned = invoke(["plan", scene, "--style", STYLE_IMAGE, *FAST, "--tasks", "2", "-o", out, "--json"])
    assert planned.exit_code == 0, planned.output
    manifest = json.loads(planned.stdout)
    first, second = manifest["tasks"]
    assert first["argv"][: len(COMMAND)] == [sys.executable, "-m", "styletex_usd"]

    # The argv as written, from a plain subprocess whose PATH has no styletex-usd.
    env = without_venv_on_path()
    assert shutil.which("styletex-usd", path=env["PATH"]) is None
    done = subprocess.run(first["argv"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]

    # The share is now mounted elsewhere: the second task runs there, and so does assemble.
    moved_share = tmp_path / "mount_b" / "share"
    moved_share.parent.mkdir()
    share.rename(moved_share)
    moved_out = moved_share / "out"
    argv = [a.replace(str(share), str(moved_share)) for a in second["argv"]]
    done = invoke(argv[len(COMMAND) :])
    assert done.exit_code == 0, done.output
    assembled = invoke(["assemble", moved_out / "manifest.json", "--json"])
    assert assembled.exit_code == 0, assembled.output
    layer = moved_out / "shot.styletex.usda"
    assert Path(json.loads(assembled.stdout)["output_layer"]) == layer.resolve()
    files = base_color_files(layer)
    assert len(files) == 2 and all(f.is_file() and f.is_relative_to(moved_out) for f in files.values())
    # Only the task command lines name the folder (as the planner saw it: they run from any folder).
    data = json.loads((moved_out / "manifest.json").read_text())
    assert (data["output_dir"], data["output_layer"], data["scene_relative"]) == (
        ".",
        "shot.styletex.usda",
        "../scene/shot.usda",
    )
    for task in data["tasks"]:
        task.pop("argv")
    data.pop("scene")
    assert str(out) not in json.dumps(data)
    for name, text in written_text(moved_out).items():
        if name != "manifest.json":  # the output folder, where it was and where it is
            assert str(out) not in text and str(moved_out) not in text, name


def test_the_version_is_printed_and_recorded(finished):
    scene, out = finished
    printed = subprocess.run(
        [sys.executable, "-m", "styletex_usd", "--version"],
        env=without_venv_on_path(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert printed.returncode == 0, printed.stderr
    assert printed.stdout.strip() == f"styletex-usd {version('styletex-usd')}"
    assert version("styletex-usd") == styletex_usd.__version__  # the metadata and the code agree

    summary = json.loads(stylize(scene, out).stdout)
    assert summary["version"] == styletex_usd.__version__
    assert json.loads(check(scene, out).stdout)["version"] == styletex_usd.__version__
    layer = Sdf.Layer.OpenAsAnonymous(str(out / "shot.styletex.usda"))
    assert layer.customLayerData["styletex"]["version"] == styletex_usd.__version__
