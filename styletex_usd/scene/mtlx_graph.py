"""The colour a MaterialX surface shows, read off its node graph: one reader for both places a
MaterialX network lives (a USD-native network, ``mtlx_network``; a ``.mtlx`` document, ``mtlx_files``).

Each place wraps its nodes in the small ``Node`` protocol below; this module knows MaterialX's
nodes and nothing of USD or of the MaterialX package, and imports neither (nor numpy: ``inspect``
uses it). What is read:

- the surface: ``standard_surface`` (``base_color`` x ``base``), ``open_pbr_surface``
  (``base_color`` x ``base_weight``), ``UsdPreviewSurface`` (``diffuseColor``), each input's
  default from the node's definition when it is not authored; a transmissive surface
  (``transmission`` or ``transmission_weight`` above 0, or fed by a map) shows its
  ``transmission_color`` instead, and that is read (its base colour is what glass does not show);
- what feeds the colour: a value, or an ``image`` / ``tiledimage`` (``uvtiling``, ``uvoffset``),
  through ``dot`` nodes and ``multiply`` nodes whose other side is a value (folded into the scale);
- what feeds the image's ``texcoord``: ``texcoord`` (index 0, which USD names ``st``) or
  ``geompropvalue`` (the primvar it names), through ``place2d``, ``multiply``, ``add``, ``subtract``
  and ``dot`` nodes whose other side is a value: an affine map of st.

Colours are linear, as MaterialX's values are (the document's ``lin_rec709``); a colour space on the
image's file says how its texels are encoded. Anything else stops the walk with a note, never an
exception: the reader falls back to the surface's colour value and says what it could not read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol

# The surfaces read: category -> (colour input, weight input, default colour, default weight), the
# defaults as the MaterialX 1.39 node definitions give them.
SURFACES: dict[str, tuple[str, str | None, tuple[float, float, float], float]] = {
    "standard_surface": ("base_color", "base", (0.8, 0.8, 0.8), 1.0),
    "open_pbr_surface": ("base_color", "base_weight", (0.8, 0.8, 0.8), 1.0),
    "UsdPreviewSurface": ("diffuseColor", None, (0.18, 0.18, 0.18), 1.0),
}
# A transmissive surface shows this colour: category -> (weight input, colour input, default colour).
TRANSMISSION: dict[str, tuple[str, str, tuple[float, float, float]]] = {
    "standard_surface": ("transmission", "transmission_color", (1.0, 1.0, 1.0)),
    "open_pbr_surface": ("transmission_weight", "transmission_color", (1.0, 1.0, 1.0)),
}
IMAGE_NODES = ("image", "tiledimage")
UV_NODES = ("texcoord", "geompropvalue", "place2d", "multiply", "add", "subtract", "dot")
# Every category this module names, for turning a USD shader id (ND_<category>_<types>) into one.
KNOWN_CATEGORIES = tuple(SURFACES) + IMAGE_NODES + UV_NODES + ("constant", "surfacematerial", "normalmap")
PRIMARY_UV = "st"  # the primvar USD reads for MaterialX texcoord index 0 (UsdMtlx's primary UV set)
_MAX_NODES = 16  # nodes followed from one input before the chain is taken for a cycle
_SRGB_SPACES = ("srgb_texture", "srgb", "srgb_rec709", "g22_rec709", "g22_ap1", "srgb_displayp3")


class Node(Protocol):
    """One node of a network, as the place it comes from presents it."""

    category: str  # the MaterialX node name: "image", "standard_surface", ...
    path: str  # how a message names it: a prim path, or "file.mtlx: element/path"

    def value(self, name: str) -> object | None:
        """The input's value (float, int, str or tuple of floats); None if unauthored or connected."""

    def upstream(self, name: str) -> Node | None:
        """The node whose output the input reads, or None."""

    def file(self, name: str) -> tuple[str, str, str] | None:
        """A filename input: (as authored, resolved absolute path or "", its colour space or "")."""


@dataclass(frozen=True)
class Affine:
    """st -> (a s + b t + c, d s + e t + f)."""

    a: float = 1.0
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0
    e: float = 1.0
    f: float = 0.0

    def then(self, other: Affine) -> Affine:
        """This map, then ``other``."""
        return Affine(
            other.a * self.a + other.b * self.d,
            other.a * self.b + other.b * self.e,
            other.a * self.c + other.b * self.f + other.c,
            other.d * self.a + other.e * self.d,
            other.d * self.b + other.e * self.e,
            other.d * self.c + other.e * self.f + other.f,
        )

    @staticmethod
    def scale_offset(scale: tuple[float, float], offset: tuple[float, float]) -> Affine:
        return Affine(a=scale[0], c=offset[0], e=scale[1], f=offset[1])

    @staticmethod
    def rotation(degrees: float) -> Affine:
        """MaterialX's rotate2d: clockwise by ``degrees``."""
        r = math.radians(degrees)
        return Affine(a=math.cos(r), b=math.sin(r), d=-math.sin(r), e=math.cos(r))

    def is_identity(self) -> bool:
        return self == Affine()


@dataclass(frozen=True)
class MtlxTexture:
    """An image feeding the surface's colour."""

    asset: str  # as authored, for messages
    resolved: str  # absolute path, "" when not found
    encoding: str  # "srgb" or "linear" as its colour space says; "" when it names none (the file decides)
    varname: str  # the primvar its st comes from
    uv: Affine  # applied to that primvar


@dataclass(frozen=True)
class MtlxLook:
    """What a MaterialX surface shows: ``color`` x ``scale`` (linear), or ``texture`` x ``scale`` with
    ``color`` x ``scale`` where the texture cannot be read."""

    surface: str  # the surface's category
    color: tuple[float, float, float]
    scale: tuple[float, float, float]
    texture: MtlxTexture | None = None
    authored: bool = False  # the colour is authored (not the definition's default)
    note: str = ""  # what was not read
    shows: str = "base_color"  # the colour input read: "base_color", "transmission_color", "diffuseColor"

    @property
    def rank(self) -> int:
        """How much it says: 2 a texture, 1 an authored colour, 0 a default."""
        return 2 if self.texture is not None else int(self.authored)


def surface_look(shader: Node) -> MtlxLook | str:
    """The look of a surface shader node, or why it is not read (one phrase)."""
    spec = SURFACES.get(shader.category)
    if spec is None:
        return f"<{shader.path}> is a {shader.category or 'node of no known kind'}, not read"
    color_name, weight_name, default, default_weight = spec
    notes: list[str] = []
    if _transmits(shader, notes):
        weight_name, default_weight = None, 1.0
        _, color_name, default = TRANSMISSION[shader.category]
    look = _surface_colour(shader, color_name, weight_name, default, default_weight, notes)
    return replace(look, shows=color_name)


def _transmits(shader: Node, notes: list[str]) -> bool:
    """Whether the surface lets light through (its transmission weight above 0 or fed by a map)."""
    spec = TRANSMISSION.get(shader.category)
    if spec is None:
        return False
    weight = _floats(shader.value(spec[0]))
    if weight is not None:
        return weight[0] > 0.0
    if shader.upstream(spec[0]) is not None:
        notes.append(f"'{spec[0]}' is connected, taken as transmissive")
        return True
    return False


def _surface_colour(shader: Node, color_name, weight_name, default, default_weight, notes: list[str]) -> MtlxLook:
    weight = default_weight
    if weight_name is not None:
        value = _floats(shader.value(weight_name))
        if value is not None:
            weight = value[0]
        elif shader.upstream(weight_name) is not None:
            notes.append(f"'{weight_name}' is connected, taken as {default_weight:g}")
    scale = (weight, weight, weight)

    node = shader.upstream(color_name)
    if node is None:
        return _constant(shader.category, _color(shader.value(color_name)), default, scale, notes)
    for _ in range(_MAX_NODES):
        if node.category == "dot":
            nxt = node.upstream("in")
            if nxt is None:
                return _constant(shader.category, _color(node.value("in")), default, scale, notes)
            node = nxt
            continue
        if node.category == "constant":
            return _constant(shader.category, _color(node.value("value")), default, scale, notes)
        if node.category == "multiply":
            node, factor = _one_side_connected(node)
            if factor is None:
                notes.append("a multiply of two connected inputs is not read")
                return MtlxLook(shader.category, default, scale, note="; ".join(notes))
            scale = tuple(s * f for s, f in zip(scale, _as3(factor), strict=True))
            continue
        if node.category in IMAGE_NODES:
            return _image_look(shader.category, node, default, scale, notes)
        notes.append(f"'{color_name}' reads <{node.path}>, a {node.category}, not read")
        return MtlxLook(shader.category, default, scale, note="; ".join(notes))
    notes.append(f"'{color_name}' has a chain too long to follow (a cycle?)")
    return MtlxLook(shader.category, default, scale, note="; ".join(notes))


def _constant(surface, color, default, scale, notes) -> MtlxLook:
    return MtlxLook(surface, color or default, scale, authored=color is not None, note="; ".join(notes))


def _image_look(surface: str, image: Node, default, scale, notes: list[str]) -> MtlxLook:
    fallback = _color(image.value("default")) or default
    file = image.file("file")
    if file is None or not file[0]:
        notes.append(f"<{image.path}> has no file")
        return MtlxLook(surface, fallback, scale, note="; ".join(notes))
    uv = Affine()
    if image.category == "tiledimage":  # texcoord * uvtiling - uvoffset (the real-world sizes cancel)
        tiling = _floats(image.value("uvtiling")) or (1.0, 1.0)
        offset = _floats(image.value("uvoffset")) or (0.0, 0.0)
        uv = Affine.scale_offset(_as2(tiling), (-_as2(offset)[0], -_as2(offset)[1]))
    source = _uv_source(image)
    if isinstance(source, str):
        notes.append(source)
        return MtlxLook(surface, fallback, scale, note="; ".join(notes))
    varname, chain = source
    texture = MtlxTexture(file[0], file[1], encoding_of(file[2]), varname, chain.then(uv))
    return MtlxLook(surface, fallback, scale, texture=texture, authored=True, note="; ".join(notes))


def _uv_source(image: Node) -> tuple[str, Affine] | str:
    """(primvar, the map applied to it) for an image's texcoord, or why it cannot be followed."""
    maps: list[Affine] = []  # nearest the image first
    node = image.upstream("texcoord")
    for _ in range(_MAX_NODES):
        if node is None:
            return PRIMARY_UV, _compose(maps)
        category = node.category
        if category == "texcoord":
            index = _floats(node.value("index")) or (0.0,)
            if int(index[0]) != 0:
                return f"<{node.path}> reads texcoord index {int(index[0])}, not read (only index 0, 'st')"
            return PRIMARY_UV, _compose(maps)
        if category == "geompropvalue":
            name = node.value("geomprop")
            if not isinstance(name, str) or not name:
                return f"<{node.path}> names no geomprop"
            return name, _compose(maps)
        if category == "dot":
            node = node.upstream("in")
            continue
        if category == "place2d":
            maps.append(_place2d(node))
            node = node.upstream("texcoord")
            continue
        if category in ("multiply", "add", "subtract"):
            step = _arithmetic(node)
            if isinstance(step, str):
                return step
            maps.append(step[1])
            node = step[0]
            continue
        return f"the texcoord of <{image.path}> comes from <{node.path}>, a {category}, not read"
    return f"the texcoord of <{image.path}> has a chain too long to follow (a cycle?)"


def _compose(maps: list[Affine]) -> Affine:
    out = Affine()
    for step in reversed(maps):  # the farthest from the image applies first
        out = out.then(step)
    return out


def _place2d(node: Node) -> Affine:
    """MaterialX place2d: SRT order ((st - pivot) / scale, rotated, - offset, + pivot), or TRS."""
    pivot = _as2(_floats(node.value("pivot")) or (0.0, 0.0))
    scale = _as2(_floats(node.value("scale")) or (1.0, 1.0))
    rotate = (_floats(node.value("rotate")) or (0.0,))[0]
    offset = _as2(_floats(node.value("offset")) or (0.0, 0.0))
    order = int((_floats(node.value("operationorder")) or (0.0,))[0])
    inv = tuple(1.0 / s if s else 0.0 for s in scale)
    shift = Affine.scale_offset((1.0, 1.0), (-pivot[0], -pivot[1]))
    back = Affine.scale_offset((1.0, 1.0), pivot)
    scaled = Affine.scale_offset(inv, (0.0, 0.0))
    moved = Affine.scale_offset((1.0, 1.0), (-offset[0], -offset[1]))
    steps = (scaled, Affine.rotation(rotate), moved) if order == 0 else (moved, Affine.rotation(rotate), scaled)
    out = shift
    for step in (*steps, back):
        out = out.then(step)
    return out


def _arithmetic(node: Node) -> tuple[Node, Affine] | str:
    """A multiply / add / subtract of the texcoord and a value, as (upstream node, affine map)."""
    first, second = node.upstream("in1"), node.upstream("in2")
    if (first is None) == (second is None):
        return f"<{node.path}> ({node.category}) needs exactly one connected input to be read"
    upstream = first if first is not None else second
    value = _floats(node.value("in2" if first is not None else "in1"))
    if value is None:
        value = (1.0,) if node.category == "multiply" else (0.0,)
    v = _as2(value)
    if node.category == "multiply":
        return upstream, Affine.scale_offset(v, (0.0, 0.0))
    if node.category == "add":
        return upstream, Affine.scale_offset((1.0, 1.0), v)
    if first is not None:  # st - v
        return upstream, Affine.scale_offset((1.0, 1.0), (-v[0], -v[1]))
    return upstream, Affine.scale_offset((-1.0, -1.0), v)  # v - st


def _one_side_connected(node: Node) -> tuple[Node | None, tuple[float, ...] | None]:
    first, second = node.upstream("in1"), node.upstream("in2")
    if (first is None) == (second is None):
        return None, None
    value = _floats(node.value("in2" if first is not None else "in1")) or (1.0,)
    return (first if first is not None else second), value


def encoding_of(colorspace: str) -> str:
    """The encoding a colour space names: "srgb", "linear", or "" (none, or unknown: the file decides)."""
    name = (colorspace or "").strip().lower()
    if not name:
        return ""
    if name in _SRGB_SPACES or name.startswith("srgb"):
        return "srgb"
    if name.startswith("lin") or name in ("raw", "acescg", "aces2065-1", "scene_linear", "data"):
        return "linear"
    return ""


def _floats(value) -> tuple[float, ...] | None:
    """A number or vector as finite floats, or None."""
    if value is None or isinstance(value, (str, bytes)):
        return None
    items = value if isinstance(value, (tuple, list)) else (value,)
    try:
        out = tuple(float(x) for x in items)
    except (TypeError, ValueError):
        return None
    return out if out and all(math.isfinite(x) for x in out) else None


def _color(value) -> tuple[float, float, float] | None:
    floats = _floats(value)
    if floats is None or len(floats) < 3:
        return None
    return floats[0], floats[1], floats[2]


def _as2(value: tuple[float, ...]) -> tuple[float, float]:
    return (value[0], value[0]) if len(value) == 1 else (value[0], value[1])


def _as3(value: tuple[float, ...]) -> tuple[float, float, float]:
    return (value[0],) * 3 if len(value) < 3 else (value[0], value[1], value[2])
