"""A production-style asset whose looks live in MaterialX keeps them under a painting: the checker
board keeps its checker (area-weighted correlation of old and new lightness over its surface, the
new lightness as it is, marks and all, as ``evaluate/looks.structure_correlation`` measures it), the
piece on the Black variant comes out darker than its White twin, the run says the .mtlx references
once, and editing the texture the .mtlx names makes the board stale."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _mtlx_scene import checker, write_mtlx_scene
from _paths import SHARED_DIR
from typer.testing import CliRunner

from benchmarks.evaluate.imageops import srgb_to_lab
from benchmarks.evaluate.looks import surface_points
from styletex_usd.cli.main import app
from styletex_usd.io.images import write_texture
from styletex_usd.scene.base_color import read_base_color
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.stage_io import open_stage

pytestmark = pytest.mark.slow  # whole runs of the tool with a painting

PAINTING = SHARED_DIR / "styles" / "paintings" / "starry_night.jpg"
MIN_CORRELATION = 0.5


@pytest.fixture
def painting() -> Path:
    if not PAINTING.is_file():
        pytest.skip(f"shared painting missing: {PAINTING}")
    return PAINTING


def lightness(scene: Path, layer: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per object, old and new L* at the same 4000 area-weighted points of its surface (the new look
    read from the output layer's own material, as any client would)."""
    old_stage, new_stage = open_stage(scene), open_stage(layer)
    new_meshes = {mesh.prim_path: mesh for mesh in scan_stage(new_stage).objects}
    out = {}
    for mesh in scan_stage(old_stage).objects:
        old, new = read_base_color(old_stage, mesh), read_base_color(new_stage, new_meshes[mesh.prim_path])
        assert new.texture is not None, new.source
        tri, bary, _ = surface_points(mesh, 4000, seed=0)
        out[mesh.prim_path] = (srgb_to_lab(old.color_at(tri, bary))[:, 0], srgb_to_lab(new.color_at(tri, bary))[:, 0])
    return out


def check_looks_kept(scene: Path, summary: dict) -> tuple[float, float, float]:
    found = lightness(scene, Path(summary["output_layer"]))
    old, new = found["/Props/Board"]
    correlation = float(np.corrcoef(old, new)[0, 1])
    dark, light = found["/Props/PieceDark/Geo"][1].mean(), found["/Props/PieceLight/Geo"][1].mean()
    assert correlation >= MIN_CORRELATION, correlation
    assert dark < light, (dark, light)
    return correlation, float(dark), float(light)


def test_mtlx_file_asset_keeps_its_looks_and_says_it_once(tmp_path, painting):
    scene = write_mtlx_scene(tmp_path / "asset")
    out = tmp_path / "out"
    args = [str(scene), "--style", str(painting), "--preset", "preview", "-o", str(out)]
    cli = [sys.executable, "-m", "styletex_usd.cli.main", "stylize"]
    done = subprocess.run([*cli, *args, "--preview", "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    mentions = [line for line in done.stderr.splitlines() if ".mtlx" in line]
    assert mentions == [
        "warning: 1 MaterialX file is referenced (props.mtlx); this USD build cannot compose it, so its "
        "materials are read with MaterialX"
    ], done.stderr
    assert "Warning: in" not in done.stderr  # none of USD's own text, previews included
    summary = json.loads(done.stdout)
    assert summary["preview"], summary  # the contact sheets opened the output stage
    check_looks_kept(scene, summary)

    checked = subprocess.run([*cli, *args, "--check"], capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0, checked.stderr
    write_texture(scene.parent / "textures" / "checker.png", checker(checks=4), "png")
    checked = subprocess.run([*cli, *args, "--check"], capture_output=True, text=True, timeout=120)
    assert checked.returncode == 1 and "</Props/Board>: would be computed" in checked.stderr, checked.stderr


def test_usd_native_network_asset_keeps_its_looks(tmp_path, painting):
    scene = write_mtlx_scene(tmp_path / "asset", native=True)
    out = tmp_path / "out"
    args = ["stylize", str(scene), "--style", str(painting), "--preset", "preview", "-o", str(out), "--json"]
    done = CliRunner().invoke(app, args)
    assert done.exit_code == 0, done.output
    check_looks_kept(scene, json.loads(done.stdout))
