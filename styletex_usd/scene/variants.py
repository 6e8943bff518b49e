"""Variant selections given on the command line (``--variant SET=NAME``, ``--variant PRIM:SET=NAME``).

A studio asset carries model, shading and LOD variant sets; the stage's own selections pick one of
each, and the user may want another. The input is never modified: the selections are authored in
the stage's session layer (the strongest layer of a stage, which USD gives every opened stage and
which is never saved), so the stage composes as if the asset had been published with them. The
output layer authors the same selections as ``over``s on the same prims (``author_selections``): the
output is the root layer over the sublayered input, so its opinions are stronger than any the input
holds (on the prim, in a sublayer, or through a reference), and opening it shows the model the
textures were made for.

``SET=NAME`` selects NAME on every prim that has the set; ``PRIM:SET=NAME`` on that prim only, and a
prim's own selection wins over a ``SET=NAME`` for every prim. A variant set that only exists inside
another variant (an LOD set in the detailed model) appears once that variant is selected: the
selections are applied until none finds a new prim, so the order they are given in does not matter.
Prims inside instances are not edited (their prototypes are shared: select the variant where the
instance itself is, or on the instanced asset).

Objects' content keys need nothing more: every key is made from what the stage composes (mesh,
UVs, old look), so another selection redoes exactly the objects whose composed content it changes.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError, UsageError

#: Rounds of applying the selections before giving up (a selection revealing a set, which reveals
#: another...): far more than any asset nests.
_MAX_ROUNDS = 64
#: Prims named in the error that lists a scene's variant sets, before "and N more".
_LISTED = 5


@dataclass(frozen=True)
class VariantRequest:
    """One ``--variant`` value: ``prim`` None for every prim that has the set."""

    text: str
    set: str
    name: str
    prim: str | None = None


@dataclass(frozen=True, order=True)
class Selection:
    """A selection authored on one prim: what the run composes and the output layer authors."""

    prim: str
    set: str
    name: str

    def to_json(self) -> dict[str, str]:
        return {"prim": self.prim, "set": self.set, "name": self.name}

    def spelled(self) -> str:
        """As ``--variant PRIM:SET=NAME`` spells it."""
        return f"{self.prim}:{self.set}={self.name}"


def parse_variant(value: str) -> VariantRequest:
    """``SET=NAME`` or ``PRIM:SET=NAME`` (PRIM an absolute prim path, e.g. /World/Chair)."""
    from pxr import Sdf

    left, sep, name = value.partition("=")
    prim, colon, set_name = left.rpartition(":") if left.startswith("/") else ("", "", left)
    usage = (
        f"--variant {value}: give SET=NAME (every prim with that variant set) or PRIM:SET=NAME (one prim), "
        "e.g. --variant model=detailed or --variant /World/Chair:model=detailed"
    )
    if not sep or not name.strip() or not set_name.strip() or (left.startswith("/") and not colon):
        raise UsageError(usage + ".")
    if prim and not (Sdf.Path.IsValidPathString(prim) and Sdf.Path(prim).IsAbsoluteRootOrPrimPath()):
        raise UsageError(f"{usage}; '{prim}' is not a prim path.")
    return VariantRequest(value, set_name.strip(), name.strip(), prim or None)


def parse_variants(values) -> list[VariantRequest]:
    """Every ``--variant`` value parsed; two different names for one set (on one prim, or on every
    prim) are refused, as neither could be said to win."""
    requests = [parse_variant(v) for v in values or ()]
    seen: dict[tuple[str | None, str], VariantRequest] = {}
    for request in requests:
        earlier = seen.setdefault((request.prim, request.set), request)
        if earlier.name != request.name:
            raise UsageError(
                f"--variant {earlier.text} and --variant {request.text} select two variants of one set; give one."
            )
    return requests


def apply_variants(stage, values, scene: str = "") -> list[Selection]:
    """Author ``values`` (``--variant`` strings) in ``stage``'s session layer and return the
    selections made, sorted. InputError (one line, listing the variant sets there are) for a set or
    name the scene does not have. ``scene`` names the file in those errors."""
    requests = parse_variants(values)
    if not requests:
        return []
    from pxr import Sdf

    session = stage.GetSessionLayer()
    own = {(r.prim, r.set) for r in requests if r.prim is not None}  # a prim's own request wins
    made: dict[tuple[str, str], str] = {}
    matched: set[VariantRequest] = set()
    for _ in range(_MAX_ROUNDS):
        new = False
        for request in requests:
            targets = _targets(stage, request)  # as the selections made so far compose
            matched.update([request] if targets else [])
            fresh = []
            for prim in targets:
                key = (str(prim.GetPath()), request.set)
                if key not in made and not (request.prim is None and key in own):
                    _check_name(prim, request)
                    fresh.append(key[0])
            with Sdf.ChangeBlock():  # one recomposition for all of them
                for path in fresh:
                    Sdf.CreatePrimInLayer(session, path).variantSelections[request.set] = request.name
                    made[(path, request.set)] = request.name
            new = new or bool(fresh)
        if not new:
            break
    for request in requests:
        if request not in matched:
            raise _no_such_set(stage, request, scene)
    return _kept(stage, session, made)


def _targets(stage, request: VariantRequest) -> list:
    """The prims ``request`` selects on, as the stage composes now (none yet: an empty list)."""
    if request.prim is not None:
        prim = stage.GetPrimAtPath(request.prim)
        if not prim:
            return []
        if prim.IsInstanceProxy():
            raise InputError(
                f"--variant {request.text}: <prim {request.prim}> is inside an instance, whose prototype is "
                "shared and cannot be edited; select the variant on the instance's own prim or in its asset."
            )
        return [prim] if prim.GetVariantSets().HasVariantSet(request.set) else []
    return [p for p in stage.Traverse() if p.HasVariantSets() and p.GetVariantSets().HasVariantSet(request.set)]


def _check_name(prim, request: VariantRequest) -> None:
    names = prim.GetVariantSets().GetVariantSet(request.set).GetVariantNames()
    if request.name not in names:
        listed = ", ".join(f"'{n}'" for n in names) or "no names"
        raise InputError(
            f"--variant {request.text}: <prim {prim.GetPath()}> has variant set '{request.set}' with names "
            f"{listed}; no '{request.name}'"
        )


def _no_such_set(stage, request: VariantRequest, scene: str) -> InputError:
    where = f"@{scene}@" if scene else "the scene"
    if request.prim is not None:
        prim = stage.GetPrimAtPath(request.prim)
        if not prim:
            return InputError(
                f"--variant {request.text}: <prim {request.prim}> is not in {where}; give a prim path as "
                "`styletex-usd inspect` lists them."
            )
        sets = describe_sets(prim)
        has = f"its variant sets: {sets}" if sets else "it has no variant sets"
        return InputError(f"--variant {request.text}: <prim {request.prim}> has no variant set '{request.set}'; {has}")
    from pxr import Usd

    inside = next(
        (
            p
            for p in stage.Traverse(Usd.TraverseInstanceProxies())
            if p.IsInstanceProxy() and p.HasVariantSets() and p.GetVariantSets().HasVariantSet(request.set)
        ),
        None,
    )
    if inside is not None:
        return InputError(
            f"--variant {request.text}: the variant set '{request.set}' is only on prims inside instances (e.g. "
            f"<prim {inside.GetPath()}>), whose prototype is shared and cannot be edited; select the variant in "
            "the instanced asset, or on a prim that is not instanceable."
        )
    prims = [p for p in stage.Traverse() if p.HasVariantSets()]
    if not prims:
        return InputError(f"--variant {request.text}: {where} has no variant sets")
    listed = "; ".join(f"<prim {p.GetPath()}> {describe_sets(p)}" for p in prims[:_LISTED])
    more = f"; and {len(prims) - _LISTED} more prims" if len(prims) > _LISTED else ""
    return InputError(
        f"--variant {request.text}: no prim of {where} has a variant set '{request.set}'; "
        f"the variant sets are: {listed}{more}"
    )


def describe_sets(prim) -> str:
    """``model (proxy, detailed), shading (matte, glossy)``: a prim's variant sets and their names."""
    sets = prim.GetVariantSets()
    return ", ".join(
        f"{name} ({', '.join(sets.GetVariantSet(name).GetVariantNames()) or 'no names'})" for name in sets.GetNames()
    )


def _kept(stage, session, made: dict[tuple[str, str], str]) -> list[Selection]:
    """The selections on prims the stage still composes: one made early on a prim that a later
    selection took away changes nothing, so it is dropped (from the session layer too), and the
    output layer holds no over for a prim that does not exist."""
    from pxr import Sdf

    kept = {key: name for key, name in made.items() if _composed(stage, key[0])}
    if len(kept) != len(made):
        with Sdf.ChangeBlock():
            session.Clear()
            for (path, set_name), name in kept.items():
                Sdf.CreatePrimInLayer(session, path).variantSelections[set_name] = name
    return sorted(Selection(path, set_name, name) for (path, set_name), name in kept.items())


def _composed(stage, path: str) -> bool:
    prim = stage.GetPrimAtPath(path)
    return bool(prim) and prim.IsDefined()


def stage_selections(stage) -> list[Selection]:
    """The selections ``apply_variants`` authored on ``stage`` (its session layer's), sorted: what
    the output layer authors and the run's summary records."""
    found: list[Selection] = []

    def visit(path) -> None:
        spec = stage.GetSessionLayer().GetPrimAtPath(path) if path.IsPrimPath() else None
        if spec is None:
            return
        found.extend(Selection(str(path), s, n) for s, n in spec.variantSelections.items())

    stage.GetSessionLayer().Traverse(stage.GetSessionLayer().pseudoRoot.path, visit)
    return sorted(found)


def author_selections(layer, selections: list[Selection]) -> None:
    """The selections as ``over``s with variant selections in ``layer`` (the output layer)."""
    from pxr import Sdf

    for selection in sorted(selections):
        spec = Sdf.CreatePrimInLayer(layer, selection.prim)
        spec.variantSelections[selection.set] = selection.name


def variant_sets(stage) -> list[dict]:
    """Every prim's variant sets with their names and the selection it composes with (``inspect``)."""
    rows = []
    for prim in stage.Traverse():
        if not prim.HasVariantSets():
            continue
        sets = prim.GetVariantSets()
        for name in sets.GetNames():
            variant_set = sets.GetVariantSet(name)
            rows.append(
                {
                    "prim": str(prim.GetPath()),
                    "set": name,
                    "names": list(variant_set.GetVariantNames()),
                    "selection": variant_set.GetVariantSelection() or None,
                }
            )
    return rows
