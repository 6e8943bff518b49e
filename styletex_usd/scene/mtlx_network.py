"""MaterialX networks authored in USD: a material's ``outputs:mtlx:surface`` and the shaders behind
it (``ND_standard_surface_surfaceshader``, ``ND_image_color3`` ... inside node graphs), read for the
colour they show by ``mtlx_graph``.

USD resolves a connection through node-graph outputs and interface inputs itself
(``GetValueProducingAttributes``), so a node here is a ``UsdShade.Shader``. A ``file`` input's
colour space is its ``colorSpace`` metadata, else the nearest ``colorSpace`` an ancestor prim
authors; none means the file decides. numpy-free (``inspect`` uses it).
"""

from __future__ import annotations

from pxr import Sdf, Tf, UsdShade

from .mtlx_graph import KNOWN_CATEGORIES, MtlxLook, surface_look

RENDER_CONTEXT = "mtlx"
# Longest first, so "tiledimage" is not taken for "image"... and "open_pbr_surface" stays whole.
_BY_LENGTH = sorted(KNOWN_CATEGORIES, key=len, reverse=True)


def network_look(material, time_code) -> MtlxLook | str | None:
    """The look of ``material``'s mtlx surface; a phrase saying why it is not read; None without one."""
    output = material.GetSurfaceOutput(RENDER_CONTEXT)
    if not output or not output.HasConnectedSource():
        return None
    try:
        shader, _, _ = material.ComputeSurfaceSource(RENDER_CONTEXT)
        if not shader:
            return f"<{material.GetPath()}> has an mtlx surface that reaches no shader"
        return surface_look(UsdNode(shader, time_code))
    except Tf.ErrorException as exc:  # a broken network is the scene's problem, not ours
        text = str(exc).strip()
        return f"<{material.GetPath()}> mtlx surface could not be read: {text.splitlines()[0] if text else exc}"


def category_of(shader_id: str) -> str:
    """``ND_image_color3`` -> ``image``; an id of no known node is returned as it is."""
    if shader_id.startswith("ND_"):
        rest = shader_id[3:]
        for category in _BY_LENGTH:
            if rest == category or rest.startswith(category + "_"):
                return category
    return shader_id


class UsdNode:
    """A ``UsdShade.Shader`` as ``mtlx_graph.Node``."""

    def __init__(self, shader, time_code) -> None:
        self.shader = shader
        self.t = time_code
        self.path = str(shader.GetPath())
        self.category = category_of(shader.GetShaderId() or "")

    def _source(self, name: str):
        shader_input = self.shader.GetInput(name)
        if not shader_input:
            return None, None
        for attr in shader_input.GetValueProducingAttributes():
            if UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output:
                return shader_input, UsdNode(UsdShade.Shader(attr.GetPrim()), self.t)
            return shader_input, attr
        return shader_input, None

    def value(self, name: str):
        _, source = self._source(name)
        if source is None or isinstance(source, UsdNode):
            return None
        return _plain(source.Get(self.t))

    def upstream(self, name: str):
        _, source = self._source(name)
        return source if isinstance(source, UsdNode) else None

    def file(self, name: str):
        shader_input, source = self._source(name)
        if source is None or isinstance(source, UsdNode):
            return None
        asset = source.Get(self.t)
        if not isinstance(asset, Sdf.AssetPath) or not asset.path:
            return None
        return asset.path, str(asset.resolvedPath or ""), _color_space(shader_input.GetAttr(), source)


def _color_space(*attrs) -> str:
    for attr in attrs:
        if attr.HasColorSpace():
            return str(attr.GetColorSpace())
    prim = attrs[0].GetPrim()
    while prim and not prim.IsPseudoRoot():  # colorSpace is inherited down namespace
        value = prim.GetMetadata("colorSpace") if prim.HasMetadata("colorSpace") else None
        if value:
            return str(value)
        prim = prim.GetParent()
    return ""


def _plain(value):
    """A USD value as what ``mtlx_graph`` reads: float, int, str or a tuple of floats."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    try:
        return tuple(float(x) for x in value)
    except TypeError:
        return str(value)
