"""Validate a stage with usd-core's UsdValidation (the successor of usdchecker / ComplianceChecker).

The wheel has no ``usdchecker`` script, and ``UsdUtils.ComplianceChecker`` is gone from 26.8 on, so
the validators are run directly. What matters for the tool is not that a scene is clean (real
scenes rarely are) but that the output layer adds no error the input did not already have:
``new_errors(input_stage, output_stage)`` compares problems by validator, error name and site
(prim/property path), never by message text, which quotes root-layer identifiers that differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True, order=True)
class Problem:
    identifier: str  # "<validator>.<error name>", e.g. usdGeomValidators:StageMetadataChecker.MissingUpAxisMetadata
    sites: tuple[str, ...]  # prim / property paths (or layer file names) the problem is about
    message: str
    severity: str  # "Error" | "Warn" | "Info"

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        return self.identifier, self.sites

    def __str__(self) -> str:
        where = ", ".join(f"<{s}>" for s in self.sites) or "stage"
        return f"{self.identifier} at {where}: {self.message}"


def validation_problems(stage, *, errors_only: bool = True) -> list[Problem]:
    """Every problem the registered validators report on ``stage``, sorted."""
    from pxr import UsdValidation

    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    problems = []
    for error in context.Validate(stage):
        severity = str(error.GetType()).rsplit(".", 1)[-1]  # "...ValidationErrorType.Error" -> "Error"
        if errors_only and error.GetType() != UsdValidation.ValidationErrorType.Error:
            continue
        problems.append(
            Problem(
                error.GetIdentifier(), tuple(sorted(_site(s) for s in error.GetSites())), error.GetMessage(), severity
            )
        )
    return sorted(problems)


def validate_stage(stage) -> list[str]:
    """Error-level problems as one line each."""
    return [str(p) for p in validation_problems(stage)]


def new_errors(input_stage, output_stage) -> list[str]:
    """Errors on ``output_stage`` that ``input_stage`` does not also have. A new material that edits
    an old one (``material_edit``) carries the old one's inputs as they were, problems included: a
    problem at a site inside it counts as the old material's at the same site under the old path."""
    before = {p.key for p in validation_problems(input_stage)}
    return [
        str(p)
        for p in validation_problems(output_stage)
        if p.key not in before and (p.identifier, _as_source_sites(output_stage, p.sites)) not in before
    ]


def _as_source_sites(stage, sites: tuple[str, ...]) -> tuple[str, ...]:
    from pxr import Sdf

    out = []
    for site in sites:
        path = Sdf.Path(site) if site.startswith("/") and Sdf.Path.IsValidPathString(site) else None
        prim_path = path.GetPrimPath() if path is not None else None  # a layer's file name is no path
        while prim_path is not None and prim_path.pathElementCount > 0:
            prim = stage.GetPrimAtPath(prim_path)
            source = prim.GetCustomDataByKey("styletex:sourceMaterial") if prim else None
            if source:
                site = str(path.ReplacePrefix(prim_path, Sdf.Path(source)))
                break
            prim_path = prim_path.GetParentPath()
        out.append(site)
    return tuple(sorted(out))


def _site(site) -> str:
    if site.IsPrim():
        return str(site.GetPrim().GetPath())
    if site.IsProperty():
        return str(site.GetProperty().GetPath())
    layer = site.GetLayer()
    return Path(layer.realPath or layer.identifier).name if layer else ""
