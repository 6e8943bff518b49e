"""The USD authoring every test scene shares: a mesh with a faceVarying ``st``, the boxes and capped
cylinders the props are made of, a UsdPreviewSurface with its ``st`` reader and image textures, a
binding.

Each scene module (``textured_scene``, ``asset_scenes``, ``props_scene``, ``material_scene``) and the
tests' small scenes build from these, so a scene has one builder. The same call always authors the
same layer, to the byte: the scene tests' numbers and the speed tables were measured on them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

# Outward-facing quads of the box's eight corners (right-handed, counter-clockwise seen from outside).
BOX_QUADS = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))


def box(size: float = 1.0, offset=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, list[int], list[int], list]:
    """(points, counts, indices, st) of a cube of side ``size`` centred on ``offset``; each face in its
    own cell of a 3 x 2 atlas, inset by 5 % of the cell."""
    s = size / 2.0
    corners = np.array([[x, y, z] for x in (-s, s) for y in (-s, s) for z in (-s, s)]) + np.asarray(offset)
    st = []
    for face in range(6):
        u0, v0 = (face % 3) / 3.0, (face // 3) / 2.0
        st += [(u0 + (a * 0.9 + 0.05) / 3.0, v0 + (b * 0.9 + 0.05) / 2.0) for a, b in [(0, 0), (1, 0), (1, 1), (0, 1)]]
    return corners, [4] * 6, [i for quad in BOX_QUADS for i in quad], st


#: st of a cap corner: (top cap?, x, z) -> (s, t), with (x, z) the corner on the unit circle, (0, 0) the centre.
CapSt = Callable[[bool, float, float], tuple[float, float]]


def cylinder(
    segments: int, *, radius: float = 1.0, bottom: float = 0.0, top: float = 1.0, cap_st: CapSt, inward_caps=False
) -> tuple[np.ndarray, list[int], list[int], list]:
    """(points, counts, indices, st) of a capped cylinder about the y axis from ``bottom`` to ``top``:
    quads around, the side unrolled over st v 0-0.45, triangle fans on the caps placed by ``cap_st``.
    ``inward_caps`` turns the caps' triangles to face inside (the props scene was written so; it stays
    so, and so do its bytes)."""
    angles = 2.0 * math.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * radius
    low = np.column_stack([ring[:, 0], np.full(segments, bottom), ring[:, 1]])
    high = np.column_stack([ring[:, 0], np.full(segments, top), ring[:, 1]])
    points = np.vstack([low, high, [[0.0, bottom, 0.0], [0.0, top, 0.0]]])
    counts, indices, st = [], [], []
    for i in range(segments):
        j = (i + 1) % segments
        counts.append(4)
        indices += [i, segments + i, segments + j, j]
        u0, u1 = i / segments, (i + 1) / segments
        st += [(u0, 0.0), (u0, 0.45), (u1, 0.45), (u1, 0.0)]
    for is_top, cap, centre in ((False, 0, 2 * segments), (True, segments, 2 * segments + 1)):
        for i in range(segments):
            j = (i + 1) % segments
            counts.append(3)
            a, b = (cap + i, cap + j) if (cap == 0) != inward_caps else (cap + j, cap + i)
            indices += [centre, a, b]
            for k in (None, a - cap, b - cap):
                x, z = (0.0, 0.0) if k is None else ring[k] / radius
                st.append(cap_st(is_top, x, z))
    return points, counts, indices, st


def define_mesh(
    stage, path: str, points, counts, indices, st=None, *, subdivision: str | None = None, extent: bool = True,
    double_sided: bool = False,
):  # fmt: skip
    """A UsdGeom.Mesh at ``path``: the points, faces, then (each when asked) the subdivision scheme,
    the extent, doubleSided and a faceVarying ``st`` (a texCoord2f[] primvar), in that order."""
    from pxr import Gf, Sdf, UsdGeom, Vt

    points = np.asarray(points)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in points]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([int(c) for c in counts]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([int(i) for i in indices]))
    if subdivision is not None:
        mesh.CreateSubdivisionSchemeAttr(subdivision)
    if extent:
        mesh.CreateExtentAttr([Gf.Vec3f(*map(float, points.min(0))), Gf.Vec3f(*map(float, points.max(0)))])
    if double_sided:
        mesh.CreateDoubleSidedAttr(True)
    if st is not None:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(float(u), float(v)) for u, v in st]))
    return mesh


def preview_surface(stage, root: str):
    """(material, surface): a Material at ``root`` whose surface output is a UsdPreviewSurface."""
    from pxr import UsdShade

    material = UsdShade.Material.Define(stage, root)
    surface = UsdShade.Shader.Define(stage, f"{root}/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return material, surface


def st_reader(stage, root: str):
    """The ``result`` output of a UsdPrimvarReader_float2 of ``st`` (a string varname) under ``root``."""
    from pxr import Sdf, UsdShade

    reader = UsdShade.Shader.Define(stage, f"{root}/StReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    return reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)


def uv_texture(stage, path: str, file: str, st, *, raw: bool = False, **inputs):
    """A UsdUVTexture at ``path`` reading ``file`` (sRGB, or raw) at ``st``; ``inputs`` are float4
    (tuples) or token values (wrap modes)."""
    from pxr import Gf, Sdf, UsdShade

    tex = UsdShade.Shader.Define(stage, path)
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw" if raw else "sRGB")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
    for key, value in inputs.items():
        kind = Sdf.ValueTypeNames.Float4 if isinstance(value, tuple) else Sdf.ValueTypeNames.Token
        tex.CreateInput(key, kind).Set(Gf.Vec4f(*value) if isinstance(value, tuple) else value)
    return tex


def diffuse_material(stage, root: str, *, diffuse=None, texture: str | None = None, color_space=None, **inputs):
    """A UsdPreviewSurface material whose diffuseColor is a value, and/or a UsdUVTexture of ``texture``
    on primvar ``st`` (a token varname; ``sourceColorSpace`` only when ``color_space`` is given; other
    float4 ``inputs``, e.g. scale and bias)."""
    from pxr import Gf, Sdf, UsdShade

    material, surface = preview_surface(stage, root)
    color = surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    if diffuse is not None:
        color.Set(Gf.Vec3f(*diffuse))
    if texture is not None:
        reader = UsdShade.Shader.Define(stage, f"{root}/StReader")
        reader.CreateIdAttr("UsdPrimvarReader_float2")
        reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
        node = UsdShade.Shader.Define(stage, f"{root}/Texture")
        node.CreateIdAttr("UsdUVTexture")
        node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(texture)
        if color_space is not None:
            node.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(color_space)
        node.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        for name, value in inputs.items():
            node.CreateInput(name, Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*value))
        color.ConnectToSource(node.ConnectableAPI(), "rgb")
    return material


def bind(prim, material) -> None:
    """Bind ``material`` to ``prim`` (a mesh, a GeomSubset or any prim; or their schema objects)."""
    from pxr import UsdShade

    UsdShade.MaterialBindingAPI.Apply(prim.GetPrim()).Bind(material)  # a prim's GetPrim is itself


def new_stage(path, *, meters_per_unit: float, reuse: bool = False):
    """A Y-up stage at ``path`` with ``/World`` as its default prim; ``reuse`` opens and clears a
    layer already there (a scene rewritten in place) instead of creating a new one."""
    from pathlib import Path

    from pxr import Usd, UsdGeom

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if reuse and path.exists():
        stage = Usd.Stage.Open(str(path))
        stage.GetRootLayer().Clear()
    else:
        stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage
