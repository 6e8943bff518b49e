"""One set-up for every front end: ``run.prepare_run`` scans the scene once per command, and what it
prepares is plain data that another process can texture objects from."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, textures, write_scene

from styletex_usd.scene import extract


@pytest.fixture
def scans(monkeypatch) -> list[str]:
    """Every scan_stage call of the test, by the scene's file name."""
    calls: list[str] = []
    real = extract.scan_stage

    def counting(stage, **kw):
        calls.append(Path(stage.GetRootLayer().realPath).name)
        return real(stage, **kw)

    monkeypatch.setattr(extract, "scan_stage", counting)
    return calls


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_scene(tmp_path_factory.mktemp("prepare") / "shot.usda", ["Crate", "Barrel", "Lamp"])


@pytest.mark.parametrize(
    "command",
    [
        ["stylize"],
        ["stylize", "--tasks", "2", "--preview"],  # plan, two tasks, assemble, previews: one scan
        ["plan", "--tasks", "2"],
        ["inspect"],
    ],
    ids=["stylize", "stylize-tasks-preview", "plan", "inspect"],
)
def test_each_command_scans_the_scene_once(scene, tmp_path, scans, command):
    args = [command[0], scene, "--style", STYLE_IMAGE, *command[1:]]
    if command[0] != "inspect":
        args += [*FAST, "-o", tmp_path / "out"]
    done = invoke(args)
    assert done.exit_code == 0, done.output
    assert scans == ["shot.usda"]


def test_a_task_argv_scans_once_and_matches_the_plan(scene, tmp_path, scans):
    out = tmp_path / "farm"
    planned = invoke(["plan", scene, "--style", STYLE_IMAGE, *FAST, "--tasks", "2", "-o", out, "--json"])
    assert planned.exit_code == 0, planned.output
    scans.clear()
    task = json.loads(planned.stdout)["tasks"][1]
    done = invoke(task["argv"][3:])
    assert done.exit_code == 0, done.output
    assert scans == ["shot.usda"]
    assert (out / "tasks" / f"{task['id']}.json").is_file()


def test_a_prepared_run_travels_as_plain_data_and_textures_alike(scene, tmp_path):
    """What a worker process gets (the pickled run, without stage or guidance) textures an object
    exactly as the process that prepared it."""
    from styletex_usd.run import StylizeOptions, prepare_run, stylize_object

    options = StylizeOptions(scene=scene, output_dir=tmp_path / "a", style=STYLE_IMAGE, preset=FAST[1], seed=4)
    here = prepare_run(options)
    result_here = stylize_object(here, here.objects[0])

    there = pickle.loads(pickle.dumps(prepare_run(StylizeOptions(**{**vars(options), "output_dir": tmp_path / "b"}))))
    assert there.local.stage is None and there.local.guidance is None  # rebuilt where it is used
    result_there = stylize_object(there, there.objects[0])

    assert result_there.status == result_here.status == "ok"
    assert result_there.key == result_here.key and result_there.material == result_here.material
    assert textures(tmp_path / "b") == textures(tmp_path / "a") != {}


def test_a_task_part_keeps_only_its_objects(scene, tmp_path):
    from styletex_usd.run import StylizeOptions, prepare_run

    run = prepare_run(
        StylizeOptions(scene=scene, output_dir=tmp_path / "out", style=STYLE_IMAGE, preset=FAST[1]),
        load_guidance=False,
    )
    assert run.local.guidance is None  # a planner loads no models
    prims = [m.prim_path for m in run.objects]
    part = run.for_task([prims[2], prims[0]], tmp_path / "out" / "tasks" / "t.usda")
    assert [m.prim_path for m in part.objects] == [prims[0], prims[2]]  # scan order kept
    assert set(part.settings) == set(part.materials) == {prims[0], prims[2]}
    assert part.layer_path == part.options.layer_path == tmp_path / "out" / "tasks" / "t.usda"
    assert part.local is run.local  # tasks run in this process share one guidance
