"""Small scenes for the texel-density tests: props of one size beside a prop laid out over UDIM
tiles (as film assets are) and beside a ground plane much larger than every prop.

- ``write_udim_scene``: ``/World/Fence``, 13 boards in one mesh, each board's six faces in a 3 x 2
  atlas of its own UDIM tile (1001-1010, then 1011-1013), faceVarying ``st``; ``/World/Box`` and
  ``/World/Post`` with plain [0, 1] UVs (the Post's use a tenth of the square).
- ``write_ground_scene``: ``/World/Ground``, a 100 x 100 plane (a 2 x 2 grid of quads, UVs over
  [0, 1]) under five boxes of about one unit, so the plane is 100 times the median prop.

Y-up, metres (metersPerUnit 1). Deterministic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.evaluate import authoring
from benchmarks.evaluate.authoring import define_mesh

QUADS = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
FENCE_BOARDS = 13


def box_points(size, offset) -> np.ndarray:
    half = np.asarray(size, np.float64) / 2.0
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    return corners * half + np.asarray(offset, np.float64)


def atlas_st(origin=(0.0, 0.0), scale: float = 1.0) -> list[tuple[float, float]]:
    """faceVarying st of a box's six quads, each in its own cell of a 3 x 2 atlas of the square at
    ``origin`` (scaled by ``scale``)."""
    values = []
    for face in range(6):
        u0, v0 = (face % 3) / 3.0, (face // 3) / 2.0
        for a, b in [(0, 0), (1, 0), (1, 1), (0, 1)]:
            u = u0 + (a * 0.9 + 0.05) / 3.0
            v = v0 + (b * 0.9 + 0.05) / 2.0
            values.append((origin[0] + u * scale, origin[1] + v * scale))
    return values


def add_box(stage, path: str, size, offset, st=None):
    return define_mesh(stage, path, box_points(size, offset), [4] * 6, [i for q in QUADS for i in q], st)


def new_stage(path: Path):
    return authoring.new_stage(path, meters_per_unit=1.0)


def fence_tiles() -> list[int]:
    return [1001 + (k % 10) + 10 * (k // 10) for k in range(FENCE_BOARDS)]


def write_udim_scene(path: Path) -> Path:
    stage = new_stage(path)
    points, indices, st = [], [], []
    for k, tile in enumerate(fence_tiles()):
        column, row = (tile - 1001) % 10, (tile - 1001) // 10
        points.append(box_points((0.12, 1.0, 0.03), (0.15 * k, 0.5, 0.0)))
        indices += [8 * k + i for q in QUADS for i in q]
        st += atlas_st((column, row))
    define_mesh(stage, "/World/Fence", np.concatenate(points), [4] * 6 * FENCE_BOARDS, indices, st)
    add_box(stage, "/World/Box", (0.8, 0.8, 0.8), (-1.5, 0.4, 0.0), atlas_st())
    add_box(stage, "/World/Post", (0.2, 1.2, 0.2), (-3.0, 0.6, 0.0), atlas_st((0.0, 0.0), 0.3))
    stage.GetRootLayer().Save()
    return path


def write_texel_scene(path: Path) -> Path:
    """Everything at once: the ground plane and its props, the UDIM fence, the wasteful post."""
    return add_udim_props(write_ground_scene(path), scale=1.0)


def add_udim_props(path: Path, *, scale: float) -> Path:
    """Add ``/World/Fence`` (UDIM tiles 1001-1013) and ``/World/Post`` (UVs on a tenth of the square),
    ``scale`` times their size in metres, to the scene at ``path``."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    points, indices, st = [], [], []
    for k, tile in enumerate(fence_tiles()):
        column, row = (tile - 1001) % 10, (tile - 1001) // 10
        points.append(
            box_points((0.12 * scale, scale, 0.03 * scale), (scale * (0.15 * k - 1.0), scale / 2, 3.0 * scale))
        )
        indices += [8 * k + i for q in QUADS for i in q]
        st += atlas_st((column, row))
    define_mesh(stage, "/World/Fence", np.concatenate(points), [4] * 6 * FENCE_BOARDS, indices, st)
    add_box(
        stage,
        "/World/Post",
        (0.2 * scale, 1.2 * scale, 0.2 * scale),
        (-3.0 * scale, 0.6 * scale, 3.0 * scale),
        atlas_st((0.0, 0.0), 0.3),
    )
    stage.GetRootLayer().Save()
    return path


GROUND_SIZE = 100.0
PROPS = [("Crate", 1.0), ("Chest", 0.8), ("Stool", 1.2), ("Drum", 0.9), ("Bin", 1.1)]


def write_ground_scene(path: Path, size: float = GROUND_SIZE) -> Path:
    stage = new_stage(path)
    half = size / 2.0
    grid = np.array([[x, 0.0, z] for z in (-half, 0.0, half) for x in (-half, 0.0, half)])
    quads = [[0, 3, 4, 1], [1, 4, 5, 2], [3, 6, 7, 4], [4, 7, 8, 5]]  # facing +Y
    st = [((p[0] + half) / size, (half - p[2]) / size) for q in quads for p in grid[q]]
    define_mesh(stage, "/World/Ground", grid, [4] * 4, [i for q in quads for i in q], st)
    for k, (name, size) in enumerate(PROPS):
        add_box(stage, f"/World/{name}", (size, size, size), (2.0 * k - 4.0, size / 2.0, 0.0), atlas_st())
    stage.GetRootLayer().Save()
    return path
