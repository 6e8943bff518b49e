"""The output: one new USD root layer over the untouched input, holding every edit the tool makes.

The layer sublayers the input scene by a relative path and adds, per successfully textured object:

- a Material ``StyleTex_<slug>`` in the default prim's ``Looks`` scope: an edit of the old material
  (an internal reference to it with the base colour re-pointed, ``material_edit``), or where none
  can be edited a new UsdPreviewSurface <- UsdUVTexture <- UsdPrimvarReader_float2 network that
  carries what a MaterialX look set besides its base colour (``mtlx_carry``); one per distinct old
  material of the mesh and its subsets;
- a direct binding of that Material on the mesh and on every ``materialBind`` GeomSubset of it;
- for a new UV set (xatlas, authored islands repacked, tile units on a huge surface), a new
  faceVarying primvar on the mesh under a name of its own: ``st`` where the mesh has no ``st``
  (xatlas on a mesh without UVs), else ``st_styletex``: never over an authored set, which other
  maps (normals, displacement) may still read;
- for a UDIM set, a texture path with ``<UDIM>`` (``basecolor.<UDIM>.png``) that reads one file per
  tile;
- for instanced meshes, the same three in a class per prototype that every instance of it inherits
  (``scene/instancing.py``: prototypes cannot be edited, and the instances stay instanced);
- the ``--variant`` selections the input was composed with, as ``over``s with those variant
  selections (``scene/variants.py``), so the layer shows the model its textures were made for.

Why these choices:

- **Looks scope.** With a default prim, materials go to ``/<defaultPrim>/Looks`` so that the result
  stays one self-contained asset (referencing the output by its default prim brings the materials
  along). Without one, or when the default prim cannot hold child materials (it is a gprim or an
  instance), a root ``/StyleTexLooks`` scope is used: a root ``/Looks`` may already exist in the
  input as something that is not a Scope (an Xform, a Material), and a name that is clearly ours
  never merges into the user's own hierarchy.
- **PNG over EXR.** When both were written, the UsdUVTexture reads the 8-bit sRGB PNG
  (``sourceColorSpace = "sRGB"``), which every Hydra delegate and DCC loads; the EXR (linear half,
  ``"raw"``) is recorded on the Material as the asset-valued attribute ``styletex:basecolorExr``:
  asset-typed, so packaging tools (usdzip, ``UsdUtils.ComputeAllDependencies``) carry it, and not a
  dangling unconnected shader a renderer would have to ignore. When only EXR exists, it is read.
  A preset's ``bake.material_texture`` ("png", "exr", "tx") picks the file instead, e.g. the
  tiled, MIP-mapped ``.tx`` a farm renderer reads directly (8-bit sRGB, like the PNG).
- **Wrap "repeat".** The baker pads every island's gutter, so at island borders both modes sample
  written texels; authored UVs that tile outside [0, 1] (a common pipeline habit) then wrap the way
  the texture was sampled rather than smearing its border, as "clamp" would.
- **Everything but the base colour kept.** An edited material keeps every input of the old one; a
  new one with nothing to carry is an unlit albedo (roughness 1, metallic 0). The texture's fallback
  (and a new surface's own diffuseColor) is mid grey, shown if the file is missing.
- **Bindings on the meshes.** Every binding is on the mesh (and its subsets) itself, never on an
  ancestor with ``strongerThanDescendants``: some importers (Blender's) read only the mesh's own
  binding, and must show what Hydra shows. For instanced meshes that binding reaches the mesh in
  the prototype through a class the instances inherit (see ``scene/instancing.py``).
- **Purposes.** The binding is authored for all purposes; where the input itself binds a target for
  the "preview" or "full" purpose, ours is authored for that purpose too, or a renderer asking for
  that purpose would still pick the old material.
- **Determinism.** Results are processed sorted by prim path, everything else in sorted order, and
  nothing time-dependent is written: the same results give a byte-identical layer (``assemble``
  relies on this to match a single-machine run).

Known limits: a binding authored on an *ancestor* of a mesh with ``strongerThanDescendants`` in the
input, or a collection-based binding there, still wins over ours; neither occurs in the scenes we
test, and both would need the input's own bindings edited.

The layer is built at a temporary name beside its target (so relative paths resolve exactly as
after the rename) and renamed into place, through ``io.atomic``. The input stage is only read.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import OutputError
from ..io.atomic import atomic_path
from ..naming import prim_slug
from ..results import ObjectResult, results_digest
from .instancing import classes_scope_path, copy_into, instance_material_path, is_instanced, plan_instancing
from .look_source import bound_material_path
from .material_edit import (
    SOURCE_KEY,
    MaterialEdit,
    add_reference,
    author_edit,
    define_new_texture,
    plan_edit,
    preview_left_behind,
)
from .stage_io import captured_usd_diagnostics
from .uv_names import new_uv_names as new_uv_names  # its home is uv_names; named here too

MATERIAL_PREFIX = "StyleTex_"
MAX_NAME = 63  # what Blender keeps of an imported name (its IDs hold 63 bytes)
LOOKS_SCOPE = "Looks"
FALLBACK_LOOKS_ROOT = "/StyleTexLooks"
EXR_ATTRIBUTE = "styletex:basecolorExr"
FALLBACK_GREY = (0.5, 0.5, 0.5)
# A texture of one UDIM tile, as the run names it: basecolor.<tile 1001-1100>.<ext>.
_UDIM_FILE = re.compile(r"(basecolor)\.(1[01]\d\d)(\.[A-Za-z]+)")
# Root-layer-only metadata: a new root layer must carry these, or the composed stage changes
# (up axis, scale, default prim) or animation is retimed (USD rescales sublayers whose
# timeCodesPerSecond differs from the root's).
_ROOT_ONLY_TIME_METADATA = ("timeCodesPerSecond", "framesPerSecond", "startTimeCode", "endTimeCode")
_PURPOSES = ("preview", "full")


@dataclass(frozen=True)
class LayerInfo:
    """What ``customLayerData["styletex"]`` records about the run that wrote the layer."""

    version: str = __version__
    guidance: str = ""
    preset: str = ""


def looks_scope_path(stage) -> str:
    """The scope the tool's materials go in (see the module docstring for the rule)."""
    from pxr import UsdGeom

    default = stage.GetDefaultPrim()
    if (
        default
        and default.IsValid()
        and not default.IsInstance()
        and not default.IsInstanceProxy()
        and not default.IsA(UsdGeom.Gprim)
    ):
        return str(default.GetPath().AppendChild(LOOKS_SCOPE))
    return FALLBACK_LOOKS_ROOT


def material_name(prim_path: str) -> str:
    """A valid USD prim name, unique and stable per prim: prim names cannot hold '-' nor start
    with a digit, so the slug's '-' becomes '_' and the name starts with ``StyleTex_``. Uniqueness
    comes from the slug's hash of the full path, which the substitution does not touch. At most
    63 characters: Blender cuts longer names, hash and all, when it imports the materials. A long
    path loses its middle (``___`` marks where), never the prim's own name where that fits
    (``naming.readable_path``), so two long names still read apart."""
    from ..naming import readable_path

    digest = prim_slug(prim_path).rsplit("-", 1)[1]
    room = MAX_NAME - len(MATERIAL_PREFIX) - len(digest) - 1
    readable = readable_path(prim_path, room, elision="___")
    return MATERIAL_PREFIX + re.sub(r"[^A-Za-z0-9_]", "_", f"{readable}_{digest}")


def material_path_for(stage, prim_path: str) -> str:
    """The material the output binds on ``prim_path``. For a mesh inside an instance it lives
    under the instance (in its prototype); this is its path through the instance of ``prim_path``."""
    return instance_material_path(stage, prim_path, material_name(prim_path)) or (
        f"{looks_scope_path(stage)}/{material_name(prim_path)}"
    )


def relative_asset_path(target: str | os.PathLike[str], anchor_dir: Path) -> str:
    """``target`` relative to ``anchor_dir``, with forward slashes, anchored (``./`` or ``../``)
    so USD's resolver treats it as relative to the layer and never as a search path."""
    try:
        rel = os.path.relpath(Path(target).resolve(), anchor_dir.resolve())
    except ValueError:  # another drive on Windows: no relative path exists
        return Path(target).resolve().as_posix()
    rel = rel.replace(os.sep, "/")
    return rel if rel.startswith("../") else f"./{rel}"


def write_output_layer(
    stage, scene_path, layer_path, results: list[ObjectResult], *, info: LayerInfo | None = None
) -> None:
    """Write the output layer at ``layer_path`` (atomically); see the module docstring.

    ``info`` overrides what is recorded in customLayerData; by default the version is this
    package's, the guidance is taken from the results, and the preset is left empty.
    """
    _output_layer(stage, scene_path, layer_path, results, info=info, save=True)


def output_layer_text(
    stage, scene_path, layer_path, results: list[ObjectResult], *, info: LayerInfo | None = None
) -> str:
    """The text ``write_output_layer`` would write at ``layer_path``, written nowhere: ``stylize
    --check`` compares it with the layer on disk, paths to the input and the textures included."""
    return _output_layer(stage, scene_path, layer_path, results, info=info, save=False)


def _output_layer(stage, scene_path, layer_path, results, *, info: LayerInfo | None, save: bool) -> str:
    import contextlib

    from pxr import Sdf, Usd

    layer_path = Path(layer_path)
    scene_path = Path(scene_path)
    anchor = layer_path.parent
    ok = sorted((r for r in results if r.status == "ok"), key=lambda r: r.prim)
    info = info or LayerInfo(guidance=",".join(sorted({r.guidance for r in results if r.guidance})))
    looks = looks_scope_path(stage)

    instanced = [r for r in ok if is_instanced(stage, r.prim)]
    plain = [r for r in ok if not is_instanced(stage, r.prim)]
    plan = None
    if instanced:

        def author_look(composed, mesh_path, material_path, source, result):
            _author_look(composed, mesh_path, material_path, source, result, anchor, stage)

        plan = plan_instancing(
            stage, instanced, scope=classes_scope_path(looks), author_look=author_look, class_name=material_name
        )

    # The paths the layer holds are computed from ``layer_path`` (never from where Sdf keeps it),
    # so an anonymous layer gives the very text the file would hold.
    with atomic_path(layer_path) if save else contextlib.nullcontext() as tmp:
        if tmp is not None:
            tmp.unlink()  # Sdf creates the file itself, in the format its suffix names
        layer = Sdf.Layer.CreateNew(str(tmp)) if tmp is not None else Sdf.Layer.CreateAnonymous(layer_path.suffix)
        if layer is None:
            raise OutputError(f"cannot create the output layer @{layer_path}@: check the folder is writable.")
        _copy_root_metadata(stage, layer, info, results_digest(results))
        _author_variant_selections(stage, layer)
        # Authored without the input composed underneath (fast, and nothing of the input can be
        # touched); the sublayer is added last.
        out = Usd.Stage.Open(layer, Usd.Stage.LoadNone)
        if plain:
            _define_looks_scope(stage, out, looks)
        references: list[tuple[str, str]] = []  # (new material, old material): added once authored
        for result in plain:
            material_path = result.material or material_path_for(stage, result.prim)
            _check_material_path(material_path, looks, result.prim)
            materials = _Materials(stage, out, result, anchor, references)
            material = materials.get(stage.GetPrimAtPath(result.prim), material_path)
            for target in sorted(set(result.bind_targets)):
                _bind_one(stage, out, target, material, result.prim)
            for subset in sorted(set(result.subsets)):
                subset_material = materials.get(stage.GetPrimAtPath(subset), f"{looks}/{material_name(subset)}")
                _bind_one(stage, out, subset, subset_material, result.prim)
            if result.uv_values:
                _author_new_uvs(out, result.prim, stage.GetPrimAtPath(result.prim), result)
        _restore_overs(stage, layer, looks)
        # From here ``out`` recomposes with references to the input's materials, which it can only
        # resolve once the input is sublayered (last): what USD says meanwhile is not the user's.
        with captured_usd_diagnostics():
            if plan is not None:
                copy_into(plan, layer)
            for material_path, source in references:
                add_reference(layer, material_path, source)
            layer.subLayerPaths.append(relative_asset_path(scene_path, anchor))
        text = layer.ExportToString() if tmp is None else ""
        if tmp is not None and not layer.Save():
            raise OutputError(f"cannot write the output layer @{layer_path}@: check free space and permissions.")
        del out, layer
    return text


def _copy_root_metadata(stage, layer, info: LayerInfo, results: str) -> None:
    from pxr import UsdGeom

    root = stage.GetRootLayer()
    layer.pseudoRoot.SetInfo("upAxis", UsdGeom.GetStageUpAxis(stage))
    layer.pseudoRoot.SetInfo("metersPerUnit", float(UsdGeom.GetStageMetersPerUnit(stage)))
    if root.HasDefaultPrim():
        layer.defaultPrim = root.defaultPrim
    for key in _ROOT_ONLY_TIME_METADATA:
        if root.pseudoRoot.HasInfo(key):
            layer.pseudoRoot.SetInfo(key, root.pseudoRoot.GetInfo(key))
    layer.documentation = "Written by styletex-usd over the untouched input; rerun the tool rather than edit."
    layer.customLayerData = {
        "styletex": {"version": info.version, "guidance": info.guidance, "preset": info.preset, "results": results}
    }


def _author_variant_selections(stage, layer) -> None:
    """The ``--variant`` selections the input stage was composed with, as overs of this layer (the
    root layer over the input, so they win over the input's own), and recorded with the results
    (``stylize --check`` compares them). Nothing at all without ``--variant``."""
    from pxr import Vt

    from .variants import author_selections, stage_selections

    selections = stage_selections(stage)
    if not selections:
        return
    author_selections(layer, selections)
    data = dict(layer.customLayerData)
    data["styletex"] = {**data["styletex"], "variants": Vt.StringArray([s.spelled() for s in selections])}
    layer.customLayerData = data


def _define_looks_scope(stage, out, looks: str) -> None:
    """Over every ancestor (their types come from the input), a Scope only where none exists."""
    from pxr import Sdf, UsdGeom

    path = Sdf.Path(looks)
    for ancestor in reversed(path.GetParentPath().GetPrefixes()):
        out.OverridePrim(ancestor)
    if stage.GetPrimAtPath(path):
        out.OverridePrim(path)  # the input's own Looks keeps its type
    else:
        UsdGeom.Scope.Define(out, path)


def _restore_overs(stage, layer, looks: str) -> None:
    """Defining a Material makes USD author its ancestors as ``def``; where the input already
    defines them, turn them back to ``over`` so the layer only overrides what it adds to."""
    from pxr import Sdf

    for path in Sdf.Path(looks).GetPrefixes():
        spec = layer.GetPrimAtPath(path)
        source = stage.GetPrimAtPath(path)
        if spec is not None and source and source.IsDefined():
            spec.specifier = Sdf.SpecifierOver
            if not spec.typeName or spec.typeName == source.GetTypeName():
                spec.typeName = ""


def _check_material_path(material_path: str, looks: str, prim: str) -> None:
    from pxr import Sdf

    if not Sdf.Path.IsValidPathString(material_path) or not material_path.startswith(looks + "/"):
        raise OutputError(
            f"<{prim}>: its result names the material <{material_path}>, not under <{looks}>; "
            "rerun with --force to recompute it for this scene."
        )


def _texture_choice(result: ObjectResult) -> tuple[str, str, str | None]:
    """(texture the shader reads, its sourceColorSpace, the EXR to record or None). The result's
    ``material_texture`` picks the file; else the PNG, else the EXR, else the .tx. A UDIM set's
    files (``basecolor.1001.png``, ...) are read through their pattern, ``basecolor.<UDIM>.png``."""
    by_ext = {Path(t).suffix.lower(): udim_pattern(t) for t in result.texture}
    wanted = f".{result.material_texture}" if result.material_texture not in (None, "auto") else None
    order = ([wanted] if wanted in by_ext else []) + [".png", ".exr", ".tx"]
    chosen = next((ext for ext in order if ext in by_ext), None)
    if chosen is None:
        raise OutputError(
            f"<{result.prim}>: its result lists no PNG, EXR or .tx texture ({result.texture}); "
            "rerun with --force to recompute it."
        )
    exr = by_ext.get(".exr") if chosen != ".exr" else None
    return by_ext[chosen], "raw" if chosen == ".exr" else "sRGB", exr


def udim_pattern(path: str) -> str:
    """``.../basecolor.1001.png`` -> ``.../basecolor.<UDIM>.png``; any other path as it is."""
    match = _UDIM_FILE.fullmatch(Path(path).name)
    if match is None:
        return path
    return str(Path(path).with_name(f"{match.group(1)}.<UDIM>{match.group(3)}"))


class _Materials:
    """The new materials of one result: one per old material among the mesh and its subsets (each
    an edit of its old material, ``material_edit``), or a new UsdPreviewSurface where none can be
    edited. ``references`` collects the (new, old) pairs whose internal reference is still to add."""

    def __init__(self, stage, out, result: ObjectResult, anchor: Path, references: list | None) -> None:
        self.stage, self.out, self.result, self.anchor = stage, out, result, anchor
        self.references = references
        self.made: dict[str, object] = {}  # old material (or "" for none) -> new material

    def get(self, source_prim, material_path: str):
        edit, carried, _ = new_look_of(self.stage, source_prim)
        key = edit.source if isinstance(edit, MaterialEdit) else repr(carried)
        if key not in self.made:
            self.made[key] = material = _author_material(
                self.out, material_path, self.result, self.anchor, edit=edit, references=self.references,
                carried=carried,
            )  # fmt: skip
            old = bound_material_path(source_prim) if source_prim else None
            if old is not None and not isinstance(edit, MaterialEdit):  # a MaterialX look: what to switch back to
                material.GetPrim().SetCustomDataByKey(SOURCE_KEY, str(old))
        return self.made[key]


def _author_material(
    out,
    material_path: str,
    result: ObjectResult,
    anchor: Path,
    *,
    edit=None,
    references: list | None = None,
    carried: list | None = None,
):
    """The new material at ``material_path``: an edit of the old one when ``edit`` is a
    ``MaterialEdit`` (its reference added at once on a composed stage, or queued on
    ``references``), else a new UsdPreviewSurface reading the texture, with what a MaterialX look
    set besides its base colour (``carried``, ``mtlx_carry``)."""
    from pxr import Gf, Sdf, UsdShade

    texture, color_space, exr = _texture_choice(result)
    if not result.uv_primvar:
        raise OutputError(f"<{result.prim}>: its result names no UV primvar; rerun with --force to recompute it.")
    if isinstance(edit, MaterialEdit):
        file = relative_asset_path(texture, anchor)
        material = author_edit(
            out,
            material_path,
            edit,
            file=file,
            color_space=color_space,
            uv_primvar=result.uv_primvar,
            alpha=result.alpha,
        )
        _mark_material(material, result, exr, anchor)
        if references is None:
            add_reference(out.GetEditTarget().GetLayer(), material_path, edit.source)
        else:
            references.append((material_path, edit.source))
        return material
    material = UsdShade.Material.Define(out, material_path)
    _mark_material(material, result, exr, anchor)

    file = relative_asset_path(texture, anchor)
    tex = define_new_texture(
        out, material_path, "TexCoordReader", "BaseColorTexture", file=file, color_space=color_space,
        uv_primvar=result.uv_primvar,
    )  # fmt: skip
    tex_rgb = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)

    surface = UsdShade.Shader.Define(out, f"{material_path}/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    diffuse = surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    diffuse.Set(Gf.Vec3f(*FALLBACK_GREY))
    diffuse.ConnectToSource(tex_rgb)
    if carried:
        _author_carried(out, material_path, surface, carried, anchor)
    else:  # nothing to keep: an unlit albedo
        surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(1.0)
        surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return material


def _author_carried(out, material_path: str, surface, carried: list, anchor: Path) -> None:
    """A MaterialX look's other inputs on the new UsdPreviewSurface: values, and textures each
    through its own reader of the primvar it read (``mtlx_carry``)."""
    from pxr import Gf, Sdf, UsdShade

    readers: dict[str, object] = {}
    for item in carried:
        value_type = Sdf.ValueTypeNames.Find(item.type_name)
        target = surface.CreateInput(item.name, value_type)
        if item.texture is None:
            value = item.value
            scalar = {"float": float, "int": int}.get(item.type_name)
            target.Set(scalar(value) if scalar else Gf.Vec3f(*value))
            continue
        texture = item.texture
        if texture.varname not in readers:
            reader = UsdShade.Shader.Define(out, f"{material_path}/CarriedTexCoord_{len(readers)}")
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(texture.varname)
            readers[texture.varname] = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        node = UsdShade.Shader.Define(out, f"{material_path}/Carried_{item.name}")
        node.CreateIdAttr("UsdUVTexture")
        node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(
            Sdf.AssetPath(relative_asset_path(texture.resolved, anchor))
        )
        node.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw" if texture.raw else "sRGB")
        node.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(readers[texture.varname])
        if texture.scale != (1.0, 1.0, 1.0, 1.0):
            node.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*texture.scale))
        if texture.bias != (0.0, 0.0, 0.0, 0.0):
            node.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*texture.bias))
        kind = Sdf.ValueTypeNames.Float if texture.output == "r" else Sdf.ValueTypeNames.Float3
        target.ConnectToSource(node.CreateOutput(texture.output, kind))


def new_look_of(stage, source_prim) -> tuple[MaterialEdit | str, list, list[str]]:
    """How the new material of ``source_prim`` (a mesh or subset on the input stage) is made: (its
    ``MaterialEdit``, or why there is none and a new surface is made; what that new surface carries
    of a MaterialX look, ``mtlx_carry``; the phrases of what it cannot carry). An edit keeps every
    input of the old material, so it carries and drops nothing here."""
    if not source_prim:
        return "not in the scene", [], []
    edit = plan_edit(stage, source_prim)
    if isinstance(edit, MaterialEdit):
        return edit, [], []
    carried, dropped = mtlx_carried(stage, source_prim)
    return edit, carried, dropped + preview_left_behind(stage, source_prim, edit)


def not_carried(stage, results: list[ObjectResult]) -> dict[str, list[str]]:
    """Per mesh and ``materialBind`` subset of every textured result: what its new material cannot
    carry of the old look (``new_look_of``), as ``stylize --json`` reports it."""
    out: dict[str, list[str]] = {}
    for result in results:
        if result.status != "ok":
            continue
        for path in [result.prim, *result.subsets]:
            out[path] = new_look_of(stage, stage.GetPrimAtPath(path))[2]
    return dict(sorted(out.items()))


def mtlx_carried(stage, prim) -> tuple[list, list[str]]:
    """What ``prim``'s MaterialX look sets besides its base colour, and the phrases of what the new
    material cannot carry of it (``mtlx_carry.carried_inputs``; both empty for any other look)."""
    from pxr import Usd

    from .look_source import mtlx_surface
    from .mtlx_carry import carried_inputs

    surface = mtlx_surface(stage, prim, Usd.TimeCode.Default())
    return carried_inputs(surface) if surface is not None else ([], [])


def _mark_material(material, result: ObjectResult, exr: str | None, anchor: Path) -> None:
    """What every new material records: the prim it was made for, its key, and the EXR master."""
    from pxr import Sdf

    material.GetPrim().SetCustomDataByKey("styletex:sourcePrim", result.prim)
    material.GetPrim().SetCustomDataByKey("styletex:key", result.key)
    if exr is not None:
        attr = material.GetPrim().CreateAttribute(EXR_ATTRIBUTE, Sdf.ValueTypeNames.Asset, custom=True)
        attr.Set(Sdf.AssetPath(relative_asset_path(exr, anchor)))


def _author_look(
    out, mesh_path: str, material_path: str, source, result: ObjectResult, anchor: Path, stage=None
) -> None:
    """One instanced mesh's look in its class (``scene/instancing.py``; ``out`` is a stage whose
    edit target is the layer being planned): the material in the class, its binding on the mesh
    and subsets, new UVs. ``source`` is the mesh as seen through the first instance on the input
    stage (read only)."""
    from pxr import Sdf, UsdGeom

    UsdGeom.Scope.Define(out, Sdf.Path(material_path).GetParentPath())
    stage = source.GetStage()
    materials = _Materials(stage, out, result, anchor, None)
    material = materials.get(source, material_path)
    _bind_prim(out, mesh_path, source, material)
    for subset in sorted(set(result.subsets)):
        subset_source = stage.GetPrimAtPath(subset)
        if not subset_source or not Sdf.Path(subset).HasPrefix(source.GetPath()):
            raise OutputError(
                f"<{result.prim}>: its subset <{subset}> is not in the scene; "
                "rerun with --force if the scene changed since it was textured."
            )
        relative = Sdf.Path(subset).MakeRelativePath(source.GetPath())
        subset_path = str(Sdf.Path(material_path).GetParentPath().AppendChild(material_name(subset)))
        _bind_prim(
            out, Sdf.Path(mesh_path).AppendPath(relative), subset_source, materials.get(subset_source, subset_path)
        )
    if result.uv_values:
        _author_new_uvs(out, mesh_path, source, result)


def _bind_one(stage, out, path: str, material, owner: str) -> None:
    source = stage.GetPrimAtPath(path)
    if not source:
        raise OutputError(
            f"<{owner}>: its bind target <{path}> is not in the scene; "
            "rerun with --force if the scene changed since it was textured."
        )
    if source.IsInstanceProxy():
        raise OutputError(
            f"<{owner}>: its bind target <{path}> is inside an instance and cannot be edited; "
            "rerun with --force to recompute its bind targets."
        )
    _bind_prim(out, path, source, material)


def _bind_prim(out, path, source, material) -> None:
    """Bind ``material`` on ``path`` of ``out`` for all purposes, and for each purpose ``source``
    (the prim on the input stage) is already bound for, or a renderer asking for that purpose
    would still pick the old material."""
    from pxr import UsdShade

    prim = out.OverridePrim(path)
    api = UsdShade.MaterialBindingAPI.Apply(prim)
    purposes = [UsdShade.Tokens.allPurpose]
    existing = UsdShade.MaterialBindingAPI(source)
    for purpose in _PURPOSES:
        rel = existing.GetDirectBindingRel(purpose)
        if rel and rel.GetTargets():
            purposes.append(purpose)
    for purpose in purposes:
        api.Bind(material, materialPurpose=purpose)


def _author_new_uvs(out, path, source, result: ObjectResult) -> None:
    """The new UV set of ``result`` (xatlas, repacked or tiled) as a faceVarying primvar on ``path``
    of ``out``, under its own name (``new_uv_names``): never over a primvar the input authored, which
    the input's other maps may still read. ``source`` is the mesh on the input stage (read only)."""
    from pxr import Sdf, UsdGeom, Vt

    if not result.texture or not result.uv_values:
        raise OutputError(f"<{result.prim}>: new UVs but no UV values recorded; rerun with --force.")
    values_path = Path(result.texture[0]).parent / result.uv_values
    try:
        values = np.load(values_path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise OutputError(
            f"cannot read the UVs of <{result.prim}> from @{values_path}@ ({exc}); "
            "rerun with --force to recompute them."
        ) from None
    if not source:
        raise OutputError(
            f"<{result.prim}>: the mesh is not in the scene; rerun with --force if the scene "
            "changed since it was textured."
        )
    indices = UsdGeom.Mesh(source).GetFaceVertexIndicesAttr().Get()
    count = len(indices) if indices is not None else 0
    if values.ndim != 2 or values.shape != (count, 2) or not np.all(np.isfinite(values)):
        raise OutputError(
            f"@{values_path}@ holds {values.shape} UVs, <{result.prim}> has {count} face "
            "corners: rerun with --force to recompute them."
        )
    name = result.uv_primvar or "st"
    if UsdGeom.PrimvarsAPI(source).HasPrimvar(name):
        raise OutputError(
            f"<{result.prim}>: the scene now has a primvar '{name}', the name of the tool's new UV set; "
            "rerun with --force to give the set another name."
        )
    prim = out.OverridePrim(path)
    primvar = UsdGeom.PrimvarsAPI(prim).CreatePrimvar(
        name, Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
    )
    primvar.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(values, dtype=np.float32)))
