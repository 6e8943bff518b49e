"""Planning pieces that need no scene: cost balancing, the task command line, the manifest schema."""

from __future__ import annotations

import copy
import itertools
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from styletex_usd.errors import InputError, UsageError
from styletex_usd.farm.executors import _check_same_plan, absolute_options
from styletex_usd.farm.manifest import (
    CostModel,
    balance,
    cli_options,
    estimate_cost,
    parse_task_ref,
    task_argv,
    validate_manifest,
)
from styletex_usd.run import StylizeOptions


def optimal_makespan(costs: list[float], bins: int) -> float:
    """Brute force over every assignment: the independent reference for the balancer."""
    best = float("inf")
    for assignment in itertools.product(range(bins), repeat=len(costs)):
        loads = [0.0] * bins
        for cost, b in zip(costs, assignment, strict=True):
            loads[b] += cost
        best = min(best, max(loads))
    return best


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(1, 1000), min_size=1, max_size=7), st.integers(1, 4))
def test_balance_partitions_all_objects_within_graham_bound(raw_costs, tasks):
    costs = [(f"/P{i}", float(c)) for i, c in enumerate(raw_costs)]
    groups = balance(costs, tasks)
    assert len(groups) == min(tasks, len(costs)) and all(groups)
    flat = [p for g in groups for p in g]
    assert sorted(flat) == sorted(p for p, _ in costs)  # every object exactly once
    order = [p for p, _ in costs]
    assert all(g == sorted(g, key=order.index) for g in groups)  # scan order kept within a task
    cost_of = dict(costs)
    makespan = max(sum(cost_of[p] for p in g) for g in groups)
    # LPT is within 4/3 - 1/(3m) of the optimum (Graham 1969).
    m = len(groups)
    assert makespan <= (4 / 3 - 1 / (3 * m)) * optimal_makespan([c for _, c in costs], m) + 1e-9


def test_balance_is_deterministic_and_refuses_zero_tasks():
    costs = [(f"/P{i}", 5.0) for i in range(10)]
    assert balance(costs, 3) == balance(list(costs), 3)
    assert [len(g) for g in balance(costs, 3)] == [4, 3, 3]
    with pytest.raises(UsageError, match="--tasks 0"):
        balance(costs, 0)


def test_cost_grows_with_triangles_times_iterations_plus_a_constant():
    model = CostModel(per_iteration=10.0, per_object=100.0)
    assert estimate_cost(0, 0, model) == 100.0
    assert estimate_cost(50, 3, model) == 50 * 3 + 10 * 3 + 100
    # More triangles or more iterations never cost less.
    assert estimate_cost(101, 300) > estimate_cost(100, 300) and estimate_cost(100, 301) > estimate_cost(100, 300)


@pytest.fixture
def options(tmp_path: Path) -> StylizeOptions:
    return absolute_options(
        StylizeOptions(
            scene=tmp_path / "my scene" / "shot.usda",
            output_dir=tmp_path / "out dir",
            style=tmp_path / "ink.png",
            style_overrides=[("/World/Rock*", tmp_path / "moss=1.png")],
            style_content="a woman",
            style_prompt=None,
            prompt_template="{name}, {style}",
            preset="preview",
            resolution=32,
            iterations=2,
            formats=("png", "exr"),
            include=["/World/*"],
            exclude=["*Proxy*"],
            uv_name="map1",
            time=12.5,
            seed=7,
        )
    )


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"style_prompt": "", "prompt_template": "{name}"},
        {"style_content": "", "formats": None, "time": None, "uv_name": None},
    ],
)
def test_task_argv_is_parsed_by_stylize_back_into_the_planned_options(options, tmp_path, changes):
    """The argv a farm runs gives the stylize command exactly the planned options."""
    import dataclasses

    import typer

    from styletex_usd.cli import stylize as stylize_cli
    from styletex_usd.cli.main import app

    options = dataclasses.replace(options, **changes)
    planned = cli_options(options)
    manifest_path = tmp_path / "out dir" / "manifest.json"
    argv = task_argv(options.scene, options.output_dir, planned, manifest_path, "task-0003")
    assert argv[:5] == [sys.executable, "-m", "styletex_usd", "stylize", str(options.scene)]
    assert argv[-2:] == ["--task", f"{manifest_path}:task-0003"]

    command = typer.main.get_command(app).commands["stylize"]
    ctx = command.make_context("stylize", list(argv[4:]))
    p = ctx.params
    style, overrides = stylize_cli.parse_style_options(p["style"])
    reparsed = StylizeOptions(
        scene=p["scene"],
        output_dir=p["output"],
        style=style,
        style_overrides=overrides,
        style_content=p["style_content"],
        style_prompt=p["style_prompt"],
        prompt_template=p["prompt"],
        preset=p["preset"],
        resolution=p["resolution"],
        iterations=p["iterations"],
        formats=stylize_cli.FORMATS[p["fmt"]] if p["fmt"] else None,
        guidance=p["guidance"],
        include=p["prim"],
        exclude=p["exclude"],
        uv_name=p["uv"],
        time=p["time"],
        seed=p["seed"],
        force=p["force"],
        models_dir=p["models"],
        device=p["device"],
    )
    assert cli_options(absolute_options(reparsed)) == planned
    assert p["task"] == f"{manifest_path}:task-0003"


def test_a_task_run_with_other_options_than_planned_is_refused(options, tmp_path):
    manifest = {"scene": str(options.scene), "output_dir": ".", "options": cli_options(options)}
    path = options.output_dir / "manifest.json"  # the plan's folder is its manifest's
    _check_same_plan(options, manifest, path)  # the same: accepted
    import dataclasses

    _check_same_plan(dataclasses.replace(options, device="cuda", force=True), manifest, path)
    with pytest.raises(UsageError, match=r"--seed is 8 here but 7 in the plan"):
        _check_same_plan(dataclasses.replace(options, seed=8), manifest, path)
    with pytest.raises(UsageError, match="writes to -o"):
        _check_same_plan(dataclasses.replace(options, output_dir=tmp_path / "x"), manifest, path)


def test_parse_task_ref_keeps_colons_of_the_path():
    assert parse_task_ref("C:/farm/out/manifest.json:task-0001") == (Path("C:/farm/out/manifest.json"), "task-0001")
    for bad in ("manifest.json", ":task-0001", "manifest.json:"):
        with pytest.raises(UsageError, match="MANIFEST:ID"):
            parse_task_ref(bad)


def good_manifest() -> dict:
    argv = ["/usr/bin/python3", "-m", "styletex_usd", "stylize", "/s/shot.usda"]
    return {
        "format": 2,
        "version": "0.1.0",
        "scene": "/s/shot.usda",
        "scene_relative": "../s/shot.usda",
        "output_dir": ".",
        "output_layer": "shot.styletex.usda",
        "options": {
            "style": ["/s/ink.png"],
            "prompt": "{name}",
            "preset": "preview",
            "prim": [],
            "exclude": [],
            "seed": 0,
        },
        "objects": ["/A", "/B", "/C"],
        "skipped": [{"prim": "/Cam", "reason": "not a mesh"}],
        "tasks": [
            {"id": "task-0000", "objects": ["/A", "/C"], "argv": argv, "cost": 2.0},
            {"id": "task-0001", "objects": ["/B"], "argv": argv, "cost": 1.0},
        ],
    }


def test_a_good_manifest_validates():
    validate_manifest(good_manifest(), Path("/o/manifest.json"))


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda m: m["tasks"][1].update(id="../../etc/passwd"), "tasks/1/id"),
        (lambda m: m["tasks"][0].update(id="a.b"), "tasks/0/id"),
        (lambda m: m.update(scene="relative/shot.usda"), "scene"),
        (lambda m: m.update(output_layer="/o/shot.styletex.usda"), "output_layer"),
        (lambda m: m.update(output_dir="/o"), "output_dir"),
        (lambda m: m["options"].update(seed="0"), "options/seed"),
        (lambda m: m["options"].update(exec="rm -rf /"), "options"),
        (lambda m: m.update(extra=1), "(top level)"),
        (lambda m: m["tasks"][0].update(objects=[]), "tasks/0/objects"),
        (lambda m: m["tasks"][0].update(argv="styletex-usd stylize"), "tasks/0/argv"),
        (lambda m: m.pop("tasks"), "(top level)"),
        (lambda m: m["tasks"][0].update(layer="../x.usda"), "tasks/0/layer"),
    ],
)
def test_a_manifest_failing_its_schema_names_the_field(edit, field):
    manifest = copy.deepcopy(good_manifest())
    edit(manifest)
    with pytest.raises(InputError) as info:
        validate_manifest(manifest, Path("/o/manifest.json"))
    assert f"field '{field}'" in str(info.value) and "@/o/manifest.json@" in str(info.value)


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda m: m["tasks"][1].update(id="task-0000"), "not unique"),
        (lambda m: m["tasks"][1].update(objects=["/B", "/A"]), "in two tasks"),
        (lambda m: m["tasks"][1].update(objects=["/Z"]), "not in 'objects'"),
        (lambda m: m.update(objects=["/A", "/B", "/C", "/D"]), "in no task"),
    ],
)
def test_a_manifest_with_inconsistent_tasks_is_rejected(edit, words):
    manifest = copy.deepcopy(good_manifest())
    edit(manifest)
    with pytest.raises(InputError, match=words):
        validate_manifest(manifest, Path("/o/manifest.json"))


def test_load_manifest_errors_name_the_file(tmp_path):
    from styletex_usd.farm.manifest import load_manifest

    with pytest.raises(InputError, match="does not exist; write it with `styletex-usd plan`"):
        load_manifest(tmp_path / "manifest.json")
    bad = tmp_path / "bad.json"
    bad.write_bytes(np.arange(5, dtype=np.uint8).tobytes())
    with pytest.raises(InputError, match="not readable JSON"):
        load_manifest(bad)


@pytest.mark.parametrize(
    "toml, field",
    [
        ('name = "x"\n[optimize]\niterations = -3\n', "optimize/iterations"),
        ('name = "x"\n[bake]\nformats = ["tiff"]\n', "bake/formats/0"),
        ('name = "x"\nshell = "rm -rf /"\n', "(top level)"),
        ("[render]\nviews = 4\n", "(top level)"),
    ],
)
def test_a_preset_failing_its_schema_is_rejected_naming_the_field(tmp_path, toml, field):
    from _farm_scene import invoke

    preset = tmp_path / "bad.toml"
    preset.write_text(toml)
    result = invoke(
        [
            "plan",
            tmp_path / "scene.usda",
            "--style",
            "ink.png",
            "--preset",
            preset,
            "--tasks",
            "2",
            "-o",
            tmp_path / "out",
        ]
    )
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and f"field '{field}'" in errors[0] and f"@{preset}@" in errors[0], result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--task", "m.json:task-0000", "--tasks", "2"], "--task runs one planned task"),
        (["--task", "m.json:task-0000", "--executor", "ray"], "--task runs one planned task"),
        (["--task", "no-colon"], "give MANIFEST:ID"),
        (["--executor", "slurm"], "--executor slurm: choose one of local, ray"),
        (["--address", "10.0.0.1:6379"], "--address is for --executor ray"),
    ],
)
def test_farm_options_of_stylize_are_checked_before_any_work(tmp_path, extra, words):
    from _farm_scene import invoke

    result = invoke(["stylize", tmp_path / "scene.usda", "--style", "ink.png", "-o", tmp_path / "out", *extra])
    assert result.exit_code == 2 and words in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()
