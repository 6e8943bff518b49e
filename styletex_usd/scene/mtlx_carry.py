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
named in ``Carried.note``-free ``skipped`` phrases, and so is every input of a lobe UsdPreviewSurface
does not have, where the surface uses it (``_NOT_IN_PREVIEW``: subsurface, transmission, sheen or
fuzz, thin film, anisotropy, diffuse roughness, specular and coat tints, thin walls, a
UsdPreviewSurface node's displacement), with the maps that fed it: ``"subsurface: from
@tex/king_scattering.jpg@ (subsurface_color from @tex/king_base.jpg@): UsdPreviewSurface has no
subsurface scattering"``. numpy-free and USD-free: ``inspect`` uses it.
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
            ("specularColor", "color3f"),
            ("useSpecularWorkflow", "int"),
        )
    ],
}

_OPAQUE = "UsdPreviewSurface has no transmission: the new surface is opaque"
_TINT = "UsdPreviewSurface's metallic workflow has no specular tint"
_FILM = "UsdPreviewSurface has no thin film"
_COAT_NORMAL = "UsdPreviewSurface's clearcoat has no normal of its own"
# category -> [(input, its default, inputs that go with it, (input that must be on, its off value) or
# None, why it is not carried)]: the lobes UsdPreviewSurface has no input for. An input is "used"
# when it is connected or its value is not the default.
_NOT_IN_PREVIEW: dict[str, list[tuple[str, object, tuple[str, ...], tuple[str, object] | None, str]]] = {
    "standard_surface": [
        ("subsurface", 0.0, ("subsurface_color", "subsurface_radius", "subsurface_scale", "subsurface_anisotropy"),
         None, "UsdPreviewSurface has no subsurface scattering"),
        ("transmission", 0.0, ("transmission_color", "transmission_depth", "transmission_scatter",
         "transmission_scatter_anisotropy", "transmission_dispersion", "transmission_extra_roughness"), None, _OPAQUE),
        ("sheen", 0.0, ("sheen_color", "sheen_roughness"), None, "UsdPreviewSurface has no sheen"),
        ("thin_film_thickness", 0.0, ("thin_film_IOR",), None, _FILM),
        ("specular_anisotropy", 0.0, ("specular_rotation",), None, "UsdPreviewSurface's specular is isotropic"),
        ("diffuse_roughness", 0.0, (), None, "UsdPreviewSurface's diffuse is Lambertian"),
        ("specular", 1.0, (), None, "UsdPreviewSurface has no specular weight"),
        ("specular_color", (1.0, 1.0, 1.0), (), None, _TINT),
        ("coat_color", (1.0, 1.0, 1.0), (), ("coat", 0.0), "UsdPreviewSurface's clearcoat is untinted"),
        ("coat_normal", None, (), ("coat", 0.0), _COAT_NORMAL),
        ("thin_walled", False, (), None, "UsdPreviewSurface has no thin-walled mode"),
    ],
    "open_pbr_surface": [
        ("subsurface_weight", 0.0, ("subsurface_color", "subsurface_radius", "subsurface_radius_scale",
         "subsurface_scatter_anisotropy"), None, "UsdPreviewSurface has no subsurface scattering"),
        ("transmission_weight", 0.0, ("transmission_color", "transmission_depth", "transmission_scatter",
         "transmission_scatter_anisotropy", "transmission_dispersion_scale", "transmission_dispersion_abbe_number"),
         None, _OPAQUE),
        ("fuzz_weight", 0.0, ("fuzz_color", "fuzz_roughness"), None, "UsdPreviewSurface has no fuzz (sheen)"),
        ("thin_film_weight", 0.0, ("thin_film_thickness", "thin_film_ior"), None, _FILM),
        ("specular_roughness_anisotropy", 0.0, (), None, "UsdPreviewSurface's specular is isotropic"),
        ("base_diffuse_roughness", 0.0, (), None, "UsdPreviewSurface's diffuse is Lambertian"),
        ("specular_weight", 1.0, (), None, "UsdPreviewSurface has no specular weight"),
        ("specular_color", (1.0, 1.0, 1.0), (), None, _TINT),
        ("coat_color", (1.0, 1.0, 1.0), (), ("coat_weight", 0.0), "UsdPreviewSurface's clearcoat is untinted"),
        ("geometry_coat_normal", None, (), ("coat_weight", 0.0), _COAT_NORMAL),
        ("geometry_thin_walled", False, (), None, "UsdPreviewSurface has no thin-walled mode"),
    ],
    "UsdPreviewSurface": [
        ("displacement", 0.0, (), None, "the new material has no displacement"),
    ],
}  # fmt: skip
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
    return carried, skipped + not_in_preview(surface)


def not_in_preview(surface: Node) -> list[str]:
    """Every lobe of ``surface`` that UsdPreviewSurface has no input for and the surface uses (see
    ``_NOT_IN_PREVIEW``), one phrase each: what it is set to, the inputs with it that read maps, why."""
    phrases = []
    for name, default, related, needs, why in _NOT_IN_PREVIEW.get(surface.category, []):
        if needs is not None and _setting(surface, *needs) is None:
            continue
        setting = _setting(surface, name, default)
        if setting is None:
            continue
        fed = [f"{other} {_setting(surface, other, None)}" for other in related if surface.upstream(other) is not None]
        detail = f" ({', '.join(fed)})" if fed else ""
        phrases.append(f"{name}: {setting}{detail}: {why}")
    return phrases


def _setting(surface: Node, name: str, default) -> str | None:
    """How ``surface`` sets the input: "from <map>" when connected, its value when that is not
    ``default`` (None: any value counts), else None."""
    node = _through_dots(surface.upstream(name))
    if node is not None:
        file = node.file("file") if node.category in IMAGE_NODES else None
        return f"from @{file[0]}@" if file and file[0] else f"from <{node.path}>, a {node.category}"
    value = surface.value(name)
    if value is None or (default is not None and _equal(value, default)):
        return None
    return _spell(value)


def _equal(value, default) -> bool:
    """Whether a MaterialX value is ``default`` (a scalar default stands for every channel)."""
    try:
        values = [float(v) for v in (value if isinstance(value, tuple) else (value,))]
        defaults = [float(d) for d in (default if isinstance(default, tuple) else (default,))]
    except (TypeError, ValueError):
        return False
    defaults = defaults * len(values) if len(defaults) == 1 else defaults
    return values == defaults


def _spell(value) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{float(v):g}" for v in value) + ")"
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _input(surface: Node, source: str, name: str, type_name: str, default) -> Carried | str | None:
    value = surface.value(source)
    if value is not None:
        return Carried(name, type_name, value=_narrow(value, type_name))
    node = _through_dots(surface.upstream(source))
    if node is None:
        return Carried(name, type_name, value=default) if default is not None else None
    if node.category not in IMAGE_NODES or type_name == "int":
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
    if type_name == "int":
        return int(values[0])
    if type_name == "float":
        return values[0]
    return values[:3] if len(values) >= 3 else (values[0],) * 3
