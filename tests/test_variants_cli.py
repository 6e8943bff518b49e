"""``--variant``: inspect composes the scene with the chosen variants (on every prim with the set, or
on one prim; nested sets in either order), lists the variant sets there are, and refuses an unknown
set, name or prim in one exit-2 line that lists what there is. The input is never modified."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from _farm_scene import invoke
from _variant_scene import BACK_TRIANGLES, BODY_TRIANGLES, PAINT, write_instanced_scene, write_variant_scene


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_variant_scene(tmp_path_factory.mktemp("variants"))


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def inspect_json(scene: Path, *variants: str) -> dict:
    args = ["inspect", scene, "--json"]
    for value in variants:
        args += ["--variant", value]
    done = invoke(args)
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def meshes(report: dict) -> dict[str, int]:
    return {o["prim"]: o["triangles"] for o in report["objects"]}


def test_without_variant_the_scenes_own_selections_and_every_variant_set_listed(scene):
    report = inspect_json(scene)
    assert meshes(report) == {
        "/World/Chair/Geom/Body": BODY_TRIANGLES["proxy"],
        "/World/Chair/Geom/Seat": 12,
        "/World/Lamp/Shade": 12,
    }
    assert report["variants"] == []
    sets = {(r["prim"], r["set"]): (sorted(r["names"]), r["selection"]) for r in report["variant_sets"]}
    assert sets == {
        ("/World/Chair", "model"): (["detailed", "proxy"], "proxy"),
        ("/World/Lamp", "shading"): (["glossy", "matte"], "matte"),
    }
    text = invoke(["inspect", scene])
    assert "variant sets: model (detailed, proxy); shading (glossy, matte)" in text.stderr


def test_a_model_variant_composes_its_meshes_and_their_painted_look(scene):
    before = digests(scene.parent)
    report = inspect_json(scene, "model=detailed")
    assert meshes(report) == {
        "/World/Chair/Geom/Body": BODY_TRIANGLES["detailed"],
        "/World/Chair/Geom/BackRoot/Back": BACK_TRIANGLES["lo"],  # the nested set's own selection
        "/World/Chair/Geom/Seat": 12,
        "/World/Lamp/Shade": 12,
    }
    body = next(o for o in report["objects"] if o["prim"] == "/World/Chair/Geom/Body")
    assert body["bound_material"] == "/World/Chair/Looks/Painted"
    assert Path(body["look"]["texture"]).name == Path(PAINT).name
    assert report["variants"] == [{"prim": "/World/Chair", "set": "model", "name": "detailed"}]
    # The detailed model's nested set is listed now that it exists.
    assert ("/World/Chair/Geom/BackRoot", "lod") in {(r["prim"], r["set"]) for r in report["variant_sets"]}
    assert digests(scene.parent) == before  # the input is only read


@pytest.mark.parametrize("order", [("model=detailed", "lod=hi"), ("lod=hi", "model=detailed")])
def test_a_nested_variant_set_is_selected_once_the_variant_holding_it_is(scene, order):
    report = inspect_json(scene, *order)
    assert meshes(report)["/World/Chair/Geom/BackRoot/Back"] == BACK_TRIANGLES["hi"]
    assert report["variants"] == [
        {"prim": "/World/Chair", "set": "model", "name": "detailed"},
        {"prim": "/World/Chair/Geom/BackRoot", "set": "lod", "name": "hi"},
    ]


def test_one_prims_selection_wins_over_the_one_for_every_prim(scene):
    report = inspect_json(scene, "model=proxy", "/World/Chair:model=detailed", "/World/Lamp:shading=glossy")
    assert meshes(report)["/World/Chair/Geom/Body"] == BODY_TRIANGLES["detailed"]
    shade = next(o for o in report["objects"] if o["prim"] == "/World/Lamp/Shade")
    assert shade["bound_material"] == "/World/Looks/Lamp_glossy"
    assert [(v["prim"], v["name"]) for v in report["variants"]] == [
        ("/World/Chair", "detailed"),
        ("/World/Lamp", "glossy"),
    ]


@pytest.mark.parametrize(
    "values, message",
    [
        (
            ["model=hero"],
            "--variant model=hero: <prim /World/Chair> has variant set 'model' with names 'detailed', 'proxy'; "
            "no 'hero'",
        ),
        (
            ["look=red"],
            "--variant look=red: no prim of @{scene}@ has a variant set 'look'; the variant sets are: "
            "<prim /World/Chair> model (detailed, proxy); <prim /World/Lamp> shading (glossy, matte)",
        ),
        (
            ["lod=hi"],  # it exists only inside the detailed model, which is not selected
            "--variant lod=hi: no prim of @{scene}@ has a variant set 'lod'; the variant sets are: "
            "<prim /World/Chair> model (detailed, proxy); <prim /World/Lamp> shading (glossy, matte)",
        ),
        (
            ["/World/Lamp:model=detailed"],
            "--variant /World/Lamp:model=detailed: <prim /World/Lamp> has no variant set 'model'; "
            "its variant sets: shading (glossy, matte)",
        ),
        (
            ["/World/Chair/Geom/Seat:model=detailed"],
            "--variant /World/Chair/Geom/Seat:model=detailed: <prim /World/Chair/Geom/Seat> has no variant set "
            "'model'; it has no variant sets",
        ),
        (
            ["/World/Stool:model=detailed"],
            "--variant /World/Stool:model=detailed: <prim /World/Stool> is not in @{scene}@; give a prim path as "
            "`styletex-usd inspect` lists them.",
        ),
        (
            ["model"],
            "--variant model: give SET=NAME (every prim with that variant set) or PRIM:SET=NAME (one prim), "
            "e.g. --variant model=detailed or --variant /World/Chair:model=detailed.",
        ),
        (
            ["/World/Chair=detailed"],
            "--variant /World/Chair=detailed: give SET=NAME (every prim with that variant set) or PRIM:SET=NAME "
            "(one prim), e.g. --variant model=detailed or --variant /World/Chair:model=detailed.",
        ),
        (
            ["model=detailed", "model=proxy"],
            "--variant model=detailed and --variant model=proxy select two variants of one set; give one.",
        ),
    ],
)
def test_an_unknown_set_name_or_prim_is_one_exit_2_line_listing_what_there_is(scene, values, message):
    args = ["inspect", scene]
    for value in values:
        args += ["--variant", value]
    done = invoke(args)
    assert done.exit_code == 2, done.output
    assert done.stderr.strip().splitlines() == [f"error: {message.format(scene=scene)}"]


def test_instances_take_a_selection_on_their_own_prim_but_not_inside_their_shared_prototype(tmp_path):
    scene = write_instanced_scene(tmp_path / "instances")
    report = inspect_json(scene, "model=detailed")
    assert [v["prim"] for v in report["variants"]] == ["/World/Chair_0", "/World/Chair_1", "/World/Chair_2"]
    body = next(o for o in report["objects"] if o["prim"].endswith("/Geom/Body"))
    assert body["triangles"] == BODY_TRIANGLES["detailed"] and body["instanced"]
    for value in ("lod=hi", "/World/Chair_0/Geom/BackRoot:lod=hi"):
        done = invoke(["inspect", scene, "--variant", "model=detailed", "--variant", value])
        assert done.exit_code == 2, done.output
        (line,) = done.stderr.strip().splitlines()
        assert (
            line.startswith(f"error: --variant {value}: ") and "whose prototype is shared and cannot be edited" in line
        )


def test_stylize_refuses_a_bad_variant_before_writing_anything(scene, tmp_path):
    from _farm_scene import FAST, STYLE_IMAGE

    out = tmp_path / "out"
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--variant", "model=hero"])
    assert done.exit_code == 2
    assert done.stderr.strip().splitlines()[-1].endswith("names 'detailed', 'proxy'; no 'hero'")
    assert not out.exists()
