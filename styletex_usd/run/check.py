"""``stylize --check``: whether a scene's outputs are up to date, computing and writing nothing.

The run is prepared as ``stylize`` prepares it, short of encoding styles and touching the output
folder (``prepare_run(check=True)``); then every object gets the decision a real run would make
(``resume.decide``, the cache looked at but not marked used), and the output layer on disk is
compared with the one those results give, through the results digest every layer records. A folder
that does not exist yet is simply out of date.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..results import ObjectResult, results_digest
from .options import StylizeOptions
from .prepared import PreparedRun, prepare_run
from .reporting import Reporter, SilentReporter
from .resume import Decision, decide


@dataclass
class ObjectCheck:
    prim: str
    reason: str  # as a real run would give it ("reused": up to date)
    changed: list[str] = field(default_factory=list)

    @property
    def up_to_date(self) -> bool:
        return self.reason == "reused"


@dataclass
class CheckSummary:
    output_layer: str
    guidance: str
    objects: list[ObjectCheck]
    layer: str  # "up to date", "missing", or "stale" (written from other results)
    unreadable: list[tuple[str, str]] = field(default_factory=list)  # meshes the scan refused: (prim, error)
    seconds: float = 0.0

    @property
    def stale(self) -> list[ObjectCheck]:
        return [o for o in self.objects if not o.up_to_date]

    @property
    def up_to_date(self) -> bool:
        return not self.stale and self.layer == "up to date"

    def to_json(self) -> dict[str, Any]:
        from .. import __version__

        return {
            "check": True,
            "version": __version__,
            "up_to_date": self.up_to_date,
            "output_layer": self.output_layer,
            "layer": self.layer,
            "guidance": self.guidance,
            "objects": [
                {"prim": o.prim, "up_to_date": o.up_to_date, "reason": o.reason, "changed": o.changed}
                for o in sorted(self.objects, key=lambda o: o.prim)
            ],
            "stale": sorted(o.prim for o in self.stale),
            "unreadable": [{"prim": p, "error": e} for p, e in sorted(self.unreadable)],
        }


def check(options: StylizeOptions, reporter: Reporter | None = None) -> CheckSummary:
    """What ``stylize`` with these options would compute, and why; nothing is computed or written."""
    reporter = reporter or SilentReporter()
    run = prepare_run(options, reporter, check=True)
    decisions = [decide(run, mesh, cache="peek") for mesh in run.objects]
    return CheckSummary(
        output_layer=str(run.layer_path.absolute()),
        guidance=run.load_guidance().name,
        objects=[ObjectCheck(m.prim_path, d.reason, d.changed) for m, d in zip(run.objects, decisions, strict=True)],
        layer=layer_state(run, decisions),
        unreadable=list(run.invalid),
    )


def layer_state(run: PreparedRun, decisions: list[Decision]) -> str:
    """Whether the output layer on disk is the one this run would write: "up to date", "missing",
    or "stale". Only a layer over up-to-date results can be up to date."""
    from pxr import Sdf

    from ..scene.variants import stage_selections

    path = Path(run.layer_path)
    if not path.is_file():
        return "missing"
    layer = Sdf.Layer.FindOrOpen(str(path))
    record = (layer.customLayerData.get("styletex") or {}) if layer is not None else {}
    recorded = record.get("results")
    if recorded is None or any(d.computes for d in decisions):
        return "stale"
    if list(record.get("variants", [])) != [s.spelled() for s in stage_selections(run.stage())]:
        return "stale"  # the same objects under other --variant selections
    expected = [
        ObjectResult(prim=m.prim_path, name=m.name, key=d.key, status="ok", material=run.materials[m.prim_path])
        for m, d in zip(run.objects, decisions, strict=True)
    ]
    expected += [ObjectResult(prim=p, name="", key="", status="failed") for p, _ in run.invalid]
    if recorded != results_digest(expected):
        return "stale"
    # The same results may still give another layer: the input was moved or copied (the layer's
    # path to it), the folder was (its paths to the textures), another version wrote it.
    if any(d.earlier is None for d in decisions):  # restored from the cache: its files are not here yet
        return "up to date"
    return "up to date" if _layer_text(path) == _expected_text(run, decisions) else "stale"


def _layer_text(path: Path) -> str:
    from pxr import Sdf

    if path.suffix == ".usda":
        return path.read_text(encoding="utf-8")
    layer = Sdf.Layer.OpenAsAnonymous(str(path))
    return layer.ExportToString() if layer is not None else ""


def _expected_text(run: PreparedRun, decisions: list[Decision]) -> str:
    """The layer a run would write now, from the results it would reuse (every one up to date)."""
    from dataclasses import replace

    from ..scene.write_layer import LayerInfo, output_layer_text

    results = [
        replace(d.earlier, material=run.materials[m.prim_path]) for m, d in zip(run.objects, decisions, strict=True)
    ]
    results += [ObjectResult(prim=p, name="", key="", status="failed", error=e) for p, e in run.invalid]
    info = LayerInfo(guidance=run.load_guidance().name, preset=run.config.name)
    return output_layer_text(run.stage(), run.options.scene, run.layer_path, results, info=info)
