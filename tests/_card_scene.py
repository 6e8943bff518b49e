"""Cut-out cards as game exports make them: a quad whose UsdPreviewSurface reads one RGBA texture,
``diffuseColor`` from its ``rgb`` and ``opacity`` from its ``a`` (opacityThreshold 0.5), with UVs
that use a small part of the texture square, so most of the new texture's gutter lies beyond the
bake's padding.

- ``/World/Fern``: st over a 0.4 x 0.4 window of the square (16 % of it), kept as authored;
- ``/World/Pane``: st in UDIM tile 1002, over 0.4 x 0.4 of it (the texture repeats there);
- ``/World/Cap``: st over 0.2 x 0.2 of the square (4 %), which the bake repacks.

``write_card_scene(folder)`` writes the layer and its texture and returns the layer's path;
``old_mask(st)`` is what the old look shows at st (alpha >= the threshold); ``card_samples()`` the
points every silhouette is measured at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from benchmarks.evaluate.material_scene import cutout_material
from styletex_usd.io.images import write_texture

THRESHOLD = 0.5
SIDE = 128  # the old texture's side
#: prim -> (lower-left st corner, width of the window in st)
CARDS = {"/World/Fern": ((0.05, 0.05), 0.4), "/World/Pane": ((1.1, 0.5), 0.4), "/World/Cap": ((0.7, 0.7), 0.2)}
FAN = ((0, 1, 2), (0, 2, 3))  # the quad's two triangles, as the scan triangulates it


def _leaf(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A leaf (an ellipse with a notch) in a card's own [0, 1]^2 coordinates."""
    s, t = s - 0.5, t - 0.5
    return ((s / 0.3) ** 2 + (t / 0.45) ** 2 <= 1.0) & ~((np.abs(s) < 0.05) & (t > 0.25))


def texture_alpha() -> np.ndarray:
    """(SIDE, SIDE) in {0, 1}, row 0 the top (t = 1): every card's leaf inside its window."""
    t, s = np.mgrid[0:SIDE, 0:SIDE]
    s = (s + 0.5) / SIDE
    t = 1.0 - (t + 0.5) / SIDE
    alpha = np.zeros((SIDE, SIDE), bool)
    for (s0, t0), width in CARDS.values():
        s0, t0 = s0 % 1.0, t0 % 1.0
        inside = (s >= s0) & (s < s0 + width) & (t >= t0) & (t < t0 + width)
        alpha |= inside & _leaf((s - s0) / width, (t - t0) / width)
    return alpha.astype(np.float32)


def old_mask(st: np.ndarray) -> np.ndarray:
    """(N,) bool: the old texture's alpha >= THRESHOLD at st (nearest texel; the texture repeats)."""
    return texel_lookup(texture_alpha(), st) >= THRESHOLD


def texel_lookup(plane: np.ndarray, st: np.ndarray) -> np.ndarray:
    """``plane`` (H, W) at st (N, 2), nearest texel, repeating in s and t (row 0 = t 1)."""
    h, w = plane.shape
    s, t = np.mod(st[:, 0], 1.0), np.mod(st[:, 1], 1.0)
    cols = np.clip((s * w).astype(int), 0, w - 1)
    rows = np.clip(((1.0 - t) * h).astype(int), 0, h - 1)
    return plane[rows, cols]


def card_samples(count: int = 60) -> np.ndarray:
    """(2, K, 3) barycentric weights of K points on each of the quad's two triangles (a grid)."""
    a, b = np.meshgrid((np.arange(count) + 0.5) / count, (np.arange(count) + 0.5) / count)
    a, b = a.reshape(-1), b.reshape(-1)
    keep = a + b < 1.0
    weights = np.stack([1.0 - a[keep] - b[keep], a[keep], b[keep]], axis=1)
    return np.stack([weights, weights])


def st_at_samples(corner_st: np.ndarray) -> np.ndarray:
    """(N, 2) st at ``card_samples`` from the quad's four face-vertex st values (4, 2)."""
    weights = card_samples()
    return np.concatenate([weights[i] @ corner_st[list(tri)] for i, tri in enumerate(FAN)])


def card_st(prim: str) -> np.ndarray:
    (s0, t0), width = CARDS[prim]
    return np.array([(s0, t0), (s0 + width, t0), (s0 + width, t0 + width), (s0, t0 + width)], np.float64)


def write_card_scene(folder: Path) -> Path:
    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    alpha = texture_alpha()
    checks = ((np.arange(SIDE)[:, None] // 8 + np.arange(SIDE)[None, :] // 8) % 2).astype(np.float32)
    green = np.stack([0.15 + 0.1 * checks, 0.5 + 0.2 * checks, 0.12 + 0.05 * checks], axis=2)
    colour = np.where(alpha[..., None] > 0, green, np.asarray([1.0, 0.0, 1.0]))  # magenta where cut
    write_texture(folder / "textures" / "cards.png", np.concatenate([colour, alpha[..., None]], axis=2), "png")

    path = folder / "cards.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    # Wrapped, so the card in UDIM tile 1002 reads the one texture through its repeat.
    material = cutout_material(
        stage, "/World/Looks/CardMat", "./textures/cards.png", THRESHOLD, wrapS="repeat", wrapT="repeat"
    )

    for index, prim in enumerate(CARDS):
        mesh = UsdGeom.Mesh.Define(stage, prim)
        x = 1.5 * index
        points = np.array([[x, 0, 0], [x + 1, 0, 0], [x + 1, 1, 0], [x, 1, 0]], np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
        mesh.CreateFaceVertexCountsAttr([4])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
        mesh.CreateDoubleSidedAttr(True)
        st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        st.Set([Gf.Vec2f(*map(float, uv)) for uv in card_st(prim)])
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    stage.GetRootLayer().Save()
    return path
