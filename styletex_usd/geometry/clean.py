"""Check a mesh before texturing it, and drop the triangles that only get in the way.

``validate_mesh`` refuses meshes nothing can be done with (one MeshError naming the prim and the
fix). ``clean_mesh`` removes triangles that contribute nothing (zero area, exact duplicates) and
reports non-manifold edges; it never moves, merges or renumbers vertices, because the authored
topology (``corner_face_vertex``, ``triangle_face``) is what new UVs are written back onto.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..datatypes import MeshData, Subset
from ..errors import MeshError
from .vectors import cross3

# A triangle whose area is below this fraction of the squared bounding-box diagonal is "zero area":
# float64 cross products of real, tiny triangles stay far above it.
ZERO_AREA_RELATIVE = 1e-14


def triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F,) float64 areas of the triangles."""
    p = np.asarray(points, dtype=np.float64)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    return 0.5 * np.linalg.norm(cross3(b - a, c - a), axis=1)


def validate_mesh(mesh: MeshData) -> None:
    """Raise MeshError for a mesh that cannot be textured: no triangles, indices out of range,
    NaN/Inf points (among the vertices the triangles use), or zero total area."""
    where = f"<{mesh.prim_path}>"
    tris = np.asarray(mesh.triangles)
    if tris.ndim != 2 or tris.shape[0] == 0 or tris.shape[1] != 3:
        raise MeshError(f"{where}: the mesh has no triangles; give it faces or exclude it with --exclude.")
    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise MeshError(f"{where}: points must be (V, 3), got {points.shape}; fix the points attribute.")
    lo, hi = int(tris.min()), int(tris.max())
    if lo < 0 or hi >= points.shape[0]:
        raise MeshError(
            f"{where}: faceVertexIndices reference vertex {hi if hi >= points.shape[0] else lo} "
            f"but the mesh has {points.shape[0]} points; fix the mesh's indices or exclude it."
        )
    used = np.unique(tris)
    if not np.isfinite(points[used]).all():
        bad = int(used[~np.isfinite(points[used]).all(axis=1)][0])
        raise MeshError(
            f"{where}: point {bad} is NaN or infinite (at the requested time); fix the points or pick another --time."
        )
    areas = triangle_areas(points, tris)
    if not np.isfinite(areas).all() or float(areas.sum()) <= 0.0:
        raise MeshError(
            f"{where}: every triangle has zero area (degenerate mesh); fix the geometry or exclude it with --exclude."
        )
    if mesh.uv is not None:
        corners = np.asarray(mesh.uv.corners)
        if corners.shape != (tris.shape[0], 3, 2):
            raise MeshError(
                f"{where}: UV set '{mesh.uv.name}' has shape {corners.shape}, expected "
                f"({tris.shape[0]}, 3, 2); pick another with --uv."
            )
    for name, arr in (("corner_face_vertex", mesh.corner_face_vertex), ("triangle_face", mesh.triangle_face)):
        if np.asarray(arr).shape[0] != tris.shape[0]:
            raise MeshError(
                f"{where}: internal bookkeeping '{name}' does not match the triangles; "
                "this is a bug in extraction, please report it."
            )


def clean_mesh(mesh: MeshData, *, count_nonmanifold: bool = True) -> MeshData:
    """A copy of ``mesh`` without zero-area and duplicate triangles; non-manifold edges are reported.

    Semantics (what the run may rely on):
    - triangles are only removed, never added or reordered: every per-triangle array
      (``triangles``, ``corner_face_vertex``, ``triangle_face``, ``uv.corners``) is indexed by the
      same kept-triangle selection, and ``subsets[*].triangles`` are remapped to the new indices
      (entries pointing at removed triangles are dropped);
    - ``points`` and ``face_vertex_count`` are unchanged (no vertex is moved, merged or removed;
      unreferenced vertices are harmless: bounds, UVs and ray casting only see referenced ones);
    - a duplicate is a triangle with the same three vertices as an earlier one, in any order or
      winding; the first is kept;
    - a polygon whose triangles are all removed keeps its authored face-vertices; ``facevarying_st``
      gives them (0, 0), which no visible surface samples;
    - one warning per kind of change is appended to ``warnings``; the mesh is returned unchanged
      (same object) when nothing was removed and there is nothing to report.
    Call it after ``validate_mesh`` (it assumes valid indices and finite points).
    ``count_nonmanifold=False`` leaves the non-manifold report out (it removes nothing): a caller
    that only lays the mesh out (``inspect``'s forecast) saves its edge sort.
    """
    tris = np.asarray(mesh.triangles, dtype=np.int64)
    areas = triangle_areas(mesh.points, tris)
    # The referenced points, in index order (as np.unique gives them, without the numpy.ma import
    # that a plain np.unique makes on first use: inspect reads one such mesh per distinct layout).
    used = mesh.points[np.bincount(tris.reshape(-1), minlength=len(mesh.points)) > 0]
    diag2 = float(np.sum((used.max(axis=0) - used.min(axis=0)) ** 2))
    zero_area = areas <= ZERO_AREA_RELATIVE * diag2
    # Repeated vertex indices are zero-area whatever the points.
    zero_area |= (tris[:, 0] == tris[:, 1]) | (tris[:, 1] == tris[:, 2]) | (tris[:, 0] == tris[:, 2])

    _, first = _unique_rows(np.sort(tris, axis=1), len(mesh.points), return_index=True)
    duplicate = np.ones(len(tris), dtype=bool)
    duplicate[first] = False
    duplicate &= ~zero_area  # count each removed triangle once, as zero-area first

    keep = ~(zero_area | duplicate)
    warnings = list(mesh.warnings)
    if zero_area.any():
        warnings.append(f"<{mesh.prim_path}>: removed {int(zero_area.sum())} zero-area triangle(s).")
    if duplicate.any():
        warnings.append(f"<{mesh.prim_path}>: removed {int(duplicate.sum())} duplicate triangle(s).")
    nonmanifold = count_nonmanifold_edges(tris[keep]) if count_nonmanifold else 0
    if nonmanifold:
        warnings.append(
            f"<{mesh.prim_path}>: {nonmanifold} non-manifold edge(s) (shared by more than two "
            "triangles); texturing works, but check the model if seams look wrong."
        )
    if keep.all() and len(warnings) == len(mesh.warnings):
        return mesh
    return subset_triangles(mesh, keep, warnings=warnings)


def _unique_rows(rows: np.ndarray, points: int, **options):
    """``np.unique(rows, axis=0, **options)`` for rows of vertex indices in [0, points), but for
    which rows are alike and where each first occurs (``return_index``, ``return_counts``) rather
    than the rows' order: each row is one int64 (its indices as digits in base ``points``), and
    ``np.unique`` of a 1-D array is several times faster than of rows. Where the digits would not
    fit in 63 bits, the rows themselves."""
    width = rows.shape[1] if rows.ndim == 2 else 0
    base = max(int(points), 1)
    if width == 0 or len(rows) == 0 or base**width >= 1 << 63 or rows.min() < 0 or rows.max() >= base:
        return np.unique(rows, axis=0, **options)
    keys = rows[:, 0].astype(np.int64)
    for column in range(1, width):
        keys = keys * base + rows[:, column]
    return np.unique(keys, **options)


def subset_triangles(mesh: MeshData, keep: np.ndarray, *, warnings: list[str] | None = None) -> MeshData:
    """A copy of ``mesh`` holding only the triangles where ``keep`` is true, bookkeeping intact."""
    keep = np.asarray(keep, dtype=bool)
    new_index = np.full(len(keep), -1, dtype=np.int64)
    new_index[keep] = np.arange(int(keep.sum()))
    subsets = []
    for s in mesh.subsets:
        mapped = new_index[np.asarray(s.triangles, dtype=np.int64)]
        subsets.append(Subset(path=s.path, family=s.family, triangles=mapped[mapped >= 0]))
    uv = None
    if mesh.uv is not None:
        uv = dataclasses.replace(mesh.uv, corners=np.asarray(mesh.uv.corners)[keep])
    return dataclasses.replace(
        mesh,
        triangles=np.asarray(mesh.triangles)[keep],
        corner_face_vertex=np.asarray(mesh.corner_face_vertex)[keep],
        triangle_face=np.asarray(mesh.triangle_face)[keep],
        uv=uv,
        subsets=subsets,
        warnings=list(mesh.warnings) if warnings is None else warnings,
    )


def count_nonmanifold_edges(triangles: np.ndarray) -> int:
    """Edges (unordered vertex pairs) used by more than two triangles."""
    if len(triangles) == 0:
        return 0
    triangles = np.asarray(triangles, dtype=np.int64)
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges = np.sort(edges, axis=1)
    _, counts = _unique_rows(edges, int(triangles.max()) + 1, return_counts=True)
    return int((counts > 2).sum())
