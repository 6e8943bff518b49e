"""The quilting painter through the command line: one recorded world scale, resume by content key,
the content guide, bad options, a farm run equal to one machine, and worker processes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import STYLE_IMAGE, invoke, run_cli, textures, write_scene

pytestmark = pytest.mark.slow  # real runs of the tool, a second or two each

PAINT = ["--preset", "preview", "--resolution", "48"]  # the shipped default guidance, small textures
SIZES = [1.0, 1.25, 1.5, 1.75]  # the boxes write_scene makes


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_scene(tmp_path_factory.mktemp("quilt") / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp", "Stool"])


def stylize(scene: Path, out: Path, *extra) -> dict:
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *PAINT, "-o", out, "--json", *extra])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def first(scene) -> tuple[Path, dict]:
    out = scene.parent.parent / "first"
    return out, stylize(scene, out)


def test_the_default_scale_is_the_median_object_size_and_is_recorded(first):
    _, summary = first
    assert summary["guidance"] == "quilting"
    assert summary["style_scale"]["value"] == pytest.approx(float(np.median(SIZES)))
    assert "median" in summary["style_scale"]["source"]
    assert all(o["status"] == "ok" and len(o["texture"]) == 1 for o in summary["objects"])


def test_the_scale_is_printed(scene, tmp_path):
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *PAINT, "-o", tmp_path / "o", "--style-scale", "0.5"])
    assert done.exit_code == 0, done.output
    assert "style scale: 0.5 scene units" in done.output and "--style-scale" in done.output


def test_a_rerun_resumes_and_another_scale_redoes_every_object(scene, tmp_path):
    out = tmp_path / "out"
    stylize(scene, out)
    again = stylize(scene, out)
    assert all(o["cached"] for o in again["objects"])
    before = textures(out)
    # Larger: at these small textures a smaller scale and the default both shrink the style to the
    # painter's smallest style image (8 px), which would paint the same texels.
    other = stylize(scene, out, "--style-scale", "3")
    assert other["style_scale"] == {"value": 3.0, "source": "--style-scale"}
    assert not any(o["cached"] for o in other["objects"])
    assert textures(out) != before


def test_a_shading_guide_changes_the_painting_and_is_part_of_the_key(scene, first, tmp_path):
    out, _ = first
    guided_out = tmp_path / "guided"
    guided = stylize(scene, guided_out, "--content-guide", "shading")
    assert "content guide: shading" in guided["guidance_description"]
    assert textures(guided_out) != textures(out)
    again = stylize(scene, guided_out, "--content-guide", "none")
    assert not any(o["cached"] for o in again["objects"])


@pytest.mark.parametrize(
    "args, words",
    [
        (["--style-scale", "0"], "--style-scale 0.0"),
        (["--style-scale", "-2"], "--style-scale -2.0"),
        (["--content-guide", "normals"], "--content-guide normals"),
        (["--content-guide", "albedo", "--guidance", "embedded"], "--content-guide albedo"),
    ],
)
def test_bad_painting_options_exit_2_naming_the_option(scene, tmp_path, args, words):
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *PAINT, "-o", tmp_path / "o", *args])
    assert done.exit_code == 2, done.output
    assert words in done.output
    assert not (tmp_path / "o").exists()  # nothing written


def test_plan_tasks_and_assemble_paint_what_one_machine_paints(scene, first, tmp_path):
    single_out, single = first
    out = tmp_path / "farm"
    planned = invoke(["plan", scene, "--style", STYLE_IMAGE, *PAINT, "--tasks", "2", "-o", out, "--json"])
    assert planned.exit_code == 0, planned.output
    manifest = json.loads(planned.stdout)
    assert manifest["style_scale"] == single["style_scale"]
    for task in manifest["tasks"]:  # each task sees only its objects, yet paints at the scene's scale
        done = invoke(task["argv"][3:])
        assert done.exit_code == 0, done.output
    assembled = invoke(["assemble", out / "manifest.json", "--json"])
    assert assembled.exit_code == 0, assembled.output
    assert json.loads(assembled.stdout)["style_scale"] == single["style_scale"]
    assert textures(out) == textures(single_out)


def test_worker_processes_paint_the_same_bytes(scene, first, tmp_path):
    # Real commands at the default thread count: two workers, then one.
    single_out, _ = first
    for workers in ("2", "1"):
        out = tmp_path / f"w{workers}"
        done = run_cli(
            ["stylize", scene, "--style", STYLE_IMAGE, *PAINT, "-o", out, "--workers", workers], timeout=300
        )
        assert done.returncode == 0, done.stderr
        assert textures(out) == textures(single_out)


def test_the_albedo_guide_keeps_each_objects_look_and_redoes_the_scene_when_a_look_changes(tmp_path):
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    from styletex_usd.io.images import read_image_rgb

    path = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel"])
    stage = Usd.Stage.Open(str(path))

    def paint(name, color):
        primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(f"/World/{name}")).CreatePrimvar(
            "displayColor", Sdf.ValueTypeNames.Color3fArray, "constant"
        )
        primvar.Set(Vt.Vec3fArray([Gf.Vec3f(*color)]))

    paint("Crate", (0.8, 0.75, 0.7))  # pale
    paint("Barrel", (0.02, 0.02, 0.03))  # near black
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    first = stylize(path, out)  # the albedo guide is the default
    assert all(o["status"] == "ok" for o in first["objects"])
    assert first["scene_look"]["objects"] == 2 and not first["scene_look"]["flat"]
    mean = {o["prim"]: float(read_image_rgb(Path(o["texture"][0])).mean()) for o in first["objects"]}
    assert mean["/World/Barrel"] < mean["/World/Crate"] - 0.03  # the dark prop stays the darker one
    assert all(o["cached"] for o in stylize(path, out)["objects"])  # nothing changed: nothing redone
    # One prim's old look changes: the scene-wide look map changes, so every object is painted again.
    paint("Crate", (0.2, 0.7, 0.2))
    stage.GetRootLayer().Save()
    again = stylize(path, out)
    assert again["scene_look"]["identity"] != first["scene_look"]["identity"]
    assert not any(o["cached"] for o in again["objects"])


def test_a_flat_blockout_paints_without_a_guide(tmp_path):
    path = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel"])  # no looks: mid grey
    done = stylize(path, tmp_path / "out")
    assert done["scene_look"]["flat"] is True
    stylize(path, tmp_path / "none", "--content-guide", "none")
    assert textures(tmp_path / "out") == textures(tmp_path / "none")
