"""Test assets whose old look has features a restyle must keep: a painted face, blocks with frames,
planks and bolts, cut-out cards and a MaterialX prop.

    python -m benchmarks.evaluate.asset_scenes OUT_DIR    # writes OUT_DIR/character/character.usda
                                                           # and OUT_DIR/blocks/blocks.usda

Y-up, one unit ~ a metre; every prop is a UsdGeom.Mesh with a faceVarying ``st`` and one sRGB PNG
texture beside the layer.

``write_character(folder)``: ``/World/Head``, one closed mesh (a sphere of radius 0.5 with two ear
bumps on top), its texture an equirectangular face painted as a function of the direction from the
head's centre: blue skin, two dark pupils in white rings, pink cheeks, pink ears, a dark mouth
(``FACE``: the angular centres and radii).

``write_blocks(folder)``: twelve unit cubes textured as a block game's (16 x 16 pixel tiles shown
with nearest-neighbour enlargement, one tile per face through a 3 x 2 atlas: top, bottom, and the
four sides): grass (a grass top, dirt sides with a green fringe), dirt, stone, oak planks, gold,
diamond, iron, quartz, purple glass with a darker frame, a piston (planks on top, a stone side with
a plank band and four bolts), lava (the texture also feeds ``emissiveColor``) and bricks; two
cut-out cards (``Fern``, ``Flower``: ``opacity`` from the texture's alpha, ``opacityThreshold``
0.5, transparent texels magenta); and ``/World/Bookshelf``, a cube whose only material is a
USD-native MaterialX ``ND_standard_surface`` with an ``ND_image_color3`` base colour.

The same call always writes the same files (noise from a seeded generator).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .authoring import bind, define_mesh, new_stage, preview_surface, st_reader, uv_texture

TILE = 16  # texels of a block tile's side
ENLARGE = 8  # each tile texel is written as ENLARGE x ENLARGE pixels (nearest neighbour)
HEAD_RADIUS = 0.5
MAGENTA = (1.0, 0.0, 1.0)
CARD_THRESHOLD = 0.5

# Face features: (longitude, latitude) in radians of the direction from the head's centre
# (longitude 0 = +Z, the front; positive towards +X; latitude positive up), angular radius.
FACE = {
    "pupils": [((-0.38, 0.18), 0.11), ((0.38, 0.18), 0.11)],
    "rings": [((-0.38, 0.18), 0.22), ((0.38, 0.18), 0.22)],
    "cheeks": [((-0.7, -0.22), 0.15), ((0.7, -0.22), 0.15)],
    "ears": [((-0.75, 1.05), 0.3), ((0.75, 1.05), 0.3)],
    "mouth": [((0.0, -0.4), 0.12)],
}
SKIN = (0.25, 0.45, 0.85)
RING = (0.96, 0.96, 0.94)
PUPIL = (0.05, 0.05, 0.08)
PINK = (0.95, 0.55, 0.7)
MOUTH = (0.35, 0.08, 0.12)


# ------------------------------------------------------------------------------------ the face


def direction(longitude, latitude) -> np.ndarray:
    """(..., 3) unit vectors: longitude 0 = +Z, pi/2 = +X; latitude pi/2 = +Y."""
    lon, lat = np.asarray(longitude, np.float64), np.asarray(latitude, np.float64)
    return np.stack([np.cos(lat) * np.sin(lon), np.sin(lat), np.cos(lat) * np.cos(lon)], axis=-1)


def _within(dirs: np.ndarray, features: list) -> np.ndarray:
    inside = np.zeros(dirs.shape[:-1], bool)
    for (lon, lat), radius in features:
        inside |= dirs @ direction(lon, lat) >= math.cos(radius)
    return inside


def face_colour(dirs: np.ndarray) -> np.ndarray:
    """(..., 3) sRGB of the face at unit directions ``dirs`` from the head's centre."""
    out = np.empty(dirs.shape, np.float32)
    out[:] = SKIN
    out[_within(dirs, FACE["ears"]) | _within(dirs, FACE["cheeks"])] = PINK
    out[_within(dirs, FACE["mouth"])] = MOUTH
    out[_within(dirs, FACE["rings"])] = RING
    out[_within(dirs, FACE["pupils"])] = PUPIL
    return out


def face_texture(width: int = 512, height: int = 256) -> np.ndarray:
    """The equirectangular face: s = (longitude + pi) / 2 pi, t = (latitude + pi/2) / pi; row 0 = top."""
    s = (np.arange(width) + 0.5) / width
    t = 1.0 - (np.arange(height) + 0.5) / height
    lon, lat = np.meshgrid(s * 2 * math.pi - math.pi, t * math.pi - math.pi / 2)
    return face_colour(direction(lon, lat))


def head_radius(dirs: np.ndarray) -> np.ndarray:
    """The head's radius along unit ``dirs``: a sphere with a rounded bump under each ear."""
    r = np.full(dirs.shape[:-1], HEAD_RADIUS)
    for (lon, lat), _ in FACE["ears"]:
        angle = np.arccos(np.clip(dirs @ direction(lon, lat), -1.0, 1.0))
        r = r + 0.22 * np.exp(-0.5 * (angle / 0.2) ** 2)
    return r


def head_mesh(segments: int = 96, rings: int = 48):
    """(points, counts, indices, st) of the closed head: a latitude-longitude grid (poles single
    vertices, fans of triangles), every vertex moved to ``head_radius``; st equirectangular with its
    seam at the back."""
    lons = -math.pi + 2 * math.pi * np.arange(segments) / segments
    lats = -math.pi / 2 + math.pi * np.arange(1, rings) / rings
    lon, lat = np.meshgrid(lons, lats)  # (rings-1, segments)
    dirs = np.concatenate([direction(lon, lat).reshape(-1, 3), [[0, -1, 0], [0, 1, 0]]])
    points = dirs * head_radius(dirs)[:, None] + np.array([0.0, HEAD_RADIUS, 0.0])
    south, north = len(dirs) - 2, len(dirs) - 1

    def vid(ring: int, seg: int) -> int:
        return ring * segments + seg % segments

    def uv(ring: float, seg: float) -> tuple[float, float]:
        return seg / segments, (ring + 1) / rings

    counts, indices, st = [], [], []
    for seg in range(segments):  # counter-clockwise seen from outside
        counts.append(3)
        indices += [south, vid(0, seg + 1), vid(0, seg)]
        st += [uv(-1, seg + 0.5), uv(0, seg + 1), uv(0, seg)]
    for ring in range(rings - 2):
        for seg in range(segments):
            counts.append(4)
            indices += [vid(ring, seg), vid(ring, seg + 1), vid(ring + 1, seg + 1), vid(ring + 1, seg)]
            st += [uv(ring, seg), uv(ring, seg + 1), uv(ring + 1, seg + 1), uv(ring + 1, seg)]
    top = rings - 2
    for seg in range(segments):
        counts.append(3)
        indices += [north, vid(top, seg), vid(top, seg + 1)]
        st += [uv(rings - 1, seg + 0.5), uv(top, seg), uv(top, seg + 1)]
    return points, counts, indices, st


# ------------------------------------------------------------------------------------ block tiles


def _rng(name: str) -> np.random.Generator:
    return np.random.default_rng(sum(ord(c) * 31**i for i, c in enumerate(name)) % 2**32)


def _noisy(name: str, colour, amount: float = 0.06) -> np.ndarray:
    tile = np.empty((TILE, TILE, 3), np.float32)
    tile[:] = colour
    shade = _rng(name).uniform(-amount, amount, (TILE, TILE, 1))
    return np.clip(tile * (1.0 + shade / max(colour)), 0.0, 1.0).astype(np.float32)


def _bevel(tile: np.ndarray, light: float = 1.15, dark: float = 0.7, width: int = 1) -> np.ndarray:
    out = tile.copy()
    out[:width, :] *= light
    out[:, :width] *= light
    out[-width:, :] *= dark
    out[:, -width:] *= dark
    return np.clip(out, 0.0, 1.0)


def _planks(name: str) -> np.ndarray:
    tile = _noisy(name, (0.66, 0.52, 0.32), 0.05)
    for board in range(4):
        tile[board * 4 + 3, :] = (0.3, 0.22, 0.12)  # the gap under each board
        joint = (board * 7 + 3) % TILE
        tile[board * 4 : board * 4 + 3, joint] = (0.42, 0.32, 0.18)
    return tile


def _stone(name: str) -> np.ndarray:
    tile = _noisy(name, (0.5, 0.5, 0.5), 0.08)
    specks = _rng(name + "specks").random((TILE, TILE)) < 0.08
    tile[specks] = (0.36, 0.36, 0.37)
    return tile


def _dirt(name: str) -> np.ndarray:
    tile = _noisy(name, (0.53, 0.37, 0.24), 0.08)
    specks = _rng(name + "specks").random((TILE, TILE)) < 0.07
    tile[specks] = (0.4, 0.27, 0.17)
    return tile


def _grass_side(name: str) -> np.ndarray:
    tile = _dirt(name)
    fringe = 3 + (_rng(name + "fringe").random(TILE) < 0.5)
    for col in range(TILE):
        tile[: fringe[col], col] = _noisy(name + "green", (0.35, 0.6, 0.2), 0.06)[: fringe[col], col]
    return tile


def _glass(name: str) -> np.ndarray:
    tile = _noisy(name, (0.62, 0.32, 0.82), 0.03)
    tile[:2, :] = tile[-2:, :] = tile[:, :2] = tile[:, -2:] = (0.3, 0.12, 0.45)  # the frame
    for i in range(4, 9):
        tile[i, 13 - i] = (0.8, 0.62, 0.92)  # a highlight streak
    return tile


def _piston_side(name: str) -> np.ndarray:
    tile = _stone(name)
    tile[:4] = _planks(name + "band")[:4]
    for r, c in ((6, 2), (6, 12), (12, 2), (12, 12)):  # bolts: a dark 2 x 2 with a light corner
        tile[r : r + 2, c : c + 2] = (0.15, 0.15, 0.16)
        tile[r, c] = (0.8, 0.8, 0.78)
    return tile


def _lava(name: str) -> np.ndarray:
    rng = _rng(name)
    y, x = np.mgrid[0:TILE, 0:TILE] / TILE
    heat = np.sin(x * 9 + 2 * np.sin(y * 7)) + np.sin(y * 11 + 1.3 * np.cos(x * 8)) + rng.normal(0, 0.2, (TILE, TILE))
    heat = (heat - heat.min()) / (heat.max() - heat.min())
    dark, orange, yellow = np.array([0.7, 0.15, 0.02]), np.array([0.95, 0.45, 0.05]), np.array([1.0, 0.85, 0.3])
    low, high = np.clip(heat * 2, 0, 1)[..., None], np.clip(heat * 2 - 1, 0, 1)[..., None]
    return (np.where(heat[..., None] < 0.5, dark + (orange - dark) * low, orange + (yellow - orange) * high)).astype(
        np.float32
    )


def _bricks(name: str) -> np.ndarray:
    tile = _noisy(name, (0.62, 0.27, 0.2), 0.06)
    mortar = (0.72, 0.68, 0.64)
    for row in range(4):
        tile[row * 4 + 3, :] = mortar
        offset = 0 if row % 2 else 4
        for c in (offset, offset + 8):
            tile[row * 4 : row * 4 + 3, c % TILE] = mortar
    return tile


def _books(name: str) -> np.ndarray:
    tile = _planks(name)
    colours = [(0.6, 0.1, 0.1), (0.15, 0.3, 0.6), (0.2, 0.5, 0.2), (0.7, 0.6, 0.2), (0.45, 0.2, 0.45)]
    rng = _rng(name + "books")
    for shelf in (1, 9):
        for col in range(1, TILE - 1):
            tile[shelf : shelf + 6, col] = colours[int(rng.integers(len(colours)))]
    return tile


def _metal(name: str, colour, line=None) -> np.ndarray:
    tile = _bevel(_noisy(name, colour, 0.03))
    if line is not None:
        tile[7:9, 2:-2] = line
    return tile


# name: (top, bottom, sides) tile makers; emission: the texture also feeds emissiveColor
BLOCKS = {
    "Grass": ("grass_top", "dirt", "grass_side"),
    "Dirt": ("dirt", "dirt", "dirt"),
    "Stone": ("stone", "stone", "stone"),
    "Planks": ("planks", "planks", "planks"),
    "Gold": ("gold", "gold", "gold"),
    "Diamond": ("diamond", "diamond", "diamond"),
    "Iron": ("iron", "iron", "iron"),
    "Quartz": ("quartz", "quartz", "quartz"),
    "PurpleGlass": ("glass", "glass", "glass"),
    "Piston": ("planks", "stone", "piston_side"),
    "Lava": ("lava", "lava", "lava"),
    "Bricks": ("bricks", "bricks", "bricks"),
}
EMISSIVE = {"Lava"}
TILES = {
    "grass_top": lambda n: _noisy(n, (0.36, 0.62, 0.22), 0.08),
    "grass_side": _grass_side,
    "dirt": _dirt,
    "stone": _stone,
    "planks": _planks,
    "gold": lambda n: _metal(n, (0.98, 0.82, 0.22), (0.85, 0.6, 0.1)),
    "diamond": lambda n: _metal(n, (0.38, 0.88, 0.85), (0.2, 0.62, 0.62)),
    "iron": lambda n: _metal(n, (0.84, 0.84, 0.84), (0.6, 0.6, 0.62)),
    "quartz": lambda n: _bevel(_noisy(n, (0.93, 0.91, 0.87), 0.02), 1.03, 0.9),
    "glass": _glass,
    "piston_side": _piston_side,
    "lava": _lava,
    "bricks": _bricks,
    "books": _books,
}


def tile(kind: str) -> np.ndarray:
    """(TILE, TILE, 3) sRGB of one block tile, row 0 = top."""
    return TILES[kind](kind)


def block_texture(top: str, bottom: str, sides: str) -> np.ndarray:
    """A cube's 3 x 2 atlas, enlarged ENLARGE times: row 0 of cells (the image's top) the four
    sides' tile, the top and the bottom (``CELLS``), the second row the sides' tile again."""
    cells = {"top": tile(top), "bottom": tile(bottom), "side": tile(sides)}
    big = {k: np.repeat(np.repeat(v, ENLARGE, 0), ENLARGE, 1) for k, v in cells.items()}
    rows = [[big["side"], big["top"], big["bottom"]], [big["side"], big["side"], big["side"]]]
    return np.concatenate([np.concatenate(r, axis=1) for r in rows], axis=0)


# Which atlas cell (column, row from the top) each cube face reads.
CUBE_FACES = (
    # name, outward normal, right, up (seen from outside), atlas cell
    ("front", (0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0)),
    ("back", (0, 0, -1), (-1, 0, 0), (0, 1, 0), (0, 1)),
    ("right", (1, 0, 0), (0, 0, -1), (0, 1, 0), (1, 1)),
    ("left", (-1, 0, 0), (0, 0, 1), (0, 1, 0), (2, 1)),
    ("top", (0, 1, 0), (1, 0, 0), (0, 0, -1), (1, 0)),
    ("bottom", (0, -1, 0), (1, 0, 0), (0, 0, 1), (2, 0)),
)


def cube_mesh(centre, size: float = 1.0):
    """(points, counts, indices, st) of a welded cube; each face reads its own atlas cell, upright
    on the sides, inset half a tile texel so no lookup reaches a neighbouring cell."""
    centre = np.asarray(centre, np.float64)
    keys: dict[tuple, int] = {}
    points, indices, st = [], [], []
    inset = 0.5 / TILE
    for _, n, r, u, (col, row) in CUBE_FACES:
        n, r, u = (np.asarray(a, np.float64) for a in (n, r, u))
        for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = centre + size * (n / 2 + (a - 0.5) * r + (b - 0.5) * u)
            key = tuple(np.round(p, 6))
            if key not in keys:
                keys[key] = len(points)
                points.append(p)
            indices.append(keys[key])
            s = (col + inset + a * (1 - 2 * inset)) / 3.0
            t = 1.0 - (row + 1 - inset - b * (1 - 2 * inset)) / 2.0
            st.append((s, t))
    return np.array(points), [4] * 6, indices, st


def card_mesh(centre, size: float = 1.0):
    """A vertical square card facing +Z, st over the unit square."""
    c = np.asarray(centre, np.float64)
    points = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]) * size + c
    return points, [4], [0, 1, 2, 3], [(0, 0), (1, 0), (1, 1), (0, 1)]


# ------------------------------------------------------------------------------------ cut-out cards


def fern(side: int = 128) -> np.ndarray:
    """(side, side, 4): a fern frond (a curved stem, leaflets shrinking towards the tip), alpha 1 on
    it and 0 elsewhere, transparent texels magenta."""
    t, s = np.mgrid[0:side, 0:side]
    x, y = (s + 0.5) / side - 0.5, 0.5 - (t + 0.5) / side  # y up
    height = y + 0.45  # 0 at the stem's foot
    stem_x = 0.06 * np.sin(height * 3.0)
    on = (np.abs(x - stem_x) < 0.02) & (height > 0) & (height < 0.9)
    for k in range(9):
        h0 = 0.12 + k * 0.085
        length = 0.36 * (1 - k / 10)
        for sign in (-1, 1):
            dx = sign * (x - stem_x)
            along = dx / length
            centre_h = h0 + 0.08 * along
            on |= (dx > 0) & (along < 1) & (np.abs(height - centre_h) < 0.03 * (1 - along) + 0.005)
    rgb = np.where(on[..., None], np.array([0.2, 0.55, 0.18]), np.array(MAGENTA))
    shade = 0.85 + 0.15 * np.sin(s * 0.7)[..., None]
    rgb = np.where(on[..., None], rgb * shade, rgb)
    return np.concatenate([rgb, on[..., None]], axis=2).astype(np.float32)


def flower(side: int = 128) -> np.ndarray:
    """(side, side, 4): a red flower of four petals round a yellow centre on a green stem with two
    leaves; alpha 1 on it and 0 elsewhere, transparent texels magenta."""
    t, s = np.mgrid[0:side, 0:side]
    x, y = (s + 0.5) / side - 0.5, 0.5 - (t + 0.5) / side
    head = np.array([0.0, 0.18])
    rgb = np.zeros((side, side, 3))
    rgb[:] = MAGENTA
    stem = (np.abs(x) < 0.025) & (y < head[1]) & (y > -0.48)
    leaves = ((x - 0.1) / 0.1) ** 2 + ((y + 0.22) / 0.04) ** 2 <= 1
    leaves |= ((x + 0.1) / 0.1) ** 2 + ((y + 0.05) / 0.04) ** 2 <= 1
    green = stem | leaves
    petals = np.zeros_like(green)
    for dx, dy in ((0.12, 0), (-0.12, 0), (0, 0.12), (0, -0.12)):
        petals |= (x - head[0] - dx) ** 2 + (y - head[1] - dy) ** 2 <= 0.1**2
    centre = (x - head[0]) ** 2 + (y - head[1]) ** 2 <= 0.06**2
    rgb[green] = (0.2, 0.5, 0.15)
    rgb[petals] = (0.85, 0.1, 0.1)
    rgb[centre] = (0.98, 0.85, 0.15)
    alpha = (green | petals | centre).astype(np.float64)
    return np.concatenate([rgb, alpha[..., None]], axis=2).astype(np.float32)


CARDS = {"Fern": fern, "Flower": flower}


# ------------------------------------------------------------------------------------ authoring


def _new_stage(path: Path):
    from pxr import UsdGeom

    stage = new_stage(path, meters_per_unit=1.0, reuse=True)
    UsdGeom.Scope.Define(stage, "/World/Looks")
    return stage


def _preview_material(stage, name: str, file: str, *, cutout: bool = False, emissive: bool = False):
    """A UsdPreviewSurface whose diffuseColor reads ``file`` through ``st`` (and its opacity the
    texture's alpha, its emissiveColor the same rgb)."""
    from pxr import Sdf

    root = f"/World/Looks/{name}"
    material, surface = preview_surface(stage, root)
    texture = uv_texture(stage, f"{root}/Texture", file, st_reader(stage, root))
    rgb = texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.8)
    if emissive:
        surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    if cutout:
        surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
            texture.CreateOutput("a", Sdf.ValueTypeNames.Float)
        )
        surface.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(CARD_THRESHOLD)
    return material


def _mtlx_material(stage, name: str, file: str):
    """A USD-native MaterialX standard_surface whose base colour is an image read through the
    default texture coordinates; no UsdPreviewSurface."""
    from pxr import Sdf, UsdShade

    root = f"/World/Looks/{name}"
    material = UsdShade.Material.Define(stage, root)
    surface = UsdShade.Shader.Define(stage, f"{root}/Surface")
    surface.CreateIdAttr("ND_standard_surface_surfaceshader")
    coords = UsdShade.Shader.Define(stage, f"{root}/Coords")
    coords.CreateIdAttr("ND_texcoord_vector2")
    image = UsdShade.Shader.Define(stage, f"{root}/BaseImage")
    image.CreateIdAttr("ND_image_color3")
    image.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    image.GetInput("file").GetAttr().SetColorSpace("srgb_texture")
    image.CreateInput("texcoord", Sdf.ValueTypeNames.Float2).ConnectToSource(
        coords.CreateOutput("out", Sdf.ValueTypeNames.Float2)
    )
    surface.CreateInput("base_color", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        image.CreateOutput("out", Sdf.ValueTypeNames.Color3f)
    )
    surface.CreateInput("specular_roughness", Sdf.ValueTypeNames.Float).Set(0.6)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(surface.CreateOutput("out", Sdf.ValueTypeNames.Token))
    return material


def write_character(folder: Path) -> Path:
    """Write ``folder/character.usda`` (the painted head) and its texture; returns the layer's path."""
    from styletex_usd.io.images import write_texture

    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    write_texture(folder / "textures" / "face.png", face_texture(), "png")
    stage = _new_stage(folder / "character.usda")
    mesh = define_mesh(stage, "/World/Head", *head_mesh(), subdivision="none")
    bind(mesh, _preview_material(stage, "Face", "./textures/face.png"))
    stage.GetRootLayer().Save()
    return folder / "character.usda"


def write_blocks(folder: Path) -> Path:
    """Write ``folder/blocks.usda`` (twelve blocks, two cut-out cards, a MaterialX bookshelf) and its
    textures; returns the layer's path."""
    from styletex_usd.io.images import write_texture

    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    stage = _new_stage(folder / "blocks.usda")
    for index, (name, tiles) in enumerate(BLOCKS.items()):
        file = f"textures/{name.lower()}.png"
        write_texture(folder / file, block_texture(*tiles), "png")
        centre = (1.6 * (index % 4), 0.5, -1.6 * (index // 4))
        mesh = define_mesh(stage, f"/World/{name}", *cube_mesh(centre), subdivision="none")
        bind(mesh, _preview_material(stage, name, f"./{file}", emissive=name in EMISSIVE))
    for index, (name, make) in enumerate(CARDS.items()):
        file = f"textures/{name.lower()}.png"
        write_texture(folder / file, make(), "png")
        mesh = define_mesh(
            stage, f"/World/{name}", *card_mesh((1.6 * index, 0.5, 1.6)), subdivision="none", double_sided=True
        )
        bind(mesh, _preview_material(stage, name, f"./{file}", cutout=True))
    write_texture(folder / "textures" / "bookshelf.png", block_texture("planks", "planks", "books"), "png")
    mesh = define_mesh(stage, "/World/Bookshelf", *cube_mesh((3.2, 0.5, 1.6)), subdivision="none")
    bind(mesh, _mtlx_material(stage, "Bookshelf", "./textures/bookshelf.png"))
    stage.GetRootLayer().Save()
    return folder / "blocks.usda"


#: The asset scenes by name: writer and the layer's file name under ``folder/name/``.
SCENES = {"character": write_character, "blocks": write_blocks}


def write_asset_scenes(folder: Path) -> dict[str, Path]:
    """Every asset scene under ``folder/<name>/``; {name: layer path}."""
    return {name: writer(Path(folder) / name) for name, writer in SCENES.items()}


if __name__ == "__main__":
    for scene in write_asset_scenes(Path(sys.argv[1] if len(sys.argv) > 1 else "out/asset_scenes")).values():
        print(scene)
