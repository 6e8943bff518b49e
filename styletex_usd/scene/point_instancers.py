"""Meshes a PointInstancer shows many times: a prototype's mesh is one prim, textured once, and every
point of the instancer that names the prototype shows that texture (``inspect`` says how many).

A prototype is any prim a PointInstancer's ``prototypes`` relationship targets (wherever it lies);
a mesh at or under it is shown once per entry of ``protoIndices`` naming it, less the
``invisibleIds`` at the time asked for. Instancers inside instances are read through their instance
proxies, so a mesh reached through an instanceable prototype counts the instancers of every instance
that shows it. numpy-free: ``inspect`` uses it.
"""

from __future__ import annotations

from collections import Counter

from pxr import Sdf, Usd, UsdGeom


def prototype_uses(stage, time_code) -> dict[str, list[dict]]:
    """Per prototype path: ``{"instancer", "prototype", "instances"}`` for every PointInstancer of
    ``stage`` that targets it."""
    uses: dict[str, list[dict]] = {}
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    for prim in Usd.PrimRange.Stage(stage, predicate):
        if not prim.IsA(UsdGeom.PointInstancer):
            continue
        instancer = UsdGeom.PointInstancer(prim)
        targets = instancer.GetPrototypesRel().GetForwardedTargets()
        indices = instancer.GetProtoIndicesAttr().Get(time_code) or []
        ids = instancer.GetIdsAttr().Get(time_code)
        hidden = set(instancer.GetInvisibleIdsAttr().Get(time_code) or [])
        shown = Counter(
            int(index)
            for n, index in enumerate(indices)
            if not hidden or (ids[n] if ids is not None and n < len(ids) else n) not in hidden
        )
        for number, target in enumerate(targets):
            use = {"instancer": str(prim.GetPath()), "prototype": str(target), "instances": shown.get(number, 0)}
            uses.setdefault(str(target), []).append(use)
    return uses


def point_instancing(uses: dict[str, list[dict]], paths: list[str]) -> list[dict]:
    """The instancers (``prototype_uses``) that show a mesh seen at any of ``paths`` (its prim and,
    for an instanced mesh, its instance roots), each once."""
    found: dict[tuple[str, str], dict] = {}
    for path in paths:
        for prefix in Sdf.Path(path).GetPrefixes():
            for use in uses.get(str(prefix), []):
                found.setdefault((use["instancer"], use["prototype"]), use)
    return [found[key] for key in sorted(found)]


def add_to_report(report: dict, stage, time_code) -> None:
    """``inspect``'s --json with each object's ``point_instancers`` (``point_instancing``; empty
    for a mesh no PointInstancer shows)."""
    uses = prototype_uses(stage, time_code)
    for row in report["objects"]:
        # Most scenes have no PointInstancer: then no mesh's prefixes need looking up.
        paths = [row["prim"], *row.get("instance_roots", [])]
        row["point_instancers"] = point_instancing(uses, paths) if uses else []


def label(uses: list[dict]) -> str:
    """The table's lines: ``PointInstancer prototype, 8 instance(s) by </Board/Pawns>``."""
    return "\n".join(f"PointInstancer prototype, {u['instances']} instance(s) by <{u['instancer']}>" for u in uses)
