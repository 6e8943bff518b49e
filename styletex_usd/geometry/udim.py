"""UDIM layouts: UVs laid out over several texture tiles, one image file per tile, as film assets are.

Tile ``1001 + u + 10 * v`` holds st in ``[u, u + 1) x [v, v + 1)`` (u in 0..9); a file name carries
the tile number where the material's path says ``<UDIM>`` (``basecolor.<UDIM>.png`` reads
``basecolor.1001.png``, ``basecolor.1002.png``, ...). USD resolves them through
``UsdShade.UdimUtils`` (tiles 1001 to 1100) and Blender imports them as one tiled image.

A layout is a UDIM set when every triangle lies inside one tile (its corners may touch the tile's
edges) and it is not all in tile 1001; UVs that cross tile borders inside a triangle are repeating
(tiling) UVs instead, whose texels are shared by design.
"""

from __future__ import annotations

import numpy as np

FIRST_TILE = 1001
COLUMNS = 10
ROWS = 10  # 1001-1100: the tiles ``UsdShade.UdimUtils`` resolves
PATTERN = "<UDIM>"
# A corner this close (in st) to a tile's edge is on it: authored UVs are stored as float32.
EDGE_TOLERANCE = 1e-4


def tile_number(column: int, row: int) -> int:
    return FIRST_TILE + int(column) + COLUMNS * int(row)


def tile_offset(number: int) -> tuple[int, int]:
    """(column, row) of a tile: its st is offset by this from [0, 1]^2."""
    index = int(number) - FIRST_TILE
    return index % COLUMNS, index // COLUMNS


def triangle_tiles(corners: np.ndarray) -> np.ndarray | None:
    """(F,) tile number of every triangle, or None when some triangle does not lie inside one tile
    (or lies outside tiles 1001-1100)."""
    st = np.asarray(corners, dtype=np.float64)
    if st.ndim != 3 or st.shape[0] == 0 or not np.isfinite(st).all():
        return None
    cell = np.floor(st.mean(axis=1))  # (F, 2): the tile of each triangle's centroid
    low = st.min(axis=1) - cell
    high = st.max(axis=1) - cell
    if (low < -EDGE_TOLERANCE).any() or (high > 1.0 + EDGE_TOLERANCE).any():
        return None
    column, row = cell[:, 0], cell[:, 1]
    if (column < 0).any() or (column >= COLUMNS).any() or (row < 0).any() or (row >= ROWS).any():
        return None
    return (FIRST_TILE + column + COLUMNS * row).astype(np.int64)


def udim_tiles(corners: np.ndarray) -> np.ndarray | None:
    """The tile of every triangle when the layout is a UDIM set (see the module docstring), else
    None (a plain layout in [0, 1]^2, or repeating UVs)."""
    tiles = triangle_tiles(corners)
    if tiles is None or (tiles == FIRST_TILE).all():
        return None
    return tiles


def tile_path(pattern_path: str, number: int) -> str:
    """``pattern_path`` with ``<UDIM>`` replaced by the tile number."""
    return pattern_path.replace(PATTERN, str(int(number)))
