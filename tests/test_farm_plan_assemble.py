"""plan -> every task's argv, run as-is -> assemble gives what one ``stylize`` gives: the same layer
bytes, the same texture bytes and the same ``--json`` summary; an unfinished or stale plan is refused
with the missing tasks and the command that makes them."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, run_cli, summary_without_timing, textures, write_scene

pytestmark = pytest.mark.slow  # a handful of real runs of the tool (a few seconds each)


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_scene(tmp_path_factory.mktemp("farm") / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp", "Stool"])


@pytest.fixture(scope="module")
def single(scene) -> tuple[Path, dict]:
    out = scene.parent.parent / "single"
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "3", "-o", out, "--json"])
    assert done.exit_code == 0, done.output
    return out, json.loads(done.stdout)


def normalise(summary: dict, out: Path) -> dict:
    """The summary with the output folder's own path replaced (the two runs write to siblings)."""
    text = json.dumps(summary_without_timing(json.dumps(summary)))
    return json.loads(text.replace(str(out.resolve()), "<OUT>"))


@pytest.fixture(scope="module")
def planned(scene) -> tuple[Path, dict]:
    out = scene.parent.parent / "farm"
    done = invoke(["plan", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "3", "--tasks", "3", "-o", out, "--json"])
    assert done.exit_code == 0, done.output
    manifest = json.loads(done.stdout)
    assert json.loads((out / "manifest.json").read_text()) == manifest
    return out, manifest


def test_manifest_lists_balanced_tasks_covering_every_object(planned, scene):
    out, manifest = planned
    assert manifest["scene"] == str(scene.resolve()) and manifest["output_dir"] == "."
    assert manifest["output_layer"] == "shot.styletex.usda" and manifest["scene_relative"] == "../scene/shot.usda"
    assert len(manifest["tasks"]) == 3
    covered = [p for t in manifest["tasks"] for p in t["objects"]]
    assert (
        sorted(covered)
        == sorted(manifest["objects"])
        == sorted(f"/World/{n}" for n in ("Crate", "Barrel", "Lamp", "Stool"))
    )
    for task in manifest["tasks"]:
        assert task["argv"][:5] == [sys.executable, "-m", "styletex_usd", "stylize", str(scene.resolve())]
        assert task["argv"][-2:] == ["--task", f"{out.resolve() / 'manifest.json'}:{task['id']}"]
    # Four objects of equal cost (12 triangles each) on three tasks.
    sizes = sorted(len(t["objects"]) for t in manifest["tasks"])
    assert sizes == [1, 1, 2]


def test_assemble_before_the_tasks_ran_names_them_and_the_command(planned):
    out, manifest = planned
    if (out / "tasks").exists():
        pytest.skip("tasks already ran in this session")
    done = run_cli(["assemble", out / "manifest.json"])  # a real process: the exit code a farm sees
    assert done.returncode == 1
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("error: 3 of 3 tasks are not finished (task-0000, task-0001, task-0002;")
    assert shlex.join(manifest["tasks"][0]["argv"]) in line


def test_tasks_run_as_is_then_assemble_equals_single_machine(planned, single):
    out, manifest = planned
    single_out, single_summary = single
    first, *rest = manifest["tasks"]
    exe = run_cli(first["argv"][3:])  # exactly the planned command (the executable is ours)
    assert exe.returncode == 0, exe.stderr
    assert (out / "tasks" / f"{first['id']}.usda").is_file()

    partial = invoke(["assemble", out / "manifest.json"])
    assert partial.exit_code == 1
    assert "2 of 3 tasks are not finished" in partial.stderr and first["id"] not in partial.stderr.split("(")[1]

    for task in rest:  # the same argv, run in this process (faster)
        done = invoke(task["argv"][3:])
        assert done.exit_code == 0, done.output
    assembled = invoke(["assemble", out / "manifest.json", "--json"])
    assert assembled.exit_code == 0, assembled.output
    summary = json.loads(assembled.stdout)

    layer = Path(summary["output_layer"])
    single_layer = Path(single_summary["output_layer"])
    assert layer.name == single_layer.name
    assert layer.read_bytes() == single_layer.read_bytes()
    assert textures(out) == textures(single_out)
    assert normalise(summary, out) == normalise(single_summary, single_out)
    assert not list(out.rglob(".tmp-*"))


def test_a_task_of_another_plan_is_not_assembled(planned, scene, tmp_path):
    """Re-planning with another seed makes earlier task records stale: assemble refuses them."""
    out, _ = planned
    replanned = invoke(
        ["plan", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "4", "--tasks", "3", "-o", out, "--json"]
    )
    assert replanned.exit_code == 0, replanned.output
    try:
        done = invoke(["assemble", out / "manifest.json"])
        assert done.exit_code == 1 and "tasks are not finished" in done.stderr
    finally:  # put the module's plan back for any later test
        restored = invoke(["plan", scene, "--style", STYLE_IMAGE, *FAST, "--seed", "3", "--tasks", "3", "-o", out])
        assert restored.exit_code == 0, restored.output


def test_a_task_run_with_other_options_is_refused(planned):
    _out, manifest = planned
    argv = list(manifest["tasks"][0]["argv"][3:])
    argv[argv.index("--seed") + 1] = "99"
    done = invoke(argv)
    assert done.exit_code == 2
    assert "--seed is 99 here but 3 in the plan" in done.stderr


def test_a_tampered_manifest_is_rejected_naming_the_field(planned, tmp_path):
    _, manifest = planned
    bad = dict(manifest, tasks=[dict(manifest["tasks"][0], id="../../escape"), *manifest["tasks"][1:]])
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(bad))
    done = invoke(["assemble", path])
    assert done.exit_code == 2
    assert "field 'tasks/0/id'" in done.stderr and "Traceback" not in done.output


def test_failed_and_unreadable_meshes_assemble_like_a_single_run(tmp_path):
    """A scene with bad meshes (failed in the pipeline, or refused by the scan, with no object
    folder), sharded over 3 tasks by the local executor: same layer bytes, same summary, exit 1."""
    from _bad_meshes import write_bad_mesh_scene

    scene = write_bad_mesh_scene(tmp_path / "scene" / "bad.usda")
    args = ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "--json"]
    single = invoke([*args, "-o", tmp_path / "single"])
    sharded = invoke([*args, "-o", tmp_path / "sharded", "--tasks", "3"])
    assert single.exit_code == sharded.exit_code == 1, sharded.output
    assert json.loads(sharded.stdout)["failed"] == json.loads(single.stdout)["failed"] != []
    layer = "bad.styletex.usda"
    assert (tmp_path / "sharded" / layer).read_bytes() == (tmp_path / "single" / layer).read_bytes()
    assert normalise(json.loads(sharded.stdout), tmp_path / "sharded") == normalise(
        json.loads(single.stdout), tmp_path / "single"
    )
    assert textures(tmp_path / "sharded") == textures(tmp_path / "single")
