"""A generated scene of many props of mixed sizes, shared by the worker tests and the scene and speed
benchmarks (``bench_scene.py``, ``bench_speed.py``): boxes (12 triangles), cylinders (32-192) and UV spheres
(224-3,968), scaled 0.3-3 units, most with authored UVs and every fifth unwrapped by xatlas, under
``/World/Props``. The same ``count`` and ``seed`` always write the same scene."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .authoring import box, cylinder, define_mesh, new_stage

KINDS = ("box", "cylinder", "sphere")


def _cap_st(top: bool, x: float, z: float) -> tuple[float, float]:
    """The caps on the upper half: the bottom one left, the top one right."""
    return (0.25 + 0.2 * x + (0.5 if top else 0.0), (0.75 if top else 0.5) + 0.1 + 0.1 * z)


def _cylinder(segments: int) -> tuple[np.ndarray, list[int], list[int], list]:
    """A unit-height, unit-radius capped cylinder centred on the origin (the side unrolled on the lower
    half, the caps above)."""
    return cylinder(segments, radius=1.0, bottom=-0.5, top=0.5, cap_st=_cap_st, inward_caps=True)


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
    points = np.asarray(points, dtype=np.float64) * scale + np.asarray(offset)
    return define_mesh(stage, path, points, counts, indices, st if uvs else None)


def write_props_scene(path: Path, count: int = 100, *, seed: int = 0) -> Path:
    """``count`` props of mixed kinds and sizes on a grid under ``/World/Props`` (Y-up, centimetres)."""
    from pxr import UsdGeom

    rng = np.random.default_rng(seed)
    stage = new_stage(path, meters_per_unit=0.01)
    UsdGeom.Scope.Define(stage, "/World/Props")
    side = max(1, math.ceil(math.sqrt(count)))
    for i in range(count):
        kind = KINDS[i % len(KINDS)]
        scale = float(rng.uniform(0.3, 3.0))
        offset = (8.0 * (i % side), scale, 8.0 * (i // side))
        uvs = i % 5 != 4
        prim = f"/World/Props/{kind.capitalize()}_{i:03d}"
        if kind == "box":
            points, counts, indices, st = box(2.0 * scale, offset)
            define_mesh(stage, prim, points, counts, indices, st if uvs else None)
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
