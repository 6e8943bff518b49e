"""The leakage benchmark runs end to end on a tiny scene: a row per field and method, a JSON report,
no false copy in the plain field."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from _farm_scene import write_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_leakage


def test_the_benchmark_counts_copies_per_figure_on_a_tiny_scene(tmp_path, capsys):
    scene = write_scene(tmp_path / "scene" / "boxes.usda", ["Crate", "Chest"])
    report = tmp_path / "report.json"
    # fmt: off
    argv = [
        "--scene", str(scene), "--styles", "stars_dots", "--methods", "pasted,triplanar",
        "--style-size", "128", "--workdir", str(tmp_path / "work"), "--json", str(report),
    ]
    # fmt: on
    assert bench_leakage.main(argv) == 0
    assert "stars_dots" in capsys.readouterr().out
    data = json.loads(report.read_text(encoding="utf-8"))
    rows = {(r["field"], r["method"]): r for r in data["rows"]}
    assert set(rows) == {(f, m) for f in ("planted", "plain") for m in ("pasted", "triplanar")}
    for row in rows.values():
        assert set(row["copies"]) == {"yellow star", "green star"}
        assert set(row["per_object"]) == {"/World/Crate", "/World/Chest"}
    assert all(rows[("plain", m)]["total"] == 0 for m in ("pasted", "triplanar"))  # no false copies
