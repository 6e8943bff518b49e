"""A scene holding one good mesh and one mesh of every kind of bad geometry or UVs the tool must survive,
authored with pxr exactly as a broken exporter would write them."""

from __future__ import annotations

from pathlib import Path

from _farm_scene import add_box

QUAD_POINTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
NAN = float("nan")
INF = float("inf")


def _mesh(stage, path, points, counts, indices, st=None, st_interp="faceVarying"):
    from pxr import Gf, Sdf, UsdGeom, Vt

    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(indices))
    if st is not None:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, st_interp)
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*uv) for uv in st]))
    return mesh


def _grid(n: int, offset=(0.0, 0.0, 0.0)):
    """An n x n grid of quads in the z = 0 plane: points, counts, indices, and per-corner st."""
    points = [(offset[0] + i / n, offset[1] + j / n, offset[2]) for j in range(n + 1) for i in range(n + 1)]
    counts, indices, st = [], [], []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            quad = [a, a + 1, a + n + 2, a + n + 1]
            counts.append(4)
            indices += quad
            st += [(points[k][0] - offset[0], points[k][1] - offset[1]) for k in quad]
    return points, counts, indices, st


#: prim name -> what the run must do with it: "failed" (the object fails, named, the rest goes on),
#: "ok" (textured), "xatlas" (textured on new xatlas UVs, with a warning), "skipped" (listed as skipped).
EXPECTED = {
    "Good": "ok",
    "NoFaces": "skipped",  # reported in the summary's skipped list, as inspect shows it
    "NanPoint": "failed",
    "InfPoint": "failed",
    "IndexOutOfRange": "failed",
    "CountsMismatch": "failed",
    "AllZeroArea": "failed",
    "ZeroAreaAndDuplicates": "ok",
    "NonManifold": "ok",
    "NanUVs": "xatlas",
    "ZeroUVs": "xatlas",
    "OverlappingUVs": "xatlas",
}


def write_bad_mesh_scene(path: Path, only: set[str] | None = None) -> Path:
    """The scene of every kind in ``EXPECTED``, or of the prims named in ``only``."""
    from pxr import Usd, UsdGeom

    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    add_box(stage, "/World/Good")
    _mesh(stage, "/World/NoFaces", QUAD_POINTS, [], [])
    _mesh(stage, "/World/NanPoint", [(0, 0, 0), (1, NAN, 0), (1, 1, 0)], [3], [0, 1, 2])
    _mesh(stage, "/World/InfPoint", [(0, 0, 0), (1, 0, INF), (1, 1, 0)], [3], [0, 1, 2])
    _mesh(stage, "/World/IndexOutOfRange", QUAD_POINTS, [4], [0, 1, 2, 7])
    _mesh(stage, "/World/CountsMismatch", QUAD_POINTS, [4, 3], [0, 1, 2, 3])  # 7 counted, 4 given
    _mesh(stage, "/World/AllZeroArea", [(0, 0, 0), (1, 0, 0), (2, 0, 0)], [3], [0, 1, 2])
    # A good grid plus a zero-area sliver and an exact duplicate of its first quad's triangle fan.
    points, counts, indices, st = _grid(3, offset=(3, 0, 0))
    points += [(3.0, 0.0, 0.0), (3.5, 0.0, 0.0), (4.0, 0.0, 0.0)]
    v = len(points) - 3
    counts += [3, 4]
    indices += [v, v + 1, v + 2, *indices[:4]]
    st += [(0, 0), (0.5, 0), (1, 0), *st[:4]]
    _mesh(stage, "/World/ZeroAreaAndDuplicates", points, counts, indices, st)
    # Three triangles sharing one edge (0-1): a non-manifold "fin".
    _mesh(
        stage,
        "/World/NonManifold",
        [(6, 0, 0), (7, 0, 0), (6.5, 1, 0), (6.5, -1, 0), (6.5, 0, 1)],
        [3, 3, 3],
        [0, 1, 2, 1, 0, 3, 0, 1, 4],
        st=[(0, 0), (1, 0), (0.5, 1), (1, 0), (0, 0), (0.5, 0.0), (0, 0.1), (1, 0.1), (0.5, 0.6)],
    )
    points, counts, indices, st = _grid(2, offset=(9, 0, 0))
    _mesh(stage, "/World/NanUVs", points, counts, indices, [(NAN, NAN), *st[1:]])
    points, counts, indices, st = _grid(2, offset=(12, 0, 0))
    _mesh(stage, "/World/ZeroUVs", points, counts, indices, [(0.0, 0.0)] * len(st))
    points, counts, indices, st = _grid(2, offset=(15, 0, 0))
    # Every quad mapped onto the whole unit square: islands lie on top of each other.
    _mesh(stage, "/World/OverlappingUVs", points, counts, indices, [(0, 0), (1, 0), (1, 1), (0, 1)] * (len(st) // 4))
    if only is not None:
        assert only <= set(EXPECTED), only - set(EXPECTED)
        for name in set(EXPECTED) - only:
            stage.RemovePrim(f"/World/{name}")
    stage.GetRootLayer().Save()
    return path
