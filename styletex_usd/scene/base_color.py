"""What each mesh showed before it is restyled: its albedo, as a content guide for a painter.

Each triangle shows what a UsdPreviewSurface renderer would give it:

1. its material: a ``materialBind`` GeomSubset's bound material for the subset's triangles, the
   mesh's bound material (``ComputeBoundMaterial``: inherited and collection bindings included)
   elsewhere;
2. that material read through the surface ``look_source.material_look`` chooses: a UsdPreviewSurface
   (the universal render context): its ``diffuseColor`` value, the schema's default (0.18 grey) when
   none is authored, or a ``UsdUVTexture`` connected to it (``rgb`` or one of ``r``/``g``/``b``;
   ``scale`` and ``bias`` applied in linear, as the texture node does; st from a
   ``UsdPrimvarReader_float2``, optionally through ``UsdTransform2d`` nodes, that names a primvar
   of the mesh); or a MaterialX surface, in USD or in a ``.mtlx`` file USD could not compose
   (``mtlx_graph``): its base colour times its weight, or its image through its uv map, the image
   decoded as its colour space says; a transmissive one (glass) its transmission colour instead;
3. without a material, or with one neither surface can be read from: ``displayColor``
   (any interpolation, indexed or not, a constant one inherited from an ancestor included);
4. with none of those: nothing, ``BaseColor.NONE_GREY`` ("none").

USD colour values (diffuseColor, displayColor, a texture's fallback) are linear and are encoded to
sRGB. A texture is decoded by ``io.images.read_image_rgb``, whose file metadata decides whether its
values are linear (EXR, HDR) or sRGB; ``sourceColorSpace`` is not consulted. Textures are read at
most ``MAX_TEXTURE_SIDE`` pixels on a side: a content guide needs no more.

A mesh shows one texture at most (``BaseColor`` holds one): the first readable one in triangle order.
Triangles whose material reads another texture get that texture's ``fallback`` when authored, else
the shader's own diffuseColor value, else the default, and ``source`` says so. The same fallback
covers a texture that cannot be used (file not found or unreadable, no such primvar on the mesh,
a node this reader does not know): a scene oddity never raises here; ``source`` names it. A file the
look reads that does not resolve or cannot be opened (the colour texture, or the alpha of a cut-out)
is also listed in ``BaseColor.unreadable`` (mesh, material, input, path, why), which the run warns of.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Ar, Tf, Usd, UsdGeom, UsdShade

from ..datatypes import BaseColor, MeshData, UnreadableInput
from ..errors import InputError
from ..io.images import is_linear_image, linear_to_srgb, read_image_alpha, read_image_rgb, srgb_to_linear
from .look_source import DISPLAY, PREVIEW, MaterialLook, material_look
from .mtlx_graph import MtlxLook
from .primvars import flatten_to_corners, primvar_elements

MAX_TEXTURE_SIDE = 2048
PREVIEW_DIFFUSE_DEFAULT = (0.18, 0.18, 0.18)  # UsdPreviewSurface's diffuseColor fallback (linear)
# Bumped whenever the same scene would give other colours, so keys built on an identity change too.
IDENTITY_VERSION = "styletex-base-color/3"  # 2: MaterialX materials are read; 3: cut-outs' alpha
_CHANNELS = ("rgb", "r", "g", "b")
_MAX_ST_NODES = 8  # UsdTransform2d nodes followed before a chain is taken for a cycle


@dataclass(frozen=True)
class _StTransform:
    """A UsdTransform2d: st * scale, rotated counter-clockwise by ``rotation`` degrees, translated."""

    scale: tuple[float, float]
    rotation: float
    translation: tuple[float, float]


@dataclass(frozen=True)
class _StSource:
    """Where a texture's st comes from: a primvar of the mesh or a constant, then transforms
    (applied first to last)."""

    varname: str | None
    constant: tuple[float, float] = (0.0, 0.0)
    transforms: tuple[_StTransform, ...] = ()
    affine: tuple[float, ...] | None = None  # a MaterialX uv map (a, b, c, d, e, f), after the transforms


@dataclass(frozen=True)
class _TextureNode:
    """A UsdUVTexture feeding diffuseColor, as authored; equal nodes show the same texture."""

    asset: str  # the asset path as authored, for messages
    resolved: str  # "" when the resolver found nothing
    channel: str  # one of _CHANNELS
    scale: tuple[float, ...]
    bias: tuple[float, ...]
    st: _StSource
    encoding: str = ""  # "srgb" / "linear" as a MaterialX colour space says; "": the file decides
    # A cut-out: the surface's opacity reads this texture's alpha (times alpha_scale plus alpha_bias).
    alpha: bool = False
    alpha_scale: float = 1.0
    alpha_bias: float = 0.0
    opacity_threshold: float = 0.0


@dataclass
class _Look:
    """What one material (or the lack of one) shows: a colour, a texture over a fallback colour, or
    displayColor."""

    description: str
    color: np.ndarray | None = None  # (3,) sRGB: the constant, or the texture's fallback
    texture: _TextureNode | None = None
    texture_label: str = ""  # how the fallback colour reads in a message: "diffuseColor", ...
    display: bool = False
    note: str = ""  # why displayColor is used although a material is bound
    digest: str = ""  # sha256 of the .mtlx file the look was read from
    material: str = ""  # the material's path, for a warning about an input it cannot read
    input_name: str = ""  # the material input the texture feeds: "diffuseColor", "base_color", ...


@dataclass
class _LoadedTexture:
    node: _TextureNode
    image: np.ndarray  # (H, W, 3) float32 sRGB
    corners: np.ndarray  # (F, 3, 2) float32 st
    file_sha256: str
    alpha: np.ndarray | None = None  # (H, W) float32 opacity, for a cut-out


@dataclass
class _Group:
    """The triangles one material (or none) covers."""

    look: _Look
    triangles: np.ndarray  # (K,) int64, ascending
    textured: bool = False
    description: str = ""
    colors: np.ndarray | None = None  # (K, 3, 3) sRGB per corner when not a plain colour
    none: bool = False  # shows nothing: NONE_GREY


def read_base_color(stage, mesh: MeshData, time: float | None = None) -> BaseColor:
    """The albedo ``mesh`` showed on ``stage`` at ``time`` (None = the default time code), as a
    ``BaseColor`` over ``mesh``'s triangles. Never raises for a scene oddity (see the module)."""
    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    prim = stage.GetPrimAtPath(mesh.prim_path)
    if not prim or not prim.IsValid():
        return _none(f"none (<{mesh.prim_path}> is not on the stage)")
    if mesh.triangle_count == 0:
        return _none("none")
    return _Reader(stage, prim, mesh, time_code).read()


def _none(source: str, unreadable: tuple[UnreadableInput, ...] = ()) -> BaseColor:
    return BaseColor(source=source, identity=_identity([b"none"]), unreadable=unreadable)


def _identity(parts: list[bytes]) -> str:
    digest = hashlib.sha256(IDENTITY_VERSION.encode())
    for part in parts:
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.hexdigest()


def _array_bytes(array: np.ndarray) -> bytes:
    array = np.ascontiguousarray(array)
    return f"{array.dtype.str}{array.shape}".encode() + array.tobytes()


class _Reader:
    def __init__(self, stage, prim, mesh: MeshData, time_code) -> None:
        self.stage = stage
        self.prim = prim
        self.mesh = mesh
        self.t = time_code
        counts = prim.GetAttribute("faceVertexCounts").Get(time_code)
        self.face_count = len(counts) if counts is not None else int(mesh.triangle_face.max(initial=-1)) + 1
        self._display: tuple[np.ndarray | None, str] | None = None
        self.unreadable: list[UnreadableInput] = []  # the look's files that cannot be read
        self._open_errors: dict[str, str] = {}  # resolved path -> why it cannot be opened

    def read(self) -> BaseColor:
        groups = self._groups()
        loaded = self._choose_texture(groups)
        if all(group.none for group in groups):
            notes = [group.description for group in groups if group.description != "none"]
            return _none(notes[0] if notes else "none", tuple(self.unreadable))

        f = self.mesh.triangle_count
        corner_colors = np.empty((f, 3, 3), dtype=np.float32)
        textured = np.zeros(f, dtype=bool)
        for group in groups:
            if group.colors is not None:
                corner_colors[group.triangles] = group.colors
            elif group.none:
                corner_colors[group.triangles] = BaseColor.NONE_GREY
            else:
                corner_colors[group.triangles] = group.look.color
            textured[group.triangles] = group.textured
        source = " + ".join(dict.fromkeys(group.description for group in groups))
        parts = [b"colors", _array_bytes(corner_colors)]
        parts += [digest.encode() for digest in dict.fromkeys(g.look.digest for g in groups) if digest]
        unreadable = tuple(self.unreadable)
        if loaded is None:
            return BaseColor(
                source=source, identity=_identity(parts), corner_colors=corner_colors, unreadable=unreadable
            )
        node = loaded.node
        parts += [
            b"texture",
            loaded.file_sha256.encode(),
            f"{node.channel} {node.scale} {node.bias} {node.encoding} {MAX_TEXTURE_SIDE}".encode(),
            f"alpha {node.alpha} {node.alpha_scale} {node.alpha_bias} {node.opacity_threshold}".encode(),
            _array_bytes(loaded.corners),
            _array_bytes(textured),
        ]
        return BaseColor(
            source=source,
            identity=_identity(parts),
            corner_colors=corner_colors,
            texture=loaded.image,
            texture_uv=loaded.corners,
            textured=None if textured.all() else textured,
            alpha=loaded.alpha,
            opacity_threshold=node.opacity_threshold if loaded.alpha is not None else 0.0,
            unreadable=unreadable,
        )

    # -- which material each triangle shows ------------------------------------------------------

    def _groups(self) -> list[_Group]:
        """One group per material (or none), in the order of their first triangle."""
        keys: dict[tuple[str, str], int] = {}
        materials: list[MaterialLook] = []

        def index_of(prim) -> int:
            choice = material_look(self.stage, prim, self.t)
            if choice.key not in keys:
                keys[choice.key] = len(materials)
                materials.append(choice)
            return keys[choice.key]

        owner = np.full(self.mesh.triangle_count, index_of(self.prim), dtype=np.int64)
        for subset in self.mesh.subsets:
            if subset.family != UsdShade.Tokens.materialBind:
                continue
            subset_prim = self.stage.GetPrimAtPath(subset.path)
            if subset_prim and subset.triangles.size:
                owner[subset.triangles] = index_of(subset_prim)

        first = {}
        for index in np.unique(owner):
            first[int(index)] = int(np.argmax(owner == index))
        groups = []
        for index in sorted(first, key=first.get):
            look = self._look(materials[index])
            groups.append(_Group(look=look, triangles=np.flatnonzero(owner == index).astype(np.int64)))
        for group in groups:
            self._settle(group)
        return groups

    def _settle(self, group: _Group) -> None:
        """The group's colours and description, a texture aside (``_choose_texture`` decides those)."""
        look = group.look
        if not look.display:
            group.description = look.description
            return
        corners, what = self._display_corners()
        if corners is None:  # ``what`` says why displayColor is unusable, "" when there is none
            group.none = True
            notes = [text for text in (what, look.note) if text]
            group.description = f"none ({'; '.join(notes)})" if notes else "none"
            return
        group.colors = corners[group.triangles]
        group.description = f"displayColor ({'; '.join(text for text in (what, look.note) if text)})"

    def _choose_texture(self, groups: list[_Group]) -> _LoadedTexture | None:
        """The first readable texture in triangle order; every other textured group falls back."""
        loaded: _LoadedTexture | None = None
        failures: dict[_TextureNode, str] = {}
        for group in groups:
            node = group.look.texture
            if node is None:
                continue
            if loaded is not None and node == loaded.node:
                group.textured = True
                continue
            if loaded is not None:
                reason = "not used: one texture per mesh"
                if not node.resolved:  # not read, but the look still reads a file that is not there
                    self._unreadable(group.look, node, "not found")
            elif node in failures:
                reason = failures[node]
            else:
                result = self._load(node)
                if isinstance(result, str):
                    reason = failures[node] = result
                    if result in ("not found", "unreadable"):
                        why = self._open_errors.get(node.resolved, result)
                        self._unreadable(group.look, node, why)
                        if node.alpha:  # the cut-out reads the same file: its silhouette is lost too
                            self._unreadable(group.look, node, why, "opacity")
                else:
                    if node.alpha and result.alpha is None and node.resolved in self._open_errors:
                        self._unreadable(group.look, node, self._open_errors[node.resolved], "opacity")
                    loaded = result
                    group.textured = True
                    continue
            group.description = f"{group.look.texture_label} (texture @{node.asset}@ {reason})"
        return loaded

    def _unreadable(self, look: _Look, node: _TextureNode, reason: str, input_name: str = "") -> None:
        problem = UnreadableInput(
            prim=str(self.mesh.prim_path),
            material=look.material,
            input=input_name or look.input_name or "diffuseColor",
            path=node.asset,
            reason=reason,
        )
        if problem not in self.unreadable:
            self.unreadable.append(problem)

    def _unreadable_file(self, choice: MaterialLook) -> None:
        problem = UnreadableInput(
            prim=str(self.mesh.prim_path),
            material=choice.material,
            input="surface",
            path=choice.mtlx_file,
            reason=choice.file_problem,
        )
        if problem not in self.unreadable:
            self.unreadable.append(problem)

    # -- one material -----------------------------------------------------------------------------

    def _look(self, choice: MaterialLook) -> _Look:
        if choice.origin == DISPLAY:
            if choice.file_problem:  # the .mtlx file the material lives in cannot be read at all
                self._unreadable_file(choice)
            return _Look("displayColor", display=True, note=choice.note, digest=choice.mtlx_sha256)
        if choice.origin != PREVIEW:
            look = self._mtlx(choice.origin, choice.mtlx, choice.mtlx_sha256)
            look.material, look.input_name = choice.material, _mtlx_input(choice.mtlx)
            return look
        try:
            look = self._diffuse(choice.preview)
            look.material, look.input_name = choice.material, "diffuseColor"
            return look
        except Tf.ErrorException as exc:  # a broken network is the scene's problem, not ours
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            return _Look("displayColor", display=True, note=f"<{choice.material}> could not be read: {first}")

    @staticmethod
    def _mtlx(origin: str, look: MtlxLook, digest: str) -> _Look:
        """A MaterialX surface's look: its colour times its weight, or its image through its uv map."""
        fallback = _srgb([c * s for c, s in zip(look.color, look.scale, strict=True)])
        note = f"; {look.note}" if look.note else ""
        colour = "transmission colour" if look.shows == "transmission_color" else "base colour"  # glass: what shows
        if look.texture is None:
            what = "constant" if look.authored else "default"
            return _Look(f"{origin}: {colour} ({what}{note})", color=fallback, digest=digest)
        texture = look.texture
        uv = texture.uv
        node = _TextureNode(
            asset=texture.asset,
            resolved=texture.resolved,
            channel="rgb",
            scale=look.scale,
            bias=(0.0, 0.0, 0.0),
            st=_StSource(texture.varname, affine=None if uv.is_identity() else (uv.a, uv.b, uv.c, uv.d, uv.e, uv.f)),
            encoding=texture.encoding,
        )
        label = f"{origin}: {colour}"
        return _Look(f"{label} texture @{texture.asset}@{note}", fallback, node, texture_label=label, digest=digest)

    def _diffuse(self, shader) -> _Look:
        diffuse = shader.GetInput("diffuseColor")
        own = _srgb(diffuse.GetAttr().Get(self.t)) if diffuse and diffuse.GetAttr().HasValue() else None
        default = _srgb(PREVIEW_DIFFUSE_DEFAULT)
        sources = diffuse.GetValueProducingAttributes() if diffuse else []
        if not sources:
            if own is not None:
                return _Look("diffuseColor (constant)", color=own)
            return _Look("diffuseColor (default)", color=default)
        source = sources[0]
        name, kind = UsdShade.Utils.GetBaseNameAndType(source.GetName())
        if kind != UsdShade.AttributeType.Output:  # a value, here or on the material's interface
            color = _srgb(source.Get(self.t))
            if color is None:
                return _Look(f"diffuseColor (default; <{source.GetPath()}> is not a colour)", color=default)
            return _Look("diffuseColor (constant)", color=color)

        upstream = UsdShade.Shader(source.GetPrim())
        fallback, label = (own, "diffuseColor") if own is not None else (default, "diffuseColor default")
        shader_id = upstream.GetShaderId() or upstream.GetPrim().GetTypeName()
        if shader_id != "UsdUVTexture":
            return _Look(f"{label} (connected to <{upstream.GetPath()}>, a {shader_id}, not read)", color=fallback)
        if name not in _CHANNELS:
            return _Look(f"{label} (texture output '{name}' not read)", color=fallback)
        texture_fallback = _input_value(upstream, "fallback", self.t)
        if texture_fallback is not None:
            value = _floats(texture_fallback)
            if value is not None and len(value) >= 3:
                picked = value[:3] if name == "rgb" else (value[_CHANNELS.index(name) - 1],) * 3
                fallback, label = _srgb(picked), "texture fallback"
        node, problem = self._texture_node(upstream, name)
        if node is None:
            return _Look(f"{label} (texture <{upstream.GetPath()}> {problem})", color=fallback)
        node = self._cut_out(shader, upstream, node)
        what = "diffuse texture, its alpha the opacity" if node.alpha else "diffuse texture"
        return _Look(f"{what} @{node.asset}@", color=fallback, texture=node, texture_label=label)

    def _cut_out(self, shader, texture, node: _TextureNode) -> _TextureNode:
        """``node`` marked as a cut-out when the surface's opacity reads the same texture's alpha
        (the usual export of a leaf, a fence, a decal), with that channel's scale and bias."""
        opacity = shader.GetInput("opacity")
        sources = opacity.GetValueProducingAttributes() if opacity else []
        if not sources or sources[0].GetPrim().GetPath() != texture.GetPath():
            return node
        name, kind = UsdShade.Utils.GetBaseNameAndType(sources[0].GetName())
        if kind != UsdShade.AttributeType.Output or name != "a":
            return node
        scale = _floats(_input_value(texture, "scale", self.t)) or (1.0, 1.0, 1.0, 1.0)
        bias = _floats(_input_value(texture, "bias", self.t)) or (0.0, 0.0, 0.0, 0.0)
        threshold = _floats(_input_value(shader, "opacityThreshold", self.t)) or (0.0,)
        return dataclasses.replace(
            node,
            alpha=True,
            alpha_scale=scale[3] if len(scale) > 3 else 1.0,
            alpha_bias=bias[3] if len(bias) > 3 else 0.0,
            opacity_threshold=float(min(max(threshold[0], 0.0), 1.0)),
        )

    def _texture_node(self, texture, channel: str) -> tuple[_TextureNode | None, str]:
        asset = _input_value(texture, "file", self.t)
        if asset is None or not getattr(asset, "path", ""):
            return None, "has no file"
        st, problem = self._st_source(texture)
        if st is None:
            return None, problem
        scale = _floats(_input_value(texture, "scale", self.t)) or (1.0, 1.0, 1.0, 1.0)
        bias = _floats(_input_value(texture, "bias", self.t)) or (0.0, 0.0, 0.0, 0.0)
        if len(scale) < 3 or len(bias) < 3:
            return None, "has a scale or bias that is not a 4-vector"
        node = _TextureNode(
            asset=str(asset.path),
            resolved=str(asset.resolvedPath or ""),
            channel=channel,
            scale=tuple(scale[:3]),
            bias=tuple(bias[:3]),
            st=st,
        )
        return node, ""

    def _st_source(self, texture) -> tuple[_StSource | None, str]:
        """How the texture's ``st`` input is fed: a primvar reader, UsdTransform2d nodes, or a value."""
        transforms: list[_StTransform] = []
        node, input_name = texture, "st"
        for _ in range(_MAX_ST_NODES):
            st_input = node.GetInput(input_name)
            sources = st_input.GetValueProducingAttributes() if st_input else []
            if not sources:
                return _StSource(None, (0.0, 0.0), tuple(reversed(transforms))), ""
            source = sources[0]
            _, kind = UsdShade.Utils.GetBaseNameAndType(source.GetName())
            if kind != UsdShade.AttributeType.Output:
                value = _floats(source.Get(self.t))
                if value is None or len(value) != 2:
                    return None, f"has an st value at <{source.GetPath()}> that is not a 2-vector"
                return _StSource(None, (value[0], value[1]), tuple(reversed(transforms))), ""
            node = UsdShade.Shader(source.GetPrim())
            node_id = node.GetShaderId() or node.GetPrim().GetTypeName()
            if node_id == "UsdTransform2d":
                transforms.append(self._transform2d(node))
                input_name = "in"
                continue
            if node_id.startswith("UsdPrimvarReader_"):
                varname = _input_value(node, "varname", self.t)
                if not varname:
                    return None, f"reads st through <{node.GetPath()}>, which names no primvar"
                return _StSource(str(varname), (0.0, 0.0), tuple(reversed(transforms))), ""
            return None, f"reads st from <{node.GetPath()}>, a {node_id}, not read"
        return None, "has an st chain too long to follow (a cycle?)"

    def _transform2d(self, node) -> _StTransform:
        scale = _floats(_input_value(node, "scale", self.t)) or (1.0, 1.0)
        rotation = _floats(_input_value(node, "rotation", self.t)) or (0.0,)
        translation = _floats(_input_value(node, "translation", self.t)) or (0.0, 0.0)
        return _StTransform(
            scale=(scale[0], scale[-1]), rotation=rotation[0], translation=(translation[0], translation[-1])
        )

    # -- reading a texture ------------------------------------------------------------------------

    def _load(self, node: _TextureNode) -> _LoadedTexture | str:
        """The texture and its st at every corner, or why it cannot be shown."""
        if "<UDIM>" in node.asset.upper():
            return "is a UDIM set (not read)"
        if not node.resolved:
            return "not found"
        if Ar.IsPackageRelativePath(node.resolved):
            return "is inside a package (not read)"
        corners = self._st_corners(node.st)
        if isinstance(corners, str):
            return corners
        path = Path(node.resolved)
        try:
            data = path.read_bytes()
            image = read_image_rgb(path, max_side=MAX_TEXTURE_SIDE)
            if node.encoding and (node.encoding == "linear") != is_linear_image(path):
                # The colour space names the encoding; read_image_rgb went by the file's metadata.
                image = linear_to_srgb(image) if node.encoding == "linear" else srgb_to_linear(image)
                image = np.clip(image, 0.0, 1.0).astype(np.float32)
        except (OSError, InputError) as exc:
            self._open_errors[node.resolved] = _cannot_open(exc, path)
            return "unreadable"
        alpha = None
        if node.alpha:
            try:
                alpha = read_image_alpha(path, max_side=MAX_TEXTURE_SIDE)
            except InputError as exc:  # the colours decoded but the alpha did not: a truncated file
                self._open_errors[node.resolved] = _cannot_open(exc, path)
                alpha = None
            if alpha is not None:
                alpha = np.clip(alpha * node.alpha_scale + node.alpha_bias, 0.0, 1.0).astype(np.float32)
        return _LoadedTexture(
            node=node,
            image=_apply_texture_node(image, node),
            corners=corners,
            file_sha256=hashlib.sha256(data).hexdigest(),
            alpha=alpha,
        )

    def _st_corners(self, st: _StSource) -> np.ndarray | str:
        f = self.mesh.triangle_count
        if st.varname is None:
            corners = np.broadcast_to(np.asarray(st.constant, dtype=np.float64), (f, 3, 2)).copy()
        else:
            primvar = UsdGeom.PrimvarsAPI(self.prim).FindPrimvarWithInheritance(st.varname)
            if not primvar or not primvar.HasValue():
                return f"needs primvar '{st.varname}', which the mesh does not have"
            values, interpolation, problem = self._elements(primvar.GetAttr(), 2)
            if problem:
                return f"needs primvar '{st.varname}' ({interpolation}), which {problem}"
            corners = self._flatten(values, interpolation)
        for transform in st.transforms:
            corners = _apply_transform2d(corners, transform)
        if st.affine is not None:
            a, b, c, d, e, f_ = st.affine
            s, t = corners[..., 0], corners[..., 1]
            corners = np.stack([a * s + b * t + c, d * s + e * t + f_], axis=-1)
        if not np.isfinite(corners).all():
            return f"has st (primvar '{st.varname}') holding NaN or infinite values"
        return corners.astype(np.float32)

    # -- displayColor -----------------------------------------------------------------------------

    def _display_corners(self) -> tuple[np.ndarray | None, str]:
        """(F, 3, 3) sRGB per corner and its interpolation, or (None, why not: "" when absent)."""
        if self._display is None:
            self._display = self._read_display()
        return self._display

    def _read_display(self) -> tuple[np.ndarray | None, str]:
        primvar = UsdGeom.PrimvarsAPI(self.prim).FindPrimvarWithInheritance(UsdGeom.Tokens.primvarsDisplayColor)
        if not primvar or not primvar.HasValue():
            return None, ""
        values, interpolation, problem = self._elements(primvar.GetAttr(), 3)
        if problem:
            return None, f"displayColor ({interpolation}) {problem}"
        if not np.isfinite(values).all():
            return None, f"displayColor ({interpolation}) holds NaN or infinite values"
        srgb = np.clip(linear_to_srgb(values), 0.0, 1.0)
        return self._flatten(srgb, interpolation).astype(np.float32), interpolation

    # -- primvars ---------------------------------------------------------------------------------

    def _elements(self, attr, width: int):
        return primvar_elements(
            attr,
            self.t,
            width,
            point_count=int(self.mesh.points.shape[0]),
            face_count=self.face_count,
            face_vertex_count=self.mesh.face_vertex_count,
        )

    def _flatten(self, values: np.ndarray, interpolation: str) -> np.ndarray:
        mesh = self.mesh
        return flatten_to_corners(values, interpolation, mesh.triangles, mesh.corner_face_vertex, mesh.triangle_face)


def _cannot_open(exc: Exception, path: Path) -> str:
    """Why a texture file cannot be opened, in a few words: the reader's own reason without the
    file name (the warning names the path) and without its advice for a style image."""
    text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    text = text.replace(f"@{path}@: ", "").split("; re-export")[0].strip()
    if text.startswith("not a readable image (") and text.endswith(")"):
        text = text[len("not a readable image (") : -1]  # the decoder's own words, as inspect gives them
    return f"cannot be opened: {text or type(exc).__name__}"


def _mtlx_input(look: MtlxLook) -> str:
    """The MaterialX input whose image the look reads, for a warning: the colour input it shows."""
    return str(getattr(look, "shows", "") or "base_color")


def _input_value(shader, name: str, time_code):
    """The value an input takes, through connections to interface inputs; None when unauthored or
    fed by another node's output."""
    shader_input = shader.GetInput(name)
    if not shader_input:
        return None
    for attr in shader_input.GetValueProducingAttributes():
        if UsdShade.Utils.GetType(attr.GetName()) != UsdShade.AttributeType.Output:
            return attr.Get(time_code)
    return None


def _floats(value) -> tuple[float, ...] | None:
    """A number or vector as finite floats, or None."""
    if value is None or isinstance(value, (str, bytes)):
        return None
    try:
        out = tuple(float(x) for x in np.asarray(value, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError):
        return None
    return out if out and all(math.isfinite(x) for x in out) else None


def _srgb(value) -> np.ndarray | None:
    """A linear USD colour as a (3,) float32 sRGB colour in [0, 1], or None when it is not one."""
    floats = _floats(value)
    if floats is None or len(floats) < 3:
        return None
    return np.clip(linear_to_srgb(np.asarray(floats[:3])), 0.0, 1.0).astype(np.float32)


def _apply_texture_node(image: np.ndarray, node: _TextureNode) -> np.ndarray:
    """The texture as the node outputs it: one channel to grey, then value * scale + bias in linear."""
    scale, bias = np.asarray(node.scale), np.asarray(node.bias)
    if node.channel != "rgb":
        c = _CHANNELS.index(node.channel) - 1
        image = np.repeat(image[..., c : c + 1], 3, axis=2)
        scale, bias = np.full(3, scale[c]), np.full(3, bias[c])
    if (scale == 1.0).all() and (bias == 0.0).all():
        return np.ascontiguousarray(image, dtype=np.float32)
    linear = srgb_to_linear(image) * scale + bias
    return np.clip(linear_to_srgb(linear), 0.0, 1.0).astype(np.float32)


def _apply_transform2d(corners: np.ndarray, transform: _StTransform) -> np.ndarray:
    angle = math.radians(transform.rotation)
    cos, sin = math.cos(angle), math.sin(angle)
    s = corners[..., 0] * transform.scale[0]
    t = corners[..., 1] * transform.scale[1]
    return np.stack(
        [s * cos - t * sin + transform.translation[0], s * sin + t * cos + transform.translation[1]], axis=-1
    )
