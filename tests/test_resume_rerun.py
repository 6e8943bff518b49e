"""Rerunning the same command reuses every finished object (content key match + textures present);
anything that changes an object's key, a missing texture, a broken result record or ``--force``
makes exactly the affected objects run again; and a run is deterministic: the same inputs and seed
give the same texture bytes and the same USD text, which holds only relative paths."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, summary_without_timing, textures, tree_digest, write_scene

pytestmark = pytest.mark.slow


def stylize(scene: Path, out: Path, *extra: str) -> dict:
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json", *extra])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def cached(summary: dict) -> dict[str, bool]:
    return {o["prim"]: o["cached"] for o in summary["objects"]}


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_scene(tmp_path_factory.mktemp("resume") / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp"])


@pytest.fixture(scope="module")
def first(scene) -> tuple[Path, dict, dict]:
    out = scene.parent.parent / "out"
    summary = stylize(scene, out)
    return out, summary, tree_digest(out)


def test_same_command_again_reuses_everything_and_changes_no_byte(scene, first):
    out, summary, before = first
    assert not any(cached(summary).values())
    again = stylize(scene, out)
    assert all(cached(again).values())
    assert tree_digest(out) == before  # not one byte rewritten: textures, results, layer
    assert summary_without_timing(json.dumps(again)) == summary_without_timing(json.dumps(summary))


def test_a_missing_texture_or_broken_record_redoes_that_object_only(scene, first):
    out, summary, before = first
    by_prim = {o["prim"]: o for o in summary["objects"]}
    Path(by_prim["/World/Crate"]["texture"][0]).unlink()
    record = Path(by_prim["/World/Lamp"]["texture"][0]).parent / "result.json"
    record.write_text(record.read_text()[:40])  # truncated, as by a crash of some other writer
    again = stylize(scene, out)
    assert cached(again) == {"/World/Crate": False, "/World/Barrel": True, "/World/Lamp": False}
    assert tree_digest(out).keys() == before.keys()
    assert textures(out) == {k: v for k, v in before.items() if "basecolor" in k}  # the same bytes again


def test_a_changed_option_recomputes_and_force_recomputes_all(scene, first, tmp_path):
    out, _, _ = first
    other_seed = stylize(scene, out, "--seed", "1")
    assert not any(cached(other_seed).values())
    back = stylize(scene, out)  # seed 0 again: its results were overwritten, so recomputed...
    assert not any(cached(back).values())
    forced = stylize(scene, out, "--force")
    assert not any(cached(forced).values())
    assert textures(out) == {k: v for k, v in first[2].items() if "basecolor" in k}  # ...bit-identical


def test_two_runs_into_two_folders_are_byte_identical_with_relative_paths_only(scene, first, tmp_path):
    out, _, _ = first
    twin = scene.parent.parent / "twin"  # a sibling, so the relative path to the scene is the same
    stylize(scene, twin)
    layer, twin_layer = out / "shot.styletex.usda", twin / "shot.styletex.usda"
    assert twin_layer.read_bytes() == layer.read_bytes()
    assert textures(twin) == textures(out)
    text = layer.read_text()
    for root in (str(out.resolve()), str(scene.parent.resolve()), str(Path.home())):
        assert root not in text
    asset_paths = re.findall(r"@([^@]+)@", text)
    assert asset_paths and all(not p.startswith("/") for p in asset_paths), asset_paths
