"""Paint one object's UV texture straight from the style image, at one world scale.

1. Rasterise the UV layout: every covered texel gets its surface point (``uv_raster``).
2. Cut the mesh into charts, each facing one of a fixed set of world directions (``charts``).
3. Give every chart a rectangle of one canvas, sized by the chart's extent in its own plane at the
   painting density, and fill the whole canvas with new, non-repeating style by quilting
   (``quilting``: patches of the style image copied whole, joined along minimum-error cuts).
4. Each texel reads its chart's rectangle at its point's plane coordinates: a stroke keeps its
   width in world units on every object, and its shape, because nothing is averaged.
5. Where two charts meet, a graph cut in 3-D picks, texel by texel, one of the two paintings along
   the path where they agree (``seams``), so no seam line is left.
6. Fill the gutters (padding) as every baked texture does.

The painting density is the style image's own (its width covers ``style_scale`` world units), capped
at ``style_pixels`` across its width, or the texture's, if that is coarser: the style is then shrunk
first (an area filter), so marks thinner than a texel blend into the colour they give from afar
instead of aliasing.

An optional content guide keeps each object's look. The default, the object's old colours mapped
onto the style scene-wide (``looks.LookGuide``), moves the tones of the style's brushwork
(``paint_brushwork``: any place of the style then serves any object); a luminance guide (its
shading) steers where the style's dark and light marks go by the guide term of quilting (texture
transfer, ``paint_as_painted``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..colour import luminance
from ..datatypes import MeshData
from ..errors import MeshError
from ..geometry.cameras import up_vector
from ..geometry.texture_layout import TextureLayout
from ..uv_raster import pad_gutters, rasterize_uv, surface_points
from .brushwork import LAB_UNIT, StyleLayers, compose
from .charts import Charts, assign_charts, chart_basis, chart_directions, triangle_neighbours, welded_triangles
from .colours import OwnColours
from .config import PainterConfig
from .guard import fitted_guard
from .quilting import QuiltConfig, quilt
from .resample import sample_bilinear, shrink
from .result import MIN_BLOCK, Painting
from .seams import cut_between
from .tileable import paint_tileable
from .uniqueness import StyleUniqueness, analyse_style_cached

#: (triangle (N,), barycentric (N, 2)) -> luminance (N,) in [0, 1] at those surface points, or a
#: colour guide (``looks.LookGuide``): (N, C) planes, with ``style_planes(style)`` giving the style's.
Guide = Callable[[np.ndarray, np.ndarray], np.ndarray]

#: Weight of the source's own tone, which travels with its brushwork, against the brushwork in
#: quilting's match: enough to keep neighbouring blocks of one tone.
TONE_MATCH = 0.5


def paint_texture(
    mesh: MeshData,
    style: np.ndarray,
    *,
    style_scale: float,
    resolution: int,
    padding: int,
    config: PainterConfig,
    seed: int,
    guide: Guide | None = None,
    uniqueness: StyleUniqueness | None = None,
    texture_layout: TextureLayout | None = None,
) -> Painting:
    """The object's texture(s), painted from ``style`` ((H, W, 3) float32 sRGB) whose width covers
    ``style_scale`` world units: one ``resolution``^2 texture through ``mesh.uv``, or the textures
    of ``texture_layout`` (one per UDIM tile, each at its own size; a "tiled" layout gets one
    tileable painting, ``tileable.paint_tileable``). ``uniqueness`` is the style's
    ``analyse_style`` (computed here when the subject guard is on and it is not given)."""
    if mesh.uv is None:
        raise MeshError(f"<{mesh.prim_path}>: cannot paint without UVs; run ensure_uvs first.")
    if not style_scale > 0:
        raise ValueError(f"style_scale = {style_scale}: give a positive length in scene units")
    if texture_layout is not None and texture_layout.kind == "tiled":
        return paint_tileable(
            style, style_scale=style_scale, layout=texture_layout, config=config, seed=seed, uniqueness=uniqueness
        )
    rng = np.random.default_rng(seed)

    # 1. Texels and their surface points, over every texture of the layout.
    texels = layout_texels(mesh, texture_layout, resolution)
    if not texels.count:
        empty = texels.padded(None, padding)
        return Painting(empty[0], {"charts": 0}, empty)
    triangle, barycentric, points = texels.triangle, texels.barycentric, texels.points

    # 2. Charts, and where each texel lies in its chart's plane, in painting pixels.
    welded = welded_triangles(mesh.points, mesh.triangles)  # split vertices still make neighbours
    charts = assign_charts(mesh.points, welded, chart_directions(config.directions), tolerance=config.chart_tolerance)
    style_density = style.shape[1] / style_scale  # style pixels per world unit
    density = min(style_density, config.style_pixels / style_scale, config.texel_fraction * texels.density)
    painted_style = shrink(style, density / style_density) if density < style_density else style
    block = max(MIN_BLOCK, round(config.block * painted_style.shape[1]))
    block = min(block, *painted_style.shape[:2])
    guard = None
    if config.subject_guard:
        uniqueness = uniqueness if uniqueness is not None else analyse_style_cached(style)
        guard, block = fitted_guard(uniqueness, painted_style.shape[:2], block, min_block=MIN_BLOCK)
    band = config.seam_band * block  # painting pixels
    texel_chart = charts.chart[triangle]
    bases = chart_bases(charts, up_vector(mesh.up_axis))

    # 3. One canvas holding a rectangle per chart, with room around it for its neighbours' band.
    layout = CanvasLayout.build(points, texel_chart, bases, charts.count, density, margin=band + 2)
    guide_values = guide(triangle, barycentric) if guide is not None else None
    # Which triangle and where in it each texel lies is not needed past the guide.
    del triangle, barycentric
    texels.triangle = texels.barycentric = np.zeros(0)
    colour_guide = guide_values is not None and guide_values.ndim == 2 and config.guide_weight > 0
    palette = None  # the brushwork canvas holds brushwork and tone until each texel is snapped
    brushwork = colour_guide and config.brushwork
    # Under the brushwork split, the look is splatted onto the canvas before the quilting, so that
    # the per-texel guide is let go before the canvas is made.
    look = layout.splat(points, texel_chart, guide_values, divisor=guide.look_map.weights) if brushwork else None
    # Past the painting only the guide's lightness is read (its correlation with the result).
    lightness = None
    if guide_values is not None:
        lightness = guide_values[:, 0].copy() if guide_values.ndim == 2 else guide_values
        if brushwork:
            del guide_values
    if brushwork:
        canvas, palette = paint_brushwork(
            painted_style,
            layout,
            guide,
            look,
            block,
            config,
            rng,
            guard,
            uniqueness if guard is not None else None,
        )
        del look
    else:
        canvas = paint_as_painted(
            painted_style, layout, points, texel_chart, guide, guide_values, block, config, rng, guard
        )
        del guide_values

    # 4. Each texel from its own chart's rectangle.
    colors = layout.sample(canvas, points, texel_chart)

    # 5. Chart borders cut where the two paintings agree.
    cuts = 0
    if band > 0 and charts.count > 1:
        cuts = cut_chart_borders(colors, canvas, layout, points, texel_chart, charts, welded, band / density, density)
    # The canvas and the per-texel surface data go before the palette snap and the gutter fill: a
    # 4096^2 texture's surface data is about a gigabyte.
    del points, texel_chart, canvas
    texels.keep_coverage_only()
    if palette is not None:  # every texel becomes the style's own colour nearest to what it reads
        colors = palette.nearest(compose(colors[:, :3], colors[:, 3:] * LAB_UNIT))

    stats = {
        "charts": float(charts.count),
        "density": float(density),
        "style_density": float(style_density),
        "block": float(block),
        "cut_borders": float(cuts),
    }
    if guard is not None:
        stats["guarded_windows"] = float(len(guard.windows))
    if lightness is not None:
        stats["guide_correlation"] = guide_correlation(colors, lightness)
    # 6. Gutters, texture by texture.
    tiles = texels.padded(np.clip(colors, 0.0, 1.0, out=colors), padding)
    return Painting(tiles[0], stats, tiles)


def paint_as_painted(style, layout, points, texel_chart, guide, guide_values, block, config, rng, guard) -> np.ndarray:
    """Step 3 with the style's own pixels: blocks are matched and copied as painted, a content guide
    steering which ones go where (texture transfer)."""
    target_guide = style_guide = tone_target = None
    if guide_values is not None and config.guide_weight > 0:
        if guide_values.ndim == 2:  # colours the style shows from a step back, compared as they are
            style_guide = guide.style_planes(style)
            target_guide = layout.splat(points, texel_chart, guide_values)
            tone_target = guide.tone(target_guide)
        else:  # a luminance: asks for as much dark and light as the style has
            style_guide = luminance(style)
            target_guide = layout.splat(points, texel_chart, match_histogram(guide_values, style_guide))
    quilt_config = QuiltConfig(
        block=block,
        overlap=config.overlap,
        tolerance=config.tolerance,
        feather=config.feather,
        # A luminance guide, matched to the style's histogram, already asks for the style's mix of
        # dark and light; tone balance would fight where it puts them. A colour guide's tones are
        # the scene's: tone balance keeps each object's blocks, on average, at the tone it asks for.
        balance=config.balance if target_guide is None or tone_target is not None else 0.0,
        guide_weight=config.guide_weight if target_guide is not None else 0.0,
        usage=config.usage,
    )
    return quilt(
        style,
        layout.height,
        layout.width,
        quilt_config,
        rng,
        style_guide=style_guide,
        target_guide=target_guide,
        guard=guard,
        tone_target=tone_target,
    )


def paint_brushwork(style, layout, guide, target, block, config, rng, guard, uniqueness):
    """Step 3 with the style split into brushwork and tone (``brushwork.py``): quilting matches and
    copies the brushwork, so any place of the style can serve any object; the object's look (the
    colour guide, CIELAB, splatted on the canvas in units of the look map's weights: ``target``,
    float32, written over) moves the tone under it; each pixel is then the style's own colour
    nearest to the sum (done per texel by the caller: the canvas and the ``Palette`` are returned)."""
    layers = StyleLayers.split_cached(style, block)
    quilt_config = QuiltConfig(
        block=block,
        overlap=config.overlap,
        tolerance=config.tolerance,
        feather=config.feather,
        # How busy the marks are, kept at the style's own mix: without it quiet places, which match
        # a quiet overlap best, would spread.
        balance=config.balance,
        usage=config.usage,
        coverage=config.coverage,
    )
    rare = uniqueness.rarity(*style.shape[:2]) if uniqueness is not None else None
    # The source's own tone travels with its brushwork (weighed lightly in the match, so neighbouring
    # blocks keep one tone); the object's look is added to it (below).
    planes = np.concatenate([layers.brushwork, layers.tone * (TONE_MATCH / LAB_UNIT)], axis=-1)
    work = quilt(
        planes,
        layout.height,
        layout.width,
        quilt_config,
        rng,
        guard=guard,
        balance_plane=layers.energy,
        rare=rare,
    )
    # Each texel's tone is the style's own where its brushwork came from, moved by the object's look:
    # how far its old colour, mapped onto the style's tones and hues, lies from where the scene's
    # median look goes (``look_lightness`` of it in lightness, ``look_tone`` in a*b*). A prop keeps
    # its place among the scene's looks and the pattern of its old texture, and still shows the
    # painting's own changes of light and colour, so its patches stay the painting's.
    shares = np.array([config.look_lightness, config.look_tone, config.look_tone], np.float32)
    # The canvas carries the brushwork and the tone under it; both are read per texel (and cut at
    # chart borders) before they are composed. The tone is written over the quilted one, in place
    # (float32 steps, in the order ``tone * unit + shares * (target - neutral)``, then ``/ LAB_UNIT``).
    tone = work[..., 3:]
    tone *= LAB_UNIT / TONE_MATCH
    own = config.colors == "objects"
    if own:  # the object's own a* and b* (``colours.py``; the look map left them unmapped), not the style's
        tone[..., 1:] = target[..., 1:]
        target[..., 1:] = guide.look_map.neutral()[1:]  # nothing more to add there
    target -= guide.look_map.neutral()
    target *= shares
    tone += target
    del target
    tone /= LAB_UNIT
    return work, (OwnColours(layers.palette) if own else layers.palette)


@dataclass
class LayoutTexels:
    """Step 1: the covered texels of every texture of a layout, in one list (row-major, texture by
    texture), with the surface point each shows."""

    rasters: list  # per texture: its side (``resolution``) and which texels are ``covered``
    triangle: np.ndarray  # (N,) mesh triangle of each texel
    barycentric: np.ndarray  # (N, 2)
    points: np.ndarray  # (N, 3) world
    density: float  # texels per world unit: the coarsest texture's

    @property
    def count(self) -> int:
        return len(self.triangle)

    def keep_coverage_only(self) -> None:
        """Let go of everything but which texels are covered (all ``padded`` needs)."""
        self.triangle = self.barycentric = self.points = np.zeros(0)

    def padded(self, colors: np.ndarray | None, padding: int) -> list[np.ndarray]:
        """Step 6: ``colors`` (N, 3) put back into each texture, gutters padded (``uv_raster.pad_gutters``)."""
        out, start = [], 0
        for raster in self.rasters:
            side = raster.resolution
            rgb = np.zeros((side, side, 3), np.float32)
            covered = raster.covered
            count = int(covered.sum())
            if colors is not None and count:
                rgb[covered] = colors[start : start + count]
            start += count
            out.append(pad_gutters(rgb, covered, padding))
        return out


@dataclass
class _Coverage:
    resolution: int
    covered: np.ndarray


def layout_texels(mesh: MeshData, layout: TextureLayout | None, resolution: int) -> LayoutTexels:
    """The texels of ``layout``'s textures (one ``resolution``^2 texture through ``mesh.uv`` when
    None) and their surface points (``uv_raster``, ``uv_raster.surface_points``)."""
    if layout is None:
        rasters = [rasterize_uv(mesh.uv.corners, resolution)]
        owners = [np.arange(mesh.triangle_count)]
        density = texel_density(mesh, resolution)
    else:
        rasters = [rasterize_uv(layout.tile_corners(mesh, tile), tile.side) for tile in layout.tiles]
        owners = [tile.triangles for tile in layout.tiles]
        density = min(tile.density for tile in layout.tiles)
    triangles, barycentrics, coverage = [], [], []
    for raster, owner in zip(rasters, owners, strict=True):
        covered = raster.covered
        triangles.append(np.asarray(owner, np.int64)[raster.triangle[covered]])
        barycentrics.append(raster.barycentric[covered])
        coverage.append(_Coverage(raster.resolution, covered))  # all that is kept of the raster
    del rasters
    triangle = np.concatenate(triangles)
    barycentric = np.concatenate(barycentrics)
    return LayoutTexels(coverage, triangle, barycentric, surface_points(mesh, triangle, barycentric), density)


def texel_density(mesh: MeshData, resolution: int) -> float:
    """Texels per world unit the UV layout gives the mesh, on average (sqrt of texel area over
    surface area)."""
    p = np.asarray(mesh.points, np.float64)[mesh.triangles]
    area3 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2
    uv = np.asarray(mesh.uv.corners, np.float64) * resolution
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum() / 2
    if area3 <= 0 or area2 <= 0:
        raise MeshError(f"<{mesh.prim_path}>: the mesh or its UV layout has no area; nothing to paint.")
    return float(np.sqrt(area2 / area3))


def chart_bases(charts: Charts, up: np.ndarray) -> np.ndarray:
    """(count, 2, 3): the (u, v) plane basis of every chart's direction."""
    per_direction = np.array([np.stack(chart_basis(d, up)) for d in charts.directions])
    return per_direction[charts.chart_direction()]


@dataclass
class CanvasLayout:
    """Where each chart's rectangle sits on the canvas: painting pixel (row, col) of a point p of
    chart c is (top_c + (t_max_c - p.v * density), left_c + (p.u * density - s_min_c))."""

    density: float
    bases: np.ndarray  # (C, 2, 3)
    s_min: np.ndarray  # (C,) painting pixels
    t_max: np.ndarray  # (C,)
    left: np.ndarray  # (C,) canvas column of each rectangle's left edge
    top: np.ndarray  # (C,)
    size: np.ndarray  # (C, 2) rectangle (width, height) in pixels
    height: int
    width: int

    @classmethod
    def build(cls, points, texel_chart, bases, count, density, *, margin) -> CanvasLayout:
        s_min = np.full(count, np.inf)
        s_max = np.full(count, -np.inf)
        t_min = np.full(count, np.inf)
        t_max = np.full(count, -np.inf)
        st = chart_plane_coordinates(points, bases, texel_chart, density)
        np.minimum.at(s_min, texel_chart, st[:, 0])
        np.maximum.at(s_max, texel_chart, st[:, 0])
        np.minimum.at(t_min, texel_chart, st[:, 1])
        np.maximum.at(t_max, texel_chart, st[:, 1])
        empty = ~np.isfinite(s_min)  # a chart whose triangles cover no texel
        s_min[empty] = s_max[empty] = t_min[empty] = t_max[empty] = 0.0
        s_min, t_max = s_min - margin, t_max + margin
        size = np.ceil(np.stack([s_max + margin - s_min, t_max - (t_min - margin)], axis=1)) + 2
        size[empty] = 0
        left, top, width, height = shelf_layout(size)
        return cls(density, bases, s_min, t_max, left, top, size, height, width)

    def pixel_of(self, points: np.ndarray, chart: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Canvas (row, col), continuous, of points read in ``chart``'s rectangle."""
        st = chart_plane_coordinates(points, self.bases, chart, self.density)
        col = self.left[chart] + (st[:, 0] - self.s_min[chart])
        row = self.top[chart] + (self.t_max[chart] - st[:, 1])
        return row, col

    def sample(self, canvas: np.ndarray, points: np.ndarray, chart: np.ndarray) -> np.ndarray:
        out = np.empty((len(points), canvas.shape[2]), np.float32)
        for start in range(0, len(points), PLANE_CHUNK):  # bounded temporaries on large textures
            stop = start + PLANE_CHUNK
            row, col = self.pixel_of(points[start:stop], chart[start:stop])
            out[start:stop] = sample_bilinear(canvas, row, col)
        return out

    def splat(
        self, points: np.ndarray, chart: np.ndarray, values: np.ndarray, divisor: np.ndarray | None = None
    ) -> np.ndarray:
        """A (height, width) map of per-point values (N,) on the canvas ((height, width, C) of (N, C)
        values, each channel divided by ``divisor``'s first): the mean of the points landing in each
        pixel, the nearest such pixel's value elsewhere. float32, built one channel at a time."""
        from scipy.ndimage import distance_transform_edt

        row, col = self.pixel_of(points, chart)
        r = np.clip(np.round(row).astype(np.int64), 0, self.height - 1)
        c = np.clip(np.round(col).astype(np.int64), 0, self.width - 1)
        del row, col
        flat = r * self.width + c  # one pixel index per point
        del r, c
        size = self.height * self.width
        index = np.int32 if size < 2**31 else np.int64
        known = np.zeros(size, bool)
        known[flat] = True
        # The known pixels numbered in raster order; each point's sum goes to its pixel's number
        # (bincount adds them in the points' order, as a canvas-sized add.at would).
        number = np.cumsum(known, dtype=index)
        number -= 1
        flat = number[flat]
        count = np.bincount(flat)
        # Which known pixel is nearest to each pixel (indices only: the distances are not needed),
        # as that pixel's number.
        rows, cols = distance_transform_edt(
            ~known.reshape(self.height, self.width), return_distances=False, return_indices=True
        )
        del known
        nearest = rows.astype(index, copy=False)
        del rows
        nearest *= self.width
        nearest += cols
        del cols
        nearest = number[nearest.reshape(-1)]
        del number
        values = np.asarray(values)
        channels = values.reshape(len(values), -1)
        out = np.empty((self.height, self.width, channels.shape[1]), np.float32)
        for k in range(channels.shape[1]):  # one channel at a time
            plane = np.asarray(channels[:, k], np.float64)
            if divisor is not None:
                plane = plane / divisor[k]
            mean = np.bincount(flat, plane, minlength=len(count))
            del plane
            mean /= count
            out[..., k] = mean.astype(np.float32)[nearest].reshape(self.height, self.width)
        return out if values.ndim == 2 else out[..., 0]


def plane_coordinates(points: np.ndarray, bases: np.ndarray, density: float) -> np.ndarray:
    """(N, 2) painting pixels (s right, t up) of points in per-point plane bases (N, 2, 3)."""
    return np.einsum("nd,nkd->nk", points, bases) * density


#: Texels whose chart bases are gathered (and whose canvas pixels are read) at once: a 4096^2
#: texture's (N, 2, 3) float64 bases would take 800 MB in one piece.
PLANE_CHUNK = 1 << 18


def chart_plane_coordinates(points: np.ndarray, bases: np.ndarray, chart: np.ndarray, density: float) -> np.ndarray:
    """``plane_coordinates`` of points in their charts' bases (``bases`` (C, 2, 3), ``chart`` (N,)),
    a bounded number of points at a time."""
    out = np.empty((len(points), 2))
    for start in range(0, len(points), PLANE_CHUNK):
        stop = start + PLANE_CHUNK
        out[start:stop] = plane_coordinates(points[start:stop], bases[chart[start:stop]], density)
    return out


def shelf_layout(size: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Rectangles (C, 2) (width, height) placed on shelves, tallest first, in a canvas about as wide
    as it is tall: (left, top, width, height)."""
    count = len(size)
    left = np.zeros(count)
    top = np.zeros(count)
    width = int(max(np.sqrt((size[:, 0] * size[:, 1]).sum()) * 1.1, size[:, 0].max(), 1))
    x = y = shelf = 0.0
    for i in np.argsort(-size[:, 1], kind="stable"):
        w, h = size[i]
        if w == 0:
            continue
        if x + w > width and x > 0:
            x, y, shelf = 0.0, y + shelf, 0.0
        left[i], top[i] = x, y
        x += w
        shelf = max(shelf, h)
    return left, top, width, int(max(y + shelf, 1))


def cut_chart_borders(colors, canvas, layout, points, texel_chart, charts, triangles, radius, density) -> int:
    """Step 5: for every pair of charts that share an edge, the band within ``radius`` (world units)
    of their border takes, by a graph cut, one of the two charts' paintings. ``colors`` is updated
    in place; returns how many borders were cut.

    The cut runs on cells of one painting pixel (texels grouped by chart and by the cube of side
    1 / density their point lies in), not on texels: the paintings hold no detail finer than that,
    and the cost then follows the style's scale instead of the texture's resolution."""
    from scipy.spatial import cKDTree

    cells = BorderCells.build(points, texel_chart, density)
    boxes = _Boxes(cells.position, radius)
    a, b = neighbouring_charts(triangles, charts)
    neighbours = 1.5 / density  # cells sharing a face or an edge
    cuts = 0
    for ca, cb in zip(a.tolist(), b.tolist(), strict=True):
        ia, ib = cells.of_chart(ca), cells.of_chart(cb)
        if len(ia) == 0 or len(ib) == 0:
            continue
        # Only cells in or beside a box of side ``radius`` that holds a cell of the other chart can
        # be in the band: the nearest-neighbour search runs on those alone (the same distances, for
        # a fraction of the cells).
        ia, ib = boxes.near(ia, ib), boxes.near(ib, ia)
        if len(ia) == 0 or len(ib) == 0:
            continue
        da, _ = cKDTree(cells.position[ib]).query(cells.position[ia], distance_upper_bound=radius)
        db, _ = cKDTree(cells.position[ia]).query(cells.position[ib], distance_upper_bound=radius)
        near_a, near_b = np.isfinite(da), np.isfinite(db)
        if not near_a.any() or not near_b.any():
            continue
        band = np.concatenate([ia[near_a], ib[near_b]])
        own_a = np.concatenate([np.ones(int(near_a.sum()), bool), np.zeros(int(near_b.sum()), bool)])
        outer = np.concatenate([da[near_a], db[near_b]]) > 0.6 * radius  # the band's far edges stay
        where = cells.position[band]
        color_a = layout.sample(canvas, where, np.full(len(band), ca))
        color_b = layout.sample(canvas, where, np.full(len(band), cb))
        take_a = cut_between(
            where, color_a, color_b, tied_a=own_a & outer, tied_b=~own_a & outer, radius=neighbours, own_a=own_a
        )
        cells.painted_by[band] = np.where(take_a, ca, cb)
        cuts += 1
    # Texels whose cell went to the other chart read that chart's painting.
    chosen = cells.painted_by[cells.of_texel]
    moved = np.flatnonzero(chosen != texel_chart)
    if len(moved):
        colors[moved] = layout.sample(canvas, points[moved], chosen[moved])
    return cuts


class _Boxes:
    """Cells binned into cubes of side ``radius``: a cell within ``radius`` of another lies in the
    same cube or one of the 26 around it."""

    OFFSETS = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1).reshape(-1, 3)

    def __init__(self, position: np.ndarray, radius: float) -> None:
        # One axis at a time: a (K, 3) integer copy of a large texture's cells is 100 MB.
        axes = [np.floor(position[:, d] / radius).astype(np.int64) for d in range(3)]
        self.low = np.array([a.min() for a in axes]) - 1
        self.span = np.array([a.max() for a in axes]) - self.low + 2
        key = axes[0] - self.low[0]
        for d in (1, 2):
            key *= self.span[d]
            key += axes[d] - self.low[d]
        self.key = key

    def _key(self, cube: np.ndarray) -> np.ndarray:
        c = cube - self.low
        return (c[..., 0] * self.span[1] + c[..., 1]) * self.span[2] + c[..., 2]

    def near(self, index: np.ndarray, other: np.ndarray) -> np.ndarray:
        """The cells of ``index`` (in their order) in or beside a cube holding a cell of ``other``:
        every one within ``radius`` of one of them among them."""
        theirs = np.unique(self.key[other])
        c = theirs[:, None]
        cube = np.stack([c // (self.span[1] * self.span[2]), c // self.span[2] % self.span[1], c % self.span[2]], -1)
        around = np.unique(self._key(cube + self.OFFSETS[None] + self.low))
        return index[np.isin(self.key[index], around, assume_unique=False)]


@dataclass
class BorderCells:
    """Texels grouped into cells: one per chart and cube of side 1 / density."""

    position: np.ndarray  # (K, 3) mean point of the cell's texels
    chart: np.ndarray  # (K,) the chart the cell's texels belong to
    painted_by: np.ndarray  # (K,) the chart whose painting the cell shows (its own, until cut)
    of_texel: np.ndarray  # (N,) cell of each texel
    order: np.ndarray  # cells sorted by chart, for ``of_chart``
    starts: np.ndarray

    @classmethod
    def build(cls, points, texel_chart, density) -> BorderCells:
        # One integer per (chart, cube): a 1-D unique is many times faster than a row-wise one. Built
        # one axis at a time: an (N, 3) copy of a large texture's points is 100 MB or more.
        keys = np.asarray(texel_chart, np.int64)
        for d in range(3):
            cube = np.floor(points[:, d] * density).astype(np.int64)
            cube -= cube.min()
            keys = keys * (int(cube.max()) + 1)
            keys += cube
            del cube
        _, of_texel, counts = np.unique(keys, return_inverse=True, return_counts=True)
        del keys
        of_texel = of_texel.reshape(-1)
        k = len(counts)
        position = np.stack([np.bincount(of_texel, points[:, d], minlength=k) for d in range(3)], axis=1)
        position /= counts[:, None]
        chart = np.zeros(k, np.int64)
        chart[of_texel] = texel_chart
        order = np.argsort(chart, kind="stable")
        starts = np.searchsorted(chart[order], np.arange(int(chart.max()) + 2))
        return cls(position, chart, chart.copy(), of_texel, order, starts)

    def of_chart(self, c: int) -> np.ndarray:
        if c + 1 >= len(self.starts):
            return np.zeros(0, np.int64)
        return self.order[self.starts[c] : self.starts[c + 1]]


def neighbouring_charts(triangles: np.ndarray, charts: Charts) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a < b) of charts that share at least one triangle edge, each pair once."""
    ta, tb = triangle_neighbours(triangles)
    ca, cb = charts.chart[ta], charts.chart[tb]
    differ = ca != cb
    pairs = np.unique(np.sort(np.stack([ca[differ], cb[differ]], axis=1), axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def match_histogram(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``values`` remapped so that their distribution is ``reference``'s (rank for rank): a guide
    then asks for as much dark and light as the style has, only in other places."""
    values = np.asarray(values, np.float64)
    order = np.argsort(values, kind="stable")
    quantiles = np.sort(np.asarray(reference, np.float64).ravel())
    ranks = np.empty(len(values))
    ranks[order] = (np.arange(len(values)) + 0.5) / len(values)
    return np.interp(ranks, (np.arange(len(quantiles)) + 0.5) / len(quantiles), quantiles)


def guide_correlation(colors: np.ndarray, guide_values: np.ndarray) -> float:
    """Pearson correlation of the painting's luminance with the guide, over texels (0 if flat)."""
    lum = luminance(colors)
    g = np.asarray(guide_values, np.float64)
    if lum.std() < 1e-9 or g.std() < 1e-9:
        return 0.0
    return float(np.corrcoef(lum, g)[0, 1])
