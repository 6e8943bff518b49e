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

from ..datatypes import MeshData, UVSet
from ..errors import MeshError
from .udim import tile_offset, udim_tiles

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
    # Larger meshes are unwrapped piece by piece (spatially coherent pieces), then the pieces'
    # atlases are packed side by side at one common texel density. xatlas' time grows faster than
    # linearly and it has crashed (segfault) on single meshes of ~250k triangles.
    max_piece_triangles: int = 50_000
    # Existing UVs are replaced by xatlas ones (with a warning) when more than this fraction of
    # their covered area is covered twice: overlapping islands would make two parts of the surface
    # fight over the same texels. Mirrored halves give ~1.0; clean layouts ~0.
    max_uv_overlap: float = 0.25
    overlap_check_resolution: int = 256


_UNREAD = object()  # ensure_uvs: the UV problem is still to be read


def ensure_uvs(mesh: MeshData, config: UnwrapConfig | None = None, *, problem: object = _UNREAD) -> MeshData:
    """``mesh`` if it has usable UVs; otherwise a copy with xatlas UVs (``name="st"``, faceVarying,
    ``source="xatlas"``). Existing UVs are unusable when ``uv_problem`` says so (NaN/Inf, all
    degenerate, overlapping islands): they are then replaced, with a warning in ``mesh.warnings``.
    ``problem``: that verdict when the caller has read it already (``texture_layout.choose_uvs``).
    xatlas is deterministic for the same input and options."""
    config = config or UnwrapConfig()
    warnings = list(mesh.warnings)
    if mesh.uv is not None:
        problem = uv_problem(mesh, config) if problem is _UNREAD else problem
        if problem is None:
            return mesh
        warnings.append(
            f"<{mesh.prim_path}>: UV set '{mesh.uv.name}' is unusable ({problem}); "
            "using new xatlas UVs (a new faceVarying UV set beside the authored one, which stays as it is)."
        )
    try:
        corners = xatlas_corners(mesh.points, mesh.triangles, config, faces=mesh.triangle_face)
    except RuntimeError as exc:
        raise MeshError(
            f"<{mesh.prim_path}>: xatlas could not unwrap the mesh ({exc}); author UVs "
            "(primvars:st) on it or exclude it with --exclude."
        ) from None
    uv = UVSet(name="st", interpolation="faceVarying", corners=corners, source="xatlas")
    unwrapped = dataclasses.replace(mesh, uv=uv, warnings=warnings)
    _, conflicts = facevarying_st_with_conflicts(unwrapped)
    if conflicts:
        unwrapped.warnings.append(
            f"<{mesh.prim_path}>: xatlas cut a UV seam through {conflicts} polygon face-vertex(es) "
            "(inside an n-gon); the authored faceVarying st keeps the first triangle's value there."
        )
    return unwrapped


def repack_uvs(mesh: MeshData, config: UnwrapConfig | None = None) -> MeshData:
    """A copy of ``mesh`` whose UVs are its authored islands packed anew by xatlas (its pack-only
    path for existing UVs): the artist's cuts and each island's shape are kept, only where the islands
    sit (and turn) in the square changes, and they fill it. ``source`` becomes
    ``repacked:<authored name>``; the set is authored as a new primvar, never over the authored one.

    Islands are the connected pieces of the layout (triangles sharing a UV corner, to float32
    precision). xatlas packs into a rectangle; its st is rescaled by the rectangle's longer side so
    that both axes keep one scale (islands are not stretched)."""
    import xatlas

    if mesh.uv is None:
        raise ValueError(f"<{mesh.prim_path}> has no UVs to repack")
    config = config or UnwrapConfig()
    st = np.ascontiguousarray(np.asarray(mesh.uv.corners, np.float32).reshape(-1, 2))
    unique, inverse = np.unique(st, axis=0, return_inverse=True)
    indices = np.ascontiguousarray(inverse.reshape(-1, 3).astype(np.uint32))
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(np.ascontiguousarray(unique, np.float32), indices)
    chart_options, pack_options = _xatlas_options(config, resolution=config.resolution, texels_per_unit=0.0)
    try:
        atlas.generate(chart_options, pack_options)
        if atlas.atlas_count != 1:
            raise RuntimeError(f"xatlas packed the islands into {atlas.atlas_count} atlases")
        _, new_indices, uvs = atlas[0]
    except RuntimeError as exc:
        raise MeshError(
            f"<{mesh.prim_path}>: xatlas could not repack its UV islands ({exc}); pass --uv-repack never."
        ) from None
    if new_indices.shape != indices.shape:
        raise MeshError(f"<{mesh.prim_path}>: xatlas returned {new_indices.shape[0]} triangles for {len(indices)}")
    corners = np.nan_to_num(uvs[new_indices.astype(np.int64)].astype(np.float64), nan=0.0)
    width, height = float(atlas.width), float(atlas.height)
    corners *= np.array([width, height]) / max(width, height, 1.0)
    uv = UVSet(
        name=mesh.uv.name,
        interpolation="faceVarying",
        corners=np.clip(corners, 0.0, 1.0).astype(np.float32),
        source=f"repacked:{mesh.uv.name}",
    )
    return dataclasses.replace(mesh, uv=uv)


def xatlas_corners(
    points: np.ndarray, triangles: np.ndarray, config: UnwrapConfig, faces: np.ndarray | None = None
) -> np.ndarray:
    """(F, 3, 2) float32 UVs in [0, 1] for every triangle, in one atlas. ``faces`` (the authored
    polygon of each triangle) keeps a polygon's triangles in one piece when the mesh is split."""
    tris = np.asarray(triangles, dtype=np.int64)
    used = np.unique(tris)
    # Normalised to the unit bounding sphere: xatlas works in float32 with absolute epsilons, so
    # far-from-origin coordinates lose precision and small objects (a prop 1e-4 units across)
    # come out as NaN/degenerate. UVs do not depend on the scale.
    centre = (points[used].min(axis=0) + points[used].max(axis=0)) / 2.0
    radius = float(np.linalg.norm(points[used] - centre, axis=1).max()) or 1.0
    positions = (np.asarray(points, dtype=np.float64) - centre) / radius
    if len(tris) <= config.max_piece_triangles:
        return _xatlas_single(positions, tris, config)
    return _xatlas_pieces(positions, tris, config, faces)


def _xatlas_options(config: UnwrapConfig, *, resolution: int, texels_per_unit: float):
    import xatlas

    chart_options = xatlas.ChartOptions()
    chart_options.max_iterations = config.max_iterations
    pack_options = xatlas.PackOptions()
    pack_options.resolution = resolution
    pack_options.padding = config.padding
    pack_options.rotate_charts = config.rotate_charts
    pack_options.bilinear = True  # leave room for bilinear filtering between charts
    pack_options.texels_per_unit = texels_per_unit
    return chart_options, pack_options


def _run_xatlas(positions: np.ndarray, tris: np.ndarray, chart_options, pack_options):
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(np.ascontiguousarray(positions, dtype=np.float32), np.ascontiguousarray(tris, dtype=np.uint32))
    atlas.generate(chart_options, pack_options)
    if atlas.atlas_count < 1:
        raise RuntimeError("xatlas produced no atlas (every triangle degenerate?)")
    _, new_indices, uvs = atlas[0]
    if new_indices.shape != tris.shape:
        raise RuntimeError(f"xatlas returned {new_indices.shape[0]} triangles for {tris.shape[0]}")
    # Triangles xatlas deems degenerate may come back NaN: collapse them onto (0, 0) (too small to
    # matter, and never left undefined).
    return atlas, np.nan_to_num(uvs[new_indices.astype(np.int64)].astype(np.float64), nan=0.0)


def _xatlas_single(positions: np.ndarray, tris: np.ndarray, config: UnwrapConfig) -> np.ndarray:
    texels_per_unit = 0.0  # 0: xatlas estimates it to fill `resolution`
    for _ in range(8):
        options = _xatlas_options(config, resolution=config.resolution, texels_per_unit=texels_per_unit)
        atlas, corners = _run_xatlas(positions, tris, *options)
        if atlas.atlas_count <= 1:
            return np.clip(corners, 0.0, 1.0).astype(np.float32)
        # The charts did not fit one atlas: shrink them until they do.
        texels_per_unit = float(atlas.texels_per_unit) * 0.8
    raise RuntimeError("xatlas could not pack the charts into one atlas")


def _xatlas_pieces(
    positions: np.ndarray, tris: np.ndarray, config: UnwrapConfig, faces: np.ndarray | None = None
) -> np.ndarray:
    """Unwrap spatial pieces separately at a common texel density, then shelf-pack their atlases."""
    a, b, c = (positions[tris[:, k]] for k in range(3))
    total_area = float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
    # Aim at ~50% of the final square being charts (xatlas packs ~70%, shelves lose some more).
    texels_per_unit = float(np.sqrt(0.5 * config.resolution**2 / max(total_area, 1e-30)))
    pieces = _split_by_polygon((a + b + c) / 3.0, faces, config.max_piece_triangles)
    corners = np.zeros((len(tris), 3, 2), dtype=np.float64)
    sizes = []
    for piece in pieces:
        verts, local = np.unique(tris[piece], return_inverse=True)
        options = _xatlas_options(config, resolution=0, texels_per_unit=texels_per_unit)
        atlas, uv = _run_xatlas(positions[verts], local.reshape(-1, 3), *options)
        if atlas.atlas_count != 1:
            raise RuntimeError(f"xatlas made {atlas.atlas_count} atlases for one piece")
        size = np.array([atlas.width, atlas.height], dtype=np.float64)
        corners[piece] = uv * size  # texels of this piece's atlas
        sizes.append(size)
    offsets, side = shelf_pack(np.array(sizes), gap=float(config.padding))
    for piece, offset in zip(pieces, offsets, strict=True):
        corners[piece] += offset
    return np.clip(corners / side, 0.0, 1.0).astype(np.float32)


def _split_by_polygon(centroids: np.ndarray, faces: np.ndarray | None, max_size: int) -> list[np.ndarray]:
    """``split_spatially`` on polygons rather than triangles, so that no piece boundary (a seam)
    runs through an authored polygon, which faceVarying st could not represent."""
    if faces is None:
        return split_spatially(centroids, max_size)
    _, inverse, counts = np.unique(np.asarray(faces), return_inverse=True, return_counts=True)
    face_centroids = np.stack([np.bincount(inverse, weights=centroids[:, k]) for k in range(3)], axis=-1)
    face_centroids /= counts[:, None]
    per_face = max(1, int(max_size * len(counts) / len(centroids)))
    label = np.empty(len(counts), dtype=np.int64)
    for k, piece in enumerate(split_spatially(face_centroids, per_face)):
        label[piece] = k
    tri_label = label[inverse]
    order = np.argsort(tri_label, kind="stable")
    bounds = np.searchsorted(tri_label[order], np.arange(label.max() + 2))
    return [order[bounds[k] : bounds[k + 1]] for k in range(label.max() + 1)]


def split_spatially(centroids: np.ndarray, max_size: int) -> list[np.ndarray]:
    """Split triangle indices into pieces of at most ``max_size`` by recursive median cuts along the
    longest axis of their centroids (deterministic, spatially coherent)."""
    pending = [np.arange(len(centroids))]
    pieces = []
    while pending:
        idx = pending.pop()
        if len(idx) <= max_size:
            pieces.append(idx)
            continue
        pts = centroids[idx]
        axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0)))
        order = idx[np.argsort(pts[:, axis], kind="stable")]
        half = len(order) // 2
        pending.extend([order[half:], order[:half]])
    return [np.sort(p) for p in pieces]


def shelf_pack(sizes: np.ndarray, gap: float) -> tuple[np.ndarray, float]:
    """Place rectangles (N, 2) (width, height) on shelves in a square; return their lower-left
    offsets and the square's side. Tallest first; the shelf width is that of a square of the total
    area, widened to the widest rectangle."""
    padded = sizes + gap
    width = max(float(np.sqrt((padded[:, 0] * padded[:, 1]).sum()) * 1.1), float(padded[:, 0].max()))
    order = np.argsort(-padded[:, 1], kind="stable")
    offsets = np.zeros_like(sizes)
    x = y = shelf_height = 0.0
    for i in order:
        w, h = padded[i]
        if x + w > width and x > 0:
            x, y = 0.0, y + shelf_height
            shelf_height = 0.0
        offsets[i] = (x + gap / 2, y + gap / 2)
        x += w
        shelf_height = max(shelf_height, h)
    side = max(width, y + shelf_height)
    return offsets, side


def uv_problem(mesh: MeshData, config: UnwrapConfig | None = None) -> str | None:
    """Why ``mesh.uv`` cannot be textured through, or None when it can."""
    config = config or UnwrapConfig()
    if mesh.uv is None:
        return "no UVs"
    corners = np.asarray(mesh.uv.corners, dtype=np.float64)
    if not np.isfinite(corners).all():
        bad = int((~np.isfinite(corners)).any(axis=(1, 2)).sum())
        return f"NaN/Inf in {bad} triangle(s)"
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    if float(area.sum()) < 1e-10:
        return "every triangle has zero UV area"
    tiles = udim_tiles(corners)
    span = corners.reshape(-1, 2).max(axis=0) - corners.reshape(-1, 2).min(axis=0)
    if tiles is None and (span > 1.5).any():  # repeating (tiling / world-scale) UVs: texels are shared by design
        return f"UVs span {span[0]:.1f} x {span[1]:.1f} texture tiles (repeating), so islands overlap"
    # A UDIM set is checked tile by tile: each tile is a texture of its own.
    for tile in [None] if tiles is None else np.unique(tiles).tolist():
        inside = slice(None) if tile is None else tiles == tile
        offset = np.zeros(2) if tile is None else np.array(tile_offset(tile), np.float64)
        overlap = overlap_fraction(corners[inside] - offset, config.overlap_check_resolution)
        if overlap > config.max_uv_overlap:
            where = "" if tile is None else f" of UDIM tile {tile}"
            return f"{overlap:.0%} of the UV area{where} is covered by overlapping islands"
    return None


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
    if mesh.uv is None:
        return 0.0
    return overlap_fraction(mesh.uv.corners, resolution)


def overlap_fraction(corners: np.ndarray, resolution: int = 256) -> float:
    """``uv_overlap_fraction`` of (F, 3, 2) st corners."""
    from ..uv_coverage import covered_and_overlapped  # the counts of uv_raster.coverage_counts

    covered, overlapped = covered_and_overlapped(corners, resolution)
    return 0.0 if covered == 0 else float(overlapped) / covered
