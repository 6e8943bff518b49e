"""The textures each compared method gives every object, in stylize's output layout.

Every method writes (or, for a stylize run, has written) ``OUTDIR/objects/<prim-slug>/`` with
``basecolor.png``, ``result.json`` (an ``ObjectResult``) and, for xatlas UVs, ``st.npy``: the
faceVarying st values the output layer authors. ``load_textured`` reads any of them back the same
way, so the views of every method are rendered through the UVs a USD client would read.

- ``default`` and ``sliced-wasserstein``: the real ``run.stylize`` library call, with the preset's
  guidance and with ``guidance="embedded"``. Their output folder is named after the resolved
  configuration (``stylize-<guidance>-<hash>``), so two methods that resolve to the same
  configuration share one run, and a rerun resumes (stylize reuses every object whose content key
  still matches).
- ``previous``: ``default`` with the quilting painter as it was before it kept each object's look
  and guarded the style's subject (``content_guide = "none"``, ``subject_guard = false``): the
  baseline the default is measured against. It runs through a preset derived from the given one
  (``derived_preset``), written into the work folder.
- ``objects`` and ``palette``: ``default`` with ``colors = "objects"`` (each object its own hue under
  the painting's brushwork) and ``colors = "painting"`` (the painting's palette), whatever the
  preset says, through derived presets the same way.
- ``pasted``: the style image itself, resized to the bake resolution, as each object's texture
  through its UVs: the style's marks intact but cut at every UV island border.
- ``triplanar``: the style image projected along the three world axes and blended with weights
  ``|n_i|^4 / sum_j |n_j|^4`` (n the shading normal: face normals averaged over faces within 40
  degrees), baked into each object's UV texture. One world scale for the scene: the style image
  spans ``triplanar_width(meshes)``, the median over objects of the bounding-box diagonal, so a
  typical object shows about one style image across. Seam-free (a function of the 3-D surface),
  but where two projections blend the marks of both show at once (ghosting), and faces at a slant
  to all three axes see the style stretched.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from styletex_usd.bake import sample_texture
from styletex_usd.datatypes import MeshData
from styletex_usd.errors import MeshError
from styletex_usd.io.images import read_image_rgb, write_texture
from styletex_usd.naming import prim_slug
from styletex_usd.results import ObjectResult
from styletex_usd.uv_raster import pad_gutters, rasterize_uv, surface_samples

from .imageops import resize

STYLIZE_METHODS = {
    "default": None,
    "previous": None,
    "objects": None,
    "palette": None,
    "sliced-wasserstein": "embedded",
}  # -> guidance override
METHODS = ("default", "previous", "objects", "palette", "sliced-wasserstein", "pasted", "triplanar")
#: Preset changes per method (``derived_preset``), by guidance table.
PRESET_CHANGES = {
    "previous": {"quilting": {"content_guide": "none", "subject_guard": False}},
    # The painter's two colour modes (``painting/colours.py``), whatever the preset's default.
    "objects": {"quilting": {"colors": "objects"}},
    "palette": {"quilting": {"colors": "painting"}},
}
CREASE_DEGREES = 40.0  # faces meeting at a sharper angle keep their own shading normals


@dataclass
class Textured:
    """One object as a method textured it: the mesh with the UVs its texture is read through."""

    mesh: MeshData
    texture: np.ndarray  # (R, R, 3) float32 sRGB, row 0 = top
    result: ObjectResult


# ------------------------------------------------------------------------------------ the scene


def scene_meshes(scene: Path, *, include: list[str] | None = None, exclude: list[str] | None = None):
    """The scene's texturable meshes as a stylize run textures them: checked, cleaned (zero-area and
    duplicate triangles dropped) and with UVs (xatlas where there are none; deterministic, so the
    same UVs the run wrote). Meshes the run would fail are left out."""
    from styletex_usd.geometry.clean import clean_mesh, validate_mesh
    from styletex_usd.geometry.uv_unwrap import ensure_uvs
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage

    scan = scan_stage(open_stage(Path(scene)), include=include or [], exclude=exclude or [], uv_name=None, time=None)
    meshes = []
    for mesh in scan.objects:
        try:
            validate_mesh(mesh)
            meshes.append(ensure_uvs(clean_mesh(mesh)))
        except MeshError:
            continue
    return meshes


# ------------------------------------------------------------------------------------ stylize


def method_preset(method: str, preset: str, workdir: Path) -> str:
    """The preset a stylize method runs: ``preset`` itself, or one derived from it."""
    changes = PRESET_CHANGES.get(method)
    return preset if changes is None else str(derived_preset(preset, changes, Path(workdir), method))


def derived_preset(preset: str, changes: dict, workdir: Path, label: str) -> Path:
    """A copy of ``preset`` (a name or a .toml path) with ``changes`` ({guidance table: {key: value}})
    applied, written as ``workdir/presets/<name>-<label>.toml``."""
    import tomllib

    from styletex_usd.config import load_preset

    source = Path(load_preset(preset).source)
    data = tomllib.loads(source.read_text(encoding="utf-8"))
    for table, values in changes.items():
        data.setdefault("guidance", {}).setdefault(table, {}).update(values)
    data["name"] = f"{data['name']}-{label}"
    path = Path(workdir) / "presets" / f"{data['name']}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = _toml(data)
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")
    return path


def _toml(data: dict, prefix: str = "") -> str:
    """TOML text of a preset's tables (strings, numbers, booleans and lists of them)."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            lines += ["", f"[{name}]", _toml(v, name + ".").strip()]
    return "\n".join(line for line in lines) + "\n"


def stylize_config(preset: str, guidance: str | None, *, resolution: int | None = None, iterations: int | None = None):
    """The configuration a stylize run with these options resolves to (``PipelineConfig``)."""
    from styletex_usd.config import load_preset

    return load_preset(preset).with_overrides(resolution=resolution, iterations=iterations, guidance=guidance)


def stylize_folder(workdir: Path, preset: str, guidance: str | None, **overrides) -> Path:
    """Where a stylize method's run lives: named after its resolved configuration, so methods that
    resolve to the same one share the run (and a run with other overrides gets its own)."""
    config = stylize_config(preset, guidance, **overrides)
    digest = hashlib.sha256(json.dumps(config.to_dict(), sort_keys=True).encode()).hexdigest()[:10]
    return Path(workdir) / f"stylize-{config.guidance}-{digest}"


def run_stylize(
    scene: Path,
    style_path: Path,
    content: str,
    output_dir: Path,
    *,
    preset: str,
    guidance: str | None,
    resolution: int | None = None,
    iterations: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    reporter=None,
) -> list[ObjectResult]:
    """The real ``stylize`` library call (resumable: finished objects are reused); returns its
    per-object results."""
    from styletex_usd.run import StylizeOptions, stylize

    options = StylizeOptions(
        scene=Path(scene),
        output_dir=Path(output_dir),
        style=Path(style_path),
        style_content=content,
        preset=preset,
        guidance=guidance,
        resolution=resolution,
        iterations=iterations,
        seed=seed,
        workers=workers,
    )
    return stylize(options, reporter).objects


# ------------------------------------------------------------------------------------ pasted / triplanar


def write_pasted(meshes: list[MeshData], style: np.ndarray, output_dir: Path, resolution: int) -> list[ObjectResult]:
    """The style image, resized to ``resolution`` squared, as every object's texture."""
    texture = resize(style, resolution, resolution)
    return [_write_object(mesh, texture, Path(output_dir), "pasted") for mesh in meshes]


def triplanar_width(meshes: list[MeshData]) -> float:
    """The world size of one style image in the triplanar projection: the median over objects of
    their bounding-box diagonal (of the vertices the triangles use)."""
    diagonals = []
    for mesh in meshes:
        used = mesh.points[np.unique(mesh.triangles)]
        diagonals.append(float(np.linalg.norm(used.max(axis=0) - used.min(axis=0))))
    return float(np.median(diagonals)) if diagonals else 1.0


def write_triplanar(
    meshes: list[MeshData], style: np.ndarray, output_dir: Path, resolution: int, padding: int, width: float
) -> list[ObjectResult]:
    """Every object's texture baked from a world-space triplanar projection of ``style`` whose image
    spans ``width`` world units."""
    results = []
    for mesh in meshes:
        texture = bake_world_function(
            mesh,
            resolution,
            padding,
            lambda p, n, m=mesh: triplanar(p, n, _prefiltered(style, m, resolution, width), width, m.up_axis),
        )
        results.append(_write_object(mesh, texture, Path(output_dir), "triplanar"))
    return results


def triplanar(points: np.ndarray, normals: np.ndarray, style: np.ndarray, width: float, up_axis: str) -> np.ndarray:
    """(N, 3) colours of a triplanar projection of ``style`` (width ``width`` world units, repeating)
    at world ``points`` with unit ``normals``: one planar projection along each world axis, blended
    with weights |n_axis|^4 normalised to sum to 1. Each projection keeps the image upright where
    its plane contains the up axis."""
    h, w = style.shape[:2]
    height = width * h / w
    up = 2 if up_axis.upper() == "Z" else 1
    weights = np.abs(normals) ** 4
    weights /= np.maximum(weights.sum(axis=1, keepdims=True), 1e-12)
    out = np.zeros((len(points), 3), dtype=np.float64)
    for axis in range(3):
        plane = [a for a in range(3) if a != axis]
        if up in plane:
            s_axis, t_axis = next(a for a in plane if a != up), up
        else:
            s_axis, t_axis = plane
        st = np.stack([points[:, s_axis] / width, points[:, t_axis] / height], axis=1).astype(np.float32)
        out += weights[:, axis : axis + 1] * sample_texture(style, st, wrap="repeat")
    return out.astype(np.float32)


def _prefiltered(style: np.ndarray, mesh: MeshData, resolution: int, width: float) -> np.ndarray:
    """The style shrunk to about one pixel per texel of this object's bake (a mipmap level): a
    projection that puts several style pixels in one texel would otherwise alias."""
    from styletex_usd.geometry.clean import triangle_areas

    area = float(triangle_areas(mesh.points, mesh.triangles).sum())
    uv = np.asarray(mesh.uv.corners, dtype=np.float64)
    a, b = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    uv_area = float(0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum())
    texel_world = np.sqrt(area / max(uv_area * resolution**2, 1e-30))  # world size of one texel
    pixels_per_texel = texel_world * style.shape[1] / width
    if pixels_per_texel <= 1.0:
        return style
    h, w = style.shape[:2]
    return resize(style, max(8, round(h / pixels_per_texel)), max(8, round(w / pixels_per_texel)))


def bake_world_function(
    mesh: MeshData, resolution: int, padding: int, colour: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> np.ndarray:
    """(R, R, 3) texture of ``colour(points, normals)`` (world positions, unit shading normals, both
    (N, 3)) at every texel the UVs cover, gutters padded as the baker pads them."""
    raster = rasterize_uv(mesh.uv.corners, resolution)
    points, _ = surface_samples(mesh, raster)
    covered = raster.covered
    tri = raster.triangle[covered]
    bary = raster.barycentric[covered].astype(np.float64)
    weights = np.stack([1.0 - bary[:, 0] - bary[:, 1], bary[:, 0], bary[:, 1]], axis=-1)
    normals = np.einsum("nk,nkd->nd", weights, corner_normals(mesh)[tri])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    rgb = np.zeros((resolution, resolution, 3), dtype=np.float32)
    rgb[covered] = np.clip(colour(points, normals), 0.0, 1.0)
    return pad_gutters(rgb, covered, padding)


def corner_normals(mesh: MeshData, crease_degrees: float = CREASE_DEGREES) -> np.ndarray:
    """(F, 3, 3) unit shading normals per triangle corner: the area-weighted normals of the faces
    around the corner's position (coincident vertices welded) that lie within ``crease_degrees`` of
    the corner's own face. Smooth across a lathe's facets, sharp at a box's edges."""
    points = np.asarray(mesh.points, dtype=np.float64)
    tris = np.asarray(mesh.triangles)
    cross = np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    unit = np.divide(cross, length, out=np.zeros_like(cross), where=length > 0)
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) or 1.0
    keys = np.round((points - points.min(axis=0)) / (extent * 1e-7)).astype(np.int64)
    _, vertex = np.unique(keys, axis=0, return_inverse=True)
    corner_vertex = vertex.reshape(-1)[tris].reshape(-1)  # (3F,)
    order = np.argsort(corner_vertex, kind="stable")
    group = corner_vertex[order]
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    counts = np.diff(np.r_[starts, len(group)])
    # Every pair (i, j) of corners at one position, i and j as positions in ``order``.
    size = np.repeat(counts, counts)  # group size per sorted corner
    first = np.repeat(starts, counts)  # group start per sorted corner
    i = np.repeat(np.arange(len(order)), size)
    j = np.repeat(first, size) + (np.arange(len(i)) - np.repeat(np.cumsum(size) - size, size))
    face_i, face_j = order[i] // 3, order[j] // 3
    keep = np.einsum("ij,ij->i", unit[face_i], unit[face_j]) >= np.cos(np.radians(crease_degrees))
    summed = np.zeros((3 * len(tris), 3))
    np.add.at(summed, order[i[keep]], cross[face_j[keep]] * 0.5)  # area-weighted: |cross| / 2 = area
    norm = np.linalg.norm(summed, axis=1, keepdims=True)
    normals = np.where(norm > 0, summed / np.maximum(norm, 1e-300), np.repeat(unit, 3, axis=0))
    return normals.reshape(-1, 3, 3)


def _write_object(mesh: MeshData, texture: np.ndarray, output_dir: Path, method: str) -> ObjectResult:
    from styletex_usd.geometry.uv_unwrap import facevarying_st
    from styletex_usd.io.atomic import atomic_path

    folder = output_dir / "objects" / prim_slug(mesh.prim_path)
    path = folder / "basecolor.png"
    write_texture(path, texture, "png")
    uv_values = None
    if mesh.uv.source == "xatlas":
        uv_values = "st.npy"
        with atomic_path(folder / uv_values) as tmp:
            np.save(tmp, facevarying_st(mesh).astype(np.float32), allow_pickle=False)
    result = ObjectResult(
        prim=mesh.prim_path,
        name=mesh.name,
        key="",
        status="ok",
        texture=[str(path.resolve())],
        material_texture="png",
        uv=mesh.uv.source,
        uv_primvar=mesh.uv.name,
        uv_values=uv_values,
        guidance=method,
    )
    result.save(folder)
    return result


# ------------------------------------------------------------------------------------ reading back


def load_textured(meshes: list[MeshData], results: list[ObjectResult]) -> list[Textured]:
    """Each ok result with its mesh (in ``meshes``' order) and texture. UVs written by the method
    (``st.npy``) are read back onto the mesh's triangle corners, as the output layer authors them."""
    by_prim = {r.prim: r for r in results if r.status == "ok"}
    out = []
    for mesh in meshes:
        result = by_prim.get(mesh.prim_path)
        if result is None:
            continue
        paths = [Path(t) for t in result.texture]
        png = next((p for p in paths if p.suffix == ".png"), paths[0])
        if result.uv_values:
            st = np.load(png.parent / result.uv_values)
            corners = st[np.asarray(mesh.corner_face_vertex)].astype(np.float32)
            mesh = replace(mesh, uv=replace(mesh.uv, corners=corners))
        out.append(Textured(mesh=mesh, texture=read_image_rgb(png), result=result))
    return out
