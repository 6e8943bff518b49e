"""A generated scene of many props of mixed sizes, shared by the worker tests and
``benchmarks/bench_scene.py``: boxes (12 triangles), cylinders (32-192) and UV spheres
(224-3,968), scaled 0.3-3 units, most with authored UVs and every fifth unwrapped by xatlas, under
``/World/Props``. The same ``count`` and ``seed`` always write the same scene."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from _farm_scene import add_box

KINDS = ("box", "cylinder", "sphere")


def _cylinder(segments: int) -> tuple[np.ndarray, list[int], list[int], np.ndarray]:
    """A unit-height, unit-radius capped cylinder: quads around, triangle fans on the caps; points,
    face counts, indices and faceVarying st (the side unrolled on the lower half, the caps above)."""
    angles = 2.0 * math.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    bottom = np.column_stack([ring[:, 0], np.full(segments, -0.5), ring[:, 1]])
    top = np.column_stack([ring[:, 0], np.full(segments, 0.5), ring[:, 1]])
    points = np.vstack([bottom, top, [[0.0, -0.5, 0.0], [0.0, 0.5, 0.0]]])
    counts, indices, st = [], [], []
    for i in range(segments):
        j = (i + 1) % segments
        counts.append(4)
        indices += [i, segments + i, segments + j, j]
        u0, u1 = i / segments, (i + 1) / segments
        st += [(u0, 0.0), (u0, 0.45), (u1, 0.45), (u1, 0.0)]
    for cap, centre, v0 in ((0, 2 * segments, 0.5), (segments, 2 * segments + 1, 0.75)):
        for i in range(segments):
            j = (i + 1) % segments
            counts.append(3)
            a, b = (cap + j, cap + i) if cap == 0 else (cap + i, cap + j)
            indices += [centre, a, b]
            for k in (None, a - cap, b - cap):
                x, y = (0.0, 0.0) if k is None else ring[k]
                st.append((0.25 + 0.2 * x + (0.5 if cap else 0.0), v0 + 0.1 + 0.1 * y))
    return points, counts, indices, np.asarray(st, dtype=np.float64)


def _sphere(rings: int, segments: int) -> tuple[np.ndarray, list[int], list[int], np.ndarray]:
    """A unit UV sphere: quads between rings, triangles at the poles, latitude-longitude st."""
    points = [[0.0, 1.0, 0.0]]
    for r in range(1, rings):
        theta = math.pi * r / rings
        for s in range(segments):
            phi = 2.0 * math.pi * s / segments
            points.append([math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)])
    points.append([0.0, -1.0, 0.0])
    south = len(points) - 1

    def vertex(r: int, s: int) -> int:
        return 1 + (r - 1) * segments + s % segments

    counts, indices, st = [], [], []
    for s in range(segments):
        u0, u1 = s / segments, (s + 1) / segments
        counts.append(3)
        indices += [0, vertex(1, s + 1), vertex(1, s)]
        st += [((u0 + u1) / 2, 1.0), (u1, 1 - 1 / rings), (u0, 1 - 1 / rings)]
        for r in range(1, rings - 1):
            v0, v1 = 1 - r / rings, 1 - (r + 1) / rings
            counts.append(4)
            indices += [vertex(r, s), vertex(r, s + 1), vertex(r + 1, s + 1), vertex(r + 1, s)]
            st += [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
        counts.append(3)
        indices += [south, vertex(rings - 1, s), vertex(rings - 1, s + 1)]
        st += [((u0 + u1) / 2, 0.0), (u0, 1 / rings), (u1, 1 / rings)]
    return np.asarray(points), counts, indices, np.asarray(st, dtype=np.float64)


def _define_mesh(stage, path: str, points, counts, indices, st, *, scale: float, offset, uvs: bool):
    from pxr import Gf, Sdf, UsdGeom, Vt

    points = np.asarray(points, dtype=np.float64) * scale + np.asarray(offset)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in points]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(indices))
    mesh.CreateExtentAttr([Gf.Vec3f(*map(float, points.min(0))), Gf.Vec3f(*map(float, points.max(0)))])
    if uvs:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(float(u), float(v)) for u, v in st]))
    return mesh


def write_props_scene(path: Path, count: int = 100, *, seed: int = 0) -> Path:
    """``count`` props of mixed kinds and sizes on a grid under ``/World/Props`` (Y-up, centimetres)."""
    from pxr import Usd, UsdGeom

    rng = np.random.default_rng(seed)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    UsdGeom.Scope.Define(stage, "/World/Props")
    side = max(1, math.ceil(math.sqrt(count)))
    for i in range(count):
        kind = KINDS[i % len(KINDS)]
        scale = float(rng.uniform(0.3, 3.0))
        offset = (8.0 * (i % side), scale, 8.0 * (i // side))
        uvs = i % 5 != 4
        prim = f"/World/Props/{kind.capitalize()}_{i:03d}"
        if kind == "box":
            add_box(stage, prim, size=2.0 * scale, offset=offset, uvs=uvs)
        elif kind == "cylinder":
            segments = int(rng.choice([8, 16, 32, 48]))
            _define_mesh(stage, prim, *_cylinder(segments), scale=scale, offset=offset, uvs=uvs)
        else:
            rings = int(rng.choice([8, 16, 24, 32]))
            # xatlas on thousands of triangles is slow; the unwrapped ones stay small.
            rings = rings if uvs else 8
            _define_mesh(stage, prim, *_sphere(rings, 2 * rings), scale=scale, offset=offset, uvs=uvs)
    stage.GetRootLayer().Save()
    return path
