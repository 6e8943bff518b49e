"""The StyleTexAPI codeless schema: run-time registration and inherited attribute lookup.

USD builds its schema registry once, at the first stage or schema query of the process, so the
plugin must be registered before that; every module of ``styletex_usd.scene`` that opens or reads
stages calls :func:`register_schema` on import. Reading does not depend on it: the attributes are
looked up by name, so they work when authored without the API applied (or when some other code
built the registry first), and they are inherited down namespace, the nearest ancestor winning.
"""

from __future__ import annotations

from ..paths import SCHEMAS_DIR

API_NAME = "StyleTexAPI"
PROMPT = "styletex:prompt"
STYLE = "styletex:style"
STYLE_CONTENT = "styletex:styleContent"
SKIP = "styletex:skip"

_registered: bool | None = None


def register_schema() -> bool:
    """Register ``schemas/StyleTexAPI`` with USD's plugin registry (idempotent).

    Returns whether ``StyleTexAPI`` is usable from ``Usd.SchemaRegistry`` (``prim.ApplyAPI``). False
    means the registry was built before registration; attribute reading still works.
    """
    global _registered
    if _registered is not None:
        return _registered
    from pxr import Plug, Usd

    plug_dir = SCHEMAS_DIR / API_NAME
    if (plug_dir / "plugInfo.json").is_file():
        Plug.Registry().RegisterPlugins(str(plug_dir))
    _registered = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(API_NAME) is not None
    return _registered


def inherited_attribute(prim, name: str, time=None):
    """The nearest authored ``name`` attribute on ``prim`` or an ancestor, as (attribute, value).

    Returns (None, None) when none authors a value. Fallback values of the applied schema (e.g.
    ``skip = false``) do not count as authored, so an ancestor's value is not masked by them.
    """
    from pxr import Usd

    time = Usd.TimeCode.Default() if time is None else time
    current = prim
    while current and not current.IsPseudoRoot():
        attr = current.GetAttribute(name)
        if attr and attr.HasAuthoredValue():
            return attr, attr.Get(time)
        current = current.GetParent()
    return None, None


class InheritedLookup:
    """:func:`inherited_attribute` for many prims of one stage, remembering every prim's answer.

    Meshes of a scene share most of their ancestors, so each prim is asked once for all its
    authored ``styletex:`` properties, and its resolved set (its own values over its parent's) is
    kept: a mesh then costs one USD call and a dictionary lookup, whatever the names asked.
    """

    def __init__(self, time=None) -> None:
        from pxr import Usd

        self.time = Usd.TimeCode.Default() if time is None else time
        self._resolved: dict[object, dict[str, tuple[object, object]]] = {}

    def get(self, prim, name: str):
        """(attribute, value) of the nearest authored ``name`` on ``prim`` or an ancestor, else
        (None, None)."""
        return self._resolve(prim).get(name, (None, None))

    def _resolve(self, prim) -> dict[str, tuple[object, object]]:
        path = prim.GetPath()
        resolved = self._resolved.get(path)
        if resolved is not None:
            return resolved
        parent = prim.GetParent()
        inherited = self._resolve(parent) if parent and not parent.IsPseudoRoot() else {}
        own = [
            prop
            for prop in prim.GetAuthoredPropertiesInNamespace("styletex")
            if getattr(prop, "HasAuthoredValue", None) and prop.HasAuthoredValue()
        ]
        if own:
            resolved = dict(inherited)
            resolved.update({prop.GetName(): (prop, prop.Get(self.time)) for prop in own})
        else:
            resolved = inherited  # shared with the parent; never mutated
        self._resolved[path] = resolved
        return resolved
