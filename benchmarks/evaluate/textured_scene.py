"""A small test scene of props whose old look has structure: does a prop keep its texture's pattern
(planks, a checker, a label) under the style?

    python -m benchmarks.evaluate.textured_scene OUT_DIR     # writes OUT_DIR/textured_props.usda

Y-up, one unit ~ a metre; each prop is a UsdGeom.Mesh with faceVarying ``st`` and a UsdPreviewSurface
material, at most one texture (sRGB PNG beside the layer, through a ``UsdPrimvarReader_float2`` on
``st``):

| prim | shape | old look |
|---|---|---|
| ``PlankCrate`` | box | horizontal planks: light boards, dark gaps, a grain |
| ``CheckerDrum`` | cylinder | a black and white checker, 8 x 8 over the texture |
| ``LabelTin`` | cylinder | a dark tin with a pale label band and dark lettering bars on it |
| ``CheckerCube`` | box | a coarser red and cream checker |
| ``DarkBox`` | box | one dark colour (diffuseColor) |
| ``LightDrum`` | cylinder | one light colour (diffuseColor) |

The same call always writes the same files. ``looks.structure_correlation`` measures each textured
prop: its old lightness against its new one over its surface.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

TEXTURE_PX = 256


# ------------------------------------------------------------------------------------ textures


def planks(px: int = TEXTURE_PX) -> np.ndarray:
    y, x = np.mgrid[0:px, 0:px] / px
    board = np.floor(y * 12)
    light = 0.55 + 0.08 * np.sin(board * 2.3) + 0.05 * np.sin(x * 40 + board * 5 + 3 * np.sin(y * 30))
    gap = (y * 12 - board) < 0.12
    value = np.where(gap, 0.12, light)
    return np.stack([value * 1.0, value * 0.75, value * 0.5], axis=-1).astype(np.float32)


def checker(px: int = TEXTURE_PX, squares: int = 8, dark=(0.08, 0.08, 0.08), light=(0.92, 0.92, 0.9)) -> np.ndarray:
    y, x = np.mgrid[0:px, 0:px] * squares // px
    on = ((x + y) % 2).astype(bool)
    return np.where(on[..., None], np.array(light), np.array(dark)).astype(np.float32)


def label(px: int = TEXTURE_PX) -> np.ndarray:
    """A dark tin (the whole texture), a pale label band over the side's middle (st v 0.1-0.35 of the
    cylinder's side, which takes v 0-0.45), dark lettering bars on the label."""
    y, x = np.mgrid[0:px, 0:px] / px
    v = 1.0 - y  # st v: row 0 is the top
    image = np.empty((px, px, 3), np.float32)
    image[:] = (0.15, 0.2, 0.3)
    band = (v > 0.1) & (v < 0.35)
    image[band] = (0.93, 0.88, 0.75)
    letters = band & (v > 0.19) & (v < 0.26) & ((x * 24) % 1.0 < 0.55) & ((x * 3) % 1.0 < 0.8)
    image[letters] = (0.1, 0.08, 0.08)
    return image


# ------------------------------------------------------------------------------------ shapes


def box(size: float) -> tuple[np.ndarray, list[int], list[int], list[tuple[float, float]]]:
    """A cube of side ``size`` on the ground, centred on x and z; each face in its cell of a 3 x 2 atlas."""
    s = size / 2.0
    corners = np.array([[x, y, z] for x in (-s, s) for y in (0.0, size) for z in (-s, s)])
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    st = []
    for index in range(6):
        u0, v0 = (index % 3) / 3.0, (index // 3) / 2.0
        st += [(u0 + (a * 0.9 + 0.05) / 3.0, v0 + (b * 0.9 + 0.05) / 2.0) for a, b in [(0, 0), (1, 0), (1, 1), (0, 1)]]
    return corners, [4] * 6, [i for f in faces for i in f], st


def cylinder(radius: float, height: float, segments: int = 48):
    """A capped cylinder on the ground: the side unrolled over st v 0-0.45, the caps above it."""
    angles = 2.0 * math.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * radius
    bottom = np.column_stack([ring[:, 0], np.zeros(segments), ring[:, 1]])
    top = np.column_stack([ring[:, 0], np.full(segments, height), ring[:, 1]])
    points = np.vstack([bottom, top, [[0.0, 0.0, 0.0], [0.0, height, 0.0]]])
    counts, indices, st = [], [], []
    for i in range(segments):
        j = (i + 1) % segments
        counts.append(4)
        indices += [i, segments + i, segments + j, j]
        u0, u1 = i / segments, (i + 1) / segments
        st += [(u0, 0.0), (u0, 0.45), (u1, 0.45), (u1, 0.0)]
    for cap, centre, u_off in ((0, 2 * segments, 0.0), (segments, 2 * segments + 1, 0.5)):
        for i in range(segments):
            j = (i + 1) % segments
            counts.append(3)
            a, b = (cap + i, cap + j) if cap == 0 else (cap + j, cap + i)
            indices += [centre, a, b]
            for k in (None, a - cap, b - cap):
                x, z = (0.0, 0.0) if k is None else ring[k] / radius
                st.append((u_off + 0.25 + 0.2 * x, 0.75 + 0.2 * z))
    return points, counts, indices, st


PROPS = (
    # name, shape, shape arguments, x offset, texture (or None), diffuse (linear, or None)
    ("PlankCrate", "box", (1.0,), 0.0, "planks", None),
    ("CheckerDrum", "cylinder", (0.45, 1.1), 1.6, "checker", None),
    ("LabelTin", "cylinder", (0.3, 0.8), 2.9, "label", None),
    ("CheckerCube", "box", (0.8,), 4.1, "checker_coarse", None),
    ("DarkBox", "box", (0.7,), 5.3, None, (0.02, 0.02, 0.025)),
    ("LightDrum", "cylinder", (0.35, 0.9), 6.4, None, (0.8, 0.78, 0.7)),
)
TEXTURES = {
    "planks": planks,
    "checker": checker,
    "label": label,
    "checker_coarse": lambda: checker(squares=4, dark=(0.55, 0.08, 0.06), light=(0.95, 0.9, 0.75)),
}


def write_scene(folder: Path) -> Path:
    """Write ``folder/textured_props.usda`` and its textures; returns the layer's path."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

    from styletex_usd.io.images import write_texture

    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    path = folder / "textured_props.usda"
    stage = Usd.Stage.CreateNew(str(path)) if not path.exists() else Usd.Stage.Open(str(path))
    stage.GetRootLayer().Clear()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    for name, shape, shape_args, x, texture, diffuse in PROPS:
        points, counts, indices, st = box(*shape_args) if shape == "box" else cylinder(*shape_args)
        points = np.asarray(points) + np.array([x, 0.0, 0.0])
        mesh = UsdGeom.Mesh.Define(stage, f"/World/{name}")
        mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in points]))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(indices))
        mesh.CreateSubdivisionSchemeAttr("none")
        mesh.CreateExtentAttr([Gf.Vec3f(*map(float, points.min(0))), Gf.Vec3f(*map(float, points.max(0)))])
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(float(u), float(v)) for u, v in st]))
        material = UsdShade.Material.Define(stage, f"/World/Looks/{name}")
        surface = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Surface")
        surface.CreateIdAttr("UsdPreviewSurface")
        material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
        color = surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
        if diffuse is not None:
            color.Set(Gf.Vec3f(*diffuse))
        if texture is not None:
            file = folder / "textures" / f"{texture}.png"
            write_texture(file, TEXTURES[texture](), "png")
            reader = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/StReader")
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
            node = UsdShade.Shader.Define(stage, f"/World/Looks/{name}/Texture")
            node.CreateIdAttr("UsdUVTexture")
            node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"./textures/{texture}.png")
            node.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
            node.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
            color.ConnectToSource(node.ConnectableAPI(), "rgb")
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    stage.GetRootLayer().Save()
    return path


if __name__ == "__main__":
    print(write_scene(Path(sys.argv[1] if len(sys.argv) > 1 else "out/textured_props")))
