"""The new look of instanced meshes, authored so that every instance shows it and stays instanced.

A prototype cannot be edited, and an opinion on a mesh inside an instance is ignored, so the look
travels in a composition arc instead. For every prototype holding a textured mesh the output layer
gets a **class prim** ``<scope>/StyleTexInstances/StyleTex_<first instance>`` (``<scope>`` is the
default prim when the Looks scope is under it, else the root) that holds, at the meshes' paths
relative to the instance root:

- the Material ``StyleTexLooks/StyleTex_<slug>`` (it ends up in the prototype: a binding inside a
  prototype can only target a prim inside it);
- the binding of that material **on the mesh itself** and on its ``materialBind`` subsets (so that
  importers which ignore ancestor bindings, as Blender's does, show what Hydra shows);
- new faceVarying UVs (``primvars:st``) where the mesh had none usable (xatlas).

Every instance of the prototype gets the same ``prepend inherits = </.../StyleTex_...>``, so they
keep sharing one prototype (the instance count and the prototype count of the composed stage are
unchanged; a class in the root layer stack is USD's own way to edit all instances at once). Why an
inherit and not a reference to a separate layer: an arc's strength follows LIVRPS, and a reference
is weaker than the inherits and variants an asset may already carry (a PointInstancer's prototypes
that inherit their source prims bind those prims' subsets through the inherit, as in
``tests/_instanced_scene.py``); an inherit prepended in the strongest layer is the strongest arc of
the instance after its local opinions, which never reach inside an instance. It also keeps the
output one layer.

Nested instancing (an instance inside a prototype) is reached one level at a time: the inner
instance's inherit is authored inside the class of the prototype around it, which the outer
instances inherit. Some inner instances already receive the inherit from the root layer through a
class arc of the scene (an inherit of, or an internal reference to, a prim we edit); adding it a
second time would give them other arcs than their peers and split their prototype. So the plan is
composed and checked, shallowest instances first: every class marks itself with
``customData["styletex"]["instanceClasses"][<name>]``, and an instance gets a new arc only where the
composed stage does not show that mark yet.

Instance prims that a run did not select (``--exclude``, ``styletex:skip`` on an instance) get no
inherit and so keep the old look; USD then gives them a prototype of their own.

Everything is deterministic: class names come from the namespace path of each prototype's first
instance (sorted), never from USD's ``/__Prototype_N`` numbering, which changes between openings.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import OutputError
from ..results import ObjectResult
from .stage_io import captured_usd_diagnostics

CLASSES_NAME = "StyleTexInstances"
LOOKS_NAME = "StyleTexLooks"
MARK = "styletex"  # customData dictionary on every class
MARK_KEY = "instanceClasses"
_MAX_SWEEPS = 64  # nesting levels times passes; real scenes need two or three


def innermost_instance(prim):
    """The nearest ancestor of ``prim`` that is an instance (for an instance proxy), else None."""
    current = prim.GetParent()
    while current and not current.IsPseudoRoot():
        if current.IsInstance():
            return current
        current = current.GetParent()
    return None


def instance_material_path(stage, prim_path: str, material_name: str) -> str | None:
    """The material of an instanced mesh as seen through its own instance, or None when the prim
    at ``prim_path`` is not inside an instance."""
    prim = stage.GetPrimAtPath(prim_path)
    if not prim or not prim.IsInstanceProxy():
        return None
    root = innermost_instance(prim)
    return str(root.GetPath().AppendChild(LOOKS_NAME).AppendChild(material_name))


def is_instanced(stage, prim_path: str) -> bool:
    prim = stage.GetPrimAtPath(prim_path)
    return bool(prim) and prim.IsInstanceProxy()


def classes_scope_path(looks_scope: str) -> str:
    """The scope holding the classes: beside the Looks scope the plain materials go in."""
    from pxr import Sdf

    return str(Sdf.Path(looks_scope).GetParentPath().AppendChild(CLASSES_NAME))


@dataclass
class _Prototype:
    key: str  # the prototype's path on the input stage (only meaningful while it is open)
    name: str  # the class's prim name and mark
    looks: list[tuple[str, ObjectResult]] = field(default_factory=list)  # (mesh path under the class, result)
    nested: dict[str, str] = field(default_factory=dict)  # inner instance path under the class -> prototype key


@dataclass
class InstancingPlan:
    scope: str  # the classes' scope
    layer: object  # an anonymous Sdf.Layer holding the classes and the instances' inherits
    instances: dict[str, str]  # instance prim path outside any prototype -> class path


def plan_instancing(stage, results: list[ObjectResult], *, scope: str, author_look, class_name) -> InstancingPlan:
    """Author every instanced result's look into classes and decide which instance prims inherit
    them (see the module docstring), on an anonymous layer over the input.

    ``author_look(stage, mesh_path, material_path, source_prim, result)`` authors one mesh's
    material, bindings and UVs (the writer's own routine); ``class_name(path)`` makes a valid,
    stable prim name from an instance path.
    """
    from pxr import Sdf, Usd

    names = _prototype_names(stage, class_name)
    prototypes: dict[str, _Prototype] = {}
    required: dict[str, str] = {}  # instance prim path (namespace) -> prototype key
    for result in sorted(results, key=lambda r: r.prim):
        mesh = stage.GetPrimAtPath(result.prim)
        root = innermost_instance(mesh)
        key = str(root.GetPrototype().GetPath())
        proto = prototypes.setdefault(key, _Prototype(key, names.get(key) or class_name(str(root.GetPath()))))
        proto.looks.append((str(mesh.GetPath().MakeRelativePath(root.GetPath())), result))
        for target in sorted(set(result.bind_targets)):
            prim = stage.GetPrimAtPath(target)
            if not prim or not prim.IsInstance() or str(prim.GetPrototype().GetPath()) != key:
                raise OutputError(
                    f"<{result.prim}>: its result names <{target}> as an instance of its prototype, which "
                    "it is not in this scene; rerun with --force to recompute its bind targets."
                )
            required[target] = key

    layer = Sdf.Layer.CreateAnonymous("styletex-instancing.usda")
    layer.subLayerPaths.append(stage.GetRootLayer().identifier)
    with captured_usd_diagnostics():  # what USD says of the input was said when it was opened
        composed = Usd.Stage.Open(layer, Usd.Stage.LoadAll)  # recomposes as the layer changes

    def class_path(proto: _Prototype) -> Sdf.Path:
        return Sdf.Path(scope).AppendChild(proto.name)

    def define_class(proto: _Prototype) -> None:
        spec = Sdf.CreatePrimInLayer(layer, class_path(proto))
        spec.specifier = Sdf.SpecifierClass
        spec.customData = {MARK: {MARK_KEY: {proto.name: True}}}
        layer.GetPrimAtPath(scope).specifier = Sdf.SpecifierClass

    for proto in sorted(prototypes.values(), key=lambda p: p.name):
        define_class(proto)
        for relative, result in proto.looks:
            material_path = class_path(proto).AppendChild(LOOKS_NAME).AppendChild(class_name(result.prim))
            mesh_path = str(class_path(proto).AppendPath(relative))
            author_look(composed, mesh_path, str(material_path), stage.GetPrimAtPath(result.prim), result)

    instances: dict[str, str] = {}
    depths = {path: _depth(stage.GetPrimAtPath(path)) for path in required}
    for _ in range(_MAX_SWEEPS):
        pending = sorted(
            (depths[path], path, key)
            for path, key in required.items()
            if not _marked(composed.GetPrimAtPath(path), prototypes[key].name)
        )
        if not pending:
            break
        level = pending[0][0]
        authored: set[tuple[str, str]] = set()  # nested sites authored in this sweep
        for depth, path, key in pending:
            if depth != level:
                break  # deeper instances wait until the ones around them compose their arcs
            prim = stage.GetPrimAtPath(path)
            if not prim.IsInstanceProxy():
                if path in instances:
                    raise _not_taking_effect(path)
                instances[path] = str(class_path(prototypes[key]))
                _add_inherit(layer, Sdf.Path(path), class_path(prototypes[key]))
                continue
            outer = innermost_instance(prim)
            outer_key = str(outer.GetPrototype().GetPath())
            if outer_key not in prototypes:
                name = names.get(outer_key) or class_name(str(outer.GetPath()))
                prototypes[outer_key] = _Prototype(outer_key, name)
                define_class(prototypes[outer_key])
            holder = prototypes[outer_key]
            site = str(prim.GetPath().MakeRelativePath(outer.GetPath()))
            if site not in holder.nested:
                holder.nested[site] = key
                authored.add((outer_key, site))
                _add_inherit(layer, class_path(holder).AppendPath(site), class_path(prototypes[key]))
            elif (outer_key, site) not in authored:  # authored in an earlier sweep, still not composed
                raise _not_taking_effect(path)
            outer_path = str(outer.GetPath())
            if outer_path not in required:
                required[outer_path] = outer_key
                depths[outer_path] = depths[path] - 1
    else:
        raise OutputError(
            "instanced prototypes nest too deeply to be textured; make the outer instances not instanceable."
        )
    del composed
    return InstancingPlan(scope=scope, layer=layer, instances=instances)


def copy_into(plan: InstancingPlan, layer) -> None:
    """Copy the classes and the instances' inherits of ``plan`` into the output layer ``layer``:
    the classes first, then every instance's ``prepend inherits``, sorted by path."""
    from pxr import Sdf

    scope = Sdf.Path(plan.scope)
    _ensure_overs(layer, scope.GetParentPath())
    if not Sdf.CopySpec(plan.layer, scope, layer, scope):
        raise OutputError(f"cannot copy <{scope}> into the output layer; rerun with --debug and report it.")
    for path, class_path in sorted(plan.instances.items()):
        _add_inherit(layer, Sdf.Path(path), Sdf.Path(class_path))


def _not_taking_effect(path: str) -> OutputError:
    return OutputError(
        f"<{path}>: the inherit of its StyleTex class does not take effect (its composition arcs override "
        "it); make this instance not instanceable to texture it."
    )


def _ensure_overs(layer, path) -> None:
    from pxr import Sdf

    if path == Sdf.Path.absoluteRootPath or layer.GetPrimAtPath(path):
        return
    Sdf.CreatePrimInLayer(layer, path).specifier = Sdf.SpecifierOver


def _add_inherit(layer, path, class_path) -> None:
    from pxr import Sdf

    spec = layer.GetPrimAtPath(path)
    if spec is None:
        _ensure_overs(layer, path.GetParentPath())
        spec = Sdf.CreatePrimInLayer(layer, path)
        spec.specifier = Sdf.SpecifierOver
    spec.inheritPathList.Prepend(class_path)


def _marked(prim, name: str) -> bool:
    return bool(prim) and bool(prim.GetCustomDataByKey(f"{MARK}:{MARK_KEY}:{name}"))


def _depth(prim) -> int:
    """How many instances enclose ``prim`` (0 for a prim outside every prototype)."""
    depth, current = 0, innermost_instance(prim)
    while current is not None:
        depth += 1
        current = innermost_instance(current)
    return depth


def _prototype_names(stage, class_name) -> dict[str, str]:
    """A stable class name per prototype, from its first instance's namespace path."""
    from pxr import Usd

    first: dict[str, str] = {}
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsInstance():
            key = str(prim.GetPrototype().GetPath())
            path = str(prim.GetPath())
            if key not in first or path < first[key]:
                first[key] = path
    return {key: class_name(path) for key, path in first.items()}
