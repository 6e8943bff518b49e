"""``bench_quality.py --assets`` runs end to end: a table per asset scene, a JSON report whose
features, colours and cut-out numbers are in range, and a picture per scene and style."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_quality


@pytest.mark.slow
def test_the_asset_bench_measures_pasted_on_the_asset_scenes(tmp_path, capsys):
    report, pictures = tmp_path / "report.json", tmp_path / "pictures"
    # fmt: off
    argv = [
        "--assets", "--styles", "dots", "--methods", "pasted", "--resolution", "64", "--style-size", "128",
        "--views", "1", "--view-size", "48", "--supersample", "1", "--picture-size", "32",
        "--workdir", str(tmp_path / "work"), "--json", str(report), "--pictures", str(pictures),
    ]
    # fmt: on
    assert bench_quality.main(argv) == 0
    out = capsys.readouterr().out
    assert "character: features" in out and "blocks: features" in out
    data = json.loads(report.read_text(encoding="utf-8"))["assets"]
    assert set(data) == {"character", "blocks"}
    (head,) = data["character"]
    assert head["objects"] == 1 and -1.0 <= head["face_structure"] <= 1.0
    assert head["face_agreement"] == head["agreement"]  # one object: the median is the face
    (blocks,) = data["blocks"]
    assert blocks["objects"] == 15 and not blocks["failed"]
    assert 0.0 <= blocks["agreement"] <= 1.0 and 0.0 <= blocks["hue_kept"] <= 1.0
    assert math.isfinite(blocks["colour_rank"])
    # The pasted style has no alpha: each card shows whole, its IoU the share its old look showed.
    assert set(blocks["cutout_iou"]) == {"/World/Fern", "/World/Flower"}
    assert all(0.0 < v < 0.6 for v in blocks["cutout_iou"].values())
    assert blocks["per_object"]["/World/Quartz"]["agreement"] is None  # a near-flat look: no feature point
    assert sorted(p.name for p in pictures.iterdir()) == ["assets-blocks-dots.png", "assets-character-dots.png"]


def test_a_run_whose_material_still_reads_the_old_alpha_keeps_the_silhouette(tmp_path):
    from pxr import Sdf, Usd, UsdGeom

    from benchmarks.evaluate.asset_scenes import write_blocks
    from benchmarks.evaluate.methods import scene_meshes

    scene = write_blocks(tmp_path / "blocks")
    file, varname, values = bench_quality._opacity_texture(Usd.Stage.Open(str(scene)), "/World/Fern")
    assert Path(file).name == "fern.png" and varname == "st" and len(values) == 4
    assert bench_quality._opacity_texture(Usd.Stage.Open(str(scene)), "/World/Gold") is None
    looks = bench_quality.AssetLooks(scene, [m for m in scene_meshes(scene) if m.name == "Fern"])
    run = tmp_path / "run"
    texture = run / "objects" / "World__Fern" / "basecolor.png"
    assert not looks.keeps_old_opacity(texture, "/World/Fern")  # no output layer: a reference method
    texture.parent.mkdir(parents=True)
    layer = Sdf.Layer.CreateNew(str(run / "blocks.styletex.usda"))
    layer.subLayerPaths.append(str(scene))
    layer.Save()
    assert looks.keeps_old_opacity(texture, "/World/Fern")  # the old material as it was
    stage = Usd.Stage.Open(layer)
    primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/Fern")).GetPrimvar("st")
    primvar.Set([(0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)])  # the old texture through other st
    layer.Save()
    assert not looks.keeps_old_opacity(texture, "/World/Fern")
