"""The restyled material is the old one with a new base colour: a USD edit of it, never a copy.

For a mesh (or ``materialBind`` subset) whose old look is a UsdPreviewSurface, the new material is a
``Material`` prim in the output layer that **references** the old one (an internal reference to its
path on the composed input; an instanced mesh's material is reached through its first instance)
and overrides only what the base colour needs:

- two new shaders beside the old ones: ``StyleTexBaseColor`` (a UsdUVTexture reading the new
  texture, sRGB, wrap "repeat") and ``StyleTexTexCoord`` (the primvar reader of the UV set that
  texture was baked through);
- the surface's ``inputs:diffuseColor`` connected to the new texture's ``rgb``;
- every other input of the network that read the old base-colour texture (``emissiveColor`` of an
  unlit asset, ``opacity`` from its alpha) connected to the same output of the new texture, whether
  it read the base colour's own UsdUVTexture or another one of the material reading the same image
  file (the same file however its path is written: relative, absolute, ``./``, through a search
  path). Such an input then reads the new texture as the base colour does: the other reader's own
  scale, bias and UVs stay behind with the old image. The alpha is re-pointed only when the new
  texture carries the old cut-out's alpha (``ObjectResult.alpha``); otherwise opacity keeps reading
  the old texture through the old UVs, which gives the same silhouette.

Everything else arrives through the reference exactly as authored: normal, roughness, metallic,
occlusion, emission, opacity and opacityThreshold, clearcoat, displacement, ior, specular, their
textures with their UV readers, wrap modes, scale/bias and colour spaces, the material's interface
inputs. The input is untouched (the old material stays where it was, bound nowhere new), the layer
opens in any USD client, ``package`` carries the old textures because the input's layers are packed
with it, and a look-dev artist switches back by binding the old material again (its path is the
new material's ``customData["styletex:sourceMaterial"]``) or by opening the input.

A material also carrying surfaces for other render contexts (``outputs:mtlx:surface``,
``outputs:ri:surface``, ...) would show its old base colour to renderers that prefer them, so the
new material blocks those outputs' connections and deactivates the shaders that only they used;
renderers then read the universal UsdPreviewSurface.

Where no UsdPreviewSurface can be edited (no material, displayColor, a MaterialX-only material, a
network that connects to shaders outside its material, which a reference cannot carry), the writer
makes a new UsdPreviewSurface material instead (``write_layer``), and :func:`plan_edit` says why.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from pxr import Sdf, Usd, UsdShade

from .look_source import PREVIEW, material_look, preview_surface

NEW_TEXTURE = "StyleTexBaseColor"
NEW_READER = "StyleTexTexCoord"
BASE_INPUT = "diffuseColor"
SOURCE_KEY = "styletex:sourceMaterial"
_UNIVERSAL_OUTPUTS = ("surface", "displacement", "volume")
_ALL = Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)  # an instanced mesh's material is a proxy
_TEXTURE_OUTPUTS = {"rgb": "Float3", "r": "Float", "g": "Float", "b": "Float", "a": "Float"}


@dataclass(frozen=True)
class Rewire:
    """One input of the old network that read the old base-colour texture."""

    shader: str  # the shader's path relative to the material ("PreviewSurface", "Graph/Emit")
    input: str  # the input's base name ("emissiveColor", "opacity")
    type_name: str  # its Sdf value type, as authored ("color3f", "float")
    output: str  # the texture output it reads ("rgb", "r", "g", "b", "a")


@dataclass(frozen=True)
class MaterialEdit:
    """How the old material of a mesh or subset becomes the new one (see the module)."""

    source: str  # the old material's path on the input stage
    surface: str  # its UsdPreviewSurface, relative to the material
    diffuse_type: str  # the type diffuseColor is authored with ("color3f")
    texture_name: str  # names for the two new shaders, free among the material's children
    reader_name: str
    rewires: tuple[Rewire, ...] = ()
    blocked_outputs: tuple[str, ...] = ()  # other render contexts' outputs ("outputs:mtlx:surface")
    inactive: tuple[str, ...] = ()  # relative paths of the shaders only those outputs used
    carried: tuple[str, ...] = ()  # what the new material keeps: "<input>" or "<input> (texture)"

    def outputs_read(self, alpha: bool) -> list[str]:
        """The outputs of the new texture that the edit connects."""
        used = {"rgb"} | {r.output for r in self.rewires if alpha or r.output != "a"}
        return [name for name in _TEXTURE_OUTPUTS if name in used]


def plan_edit(stage, prim, time_code=None) -> MaterialEdit | str:
    """How the material bound to ``prim`` (a mesh or a GeomSubset, on the input stage) is edited,
    or a short reason why it cannot be (then the writer makes a new material)."""
    time_code = Usd.TimeCode.Default() if time_code is None else time_code
    choice = material_look(stage, prim, time_code)
    if not choice.material:
        return "no material bound"
    if choice.origin != PREVIEW:
        return f"its look is read from {choice.origin}, not a UsdPreviewSurface"
    material = UsdShade.Material(stage.GetPrimAtPath(choice.material))
    surface = preview_surface(material)
    root = material.GetPath()
    if surface is None or not surface.GetPath().HasPrefix(root):
        return "its UsdPreviewSurface lies outside the material"
    shaders = [p for p in Usd.PrimRange(material.GetPrim(), _ALL) if p.GetPath() != root]
    outside = _outside_connection(shaders, root)
    if outside:
        return f"its network connects to <{outside}>, outside the material"
    diffuse = surface.GetInput(BASE_INPUT)
    diffuse_type = _declared_type(surface, BASE_INPUT, diffuse.GetTypeName() if diffuse else None)
    base_texture = _base_texture(diffuse)
    readers = _readers_of_the_same_file(shaders, base_texture) if base_texture is not None else set()
    rewires = []
    for shader_prim in shaders:
        shader = UsdShade.Shader(shader_prim)
        for shader_input in shader.GetInputs():
            if shader_prim.GetPath() == surface.GetPath() and shader_input.GetBaseName() == BASE_INPUT:
                continue
            for target in shader_input.GetAttr().GetConnections():
                name = target.name.split(":", 1)[-1]
                if target.GetPrimPath() in readers and name in _TEXTURE_OUTPUTS:
                    relative = str(shader_prim.GetPath().MakeRelativePath(root))
                    type_name = _declared_type(shader, shader_input.GetBaseName(), shader_input.GetTypeName())
                    rewires.append(Rewire(relative, shader_input.GetBaseName(), type_name, name))
                    break
    blocked, inactive = _other_contexts(material, shaders, root)
    taken = {p.GetName() for p in material.GetPrim().GetFilteredChildren(_ALL)}
    return MaterialEdit(
        source=str(root),
        surface=str(surface.GetPath().MakeRelativePath(root)),
        diffuse_type=diffuse_type,
        texture_name=_free_name(NEW_TEXTURE, taken),
        reader_name=_free_name(NEW_READER, taken),
        rewires=tuple(rewires),
        blocked_outputs=blocked,
        inactive=inactive,
        carried=_carried(surface, material, time_code),
    )


def author_edit(
    out, material_path: str, edit: MaterialEdit, *, file: str, color_space: str, uv_primvar: str, alpha: bool
):
    """Author ``edit`` at ``material_path`` on ``out`` (a stage whose edit target is the output layer);
    ``file`` is the new texture's asset path as it is to be written. The reference itself is added by
    :func:`add_reference` (on the layer, once the layer needs no more composing)."""

    material = UsdShade.Material.Define(out, material_path)
    material.GetPrim().SetCustomDataByKey(SOURCE_KEY, edit.source)
    path = Sdf.Path(material_path)

    texture = define_new_texture(
        out, path, edit.reader_name, edit.texture_name, file=file, color_space=color_space, uv_primvar=uv_primvar
    )
    outputs = {
        name: texture.CreateOutput(name, getattr(Sdf.ValueTypeNames, _TEXTURE_OUTPUTS[name])).GetAttr().GetPath()
        for name in edit.outputs_read(alpha)
    }

    _connect(out, path.AppendPath(edit.surface), BASE_INPUT, edit.diffuse_type, outputs["rgb"])
    for rewire in edit.rewires:
        if rewire.output in outputs:
            _connect(out, path.AppendPath(rewire.shader), rewire.input, rewire.type_name, outputs[rewire.output])
    for name in edit.blocked_outputs:
        attr = out.OverridePrim(path).CreateAttribute(name, Sdf.ValueTypeNames.Token, custom=False)
        attr.SetConnections([])
    for relative in edit.inactive:
        out.OverridePrim(path.AppendPath(relative)).SetActive(False)
    return material


def define_new_texture(
    out, material_path, reader_name: str, texture_name: str, *, file: str, color_space: str, uv_primvar: str
):
    """The new texture's two shaders under ``material_path``: a UsdPrimvarReader_float2 of the UV
    set it was baked through and the UsdUVTexture reading ``file`` through it (wrap "repeat", mid
    grey fallback). Every new material, an edit or a new surface, reads its texture this way."""
    from pxr import Gf

    path = Sdf.Path(str(material_path))
    reader = UsdShade.Shader.Define(out, path.AppendChild(reader_name))
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(uv_primvar)
    reader_out = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)

    texture = UsdShade.Shader.Define(out, path.AppendChild(texture_name))
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(file))
    texture.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(color_space)
    texture.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    texture.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    texture.CreateInput("fallback", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(0.5, 0.5, 0.5, 1.0))
    texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader_out)
    return texture


def add_reference(layer, material_path: str, source: str) -> None:
    """The internal reference that makes the new material an edit of the old one."""
    spec = layer.GetPrimAtPath(material_path)
    spec.referenceList.Prepend(Sdf.Reference(primPath=Sdf.Path(source)))


def _connect(out, shader_path: Sdf.Path, name: str, type_name: str, source: Sdf.Path) -> None:
    value_type = Sdf.ValueTypeNames.Find(type_name) or Sdf.ValueTypeNames.Color3f
    attr = out.OverridePrim(shader_path).CreateAttribute(f"inputs:{name}", value_type, custom=False)
    attr.SetConnections([source])


def _declared_type(shader, name: str, authored) -> str:
    """The type an input is overridden with: the type the old material authored it with, whatever
    its shader definition says (an override of another type is itself a type mismatch in USD)."""
    return str(authored) if authored else "color3f"


def _base_texture(diffuse) -> Sdf.Path | None:
    """The UsdUVTexture whose output feeds diffuseColor directly, or None."""
    for attr in diffuse.GetValueProducingAttributes() if diffuse else []:
        if UsdShade.Utils.GetType(attr.GetName()) != UsdShade.AttributeType.Output:
            return None
        if UsdShade.Shader(attr.GetPrim()).GetShaderId() == "UsdUVTexture":
            return attr.GetPrim().GetPath()
    return None


def _readers_of_the_same_file(shaders, base_texture: Sdf.Path) -> set[Sdf.Path]:
    """The base colour's UsdUVTexture and every other one among ``shaders`` that reads its file."""
    stage = shaders[0].GetStage() if shaders else None
    base = _texture_file(stage.GetPrimAtPath(base_texture)) if stage is not None else None
    found = {base_texture}
    if base is None:
        return found
    for prim in shaders:
        if prim.GetPath() != base_texture and _texture_file(prim) == base:
            found.add(prim.GetPath())
    return found


def _texture_file(prim) -> str | None:
    """The file a UsdUVTexture reads, as one absolute, normalised path (None for another shader):
    resolved where it exists, else anchored to the layer that authored it (a UDIM pattern)."""
    if not prim or not prim.IsA(UsdShade.Shader):  # a NodeGraph has no shader id: asking makes USD warn
        return None
    shader = UsdShade.Shader(prim)
    file_input = shader.GetInput("file") if shader.GetShaderId() == "UsdUVTexture" else None
    if not file_input:
        return None
    sources = file_input.GetValueProducingAttributes()  # through the material's interface inputs
    attr = sources[0] if sources else file_input.GetAttr()
    value = attr.Get()
    if not isinstance(value, Sdf.AssetPath) or not value.path:
        return None
    if value.resolvedPath:
        return os.path.normcase(os.path.realpath(value.resolvedPath))
    for spec in attr.GetPropertyStack(Usd.TimeCode.Default()):
        if spec.HasDefaultValue():
            return os.path.normcase(os.path.normpath(spec.layer.ComputeAbsolutePath(value.path)))
    return None


def _outside_connection(shaders, root: Sdf.Path) -> str:
    for prim in shaders:
        for attr in prim.GetAttributes():
            for target in attr.GetConnections():
                if not target.HasPrefix(root):
                    return str(target)
    return ""


def _upstream(material, names) -> set[Sdf.Path]:
    """Every prim upstream of the material's outputs ``names``."""
    seen: set[Sdf.Path] = set()
    stack = []
    for output in material.GetOutputs():
        if output.GetBaseName() in names:
            stack += [t.GetPrimPath() for t in output.GetAttr().GetConnections()]
    while stack:
        path = stack.pop()
        if path in seen:
            continue
        seen.add(path)
        prim = material.GetPrim().GetStage().GetPrimAtPath(path)
        if not prim:
            continue
        for attr in prim.GetAttributes():
            stack += [t.GetPrimPath() for t in attr.GetConnections()]
    return seen


def _other_contexts(material, shaders, root: Sdf.Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Outputs of other render contexts (blocked) and the shaders only they use (deactivated)."""
    blocked = sorted(
        o.GetAttr().GetName()
        for o in material.GetOutputs()
        if o.GetBaseName() not in _UNIVERSAL_OUTPUTS and o.GetAttr().GetConnections()
    )
    if not blocked:
        return (), ()
    used = _upstream(material, _UNIVERSAL_OUTPUTS)
    inactive = []
    for prim in shaders:
        if prim.GetPath() in used or prim.GetParent().GetPath() != root:
            continue
        if not any(p.GetPath() in used for p in Usd.PrimRange(prim, _ALL)):
            inactive.append(str(prim.GetPath().MakeRelativePath(root)))
    return tuple(blocked), tuple(sorted(inactive))


def _carried(surface, material, time_code) -> tuple[str, ...]:
    """The old surface's authored inputs other than the base colour, and a connected displacement,
    as ``inspect`` lists them: "roughness", "normal (texture)", ..."""
    out = []
    for shader_input in sorted(surface.GetInputs(), key=lambda i: i.GetBaseName()):
        name = shader_input.GetBaseName()
        if name == BASE_INPUT:
            continue
        attr = shader_input.GetAttr()
        if attr.GetConnections():
            out.append(f"{name} (texture)" if _reads_texture(shader_input) else f"{name} (connected)")
        elif attr.HasAuthoredValue():
            out.append(name)
    displacement = material.GetDisplacementOutput()
    if displacement and displacement.GetAttr().GetConnections():
        out.append("displacement")
    return tuple(out)


def _reads_texture(shader_input) -> bool:
    for attr in shader_input.GetValueProducingAttributes():
        if UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output:
            return UsdShade.Shader(attr.GetPrim()).GetShaderId() == "UsdUVTexture"
    return False


def _free_name(base: str, taken: set[str]) -> str:
    name, n = base, 0
    while name in taken:
        n += 1
        name = f"{base}{n}"
    return name


def base_color_texture(material) -> UsdShade.Shader | None:
    """The UsdUVTexture a material's surface reads its base colour from (ours, in a new material)."""
    surface = preview_surface(material)
    path = _base_texture(surface.GetInput(BASE_INPUT)) if surface else None
    return UsdShade.Shader(material.GetPrim().GetStage().GetPrimAtPath(path)) if path else None


def carried_summary(stage, prim, time_code=None) -> dict:
    """For ``inspect``: how the new material of ``prim`` relates to its old one and what it keeps
    besides the base colour: ``{"how": "edit" | "new", "source": old material or None, "inputs":
    [...], "not_carried": [...], "why": why it is not an edit, or None}``."""
    from .look_source import mtlx_surface
    from .mtlx_carry import carried_inputs

    time_code = Usd.TimeCode.Default() if time_code is None else time_code
    edit = plan_edit(stage, prim, time_code)
    if isinstance(edit, MaterialEdit):
        return {"how": "edit", "source": edit.source, "inputs": list(edit.carried), "not_carried": [], "why": None}
    surface = mtlx_surface(stage, prim, time_code)
    carried, skipped = carried_inputs(surface) if surface is not None else ([], [])
    inputs = [f"{c.name} (texture)" if c.texture is not None else c.name for c in carried]
    skipped = skipped + preview_left_behind(stage, prim, edit, time_code)
    return {"how": "new", "source": None, "inputs": inputs, "not_carried": skipped, "why": edit}


def preview_left_behind(stage, prim, why: str, time_code=None) -> list[str]:
    """The inputs of a UsdPreviewSurface look that cannot be edited (``plan_edit`` says ``why``: its
    network reaches outside its material), which the new surface made instead does not carry: one
    phrase per input the old surface authored besides its base colour ("roughness (texture): ...")."""
    time_code = Usd.TimeCode.Default() if time_code is None else time_code
    choice = material_look(stage, prim, time_code)
    if choice.origin != PREVIEW or choice.preview is None:
        return []
    material = UsdShade.Material(stage.GetPrimAtPath(choice.material))
    return [f"{name}: not carried, {why}" for name in _carried(choice.preview, material, time_code)]
