"""Contact sheets of the textured result, so a person can judge it by eye (``--preview``).

One PNG per textured object and one for the whole scene, each a 2x2 sheet of views from fixed,
evenly spaced, slightly raised directions (not the seeded random training views: sheets from two
runs should be comparable side by side), each framed tightly on what it shows. Shading is
deliberately simple: albedo x (ambient + Lambert from a head light, flat per triangle), on a light
background; ``PreviewConfig.supersample = 2`` smooths edges at four times the cost.

What is drawn is what the output layer says, not what the run meant to write: each object's
texture file and UV primvar are looked up through the material USD binds to it in the composed
output layer, so a broken binding, path or primvar shows up as grey (the material's fallback)
instead of being hidden. The whole-scene sheet draws every instance of an instanced prop, placed
by its own instance's transform, and untextured objects in grey.

With the style images given, each sheet has the style its object was textured from on its left (the
scene sheet: every distinct style, stacked), so the result is judged against what it should carry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .colour import linear_to_srgb, srgb_to_linear
from .datatypes import MeshData, UVSet
from .errors import StyleTexError
from .geometry.cameras import orbit_direction, up_vector
from .geometry.gbuffer import Camera
from .io.images import area_weights, read_image_rgb, write_texture
from .naming import prim_slug
from .results import ObjectResult

SCENE_SHEET = "scene.png"
GREY = 0.5  # albedo of what has no (resolvable) texture: UsdUVTexture's fallback in the layer


@dataclass(frozen=True)
class PreviewConfig:
    view_size: int = 256  # pixels per view in an object's sheet
    scene_view_size: int = 384  # pixels per view in the whole-scene sheet
    # Rays per pixel along each axis: 2 smooths the edges at 4x the cost (~2.5 s a sheet on 2 busy cores).
    supersample: int = 1
    views: tuple[tuple[float, float], ...] = ((30.0, 25.0), (120.0, 25.0), (210.0, 25.0), (300.0, 25.0))
    fovy_deg: float = 35.0
    margin: float = 0.06  # of the half-view left empty around the object
    ambient: float = 0.35
    background: float = 0.93  # sRGB grey of the backdrop
    gap: int = 4  # background pixels between views


@dataclass
class _Shaded:
    """One drawable object: world triangles, per-corner UVs, and its texture (or None for grey)."""

    points: np.ndarray  # (V, 3)
    triangles: np.ndarray  # (F, 3)
    uv: np.ndarray | None  # (F, 3, 2)
    texture: np.ndarray | UdimTexture | None  # (H, W, 3) sRGB, or one per UDIM tile
    extra_instances: list[np.ndarray] = field(default_factory=list)  # 4x4 maps first instance -> other


def write_previews(
    layer_path,
    objects: list[MeshData],
    results: list[ObjectResult],
    folder,
    config: PreviewConfig | None = None,
    styles: dict[str, np.ndarray] | None = None,
) -> list[str]:
    """Write the sheets into ``folder``; returns their absolute paths (objects sorted by prim, then
    the scene sheet). Objects without an ok result get no sheet of their own. ``styles`` maps a
    prim to the (H, W, 3) sRGB style image it was textured from, shown beside its views."""
    styles = styles or {}
    from .scene.stage_io import open_output_stage

    config = config or PreviewConfig()
    folder = Path(folder)
    stage = open_output_stage(layer_path)  # repeats none of the input's diagnostics
    by_prim = {r.prim: r for r in results}
    drawables = {}
    for mesh in sorted(objects, key=lambda m: m.prim_path):
        if mesh.triangle_count == 0:
            continue  # nothing to draw (such meshes fail before texturing anyway)
        result = by_prim.get(mesh.prim_path)
        ok = result is not None and result.status == "ok"
        drawables[mesh.prim_path] = (mesh, _drawable(stage, mesh, ok))
    written = []
    for prim_path, (mesh, drawable) in drawables.items():
        if by_prim.get(prim_path) is None or by_prim[prim_path].status != "ok":
            continue
        sheet = render_sheet([drawable], mesh.up_axis, config.view_size, config, instances=False)
        if prim_path in styles:
            sheet = beside_styles(sheet, [styles[prim_path]], config)
        path = folder / f"{prim_slug(prim_path)}.png"
        write_texture(path, sheet, "png")
        written.append(str(path.resolve()))
    if drawables:
        up_axis = next(iter(drawables.values()))[0].up_axis
        sheet = render_sheet(
            [d for _, d in drawables.values()], up_axis, config.scene_view_size, config, instances=True
        )
        distinct = {id(image): image for prim, image in sorted(styles.items()) if prim in drawables}
        if distinct:
            sheet = beside_styles(sheet, list(distinct.values()), config)
        path = folder / SCENE_SHEET
        write_texture(path, sheet, "png")
        written.append(str(path.resolve()))
    return written


def render_sheet(
    drawables: list[_Shaded], up_axis: str, view_size: int, config: PreviewConfig, *, instances: bool
) -> np.ndarray:
    """A 2x2 (for four views) sheet, (H, W, 3) sRGB, row 0 = top."""
    from .geometry.raycast import cast_gbuffers

    merged, owner, uv = _merge(drawables, instances)
    mesh = MeshData(
        prim_path="/preview",
        name="preview",
        points=merged[0],
        triangles=merged[1],
        corner_face_vertex=np.zeros_like(merged[1]),
        triangle_face=np.arange(len(merged[1])),
        face_vertex_count=0,
        uv=UVSet("st", "faceVarying", uv, "preview"),
        up_axis=up_axis,
    )
    size = view_size * config.supersample
    used = mesh.points[np.unique(mesh.triangles)]
    cameras = [
        framed_camera(
            used,
            orbit_direction(azimuth, elevation, up_axis),
            up_vector(up_axis),
            config.fovy_deg,
            size,
            config.margin,
        )
        for azimuth, elevation in config.views
    ]
    views = [_shade(g, drawables, owner, config) for g in cast_gbuffers(mesh, cameras)]
    views = [_downsample(v, config.supersample) for v in views]
    return _tile(views, config)


def framed_camera(
    points: np.ndarray, direction: np.ndarray, up: np.ndarray, fovy_deg: float, size: int, margin: float
) -> Camera:
    """A square camera looking along ``-direction`` at the points' box centre, as close as it can be
    with every point inside the view (less ``margin``): a tight fit, where a bounding sphere would
    leave long flat scenes small in the frame."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2.0
    probe = Camera(eye=centre + direction, target=centre, up=up, fovy_deg=fovy_deg, width=size, height=size)
    rot = probe.world_to_camera()[:3, :3]  # rows: right, up, backwards (towards the eye)
    rel = (points - centre) @ rot.T
    tan_half = np.tan(np.radians(fovy_deg) / 2.0) * (1.0 - margin)
    # A point at camera-space (x, y, z) with the eye at distance D sits at depth D - z; it is in
    # view when max(|x|, |y|) <= tan_half * (D - z).
    distance = float(np.max(np.maximum(np.abs(rel[:, 0]), np.abs(rel[:, 1])) / tan_half + rel[:, 2]))
    extent = float(np.linalg.norm(hi - lo))
    distance = max(distance, 1e-6 + float(rel[:, 2].max()), 1e-3 * max(extent, 1e-9))
    return Camera(eye=centre + distance * direction, target=centre, up=up, fovy_deg=fovy_deg, width=size, height=size)


def _shade(gbuffer, drawables: list[_Shaded], owner: np.ndarray, config: PreviewConfig) -> np.ndarray:
    from .bake import sample_texture

    h, w = gbuffer.mask.shape
    albedo = np.full((h, w, 3), GREY, dtype=np.float64)
    hit = gbuffer.mask
    tri = gbuffer.triangle[hit]
    uv = gbuffer.uv[hit]
    colors = np.full((tri.size, 3), GREY)
    for index, drawable in enumerate(drawables):
        if drawable.texture is None:
            continue
        mine = owner[tri] == index
        if mine.any() and isinstance(drawable.texture, UdimTexture):
            colors[mine] = drawable.texture.sample(uv[mine].astype(np.float32))
        elif mine.any():
            colors[mine] = sample_texture(drawable.texture, uv[mine].astype(np.float32))
    albedo[hit] = colors
    to_eye = gbuffer.camera.eye[None, :] - gbuffer.position[hit]
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True) + 1e-12
    lambert = np.clip(np.einsum("ij,ij->i", gbuffer.normal_world[hit], to_eye), 0.0, 1.0)
    light = config.ambient + (1.0 - config.ambient) * lambert
    image = np.full((h, w, 3), config.background)
    image[hit] = linear_to_srgb(srgb_to_linear(albedo[hit]) * light[:, None])
    return image


def _merge(drawables: list[_Shaded], instances: bool):
    points, triangles, uvs, owner = [], [], [], []
    offset = 0
    for index, d in enumerate(drawables):
        placements = [np.eye(4)] + (d.extra_instances if instances else [])
        uv = d.uv if d.uv is not None else np.zeros((len(d.triangles), 3, 2), dtype=np.float32)
        for matrix in placements:
            homogeneous = np.c_[d.points, np.ones(len(d.points))] @ matrix.T
            points.append(homogeneous[:, :3])
            triangles.append(d.triangles + offset)
            uvs.append(uv)
            owner.append(np.full(len(d.triangles), index))
            offset += len(d.points)
    return (
        (np.concatenate(points), np.concatenate(triangles)),
        np.concatenate(owner),
        np.concatenate(uvs).astype(np.float32),
    )


def beside_styles(sheet: np.ndarray, styles: list[np.ndarray], config: PreviewConfig) -> np.ndarray:
    """``sheet`` with the style images stacked on its left, together as tall as the sheet."""
    g = config.gap
    height = sheet.shape[0]
    side = max(8, (height - (len(styles) + 1) * g) // len(styles))
    column = np.full((height, side + 2 * g, 3), config.background, np.float32)
    for n, style in enumerate(styles):
        fitted = fit_height(style, side)[:, :side]
        y = g + n * (side + g)
        column[y : y + fitted.shape[0], g : g + fitted.shape[1]] = fitted
    return np.concatenate([column, sheet], axis=1)


def fit_height(image: np.ndarray, height: int) -> np.ndarray:
    """``image`` scaled to ``height`` rows, keeping its aspect: an area filter when shrinking,
    bilinear when enlarging."""
    h, w = image.shape[:2]
    width = max(1, round(w * height / h))

    def axis(size: int, new: int) -> np.ndarray:
        if new <= size:
            return area_weights(size, new)
        centres = np.clip((np.arange(new) + 0.5) * size / new - 0.5, 0, size - 1)
        weights = np.zeros((new, size))
        lo = np.floor(centres).astype(int)
        hi = np.minimum(lo + 1, size - 1)
        frac = centres - lo
        weights[np.arange(new), lo] += 1 - frac
        weights[np.arange(new), hi] += frac
        return weights

    rows, cols = axis(h, height), axis(w, width)
    # Rows, then columns: two matrix products.
    out = (rows @ image.astype(np.float64).reshape(h, -1)).reshape(height, w, -1)
    out = (out.transpose(0, 2, 1) @ cols.T).transpose(0, 2, 1)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def _downsample(image: np.ndarray, factor: int) -> np.ndarray:
    if factor == 1:
        return image
    h, w, c = image.shape
    return image.reshape(h // factor, factor, w // factor, factor, c).mean(axis=(1, 3))


def _tile(views: list[np.ndarray], config: PreviewConfig) -> np.ndarray:
    size = views[0].shape[0]
    cols = 2 if len(views) > 1 else 1
    rows = -(-len(views) // cols)
    g = config.gap
    sheet = np.full((rows * size + (rows + 1) * g, cols * size + (cols + 1) * g, 3), config.background)
    for n, view in enumerate(views):
        r, c = divmod(n, cols)
        y, x = g + r * (size + g), g + c * (size + g)
        sheet[y : y + size, x : x + size] = view
    return np.clip(sheet, 0.0, 1.0).astype(np.float32)


# ------------------------------------------------------------------------------------------------
# What the output layer binds.


class UdimTexture:
    """The files of a UDIM set (tile number -> (H, W, 3) sRGB): st in tile 1001 + u + 10 v reads
    that tile's image at st - (u, v); a tile with no file is grey, as a renderer shows it."""

    def __init__(self, tiles: dict[int, np.ndarray]) -> None:
        self.tiles = tiles

    def sample(self, uv: np.ndarray) -> np.ndarray:
        from .bake import sample_texture

        cell = np.floor(uv).astype(np.int64)
        number = 1001 + cell[:, 0] + 10 * cell[:, 1]
        out = np.full((len(uv), 3), GREY)
        for tile, image in self.tiles.items():
            mine = number == tile
            if mine.any():
                out[mine] = sample_texture(image, (uv[mine] - cell[mine]).astype(np.float32))
        return out


def _read_texture(file_path: str):
    if "<UDIM>" not in file_path:
        return read_image_rgb(Path(file_path))
    prefix, suffix = Path(file_path).name.split("<UDIM>", 1)
    tiles = {}
    for path in sorted(Path(file_path).parent.glob(f"{prefix}*{suffix}")):
        number = path.name[len(prefix) : len(path.name) - len(suffix)]
        if number.isdigit() and 1001 <= int(number) <= 1100:
            tiles[int(number)] = read_image_rgb(path)
    return UdimTexture(tiles) if tiles else None


def _drawable(stage, mesh: MeshData, textured: bool) -> _Shaded:
    texture, uv = None, None
    prim = stage.GetPrimAtPath(mesh.prim_path)
    if textured and prim:
        found = _bound_texture(prim)
        if found is not None:
            file_path, varname = found
            uv = _corner_uvs(prim, mesh, varname)
            if uv is not None:
                try:
                    texture = _read_texture(file_path)
                except (StyleTexError, OSError):  # unreadable: previewed grey, as a renderer would
                    texture = None
    extra = []
    if mesh.instanced and prim:
        extra = _instance_placements(stage, mesh)
    return _Shaded(points=mesh.points, triangles=mesh.triangles, uv=uv, texture=texture, extra_instances=extra)


def _bound_texture(prim) -> tuple[str, str] | None:
    """(resolved texture file, UV primvar name) of the UsdUVTexture feeding diffuseColor."""
    from pxr import UsdShade

    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not material:
        return None
    surface = material.ComputeSurfaceSource()[0]
    if not surface:
        return None
    diffuse = surface.GetInput("diffuseColor")
    sources = diffuse.GetConnectedSources()[0] if diffuse else []
    if not sources:
        return None
    texture = UsdShade.Shader(sources[0].source.GetPrim())
    file_input, st_input = texture.GetInput("file"), texture.GetInput("st")
    if not file_input or not st_input or not file_input.Get() or not st_input.GetConnectedSources()[0]:
        return None
    reader = UsdShade.Shader(st_input.GetConnectedSources()[0][0].source.GetPrim())
    varname = reader.GetInput("varname").Get() if reader.GetInput("varname") else None
    resolved = file_input.Get().resolvedPath
    if UsdShade.UdimUtils.IsUdimIdentifier(file_input.Get().path):  # one file per tile
        stack = file_input.GetAttr().GetPropertyStack()
        tiles = UsdShade.UdimUtils.ResolveUdimTilePaths(file_input.Get().path, stack[0].layer) if stack else []
        resolved = str(Path(tiles[0][0]).parent / Path(file_input.Get().path).name) if tiles else ""
    if not resolved or not varname:
        return None
    return resolved, str(varname)


def _corner_uvs(prim, mesh: MeshData, varname: str) -> np.ndarray | None:
    """(F, 3, 2) UVs of the mesh's triangles for the primvar the material reads."""
    from pxr import UsdGeom

    if mesh.uv is not None and mesh.uv.name == varname:
        return mesh.uv.corners
    primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar(varname) if UsdGeom.PrimvarsAPI(prim).HasPrimvar(varname) else None
    if primvar is None or primvar.GetInterpolation() != UsdGeom.Tokens.faceVarying:
        return None  # the writer authors new UVs faceVarying; other cases come with mesh.uv
    values = np.asarray(primvar.ComputeFlattened(), dtype=np.float32)
    if values.shape != (mesh.face_vertex_count, 2):
        return None
    return values[mesh.corner_face_vertex]


def _instance_placements(stage, mesh: MeshData) -> list[np.ndarray]:
    """4x4 (column-vector) maps from the first instance's world space to every other instance's."""
    from pxr import Usd, UsdGeom

    roots = sorted(mesh.instance_roots)
    first = next((r for r in roots if mesh.prim_path.startswith(r + "/")), None)
    if first is None:
        return []
    suffix = mesh.prim_path[len(first) :]
    time = Usd.TimeCode.Default()

    def world(path: str) -> np.ndarray | None:
        prim = stage.GetPrimAtPath(path)
        if not prim:
            return None
        # Gf matrices are row-vector style: transpose to act on column vectors.
        return np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=np.float64).T

    base = world(mesh.prim_path)
    if base is None:
        return []
    inverse = np.linalg.inv(base)
    placements = []
    for root in roots:
        if root == first:
            continue
        other = world(root + suffix)
        if other is not None:
            placements.append(other @ inverse)
    return placements
