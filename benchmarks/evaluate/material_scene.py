"""Props whose materials set much more than a base colour, as game and DCC exports do:

- ``/World/Crate``, UsdPreviewSurface: diffuse texture, normal map (raw, scale 2 / bias -1, wrap
  mirror), roughness from a texture's red channel, occlusion texture, metallic 0.25, clearcoat 0.4 /
  0.2, ior 1.33; each face's UVs fill the square (they overlap: the new texture gets xatlas UVs, the
  other maps keep reading ``st``);
- ``/World/Fern``, a card: diffuse texture with an alpha cut-out (transparent texels magenta),
  ``opacity`` from its ``a``, ``opacityThreshold`` 0.5;
- ``/World/Lava``: a diffuse texture that also feeds ``emissiveColor`` (an unlit, glowing look);
- ``/World/Board``, USD-native MaterialX: standard_surface with a base-colour image, a normal map
  through ``normalmap``, specular_roughness 0.35, metalness 0.1, an emission colour; no
  UsdPreviewSurface.

``write_material_scene(folder)`` writes the layer and its textures and returns the layer's path.
``leaf_alpha(side)`` is the cut-out's mask, for measuring silhouettes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, UsdGeom, UsdShade

from styletex_usd.io.images import write_texture

from .authoring import bind, define_mesh, new_stage, preview_surface, st_reader, uv_texture

MAGENTA = (1.0, 0.0, 1.0)
FERN_THRESHOLD = 0.5
CRATE_INPUTS = {"metallic": 0.25, "clearcoat": 0.4, "clearcoatRoughness": 0.2, "ior": 1.33}


def leaf_alpha(side: int) -> np.ndarray:
    """(side, side) in {0, 1}: a leaf (an ellipse with a notch), row 0 the top (t = 1)."""
    t, s = np.mgrid[0:side, 0:side]
    s = (s + 0.5) / side - 0.5
    t = 0.5 - (t + 0.5) / side
    leaf = (s / 0.3) ** 2 + (t / 0.45) ** 2 <= 1.0
    notch = (np.abs(s) < 0.05) & (t > 0.25)
    return (leaf & ~notch).astype(np.float32)


def _textures(folder: Path) -> dict[str, str]:
    side = 64
    rows = (np.arange(side)[::-1] // 8)[:, None]
    cols = (np.arange(side) // 8)[None, :]
    checks = ((rows + cols) % 2).astype(np.float32)
    brown = np.stack([0.35 + 0.3 * checks, 0.22 + 0.2 * checks, 0.1 + 0.1 * checks], axis=2)
    normal = np.dstack(
        [np.full((side, side), 0.5), 0.5 + 0.3 * np.sin(cols * 0.8) * np.ones((side, 1)), np.ones((side, side))]
    )
    rough = np.repeat((0.3 + 0.5 * checks)[..., None], 3, axis=2)
    alpha = leaf_alpha(side)
    green = np.stack([0.15 + 0.1 * checks, 0.5 + 0.2 * checks, 0.12 + 0.0 * checks], axis=2)
    fern = np.where(alpha[..., None] > 0, green, np.asarray(MAGENTA))
    lava = np.stack([0.9 + 0.0 * checks, 0.3 + 0.4 * checks, 0.05 + 0.0 * checks], axis=2)
    board = np.repeat((0.2 + 0.6 * checks)[..., None], 3, axis=2) * np.asarray([0.3, 0.4, 1.0])
    images = {
        "crate_base.png": brown,
        "crate_normal.png": normal,
        "crate_rough.png": rough,
        "crate_ao.png": np.full((side, side, 3), 0.8),
        "fern.png": np.concatenate([fern, alpha[..., None]], axis=2),
        "lava.png": lava,
        "board_base.png": board,
        "board_normal.png": normal,
    }
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    for name, pixels in images.items():
        write_texture(folder / "textures" / name, np.asarray(pixels, np.float32), "png")
    return {name: f"./textures/{name}" for name in images}


def _box(stage, path: str, centre, size: float) -> UsdGeom.Mesh:
    """A cube whose every face's UVs fill the square (they overlap)."""
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], np.float32) - 0.5
    faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    points = corners * size + np.asarray(centre, np.float32)
    st = [uv for _ in faces for uv in [(0, 0), (1, 0), (1, 1), (0, 1)]]
    return define_mesh(stage, path, points, [4] * 6, [i for face in faces for i in face], st, extent=False)


def _card(stage, path: str, centre, size: float) -> UsdGeom.Mesh:
    c = np.asarray(centre, np.float32)
    points = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32) * size + c
    st = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return define_mesh(stage, path, points, [4], [0, 1, 2, 3], st, extent=False, double_sided=True)


def _texture(stage, material: str, name: str, file: str, st, *, raw: bool = False, **inputs) -> UsdShade.Shader:
    return uv_texture(stage, f"{material}/{name}", file, st, raw=raw, **inputs)


def _preview(stage, material_path: str) -> tuple[UsdShade.Material, UsdShade.Shader, UsdShade.Output]:
    material, surface = preview_surface(stage, material_path)
    return material, surface, st_reader(stage, material_path)


def cutout_material(stage, root: str, file: str, threshold: float, **inputs) -> UsdShade.Material:
    """A cut-out card's UsdPreviewSurface: diffuseColor from ``file``'s rgb, opacity from its alpha,
    cut at ``threshold``; ``inputs`` go to the texture reader (wrap modes)."""
    material, surface, st = _preview(stage, root)
    leaf = _texture(stage, root, "Leaf", file, st, **inputs)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        leaf.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
        leaf.CreateOutput("a", Sdf.ValueTypeNames.Float)
    )
    surface.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(threshold)
    return material


def write_material_scene(folder: Path, *, mtlx: bool = True) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = _textures(folder)
    path = folder / "materials.usda"
    stage = new_stage(path, meters_per_unit=1.0)
    UsdGeom.Scope.Define(stage, "/World/Looks")

    material, surface, st = _preview(stage, "/World/Looks/CrateMat")
    base = _texture(stage, "/World/Looks/CrateMat", "Base", files["crate_base.png"], st)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        base.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    normal = _texture(
        stage, "/World/Looks/CrateMat", "Normal", files["crate_normal.png"], st, raw=True,
        scale=(2.0, 2.0, 2.0, 1.0), bias=(-1.0, -1.0, -1.0, 0.0), wrapS="mirror", wrapT="mirror",
    )  # fmt: skip
    surface.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(
        normal.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    rough = _texture(stage, "/World/Looks/CrateMat", "Rough", files["crate_rough.png"], st, raw=True)
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(
        rough.CreateOutput("r", Sdf.ValueTypeNames.Float)
    )
    ao = _texture(stage, "/World/Looks/CrateMat", "Occlusion", files["crate_ao.png"], st, raw=True)
    surface.CreateInput("occlusion", Sdf.ValueTypeNames.Float).ConnectToSource(
        ao.CreateOutput("r", Sdf.ValueTypeNames.Float)
    )
    for name, value in CRATE_INPUTS.items():
        surface.CreateInput(name, Sdf.ValueTypeNames.Float).Set(value)
    bind(_box(stage, "/World/Crate", (0, 0.5, 0), 1.0), material)

    material = cutout_material(stage, "/World/Looks/FernMat", files["fern.png"], FERN_THRESHOLD)
    bind(_card(stage, "/World/Fern", (2.0, 0.6, 0), 1.2), material)

    material, surface, st = _preview(stage, "/World/Looks/LavaMat")
    glow = _texture(stage, "/World/Looks/LavaMat", "Glow", files["lava.png"], st)
    rgb = glow.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    bind(_box(stage, "/World/Lava", (-2.0, 0.5, 0), 1.0), material)

    if mtlx:
        _board(stage, files)
    stage.GetRootLayer().Save()
    return path


def _board(stage, files: dict[str, str]) -> None:
    """A USD-native MaterialX standard_surface: base colour and normal map from images."""
    path = "/World/Looks/BoardMat"
    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/Surface")
    surface.CreateIdAttr("ND_standard_surface_surfaceshader")
    coords = UsdShade.Shader.Define(stage, f"{path}/Coords")
    coords.CreateIdAttr("ND_texcoord_vector2")
    uv = coords.CreateOutput("out", Sdf.ValueTypeNames.Float2)

    def image(name: str, file: str, kind: str, space: str):
        node = UsdShade.Shader.Define(stage, f"{path}/{name}")
        node.CreateIdAttr(f"ND_image_{kind}")
        node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
        node.GetInput("file").GetAttr().SetColorSpace(space)
        node.CreateInput("texcoord", Sdf.ValueTypeNames.Float2).ConnectToSource(uv)
        return node.CreateOutput("out", Sdf.ValueTypeNames.Color3f if kind == "color3" else Sdf.ValueTypeNames.Float3)

    surface.CreateInput("base_color", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        image("BaseImage", files["board_base.png"], "color3", "srgb_texture")
    )
    normalmap = UsdShade.Shader.Define(stage, f"{path}/NormalMap")
    normalmap.CreateIdAttr("ND_normalmap")
    normalmap.CreateInput("in", Sdf.ValueTypeNames.Float3).ConnectToSource(
        image("NormalImage", files["board_normal.png"], "vector3", "lin_rec709")
    )
    surface.CreateInput("normal", Sdf.ValueTypeNames.Float3).ConnectToSource(
        normalmap.CreateOutput("out", Sdf.ValueTypeNames.Float3)
    )
    surface.CreateInput("specular_roughness", Sdf.ValueTypeNames.Float).Set(0.35)
    surface.CreateInput("metalness", Sdf.ValueTypeNames.Float).Set(0.1)
    surface.CreateInput("emission", Sdf.ValueTypeNames.Float).Set(0.5)
    surface.CreateInput("emission_color", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.2, 0.1, 0.0))
    out = surface.CreateOutput("out", Sdf.ValueTypeNames.Token)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(out)
    bind(_box(stage, "/World/Board", (0, 0.1, 2.0), 1.0), material)
