"""What a MaterialX surface sets besides its base colour, as UsdPreviewSurface inputs, so that the new
material of an asset whose look is MaterialX keeps its maps (``write_layer``).

The new material of such an asset is a UsdPreviewSurface (every client reads it, and usd-core has no
MaterialX node definitions to validate an mtlx network against), so each input that UsdPreviewSurface
has is carried over from the surface node, read through ``mtlx_graph``'s ``Node`` protocol:

| UsdPreviewSurface | standard_surface | open_pbr_surface | ND_UsdPreviewSurface |
|---|---|---|---|
| roughness | specular_roughness | specular_roughness | roughness |
| metallic | metalness | base_metalness | metallic |
| clearcoat / clearcoatRoughness | coat / coat_roughness | coat_weight / coat_roughness | same |
| ior | specular_IOR | specular_ior | ior |
| opacity | opacity (its first channel) | geometry_opacity | opacity, opacityThreshold |
| emissiveColor | emission_color x emission | emission_color (when emission_luminance > 0) | emissiveColor |
| normal | normal <- normalmap <- image | geometry_normal <- normalmap <- image | normal |
| occlusion | - | - | occlusion |

A value is carried as a value (the node definition's default where the surface leaves it unset and
the default differs from UsdPreviewSurface's, e.g. standard_surface's roughness 0.2); an image as a
UsdUVTexture reading the same file through the same primvar (a normal map's image with scale 2 and
bias -1, raw). What cannot be carried (an input fed by a node graph this reader does not follow) is
named in ``Carried.note``-free ``skipped`` phrases. numpy-free and USD-free: ``inspect`` uses it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .mtlx_graph import IMAGE_NODES, Node, _uv_source, encoding_of

# category -> [(UsdPreviewSurface input, its type, the surface's input, default or None)]
_MAPS: dict[str, list[tuple[str, str, str, object]]] = {
    "standard_surface": [
        ("roughness", "float", "specular_roughness", 0.2),
        ("metallic", "float", "metalness", None),
        ("clearcoat", "float", "coat", None),
        ("clearcoatRoughness", "float", "coat_roughness", None),
        ("ior", "float", "specular_IOR", None),
        ("opacity", "float", "opacity", None),
        ("normal", "normal3f", "normal", None),
    ],
    "open_pbr_surface": [
        ("roughness", "float", "specular_roughness", 0.3),
        ("metallic", "float", "base_metalness", None),
        ("clearcoat", "float", "coat_weight", None),
        ("clearcoatRoughness", "float", "coat_roughness", None),
        ("ior", "float", "specular_ior", None),
        ("opacity", "float", "geometry_opacity", None),
        ("normal", "normal3f", "geometry_normal", None),
    ],
    "UsdPreviewSurface": [
        (name, kind, name, None)
        for name, kind in (
            ("roughness", "float"),
            ("metallic", "float"),
            ("clearcoat", "float"),
            ("clearcoatRoughness", "float"),
            ("ior", "float"),
            ("opacity", "float"),
            ("opacityThreshold", "float"),
            ("emissiveColor", "color3f"),
            ("occlusion", "float"),
            ("normal", "normal3f"),
        )
    ],
}
_MAX_DOTS = 8


@dataclass(frozen=True)
class CarriedTexture:
    """An image a carried input reads."""

    resolved: str  # absolute path of the file
    asset: str  # as authored, for messages
    varname: str  # the primvar its st comes from
    output: str  # the UsdUVTexture output read: "rgb" or "r"
    raw: bool  # read as data (a normal map, roughness), not as sRGB colour
    scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bias: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Carried:
    """One UsdPreviewSurface input the new material sets: a value or a texture."""

    name: str
    type_name: str  # "float", "color3f", "normal3f"
    value: object = None  # float or (r, g, b)
    texture: CarriedTexture | None = None


def carried_inputs(surface: Node) -> tuple[list[Carried], list[str]]:
    """(the inputs to set, phrases for what could not be carried) of a MaterialX surface node."""
    carried: list[Carried] = []
    skipped: list[str] = []
    for name, type_name, source, default in _MAPS.get(surface.category, []):
        normal = name == "normal"
        found = _normal(surface, source) if normal else _input(surface, source, name, type_name, default)
        if isinstance(found, str):
            skipped.append(found)
        elif found is not None:
            carried.append(found)
    emission = _emission(surface)
    if isinstance(emission, str):
        skipped.append(emission)
    elif emission is not None:
        carried.append(emission)
    return carried, skipped


def _input(surface: Node, source: str, name: str, type_name: str, default) -> Carried | str | None:
    value = surface.value(source)
    if value is not None:
        return Carried(name, type_name, value=_narrow(value, type_name))
    node = _through_dots(surface.upstream(source))
    if node is None:
        return Carried(name, type_name, value=default) if default is not None else None
    if node.category not in IMAGE_NODES:
        return f"{name}: '{source}' reads <{node.path}>, a {node.category}"
    texture = _texture(node, "rgb" if type_name != "float" else "r", raw=type_name == "float")
    return Carried(name, type_name, texture=texture) if not isinstance(texture, str) else f"{name}: {texture}"


def _normal(surface: Node, source: str) -> Carried | str | None:
    node = _through_dots(surface.upstream(source))
    if node is None:
        return None
    if node.category != "normalmap":
        return f"normal: '{source}' reads <{node.path}>, a {node.category}"
    image = _through_dots(node.upstream("in"))
    if image is None or image.category not in IMAGE_NODES:
        return f"normal: <{node.path}> reads no image"
    texture = _texture(image, "rgb", raw=True, scale=(2.0, 2.0, 2.0, 1.0), bias=(-1.0, -1.0, -1.0, 0.0))
    return Carried("normal", "normal3f", texture=texture) if not isinstance(texture, str) else f"normal: {texture}"


def _emission(surface: Node) -> Carried | str | None:
    """standard_surface: emission_color x emission; open_pbr: emission_color where it glows."""
    if surface.category not in ("standard_surface", "open_pbr_surface"):
        return None
    weight_name = "emission" if surface.category == "standard_surface" else "emission_luminance"
    weight = surface.value(weight_name)
    weight = float(weight[0] if isinstance(weight, tuple) else weight) if weight is not None else 0.0
    if weight <= 0.0:
        return None
    scale = weight if surface.category == "standard_surface" else 1.0
    value = surface.value("emission_color")
    if value is not None:
        rgb = _narrow(value, "color3f")
        return Carried("emissiveColor", "color3f", value=tuple(c * scale for c in rgb))
    node = _through_dots(surface.upstream("emission_color"))
    if node is None:
        return Carried("emissiveColor", "color3f", value=(scale, scale, scale))
    if node.category not in IMAGE_NODES:
        return f"emissiveColor: 'emission_color' reads <{node.path}>, a {node.category}"
    texture = _texture(node, "rgb", raw=False, scale=(scale, scale, scale, 1.0))
    return Carried("emissiveColor", "color3f", texture=texture) if not isinstance(texture, str) else texture


def _texture(image: Node, output: str, *, raw: bool, scale=(1.0,) * 4, bias=(0.0,) * 4) -> CarriedTexture | str:
    file = image.file("file")
    if file is None or not file[0]:
        return f"<{image.path}> has no file"
    if not file[1]:
        return f"<{image.path}> reads @{file[0]}@, not found"
    source = _uv_source(image)
    if isinstance(source, str):
        return source
    varname, uv = source
    if not uv.is_identity() or image.category == "tiledimage":
        return f"<{image.path}> maps its texcoord (not carried)"
    encoding = encoding_of(file[2])
    return CarriedTexture(
        resolved=file[1],
        asset=file[0],
        varname=varname,
        output=output,
        raw=raw or encoding == "linear",
        scale=tuple(scale),
        bias=tuple(bias),
    )


def _through_dots(node: Node | None) -> Node | None:
    for _ in range(_MAX_DOTS):
        if node is None or node.category != "dot":
            return node
        node = node.upstream("in")
    return node


def _narrow(value, type_name: str):
    """A MaterialX value as the UsdPreviewSurface input's: a float, or an (r, g, b) triple."""
    values = value if isinstance(value, tuple) else (value,)
    values = tuple(float(v) for v in values)
    if type_name == "float":
        return values[0]
    return values[:3] if len(values) >= 3 else (values[0],) * 3
