"""A small test scene of props whose old look has structure: does a prop keep its texture's pattern
(planks, a checker, a label) under the style?

    python -m benchmarks.evaluate.textured_scene OUT_DIR  # writes OUT_DIR/textured_props.usda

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

import sys
from pathlib import Path

import numpy as np

from .authoring import bind, box, cylinder, define_mesh, diffuse_material, new_stage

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


def _cap_st(top: bool, x: float, z: float) -> tuple[float, float]:
    """The caps above the side: the bottom one left, the top one right."""
    return ((0.5 if top else 0.0) + 0.25 + 0.2 * x, 0.75 + 0.2 * z)


def shape(kind: str, *args):
    """(points, counts, indices, st) of a prop standing on the ground, centred on x and z: a ``box``
    of side ``size`` (each face in its cell of a 3 x 2 atlas) or a ``cylinder`` of ``radius`` and
    ``height`` (the side unrolled over st v 0-0.45, the caps above it)."""
    if kind == "box":
        (size,) = args
        return box(size, (0.0, size / 2.0, 0.0))
    radius, height = args
    return cylinder(48, radius=radius, bottom=0.0, top=height, cap_st=_cap_st)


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
    from styletex_usd.io.images import write_texture

    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    path = folder / "textured_props.usda"
    stage = new_stage(path, meters_per_unit=1.0, reuse=True)
    for name, kind, shape_args, x, texture, diffuse in PROPS:
        points, counts, indices, st = shape(kind, *shape_args)
        points = np.asarray(points) + np.array([x, 0.0, 0.0])
        mesh = define_mesh(stage, f"/World/{name}", points, counts, indices, st, subdivision="none")
        file = None
        if texture is not None:
            write_texture(folder / "textures" / f"{texture}.png", TEXTURES[texture](), "png")
            file = f"./textures/{texture}.png"
        material = diffuse_material(stage, f"/World/Looks/{name}", diffuse=diffuse, texture=file, color_space="sRGB")
        bind(mesh, material)
    stage.GetRootLayer().Save()
    return path


if __name__ == "__main__":
    print(write_scene(Path(sys.argv[1] if len(sys.argv) > 1 else "out/textured_props")))
