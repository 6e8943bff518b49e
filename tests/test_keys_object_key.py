"""The content key: equal for equal inputs (across processes), different when anything that
determines the result differs, and indifferent to what does not (the preset's file path, dict order)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from styletex_usd.config import OptimizeConfig, PipelineConfig
from styletex_usd.datatypes import MeshData, Subset, UVSet
from styletex_usd.guidance.base import ObjectPrompts, StyleReference
from styletex_usd.object_key import canonical_json, changed_parts, key_inputs, key_of, object_key


def make_mesh(**changes) -> MeshData:
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    uv = UVSet(
        "st",
        "faceVarying",
        np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], dtype=np.float32),
        "existing:st",
    )
    mesh = MeshData(
        "/World/Crate",
        "Crate",
        points,
        triangles,
        np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64),
        np.array([0, 0], dtype=np.int64),
        4,
        uv=uv,
        up_axis="Y",
    )
    return dataclasses.replace(mesh, **changes)


STYLE = StyleReference("/styles/ink.png", "ab" * 32, np.zeros((2, 2, 3), np.float32), "a woman")
PROMPTS = ObjectPrompts("Crate", "Crate, ink style", "a woman")
CONFIG = PipelineConfig(name="preview", source="/repo/pipelines/preview.toml")
GUIDANCE = {"name": "embedded", "options": {"scales": [1, 2, 4], "patch": 7}}


def key(mesh=None, style=STYLE, prompts=PROMPTS, config=CONFIG, guidance=GUIDANCE, seed=0, version="0.1.0"):
    return object_key(mesh or make_mesh(), style, prompts, config, guidance, seed=seed, version=version)


def test_key_is_a_sha256_hex_and_repeatable():
    first = key()
    assert len(first) == 64 and int(first, 16) >= 0
    assert key() == first
    # A deep copy (new array objects, same bytes) gives the same key.
    assert key(mesh=dataclasses.replace(make_mesh(), points=make_mesh().points.copy())) == first


def test_key_is_stable_across_processes_with_different_hash_seeds():
    """No Python hash() anywhere: a child process with another PYTHONHASHSEED agrees (this one's
    is random per run unless the environment pins it)."""
    here = os.path.dirname(__file__)
    code = f"import sys; sys.path.insert(0, {here!r}); import test_keys_object_key as t; print(t.key())"
    hash_seed = "1" if os.environ.get("PYTHONHASHSEED") != "1" else "2"
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == key()


def _bump(value: float) -> float:
    return float(np.nextafter(value, np.inf))


MUTATIONS = {
    "one point moved by one ulp": lambda: dict(
        mesh=make_mesh(points=np.where(np.arange(12).reshape(4, 3) == 4, _bump(1.0), make_mesh().points))
    ),
    "points as float32, same values": lambda: dict(mesh=make_mesh(points=make_mesh().points.astype(np.float32))),
    "triangle winding": lambda: dict(mesh=make_mesh(triangles=np.array([[0, 2, 1], [0, 2, 3]]))),
    "triangles, same bytes other shape": lambda: dict(mesh=make_mesh(triangles=make_mesh().triangles.reshape(3, 2))),
    "uv corner": lambda: dict(
        mesh=make_mesh(uv=dataclasses.replace(make_mesh().uv, corners=make_mesh().uv.corners + np.float32(1e-3)))
    ),
    "uv primvar name": lambda: dict(mesh=make_mesh(uv=dataclasses.replace(make_mesh().uv, name="map1"))),
    "no uv (xatlas)": lambda: dict(mesh=make_mesh(uv=None)),
    "corner_face_vertex": lambda: dict(mesh=make_mesh(corner_face_vertex=np.array([[0, 1, 2], [3, 4, 5]]))),
    "prim path (seeds the object)": lambda: dict(mesh=make_mesh(prim_path="/World/Crate2")),
    "materialBind subset": lambda: dict(
        mesh=make_mesh(subsets=[Subset("/World/Crate/top", "materialBind", np.array([0], dtype=np.int64))])
    ),
    "up axis": lambda: dict(mesh=make_mesh(up_axis="Z")),
    "instance roots": lambda: dict(mesh=make_mesh(instanced=True, instance_roots=["/World/A", "/World/B"])),
    "style image bytes": lambda: dict(style=dataclasses.replace(STYLE, sha256="cd" * 32)),
    "style content prompt": lambda: dict(style=dataclasses.replace(STYLE, content_prompt="a man")),
    "object prompt": lambda: dict(prompts=dataclasses.replace(PROMPTS, prompt="Crate, oil style")),
    "negative prompt": lambda: dict(prompts=dataclasses.replace(PROMPTS, content_prompt="")),
    "iterations": lambda: dict(config=dataclasses.replace(CONFIG, optimize=OptimizeConfig(iterations=301))),
    "learning rate": lambda: dict(config=dataclasses.replace(CONFIG, optimize=OptimizeConfig(lr=0.0051))),
    "field options": lambda: dict(config=dataclasses.replace(CONFIG, field_options={"levels": 5})),
    "guidance option": lambda: dict(guidance={"name": "embedded", "options": {"scales": [1, 2], "patch": 7}}),
    "guidance model id": lambda: dict(guidance={**GUIDANCE, "model": "sd-legacy/stable-diffusion-v1-5"}),
    "seed": lambda: dict(seed=1),
    "tool version": lambda: dict(version="0.1.1"),
}


@pytest.mark.parametrize("what", sorted(MUTATIONS))
def test_everything_that_determines_the_result_changes_the_key(what):
    assert key(**MUTATIONS[what]()) != key()


def test_all_mutations_give_pairwise_distinct_keys():
    keys = [key(**m()) for m in MUTATIONS.values()] + [key()]
    assert len(set(keys)) == len(keys)


def test_what_does_not_determine_the_result_leaves_the_key():
    # Where the preset file lives, and the order of a guidance dict's keys.
    moved = dataclasses.replace(CONFIG, source="/elsewhere/preview.toml")
    reordered = json.loads(json.dumps({"options": {"patch": 7, "scales": [1, 2, 4]}, "name": "embedded"}))
    assert key(config=moved, guidance=reordered) == key()
    # The style image's path: the bytes identify it (moving the file does not invalidate results).
    assert key(style=dataclasses.replace(STYLE, path="/moved/ink.png")) == key()


def test_canonical_json_is_one_spelling_and_refuses_what_it_cannot_encode():
    assert canonical_json({"b": (1, 2.5), "a": np.float32(0.5)}) == '{"a":0.5,"b":[1,2.5]}'
    assert canonical_json({"x": float("nan")}) != canonical_json({"x": "nan"})
    with pytest.raises(TypeError):
        canonical_json({"x": object()})


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=9, max_size=9),
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=9, max_size=9),
)
def test_distinct_point_sets_give_distinct_keys(a, b):
    mesh_a = make_mesh(
        points=np.array(a, dtype=np.float64).reshape(3, 3),
        triangles=np.array([[0, 1, 2]]),
        corner_face_vertex=np.array([[0, 1, 2]]),
        triangle_face=np.array([0]),
        face_vertex_count=3,
        uv=None,
    )
    mesh_b = dataclasses.replace(mesh_a, points=np.array(b, dtype=np.float64).reshape(3, 3))
    same_bytes = mesh_a.points.tobytes() == mesh_b.points.tobytes()
    assert (key(mesh=mesh_a) == key(mesh=mesh_b)) == same_bytes


# The part of the key each mutation belongs to: what a rerun names as the reason (``run.resume``).
MUTATION_PARTS = {
    "one point moved by one ulp": "mesh",
    "points as float32, same values": "mesh",
    "triangle winding": "mesh",
    "triangles, same bytes other shape": "mesh",
    "uv corner": "uvs",
    "uv primvar name": "uvs",
    "no uv (xatlas)": "uvs",
    "corner_face_vertex": "mesh",
    "prim path (seeds the object)": "prim",
    "materialBind subset": "mesh",
    "up axis": "mesh",
    "instance roots": "mesh",
    "style image bytes": "style",
    "style content prompt": "style",
    "object prompt": "prompts",
    "negative prompt": "prompts",
    "iterations": "preset",
    "learning rate": "preset",
    "field options": "preset",
    "guidance option": "guidance",
    "guidance model id": "guidance",
    "seed": "seed",
    "tool version": "version",
}


def inputs(mesh=None, style=STYLE, prompts=PROMPTS, config=CONFIG, guidance=GUIDANCE, seed=0, version="0.1.0", **kw):
    return key_inputs(mesh or make_mesh(), style, prompts, config, guidance, seed=seed, version=version, **kw)


def test_every_mutation_has_its_part():
    assert set(MUTATION_PARTS) == set(MUTATIONS)


@pytest.mark.parametrize("what", sorted(MUTATIONS))
def test_exactly_the_changed_part_differs(what):
    """Each change shows in its own part and in no other, so a rerun says why it redoes an object."""
    assert changed_parts(inputs(), inputs(**MUTATIONS[what]())) == [MUTATION_PARTS[what]]


def test_the_key_is_the_digest_of_its_parts_and_scene_settings_are_parts_of_their_own():
    assert key_of(inputs()) == key()
    scaled = inputs(scene={"scale": 44.0, "look": None})
    assert changed_parts(scaled, inputs(scene={"scale": 45.0, "look": None})) == ["scale"]
    assert key_of(scaled) != key()
    with pytest.raises(ValueError, match="shadow"):
        inputs(scene={"mesh": 1})


def test_a_change_to_a_preset_setting_of_the_guidance_is_the_guidance_not_the_preset():
    options = dataclasses.replace(CONFIG, guidance="quilting", guidance_options={"quilting": {"block": 0.3}})
    other = dataclasses.replace(options, guidance_options={"quilting": {"block": 0.2}})
    assert changed_parts(inputs(config=options), inputs(config=other)) == ["guidance"]


def test_changed_parts_lists_several_in_reason_order_and_everything_without_a_record():
    both = inputs(seed=1, style=dataclasses.replace(STYLE, sha256="cd" * 32))
    assert changed_parts(inputs(), both) == ["seed", "style"]
    assert changed_parts(None, inputs())[:3] == ["version", "seed", "prim"]
