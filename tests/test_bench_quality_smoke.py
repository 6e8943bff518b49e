"""The quality benchmark runs end to end on a tiny scene: a table of finite numbers, a JSON report
and a picture per style."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from _farm_scene import write_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_quality


def test_the_benchmark_measures_pasted_and_triplanar_on_a_tiny_scene(tmp_path, capsys):
    scene = write_scene(tmp_path / "scene" / "boxes.usda", ["Crate", "Chest"])  # one with UVs, one without
    report, pictures = tmp_path / "report.json", tmp_path / "pictures"
    # fmt: off
    argv = [
        "--scene", str(scene), "--styles", "dots", "--methods", "pasted,triplanar",
        "--views", "2", "--view-size", "64", "--supersample", "1", "--style-size", "128",
        "--resolution", "64", "--picture-size", "48",
        "--workdir", str(tmp_path / "work"), "--json", str(report), "--pictures", str(pictures),
    ]
    # fmt: on
    assert bench_quality.main(argv) == 0
    table = capsys.readouterr().out
    assert "pasted" in table and "triplanar" in table
    rows = json.loads(report.read_text(encoding="utf-8"))["rows"]
    assert [(r["style"], r["method"]) for r in rows] == [("dots", "pasted"), ("dots", "triplanar")]
    for row in rows:
        assert row["objects"] == 2 and not row["failed"]
        for measure in bench_quality.MEASURES:
            assert math.isfinite(row[measure]) and row[measure] >= 0.0, (row["method"], measure)
    # The style pasted through the boxes' UVs is cut at every edge of a face.
    assert rows[0]["seam"] > 0.0
    # The painted-scale table: the painting's own row, the projection's, one per method.
    painted = json.loads(report.read_text(encoding="utf-8"))["painted"]
    assert [r["method"] for r in painted] == ["painting", "projection", "pasted", "triplanar"]
    for row in painted:
        assert 0.0 < row["scene"]["evenness"] <= 1.0 and math.isfinite(row["reuse_max"]), row["method"]
    assert "painted-scale measures" in table and "structure" in table
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(str(pictures / "dots.png"))
    assert image is not None
    spec = image.spec()
    image.close()
    assert spec.width > 4 * 48 and spec.height > 2 * 48
