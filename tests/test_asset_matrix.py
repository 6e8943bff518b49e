"""Every kind of real production asset in one stage (``_asset_matrix``), run once at ``--preset
preview`` with the smallest texel budget the CLI takes: every object is done, the output validates as
cleanly as the input, each kind comes out as it should, and ``inspect`` said beforehand, object for
object, what ``stylize`` then did (the UV set it reads or writes, repacks included; what the new
material cannot carry of the old look; instancing, PointInstancers included)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _asset_matrix import GLASS_TINT, KINDS, PAWNS, write_asset_matrix
from pxr import Usd, UsdGeom, UsdShade

from styletex_usd.io.images import linear_to_srgb, write_texture
from styletex_usd.scene.base_color import read_base_color
from styletex_usd.scene.extract import read_mesh
from styletex_usd.scene.validate import new_errors

pytestmark = pytest.mark.slow  # whole runs of the tool on a stage of every kind of asset

CLI = [sys.executable, "-m", "styletex_usd.cli.main"]
OPTIONS = ["--preset", "preview", "--resolution", "8"]  # 8: the smallest texel budget --resolution takes


def _style(path: Path) -> Path:
    y, x = np.mgrid[0:64, 0:64]
    image = np.stack([0.5 + 0.4 * np.sin(x / 5 + y / 9), 0.4 + 0.3 * np.cos(y / 4), 0.3 + 0.2 * np.sin(x / 3)], axis=2)
    write_texture(path, np.clip(image, 0, 1).astype(np.float32), "png")
    return path


@pytest.fixture(scope="module")
def matrix(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("matrix")
    scene = write_asset_matrix(folder / "asset")
    style = _style(folder / "style.png")
    before = {p.name: p.read_bytes() for p in scene.parent.rglob("*") if p.is_file()}
    looked = subprocess.run(
        [*CLI, "inspect", str(scene), *OPTIONS, "--json"], capture_output=True, text=True, timeout=300
    )
    assert looked.returncode == 0, looked.stderr
    done = subprocess.run(
        [*CLI, "stylize", str(scene), "--style", str(style), *OPTIONS, "--json", "-o", str(folder / "out")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    after = {p.name: p.read_bytes() for p in scene.parent.rglob("*") if p.is_file()}
    return {
        "scene": scene,
        "inspect": json.loads(looked.stdout),
        "inspect_stderr": looked.stderr,
        "done": done,
        "summary": json.loads(done.stdout) if done.stdout.strip() else {},
        "input_untouched": before == after,
    }


def _objects(matrix) -> dict[str, dict]:
    return {o["prim"]: o for o in matrix["summary"]["objects"]}


def _output(matrix) -> Usd.Stage:
    return Usd.Stage.Open(matrix["summary"]["output_layer"])


def test_every_object_of_every_kind_is_done(matrix):
    assert matrix["done"].returncode == 0, matrix["done"].stderr[-3000:]
    summary = matrix["summary"]
    assert summary["failed"] == []
    objects = _objects(matrix)
    assert all(o["status"] == "ok" for o in objects.values())
    # Nothing of USD's own text (a NodeGraph asked for a shader id made USD warn at every material).
    assert "Warning: in" not in matrix["done"].stderr and "Warning: in" not in matrix["inspect_stderr"]
    missing = {kind: prim for kind, prim in KINDS.items() if prim not in objects}
    assert missing == {}
    assert matrix["input_untouched"]


def test_the_output_validates_as_cleanly_as_the_input(matrix):
    assert new_errors(Usd.Stage.Open(str(matrix["scene"])), _output(matrix)) == []


def test_inspect_said_what_stylize_did_object_for_object(matrix):
    """The same objects; per object the same UV source and primvar, the same inputs left behind per
    mesh and subset, and instancing: textured once, bound on every instance it named."""
    looked = {o["prim"]: o for o in matrix["inspect"]["objects"]}
    done = _objects(matrix)
    assert set(looked) == set(done)
    for prim, row in looked.items():
        result = done[prim]
        assert (row["uv_plan"]["uv"], row["uv_plan"]["primvar"]) == (result["uv"], result["uv_primvar"]), prim
        said = {prim: row["look"]["new_material"]["not_carried"]}
        said |= {s["path"]: s["look"]["new_material"]["not_carried"] for s in row["subsets"] if "look" in s}
        assert said == result["not_carried"], prim
        expected_targets = row["instance_roots"] if row["instanced"] else [prim]
        assert sorted(expected_targets) == result["bind_targets"], prim
    assert matrix["inspect"]["texel_density"] == matrix["summary"]["texel_density"]


def test_a_point_instancer_prototype_is_said_to_be_instanced_and_textured_once(matrix):
    top = KINDS["PointInstancer"]
    row = next(o for o in matrix["inspect"]["objects"] if o["prim"] == top)
    assert row["point_instancers"] == [
        {"instancer": "/Matrix/Pawns", "prototype": "/Matrix/Pawns/Protos/Pawn", "instances": PAWNS}
    ]
    assert [p for p in _objects(matrix) if p.startswith("/Matrix/Pawns/")] == [
        "/Matrix/Pawns/Protos/Pawn/Base",
        "/Matrix/Pawns/Protos/Pawn/Top",
    ]
    # The prototype itself wears the new look, so every point of the instancer shows it.
    out = _output(matrix)
    bound, _ = UsdShade.MaterialBindingAPI(out.GetPrimAtPath(top)).ComputeBoundMaterial()
    assert bound.GetPath().name.startswith("StyleTex_")


def test_the_glass_pawn_tops_sparse_islands_are_repacked_as_inspect_said(matrix):
    top = KINDS["PointInstancer"]
    row = next(o for o in matrix["inspect"]["objects"] if o["prim"] == top)
    assert row["uv_plan"]["layout"] == "repacked" and "under repack_below" in row["uv_plan"]["why"]
    assert row["new_uv"] == {"source": "repacked:st", "primvar": "st_styletex"}
    assert "stylize: repacked:st -> new primvars:st_styletex" in _table(matrix)
    out = _output(matrix)
    mesh = UsdGeom.Mesh(out.GetPrimAtPath(top))
    assert UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st_styletex").HasValue()
    assert _objects(matrix)[top]["texels"]["uv"] == "repacked"


def _table(matrix) -> str:
    shown = subprocess.run(
        [*CLI, "inspect", str(matrix["scene"]), *OPTIONS, "--prim", KINDS["PointInstancer"]],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "400"},
    )
    assert shown.returncode == 0, shown.stderr
    assert "PointInstancer prototype, 8 instance(s) by </Matrix/Pawns>" in shown.stderr
    return shown.stderr


@pytest.mark.parametrize("kind", ["glass (standard_surface)", "glass (open_pbr)", "PointInstancer"])
def test_a_glass_look_is_its_transmission_colour_and_its_transmission_is_said_lost(matrix, kind):
    prim = KINDS[kind]
    stage = Usd.Stage.Open(str(matrix["scene"]))
    old = read_base_color(stage, read_mesh(stage, prim))
    assert "transmission colour" in old.source, old.source
    if kind == "glass (open_pbr)":
        assert old.texture is not None and "tint.png" in old.source
    else:
        expected = np.clip(linear_to_srgb(np.asarray(GLASS_TINT)), 0, 1)
        assert np.allclose(old.corner_colors.reshape(-1, 3), expected, atol=1e-3)
    [phrase] = _objects(matrix)[prim]["not_carried"][prim]
    assert phrase.startswith("transmission") and "no transmission" in phrase
    row = next(o for o in matrix["inspect"]["objects"] if o["prim"] == prim)
    assert row["look"]["color_input"] == "transmission_color"


def test_the_subsurface_look_says_its_subsurface_and_map_are_not_carried(matrix):
    prim = KINDS["subsurface"]
    dropped = _objects(matrix)[prim]["not_carried"][prim]
    assert dropped == [
        "subsurface: 1 (subsurface_color from @./textures/marble.png@): "
        "UsdPreviewSurface has no subsurface scattering",
        "sheen: 0.5: UsdPreviewSurface has no sheen",
    ]
    out = _output(matrix)
    bound, _ = UsdShade.MaterialBindingAPI(out.GetPrimAtPath(prim)).ComputeBoundMaterial()
    surface = bound.ComputeSurfaceSource()[0]
    assert surface.GetShaderId() == "UsdPreviewSurface"


def test_variants_payloads_skins_subsets_and_tiling_come_through(matrix):
    out = _output(matrix)
    objects = _objects(matrix)

    def new_material(prim: str) -> str:
        bound, _ = UsdShade.MaterialBindingAPI(out.GetPrimAtPath(prim)).ComputeBoundMaterial()
        return bound.GetPath().name

    # The model the stage selects (Detailed: a 1.4 box) is the one textured and shown.
    model = KINDS["model variant"]
    assert out.GetPrimAtPath("/Matrix/Model").GetVariantSet("modelVariant").GetVariantSelection() == "Detailed"
    extent = np.ptp(np.asarray(UsdGeom.Mesh(out.GetPrimAtPath(model)).GetPointsAttr().Get()), axis=0)
    assert np.allclose(extent, 1.4) and new_material(model).startswith("StyleTex_")
    assert new_material(KINDS["payload"]).startswith("StyleTex_")  # the payload is loaded and bound
    skinned = out.GetPrimAtPath(KINDS["skinned mesh"])
    assert _skinned(skinned) and new_material(KINDS["skinned mesh"]).startswith("StyleTex_")
    quad = KINDS["geom subsets"]
    for subset in ("Subset1", "Subset2", "Subset3"):
        assert new_material(f"{quad}/{subset}").startswith("StyleTex_")
    assert objects[KINDS["tiling UVs"]]["uv"] == "xatlas"  # repeating UVs share texels: new ones
    assert objects[KINDS["cut-out card, sparse UVs"]]["uv"] == "existing:st"


def _skinned(prim) -> bool:
    from pxr import UsdSkel

    return bool(UsdSkel.BindingAPI(prim).GetSkeletonRel().GetTargets())
