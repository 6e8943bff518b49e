"""Generate the bundled example scene: a small market stall, built procedurally with pxr.

    python examples/make_example_scene.py [OUTDIR]     (default: examples/scenes/market)
    python examples/make_example_scene.py --blockout OUTDIR    (every prop one flat grey)

The scene is the project's own (no third-party data) and is made to exercise what real set
dressing throws at the tool, while staying small (about two thousand triangles) so that the preview
preset textures all of it in well under a minute on a CPU:

- ``market.usda``: the Y-up root in centimetres (metersPerUnit 0.01), defaultPrim ``/Market``
  (kind assembly), a ``Looks`` scope of simple UsdPreviewSurface materials;
- Counter: a bevelled table top and four legs in one mesh, with two ``materialBind`` GeomSubsets
  (Top: pale limed wood, Legs: dark stained wood), each bound to its own material; faceVarying
  ``st``, not indexed;
- Barrel: a bulged lathe with 24-sided cap n-gons, brown oak; faceVarying ``st`` that is indexed;
- Crate: a bevelled box of light pine whose UV set is called ``map1`` (indexed faceVarying);
- Vase (terracotta) and Bowl (blue glaze): lathes without UVs; Sign: a star prism whose caps are
  concave 10-gons on a post, no UVs and no material: a ``displayColor`` per face (a yellow star on a
  dark post), as a layout artist's quick colours;
- Apples: four instanceable Xforms referencing ``props/apple.usda`` (one mesh with UVs and a red
  material bound inside the prototype);
- Lantern: referenced from ``props/lantern.usda``, a Z-up layer in inches (metersPerUnit 0.0254),
  stood up and scaled to centimetres by its referencing Xform, as real pipelines do; no UVs; black
  iron.

The looks are what set dressing has before it is restyled (colours in linear, as USD stores them):
each prop its own, dark and light, warm and cool, so a painter that keeps each object's look can
be seen to, and measured.

Deterministic: rerunning writes byte-identical files. Every file goes through the project's atomic
writer, so an interrupted run never leaves a half-written layer.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade, Vt

from styletex_usd.io.atomic import atomic_path

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "scenes" / "market"
ROOT_NAME = "market.usda"


# --------------------------------------------------------------------------------------------
# Polygon soups. A "part" is (points (V,3), faces: list of vertex-index lists), CCW from outside.


def newell_normal(points: np.ndarray, face: list[int]) -> np.ndarray:
    """Polygon normal that is right for concave polygons too (Newell's method)."""
    p = points[face]
    q = np.roll(p, -1, axis=0)
    n = np.array(
        [
            np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
            np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
            np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])),
        ]
    )
    return n / max(np.linalg.norm(n), 1e-12)


def orient_outward(points: np.ndarray, faces: list[list[int]], centre: np.ndarray) -> list[list[int]]:
    """Turn every face to face away from ``centre``; right for shapes star-shaped about it."""
    out = []
    for face in faces:
        normal = newell_normal(points, face)
        if np.dot(normal, points[face].mean(axis=0) - centre) < 0:
            face = face[::-1]
        out.append(list(face))
    return out


def bevelled_box(size: tuple[float, float, float], bevel: float, centre=(0.0, 0.0, 0.0)):
    """A box with chamfered edges and corners: 6 faces, 12 edge strips, 8 corner triangles."""
    h = np.array(size, dtype=np.float64) / 2.0
    b = bevel
    points, index = [], {}
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                s = np.array([sx, sy, sz], dtype=np.float64)
                for axis in range(3):  # the corner's vertex that lies on the face normal to `axis`
                    p = s * (h - b)
                    p[axis] = s[axis] * h[axis]
                    index[(sx, sy, sz, axis)] = len(points)
                    points.append(p)
    points = np.array(points) + np.asarray(centre, dtype=np.float64)
    faces = []
    for axis in range(3):
        a1, a2 = [a for a in range(3) if a != axis]
        for s in (-1, 1):
            corners = []
            for c1, c2 in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                key = [0, 0, 0]
                key[axis], key[a1], key[a2] = s, c1, c2
                corners.append(index[(*key, axis)])
            faces.append(corners)
    for axis in range(3):  # edge strips run along `axis`, between the faces of the other two
        a1, a2 = [a for a in range(3) if a != axis]
        for s1 in (-1, 1):
            for s2 in (-1, 1):
                quad = []
                for end, face_axis in ((-1, a1), (1, a1), (1, a2), (-1, a2)):
                    key = [0, 0, 0]
                    key[axis], key[a1], key[a2] = end, s1, s2
                    quad.append(index[(*key, face_axis)])
                faces.append(quad)
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                faces.append([index[(sx, sy, sz, a)] for a in range(3)])
    return points, orient_outward(points, faces, np.asarray(centre, dtype=np.float64))


def lathe(profile: list[tuple[float, float]], segments: int):
    """Revolve (radius, height) about +Y. A profile point with radius 0 becomes one pole vertex.

    The profile runs so that its left side (seen walking along it in the (r, y) plane) is
    the outside; quads get that orientation, pole fans follow.
    """
    points, rings = [], []
    for r, y in profile:
        if r == 0.0:
            rings.append([len(points)] * segments)
            points.append((0.0, y, 0.0))
            continue
        ring = []
        for j in range(segments):
            angle = 2.0 * np.pi * j / segments
            ring.append(len(points))
            points.append((r * np.cos(angle), y, -r * np.sin(angle)))
        rings.append(ring)
    faces = []
    for i in range(len(rings) - 1):
        lo, hi = rings[i], rings[i + 1]
        for j in range(segments):
            k = (j + 1) % segments
            face = [lo[j], lo[k], hi[k], hi[j]]
            face = [v for n, v in enumerate(face) if v not in face[:n]]  # collapse poles
            faces.append(face)
    return np.array(points, dtype=np.float64), faces


def star_prism(outer: float, inner: float, tips: int, thickness: float):
    """A star in the XY plane extruded along Z: two concave 2*tips-gon caps and side quads."""
    n = 2 * tips
    outline = []
    for i in range(n):
        angle = np.pi / 2 + np.pi * i / tips
        r = outer if i % 2 == 0 else inner
        outline.append((r * np.cos(angle), r * np.sin(angle)))
    points = [(x, y, thickness / 2) for x, y in outline] + [(x, y, -thickness / 2) for x, y in outline]
    points = np.array(points, dtype=np.float64)
    faces = [list(range(n)), list(range(2 * n - 1, n - 1, -1))]
    faces += [[i, i + n, (i + 1) % n + n, (i + 1) % n] for i in range(n)]
    return points, orient_outward(points, faces, np.zeros(3))


def hex_lantern_zup():
    """A lantern authored Z-up in inches: hexagonal body, a pyramid roof, a small ring base."""
    body = []
    for z in (0.0, 0.6, 6.5):
        radius = 3.4 if z == 0.0 else 3.0
        for j in range(6):
            a = np.pi * j / 3
            body.append((radius * np.cos(a), radius * np.sin(a), z))
    body.append((0.0, 0.0, 9.5))  # roof apex
    points = np.array(body, dtype=np.float64)
    faces = [[5, 4, 3, 2, 1, 0]]  # base hexagon
    for ring in range(2):
        for j in range(6):
            k = (j + 1) % 6
            faces.append([ring * 6 + j, ring * 6 + k, (ring + 1) * 6 + k, (ring + 1) * 6 + j])
    faces += [[12 + j, 12 + (j + 1) % 6, 18] for j in range(6)]
    return points, orient_outward(points, faces, np.array([0.0, 0.0, 4.0]))


def merge(parts):
    points, faces, ranges = [], [], []
    offset = 0
    for p, f in parts:
        start = len(faces)
        points.append(p)
        faces += [[v + offset for v in face] for face in f]
        ranges.append(range(start, len(faces)))
        offset += len(p)
    return np.concatenate(points), faces, ranges


# --------------------------------------------------------------------------------------------
# UV layouts (faceVarying, one (s, t) per face corner, non-overlapping islands in [0, 1]^2).


def cube_atlas(points: np.ndarray, faces: list[list[int]]) -> list[np.ndarray]:
    """Project each face on the plane of its signed dominant normal axis; 6 charts in a 3x2 grid.

    Right (no overlap) for convex shapes such as bevelled boxes: every chart is a height field.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = float((hi - lo).max())
    corners = []
    for face in faces:
        normal = np.round(newell_normal(points, face), 6)
        axis = int(np.argmax(np.abs(normal)))
        side = 0 if normal[axis] > 0 else 1
        a1, a2 = [a for a in range(3) if a != axis]
        p = points[face]
        u = (p[:, a1] - lo[a1]) / extent
        v = (p[:, a2] - lo[a2]) / extent
        if side == 1:  # mirror the back side so its image is not flipped
            u = (hi[a1] - lo[a1]) / extent - u
        cell = axis * 2 + side
        cu, cv = cell % 3, cell // 3
        corners.append(np.stack([(cu + 0.04 + 0.92 * u) / 3.0, (cv + 0.04 + 0.92 * v) / 2.0], axis=1))
    return corners


def place(corners: list[np.ndarray], lo: tuple[float, float], hi: tuple[float, float]):
    """Fit a part's UV corners (already in [0, 1]^2) into the rectangle lo..hi."""
    lo, hi = np.array(lo), np.array(hi)
    return [lo + c * (hi - lo) for c in corners]


def cylinder_uvs(points: np.ndarray, faces: list[list[int]], segments: int, side_faces: int):
    """Side quads unrolled into a strip (seam at angle 0), caps as discs above it."""
    y_lo, y_hi = points[:, 1].min(), points[:, 1].max()
    corners = []
    for n, face in enumerate(faces):
        p = points[face]
        if n < side_faces:
            angle = np.mod(np.arctan2(-p[:, 2], p[:, 0]), 2 * np.pi) / (2 * np.pi)
            # The seam: a quad that spans angle 0 gets 1.0 for its vertices at angle 0.
            if angle.max() - angle.min() > 0.5:
                angle = np.where(angle < 0.5, angle + 1.0, angle)
            corners.append(np.stack([0.02 + 0.96 * angle, 0.02 + 0.56 * (p[:, 1] - y_lo) / (y_hi - y_lo)], 1))
        else:
            r = np.abs(p[:, [0, 2]]).max() + 1e-9
            centre = (0.22, 0.8) if p[:, 1].mean() > (y_lo + y_hi) / 2 else (0.66, 0.8)
            corners.append(np.stack([centre[0] + 0.18 * p[:, 0] / r, centre[1] - 0.18 * p[:, 2] / r], 1))
    return corners


def latlong_uvs(points: np.ndarray, faces: list[list[int]]):
    y_lo, y_hi = points[:, 1].min(), points[:, 1].max()
    corners = []
    for face in faces:
        p = points[face]
        radial = np.hypot(p[:, 0], p[:, 2])
        angle = np.mod(np.arctan2(-p[:, 2], p[:, 0]), 2 * np.pi) / (2 * np.pi)
        on_axis = radial < 1e-9
        if angle[~on_axis].max() - angle[~on_axis].min() > 0.5:
            angle = np.where(angle < 0.5, angle + 1.0, angle)
        angle[on_axis] = angle[~on_axis].mean()  # a pole takes the middle of its fan's edge
        corners.append(np.stack([0.02 + 0.96 * angle, 0.02 + 0.96 * (p[:, 1] - y_lo) / (y_hi - y_lo)], 1))
    return corners


def index_uvs(corners: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Turn per-corner values into unique values + indices (an indexed primvar)."""
    flat = np.round(np.concatenate(corners), 6)
    values, inverse = np.unique(flat, axis=0, return_inverse=True)
    return values, inverse.reshape(-1)


# --------------------------------------------------------------------------------------------
# Authoring.


def author_mesh(
    stage: Usd.Stage, path: str, points: np.ndarray, faces: list[list[int]], *, double_sided: bool = False
) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = Vt.Vec3fArray.FromNumpy(np.round(points, 4).astype(np.float32))
    mesh.CreatePointsAttr(pts)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([len(f) for f in faces]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([int(v) for f in faces for v in f]))
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(pts))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # polygonal props, not subdivision cages
    mesh.CreateDoubleSidedAttr(double_sided)
    return mesh


def author_uvs(mesh: UsdGeom.Mesh, name: str, corners: list[np.ndarray], *, indexed: bool) -> None:
    primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        name, Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
    )
    if indexed:
        values, indices = index_uvs(corners)
        primvar.Set(Vt.Vec2fArray.FromNumpy(values.astype(np.float32)))
        primvar.SetIndices(Vt.IntArray([int(i) for i in indices]))
    else:
        flat = np.round(np.concatenate(corners), 6).astype(np.float32)
        primvar.Set(Vt.Vec2fArray.FromNumpy(flat))


#: A grey blockout (``generate(..., blockout=True)``): every look is this one grey (UsdPreviewSurface's
#: default diffuseColor, linear), as a layout scene is before set dressing has its looks.
BLOCKOUT_GREY = (0.18, 0.18, 0.18)
_blockout = False


def look(color: tuple[float, float, float]) -> tuple[float, float, float]:
    """A prop's colour, or the blockout grey."""
    return BLOCKOUT_GREY if _blockout else color


def author_material(
    stage: Usd.Stage, path: str, color: tuple[float, float, float], roughness: float = 0.7
) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*look(color)))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def bind(prim: Usd.Prim, material: UsdShade.Material) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def component(stage: Usd.Stage, path: str, translate=(0.0, 0.0, 0.0), rotate_y: float = 0.0) -> Usd.Prim:
    xform = UsdGeom.Xform.Define(stage, path)
    xform.AddTranslateOp().Set(Gf.Vec3d(*translate))
    if rotate_y:
        xform.AddRotateYOp().Set(rotate_y)
    Usd.ModelAPI(xform.GetPrim()).SetKind(Kind.Tokens.component)
    return xform.GetPrim()


def set_stage_metadata(stage: Usd.Stage, up_axis: str, meters_per_unit: float, default_prim: str) -> None:
    UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.GetRootLayer().defaultPrim = default_prim.lstrip("/")  # the prim is defined just after


def write_layer(target: Path, build) -> None:
    """Author a layer with ``build(stage)`` and write it atomically.

    The layer is created at the temporary path beside the target, so that relative asset paths
    (references to the prop layers) resolve while it is authored exactly as they will after rename.
    """
    with atomic_path(target) as tmp:
        tmp.unlink()  # Sdf creates the file itself
        layer = Sdf.Layer.CreateNew(str(tmp))
        stage = Usd.Stage.Open(layer)
        build(stage)
        layer.Save()
        del stage, layer


# --------------------------------------------------------------------------------------------
# The props.


APPLE_SEGMENTS = 14


def build_apple(stage: Usd.Stage) -> None:
    set_stage_metadata(stage, UsdGeom.Tokens.y, 0.01, "/Apple")
    root = UsdGeom.Xform.Define(stage, "/Apple").GetPrim()
    Usd.ModelAPI(root).SetKind(Kind.Tokens.component)
    profile = (
        [(0.0, 0.6)]
        + [
            (4.2 * np.sin(a) * (1.0 - 0.08 * np.cos(a)), 4.0 - 4.0 * np.cos(a) + 0.4 * np.sin(a) ** 2)
            for a in np.linspace(0.18 * np.pi, 0.9 * np.pi, 8)
        ]
        + [(0.0, 7.4)]
    )
    points, faces = lathe(profile, APPLE_SEGMENTS)
    mesh = author_mesh(stage, "/Apple/Apple", points, faces)
    author_uvs(mesh, "st", latlong_uvs(points, faces), indexed=False)
    UsdGeom.Scope.Define(stage, "/Apple/Looks")
    bind(mesh.GetPrim(), author_material(stage, "/Apple/Looks/AppleRed", (0.7, 0.08, 0.06), 0.4))


def build_lantern(stage: Usd.Stage) -> None:
    # Authored the way a Z-up DCC in inches writes it; the root layer stands it up and scales it.
    set_stage_metadata(stage, UsdGeom.Tokens.z, 0.0254, "/Lantern")
    root = UsdGeom.Xform.Define(stage, "/Lantern").GetPrim()
    Usd.ModelAPI(root).SetKind(Kind.Tokens.component)
    points, faces = hex_lantern_zup()
    mesh = author_mesh(stage, "/Lantern/Lantern", points, faces)
    UsdGeom.Scope.Define(stage, "/Lantern/Looks")
    bind(mesh.GetPrim(), author_material(stage, "/Lantern/Looks/Iron", (0.12, 0.12, 0.13), 0.5))


BARREL_SEGMENTS = 24
TABLE_HEIGHT = 90.0


def build_market(stage: Usd.Stage) -> None:
    set_stage_metadata(stage, UsdGeom.Tokens.y, 0.01, "/Market")
    market = UsdGeom.Xform.Define(stage, "/Market").GetPrim()
    Usd.ModelAPI(market).SetKind(Kind.Tokens.assembly)
    stage.GetRootLayer().documentation = (
        "styletex-usd example scene (the project's own, licence-free). "
        "Generated by examples/make_example_scene.py; do not edit by hand."
    )

    UsdGeom.Scope.Define(stage, "/Market/Looks")
    limed = author_material(stage, "/Market/Looks/LimedWood", (0.66, 0.56, 0.40))
    stained = author_material(stage, "/Market/Looks/StainedWood", (0.035, 0.02, 0.012))
    oak = author_material(stage, "/Market/Looks/Oak", (0.24, 0.11, 0.035))
    pine = author_material(stage, "/Market/Looks/Pine", (0.64, 0.50, 0.30))
    terracotta = author_material(stage, "/Market/Looks/Terracotta", (0.55, 0.17, 0.07))
    glaze = author_material(stage, "/Market/Looks/BlueGlaze", (0.04, 0.13, 0.32))

    # Counter: bevelled top + four legs, one mesh, one materialBind subset per part.
    component(stage, "/Market/Counter")
    top = bevelled_box((160.0, 5.0, 70.0), 1.2, (0.0, TABLE_HEIGHT - 2.5, 0.0))
    legs = [
        bevelled_box((6.0, TABLE_HEIGHT - 5.0, 6.0), 0.8, (sx * 72.0, (TABLE_HEIGHT - 5.0) / 2, sz * 28.0))
        for sx in (-1, 1)
        for sz in (-1, 1)
    ]
    points, faces, ranges = merge([top, *legs])
    counter = author_mesh(stage, "/Market/Counter/Counter", points, faces)
    uv = place(cube_atlas(*top), (0.0, 0.5), (1.0, 1.0))
    for n, leg in enumerate(legs):
        uv += place(cube_atlas(*leg), (n * 0.25, 0.0), (n * 0.25 + 0.25, 0.5))
    author_uvs(counter, "st", uv, indexed=False)
    UsdShade.MaterialBindingAPI.Apply(counter.GetPrim())
    top_faces = list(ranges[0])
    leg_faces = [f for r in ranges[1:] for f in r]
    for name, indices, material in (("Top", top_faces, limed), ("Legs", leg_faces, stained)):
        subset = UsdGeom.Subset.Define(stage, f"/Market/Counter/Counter/{name}")
        subset.CreateElementTypeAttr(UsdGeom.Tokens.face)
        subset.CreateIndicesAttr(Vt.IntArray(indices))
        subset.CreateFamilyNameAttr(UsdShade.Tokens.materialBind)
        bind(subset.GetPrim(), material)
    UsdGeom.Subset.SetFamilyType(counter, UsdShade.Tokens.materialBind, UsdGeom.Tokens.nonOverlapping)

    # Barrel: a bulged lathe, 24-gon caps, an indexed faceVarying st.
    component(stage, "/Market/Barrel", (-125.0, 0.0, 10.0))
    rings = [(27.0 + 5.0 * np.sin(np.pi * h / 80.0), h) for h in np.linspace(0.0, 80.0, 9)]
    points, side = lathe(rings, BARREL_SEGMENTS)
    n = BARREL_SEGMENTS
    caps = [list(range(n - 1, -1, -1)), list(range(len(points) - n, len(points)))]  # bottom, top
    faces = side + caps
    barrel = author_mesh(stage, "/Market/Barrel/Barrel", points, faces)
    author_uvs(barrel, "st", cylinder_uvs(points, faces, n, len(side)), indexed=True)
    bind(barrel.GetPrim(), oak)

    # Crate: a bevelled box with a UV set named map1 (as Maya writes it), indexed.
    component(stage, "/Market/Crate", (118.0, 0.0, 15.0), rotate_y=12.0)
    points, faces = bevelled_box((50.0, 36.0, 40.0), 2.5, (0.0, 18.0, 0.0))
    crate = author_mesh(stage, "/Market/Crate/Crate", points, faces)
    author_uvs(crate, "map1", cube_atlas(points, faces), indexed=True)
    bind(crate.GetPrim(), pine)

    # Vase: an open lathe (thin wall, so double-sided), no UVs.
    component(stage, "/Market/Vase", (-55.0, TABLE_HEIGHT, -8.0))
    profile = [(0.0, 0.0), (5.0, 0.0), (8.5, 5.0), (10.0, 11.0), (8.0, 18.0), (4.2, 24.0), (3.6, 28.0), (5.2, 32.0)]
    points, faces = lathe(profile, 20)
    bind(author_mesh(stage, "/Market/Vase/Vase", points, faces, double_sided=True).GetPrim(), terracotta)

    # Bowl: a closed lathe with a wall thickness (outside up to the rim, inside back down), no UVs.
    component(stage, "/Market/Bowl", (-15.0, TABLE_HEIGHT, 8.0))
    outside = [(0.0, 0.0), (6.0, 0.0), (6.5, 1.0), (11.5, 4.5), (14.5, 9.0)]
    inside = [(13.5, 9.0), (10.5, 5.2), (5.5, 2.0), (0.0, 1.5)]
    points, faces = lathe(outside + inside, 20)
    bind(author_mesh(stage, "/Market/Bowl/Bowl", points, faces).GetPrim(), glaze)

    # Sign: a star prism with concave 10-gon caps, on a post, standing on the crate; no UVs.
    component(stage, "/Market/Sign", (118.0, 36.0, 15.0), rotate_y=-20.0)
    post = bevelled_box((3.0, 30.0, 3.0), 0.5, (0.0, 15.0, 0.0))
    star_points, star_faces = star_prism(16.0, 7.0, 5, 3.0)
    star = (star_points + np.array([0.0, 44.0, 0.0]), star_faces)
    points, faces, ranges = merge([post, star])
    sign = author_mesh(stage, "/Market/Sign/Sign", points, faces)
    colors = [(0.05, 0.035, 0.025)] * len(ranges[0]) + [(0.80, 0.55, 0.05)] * len(ranges[1])  # post, star
    display = sign.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform)
    display.Set(Vt.Vec3fArray([Gf.Vec3f(*look(c)) for c in colors]))

    # Apples: instanceable references to one prototype asset.
    apples = UsdGeom.Xform.Define(stage, "/Market/Apples").GetPrim()
    Usd.ModelAPI(apples).SetKind(Kind.Tokens.group)
    spots = [(20.0, 0.0, -14.0, 0.0), (31.0, 0.0, -6.0, 40.0), (24.0, 0.0, 6.0, 95.0), (36.0, 0.0, 12.0, 200.0)]
    for n, (x, y, z, turn) in enumerate(spots, start=1):
        prim = component(stage, f"/Market/Apples/Apple_{n:02d}", (x, TABLE_HEIGHT + y, z), rotate_y=turn)
        prim.GetReferences().AddReference("./props/apple.usda")
        prim.SetInstanceable(True)

    # Lantern: a Z-up layer in inches, stood up (rotateX -90) and scaled to centimetres.
    lantern = UsdGeom.Xform.Define(stage, "/Market/Lantern")
    lantern.AddTranslateOp().Set(Gf.Vec3d(58.0, TABLE_HEIGHT, -12.0))
    lantern.AddRotateXOp().Set(-90.0)
    lantern.AddScaleOp().Set(Gf.Vec3f(2.54, 2.54, 2.54))
    lantern.GetPrim().GetReferences().AddReference("./props/lantern.usda")
    Usd.ModelAPI(lantern.GetPrim()).SetKind(Kind.Tokens.component)


def generate(out_dir: Path = DEFAULT_OUT, *, blockout: bool = False) -> list[Path]:
    """Write the scene into ``out_dir``; returns the files written (root layer first). With
    ``blockout``, every prop has one flat grey look (for pictures of what the painter does then)."""
    global _blockout
    _blockout = blockout
    try:
        return _generate(Path(out_dir))
    finally:
        _blockout = False


def _generate(out_dir: Path) -> list[Path]:
    out_dir = Path(out_dir)
    written = [out_dir / ROOT_NAME, out_dir / "props" / "apple.usda", out_dir / "props" / "lantern.usda"]
    # Props first: the root layer's references resolve against them while it is authored.
    write_layer(written[1], build_apple)
    write_layer(written[2], build_lantern)
    write_layer(written[0], build_market)
    return written


def main(argv: list[str]) -> int:
    blockout = "--blockout" in argv
    argv = [a for a in argv if a != "--blockout"]
    out_dir = Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT
    if blockout and len(argv) < 2:
        raise SystemExit("--blockout writes a variant: give an OUTDIR other than the committed scene's")
    for path in generate(out_dir, blockout=blockout):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
