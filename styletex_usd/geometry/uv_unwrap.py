"""UVs for meshes that have none (xatlas), and the faceVarying values to author them back.

xatlas works on the triangles; the output layer writes a faceVarying ``primvars:st`` on the
*authored* polygons, so each triangle corner's UV is mapped back to its authored face-vertex through
``MeshData.corner_face_vertex``.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from ..scene.mesh_data import MeshData, UVSet

log = logging.getLogger(__name__)

# Two UVs of one face-vertex closer than this (in st) are the same value.
SAME_UV_TOLERANCE = 1e-6


@dataclass(frozen=True)
class UnwrapConfig:
    """xatlas options. ``resolution``/``padding`` are in texels of the atlas xatlas packs for; the
    gutters they leave are what keeps neighbouring islands from bleeding into each other when baked."""

    resolution: int = 1024
    padding: int = 4
    rotate_charts: bool = True
    max_iterations: int = 1  # chart growing iterations; xatlas' default, deterministic


def ensure_uvs(mesh: MeshData, config: UnwrapConfig | None = None) -> MeshData:
    """``mesh`` if it has UVs; otherwise a copy with xatlas UVs (``name="st"``, faceVarying,
    ``source="xatlas"``). xatlas is deterministic for the same input and options."""
    if mesh.uv is not None:
        return mesh
    config = config or UnwrapConfig()
    corners = xatlas_corners(mesh.points, mesh.triangles, config)
    uv = UVSet(name="st", interpolation="faceVarying", corners=corners, source="xatlas")
    unwrapped = dataclasses.replace(mesh, uv=uv, warnings=list(mesh.warnings))
    _, conflicts = facevarying_st_with_conflicts(unwrapped)
    if conflicts:
        unwrapped.warnings.append(
            f"<{mesh.prim_path}>: xatlas cut a UV seam through {conflicts} polygon face-vertex(es) "
            "(inside an n-gon); the authored faceVarying st keeps the first triangle's value there."
        )
    return unwrapped


def xatlas_corners(points: np.ndarray, triangles: np.ndarray, config: UnwrapConfig) -> np.ndarray:
    """(F, 3, 2) float32 UVs in [0, 1] for every triangle, packed into one atlas."""
    import xatlas

    tris = np.asarray(triangles, dtype=np.int64)
    used = np.unique(tris)
    # float32 relative to the centre: world coordinates far from the origin keep their precision.
    centre = (points[used].min(axis=0) + points[used].max(axis=0)) / 2.0
    positions = np.ascontiguousarray(points - centre, dtype=np.float32)
    indices = np.ascontiguousarray(tris, dtype=np.uint32)

    chart_options = xatlas.ChartOptions()
    chart_options.max_iterations = config.max_iterations
    pack_options = xatlas.PackOptions()
    pack_options.resolution = config.resolution
    pack_options.padding = config.padding
    pack_options.rotate_charts = config.rotate_charts
    pack_options.bilinear = True  # leave room for bilinear filtering between charts

    texels_per_unit = 0.0  # 0: xatlas estimates it to fill `resolution`
    for _ in range(8):
        pack_options.texels_per_unit = texels_per_unit
        atlas = xatlas.Atlas()
        atlas.add_mesh(positions, indices)
        atlas.generate(chart_options, pack_options)
        if atlas.atlas_count <= 1:
            break
        # The charts did not fit one atlas: shrink them until they do.
        texels_per_unit = float(atlas.texels_per_unit) * 0.8
    else:
        raise RuntimeError("xatlas could not pack the charts into one atlas")
    _, new_indices, uvs = atlas[0]
    if new_indices.shape != tris.shape:
        raise RuntimeError(f"xatlas returned {new_indices.shape[0]} triangles for {tris.shape[0]}")
    corners = uvs[new_indices.astype(np.int64)]
    return np.clip(corners, 0.0, 1.0).astype(np.float32)


def facevarying_st(mesh: MeshData) -> np.ndarray:
    """(face_vertex_count, 2) float32 st per authored face-vertex, from ``mesh.uv.corners``.

    Face-vertices no triangle references get (0, 0). Where the triangles of one polygon disagree on a
    shared face-vertex, the first triangle's value is kept (``ensure_uvs`` warns with the count).
    """
    values, _ = facevarying_st_with_conflicts(mesh)
    return values


def facevarying_st_with_conflicts(mesh: MeshData) -> tuple[np.ndarray, int]:
    """``facevarying_st`` and the number of face-vertices whose triangles disagreed."""
    if mesh.uv is None:
        raise ValueError(f"<{mesh.prim_path}> has no UVs; call ensure_uvs first")
    fv = np.asarray(mesh.corner_face_vertex, dtype=np.int64).reshape(-1)
    st = np.asarray(mesh.uv.corners, dtype=np.float32).reshape(-1, 2)
    out = np.zeros((mesh.face_vertex_count, 2), dtype=np.float32)
    if fv.size == 0:
        return out, 0
    unique_fv, first = np.unique(fv, return_index=True)  # first occurrence in triangle order
    out[unique_fv] = st[first]
    differs = np.abs(st - out[fv]).max(axis=1) > SAME_UV_TOLERANCE
    conflicts = int(np.unique(fv[differs]).size)
    if conflicts:
        log.debug("<%s>: %d face-vertices with disagreeing UVs", mesh.prim_path, conflicts)
    return out, conflicts


def uv_overlap_fraction(mesh: MeshData, resolution: int = 256) -> float:
    """Fraction of the covered UV area that more than one triangle covers (0 = no overlap).

    Measured on texel centres at ``resolution``; mirrored/stacked islands (common in game assets)
    give large values. Uses the same rasteriser as the baker.
    """
    from ..uv_raster import coverage_counts

    if mesh.uv is None:
        return 0.0
    counts = coverage_counts(mesh.uv.corners, resolution)
    covered = int((counts > 0).sum())
    return 0.0 if covered == 0 else float((counts > 1).sum()) / covered
