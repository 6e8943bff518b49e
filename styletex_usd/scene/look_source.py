"""Which surface decides what a prim showed before restyling: its bound material's UsdPreviewSurface,
its MaterialX network, a material in a ``.mtlx`` file USD could not compose, or none (displayColor).

``base_color`` reads the colours from this choice and ``inspect`` shows it, so the two never
disagree. A material with both a UsdPreviewSurface and an mtlx surface is read through the one that
says more (a texture beats a colour, an authored colour a default); on a tie the UsdPreviewSurface,
which every client reads. numpy-free: ``inspect`` of a sound scene imports no numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

from pxr import Sdf, UsdGeom, UsdShade

from .mtlx_files import file_look, mtlx_material_for
from .mtlx_graph import MtlxLook
from .mtlx_network import network_look

PREVIEW = "UsdPreviewSurface"
NETWORK = "mtlx network"
DISPLAY = "displayColor"
NONE = "none"


@dataclass(frozen=True)
class MaterialLook:
    """The surface one prim's bound material is read through."""

    material: str  # the bound material's path, "" when none is bound
    origin: str  # PREVIEW, NETWORK, "<file>.mtlx: <material>", or DISPLAY (no material read)
    preview: object | None = None  # the UsdPreviewSurface shader when origin is PREVIEW
    mtlx: MtlxLook | None = None  # when origin is NETWORK or a .mtlx file
    mtlx_file: str = ""  # the .mtlx file read, "" otherwise
    mtlx_sha256: str = ""  # its bytes' digest: editing the file changes the look's identity
    note: str = ""  # why no material is read, or which surface was set aside
    # The .mtlx file's own problem when it cannot be read at all: "not found" or "cannot be opened: ...".
    file_problem: str = ""

    @property
    def key(self) -> tuple[str, str]:
        return self.material, self.origin


def material_look(stage, prim, time_code) -> MaterialLook:
    """The surface ``prim`` (a mesh or a GeomSubset) is read through."""
    target = bound_material_path(prim)
    if target is None:
        return MaterialLook("", DISPLAY)
    material = UsdShade.Material(stage.GetPrimAtPath(target))
    if not material or not material.GetPrim().IsValid():
        return _from_file(stage, target, note="")
    preview = preview_surface(material)
    network = network_look(material, time_code)
    if preview is not None and not (isinstance(network, MtlxLook) and network.rank > preview_rank(preview)):
        aside = "; its mtlx surface says no more" if isinstance(network, MtlxLook) else ""
        return MaterialLook(str(target), PREVIEW, preview=preview, note=aside)
    if isinstance(network, MtlxLook):
        aside = "; its UsdPreviewSurface says less" if preview is not None else ""
        return MaterialLook(str(target), NETWORK, mtlx=network, note=aside)
    if network is None and preview is None:
        return _from_file(stage, target, note=f"<{target}> has no UsdPreviewSurface")
    return MaterialLook(str(target), DISPLAY, note=network or f"<{target}> has no UsdPreviewSurface")


def _from_file(stage, target, *, note: str) -> MaterialLook:
    found = mtlx_material_for(stage, target)
    if found is None:
        return MaterialLook(str(target), DISPLAY, note=note)
    look, digest = file_look(found)
    if isinstance(look, str):
        problem = _file_problem(found.file, look)
        return MaterialLook(
            str(target), DISPLAY, mtlx_file=found.file, mtlx_sha256=digest, note=look, file_problem=problem
        )
    return MaterialLook(str(target), found.label, mtlx=look, mtlx_file=found.file, mtlx_sha256=digest)


def _file_problem(file: str, why: str) -> str:
    """From ``mtlx_files``' reason a material cannot be read: the file's own problem ("not found",
    "cannot be opened: <why>"), or "" when the file reads but lacks the material or its surface."""
    rest = why.removeprefix(f"@{file}@ ")
    if rest == "not found":
        return rest
    unreadable = "cannot be read by MaterialX ("
    if rest.startswith(unreadable) and rest.endswith(")"):
        return f"cannot be opened: {rest[len(unreadable) : -1]}"
    return ""


def mtlx_surface(stage, prim, time_code):
    """The MaterialX surface node (``mtlx_graph.Node``) ``prim``'s old look is read from, or None
    when that look is not MaterialX."""
    from .mtlx_files import surface_node
    from .mtlx_network import RENDER_CONTEXT, UsdNode

    choice = material_look(stage, prim, time_code)
    if choice.origin == NETWORK:
        material = UsdShade.Material(stage.GetPrimAtPath(choice.material))
        shader, _, _ = material.ComputeSurfaceSource(RENDER_CONTEXT)
        return UsdNode(shader, time_code) if shader else None
    if choice.mtlx_file:
        node, _ = surface_node(mtlx_material_for(stage, Sdf.Path(choice.material)))
        return None if isinstance(node, str) else node
    return None


def bound_material_path(prim) -> Sdf.Path | None:
    """The material the prim's winning binding names, whether or not that prim is on the stage."""
    material, relationship = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if material and material.GetPrim().IsValid():
        return material.GetPath()
    if not relationship:
        return None
    api = UsdShade.MaterialBindingAPI
    if api.CollectionBinding.IsCollectionBindingRel(relationship):
        path = api.CollectionBinding(relationship).GetMaterialPath()
    else:
        path = api.DirectBinding(relationship).GetMaterialPath()
    return path if path and not path.isEmpty else None


def preview_surface(material):
    """The material's UsdPreviewSurface surface shader (universal render context), or None."""
    shader, _, _ = material.ComputeSurfaceSource()
    if shader and shader.GetShaderId() == "UsdPreviewSurface":
        return shader
    return None


def preview_rank(shader) -> int:
    """How much a UsdPreviewSurface says: 2 a texture feeds diffuseColor, 1 a colour, 0 the default."""
    diffuse = shader.GetInput("diffuseColor")
    if not diffuse:
        return 0
    for attr in diffuse.GetValueProducingAttributes():
        if UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output:
            upstream = UsdShade.Shader(attr.GetPrim())
            return 2 if upstream.GetShaderId() == "UsdUVTexture" else 0
        return 1
    return 0


def preview_texture(shader) -> tuple[str, str]:
    """The file a UsdPreviewSurface's diffuseColor texture reads: (as authored, as resolved), each
    "" for none."""
    diffuse = shader.GetInput("diffuseColor")
    for attr in diffuse.GetValueProducingAttributes() if diffuse else []:
        if UsdShade.Utils.GetType(attr.GetName()) != UsdShade.AttributeType.Output:
            return "", ""
        file_input = UsdShade.Shader(attr.GetPrim()).GetInput("file")
        for value_attr in file_input.GetValueProducingAttributes() if file_input else []:
            value = value_attr.Get()
            return (value.path, value.resolvedPath or "") if isinstance(value, Sdf.AssetPath) else ("", "")
    return "", ""


def describe(stage, prim, time_code) -> dict:
    """For ``inspect``: where ``prim``'s old look comes from and the texture it reads, with
    ``texture_status`` "missing" (and ``texture_problem``, why) when that file does not resolve or
    cannot be opened, as ``stylize`` then warns ("found", "not checked": ``texture_files``); the same
    for the ``.mtlx`` file a look is read from (``mtlx_file_status``, ``mtlx_file_problem``); and
    ``color_input``, the input its colour is read from ("diffuseColor", "base_color",
    "transmission_color"; None without a material read)."""
    from .texture_files import texture_status

    choice = material_look(stage, prim, time_code)
    origin, texture, resolved = choice.origin, "", ""
    if choice.preview is not None:
        texture, resolved = preview_texture(choice.preview)
    elif choice.mtlx is not None and choice.mtlx.texture is not None:
        texture, resolved = choice.mtlx.texture.asset, choice.mtlx.texture.resolved
    status, problem = texture_status(texture, resolved) if texture else (None, None)
    if origin == DISPLAY:
        primvar = UsdGeom.PrimvarsAPI(prim).FindPrimvarWithInheritance(UsdGeom.Tokens.primvarsDisplayColor)
        origin = DISPLAY if primvar and primvar.HasValue() else NONE
    return {
        "source": origin,
        "material": choice.material or None,
        "texture": texture or None,
        "texture_status": status,
        "texture_problem": problem,
        "mtlx_file": choice.mtlx_file or None,
        "mtlx_file_status": ("missing" if choice.file_problem else "found") if choice.mtlx_file else None,
        "mtlx_file_problem": choice.file_problem or None,
        "note": choice.note.lstrip("; ") or None,
        # The input the old colour is read from: a glass shows its transmission_color, not its base.
        "color_input": "diffuseColor" if choice.preview is not None else (choice.mtlx.shows if choice.mtlx else None),
    }
