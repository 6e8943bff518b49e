"""A shot with a published asset's model variants and a shading variant, as studio assets carry them.

``chair.usda`` (the asset, default prim ``/Chair``) has a variant set ``model``:

- ``proxy`` (the asset's selection): ``Geom/Body``, a plain box bound to ``Looks/Plain``, a
  UsdPreviewSurface of one constant colour;
- ``detailed``: ``Geom/Body``, a finer mesh of another shape at the same path, and
  ``Geom/BackRoot/Back`` (only in this variant), both bound to ``Looks/Painted``, whose diffuse colour
  is a painted texture (``textures/paint.png``). ``Geom/BackRoot`` has a nested variant set ``lod``
  (``lo``: a box, the selection; ``hi``: a finer box), which exists only while ``detailed`` is selected.

``Geom/Seat``, outside the variant set, is the same box under either model. ``shot.usda`` (default
prim ``/World``) references the asset as ``/World/Chair`` and selects ``model = "proxy"`` on it itself,
the strongest opinion the input holds; ``/World/Lamp`` has a variant set ``shading`` (``matte``, the
selection: red; ``glossy``: blue) that binds ``/World/Lamp/Shade`` to one of two materials.

``write_variant_scene(folder)`` writes the layers and the texture and returns the shot's path;
``write_instanced_scene(folder)`` a shot of instanceable references to the same asset.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom

from benchmarks.evaluate.authoring import bind, define_mesh, diffuse_material, new_stage
from styletex_usd.io.images import write_texture

PAINT = "textures/paint.png"
BODY_TRIANGLES = {"proxy": 12, "detailed": 48}
BACK_TRIANGLES = {"lo": 12, "hi": 48}
LAMP_COLOURS = {"matte": (0.8, 0.1, 0.1), "glossy": (0.1, 0.2, 0.9)}


def _box(stage, path: str, centre, size, cuts: int = 1):
    """An axis-aligned box of ``size`` (x, y, z) with each face cut into ``cuts``^2 quads, each face
    its own cell of a 3x2 UV atlas."""
    size = np.asarray(size, np.float64)
    points, counts, indices, st = [], [], [], []
    axes = [(0, 1, 2, 1), (0, 1, 2, -1), (1, 2, 0, 1), (1, 2, 0, -1), (2, 0, 1, 1), (2, 0, 1, -1)]
    for face, (u_axis, v_axis, n_axis, sign) in enumerate(axes):
        u0, v0 = (face % 3) / 3.0, (face // 3) / 2.0
        for i in range(cuts):
            for j in range(cuts):
                quad = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                for a, b in quad if sign > 0 else quad[::-1]:  # counter-clockwise seen from outside
                    p = np.zeros(3)
                    p[u_axis], p[v_axis], p[n_axis] = a / cuts - 0.5, b / cuts - 0.5, 0.5 * sign
                    points.append(p * size + np.asarray(centre))
                    indices.append(len(points) - 1)
                    st.append((u0 + (0.05 + 0.9 * a / cuts) / 3.0, v0 + (0.05 + 0.9 * b / cuts) / 2.0))
                counts.append(4)
    return define_mesh(stage, path, points, counts, indices, st)


def _paint(path: Path) -> None:
    """Stripes of three colours, the painted texture of the detailed model."""
    side = 64
    rows = (np.arange(side)[:, None] // 8 + np.arange(side)[None, :] // 16) % 3
    palette = np.asarray([[0.7, 0.45, 0.2], [0.25, 0.5, 0.3], [0.9, 0.85, 0.6]], np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_texture(path, palette[rows], "png")


def write_asset(path: Path) -> Path:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    chair = UsdGeom.Xform.Define(stage, "/Chair")
    stage.SetDefaultPrim(chair.GetPrim())
    UsdGeom.Scope.Define(stage, "/Chair/Looks")
    plain = diffuse_material(stage, "/Chair/Looks/Plain", diffuse=(0.55, 0.55, 0.5))
    painted = diffuse_material(stage, "/Chair/Looks/Painted", texture=f"./{PAINT}", color_space="sRGB")
    UsdGeom.Xform.Define(stage, "/Chair/Geom")
    bind(_box(stage, "/Chair/Geom/Seat", (0.0, 0.45, 0.0), (1.0, 0.1, 1.0)), plain)

    model = chair.GetPrim().GetVariantSets().AddVariantSet("model")
    for name in ("proxy", "detailed"):
        model.AddVariant(name)
        model.SetVariantSelection(name)
        with model.GetVariantEditContext():
            if name == "proxy":
                bind(_box(stage, "/Chair/Geom/Body", (0.0, 0.2, 0.0), (0.9, 0.4, 0.9)), plain)
            else:
                bind(_box(stage, "/Chair/Geom/Body", (0.0, 0.2, 0.0), (0.8, 0.4, 0.7), cuts=2), painted)
                back = UsdGeom.Xform.Define(stage, "/Chair/Geom/BackRoot")
                lod = back.GetPrim().GetVariantSets().AddVariantSet("lod")
                for level in ("lo", "hi"):
                    lod.AddVariant(level)
                    lod.SetVariantSelection(level)
                    with lod.GetVariantEditContext():
                        mesh = _box(
                            stage, "/Chair/Geom/BackRoot/Back", (0.0, 0.9, -0.45), (1.0, 0.8, 0.1),
                            cuts=1 if level == "lo" else 2,
                        )  # fmt: skip
                        bind(mesh, painted)
                lod.SetVariantSelection("lo")
    model.SetVariantSelection("proxy")
    stage.GetRootLayer().Save()
    return path


def write_variant_scene(folder: Path) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    _paint(folder / PAINT)
    write_asset(folder / "chair.usda")
    path = folder / "shot.usda"
    stage = new_stage(path, meters_per_unit=1.0)
    chair = UsdGeom.Xform.Define(stage, "/World/Chair")
    chair.GetPrim().GetReferences().AddReference("./chair.usda")
    chair.GetPrim().GetVariantSets().SetSelection("model", "proxy")  # the shot's own, strongest opinion

    UsdGeom.Scope.Define(stage, "/World/Looks")
    materials = {
        name: diffuse_material(stage, f"/World/Looks/Lamp_{name}", diffuse=c) for name, c in LAMP_COLOURS.items()
    }
    lamp = UsdGeom.Xform.Define(stage, "/World/Lamp")
    shade = _box(stage, "/World/Lamp/Shade", (2.0, 0.5, 0.0), (0.6, 0.6, 0.6))
    shading = lamp.GetPrim().GetVariantSets().AddVariantSet("shading")
    for name in LAMP_COLOURS:
        shading.AddVariant(name)
        shading.SetVariantSelection(name)
        with shading.GetVariantEditContext():
            bind(shade, materials[name])
    shading.SetVariantSelection("matte")
    stage.GetRootLayer().Save()
    return path


def write_instanced_scene(folder: Path, count: int = 3) -> Path:
    """``count`` instanceable references to the chair asset (``/World/Chair_<i>``): the model set is on
    each instance's own prim, the nested ``lod`` set only inside the shared prototype."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    _paint(folder / PAINT)
    write_asset(folder / "chair.usda")
    path = folder / "instances.usda"
    stage = new_stage(path, meters_per_unit=1.0)
    for index in range(count):
        chair = UsdGeom.Xform.Define(stage, f"/World/Chair_{index}")
        chair.AddTranslateOp().Set(Gf.Vec3d(2.0 * index, 0.0, 0.0))
        chair.GetPrim().GetReferences().AddReference("./chair.usda")
        chair.GetPrim().SetInstanceable(True)
    stage.GetRootLayer().Save()
    return path
