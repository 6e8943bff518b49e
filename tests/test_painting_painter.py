"""The painter: one world scale, upright unmirrored marks, style colours only, seamless, seeded."""

from __future__ import annotations

import numpy as np
import pytest
from _meshes import mesh_from, unit_quad, uv_sphere

from styletex_usd.bake import sample_texture
from styletex_usd.colour import luminance
from styletex_usd.painting.painter import PainterConfig, match_histogram, paint_texture, texel_density


def stripes(size=96, period=12, width=3, angle_deg=0.0):
    """Dark lines on white: period and width in pixels, lines running at angle_deg from the
    horizontal (counter-clockwise, image y up)."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
    a = np.radians(angle_deg)
    across = -xx * np.sin(a) + (size - yy) * np.cos(a)  # distance across the lines (y up)
    dark = (across % period) < width
    img = np.ones((size, size, 3), np.float32)
    img[dark] = 0.05
    return img


def scaled_quad(side: float) -> object:
    """A square of ``side`` world units facing +Z (Y up), UVs 0..1 over it."""
    mesh = unit_quad()
    mesh.points = mesh.points * (side / 2.0)
    return mesh


def dominant_period(texture: np.ndarray) -> float:
    """The period, in texels, of the lines down the texture's columns: the first peak of the
    columns' mean autocorrelation (phase-free, so a block copied from elsewhere does not matter)."""
    lum = luminance(texture)
    x = lum - lum.mean(axis=0, keepdims=True)
    n = x.shape[0]
    spectrum = np.fft.rfft(x, 2 * n, axis=0)
    ac = np.fft.irfft(np.abs(spectrum) ** 2, axis=0)[:n].mean(axis=1)
    first_negative = int(np.argmax(ac < 0))
    lag = first_negative + int(np.argmax(ac[first_negative : n // 2]))
    # Parabolic refinement of the peak.
    y0, y1, y2 = ac[lag - 1], ac[lag], ac[lag + 1]
    return lag + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)


@pytest.mark.parametrize("side", [1.0, 2.0, 4.0])
def test_marks_have_one_world_size_whatever_the_object_size(side):
    # Horizontal lines 12 px apart in a 96 px style that covers 1 world unit: a line every 0.125
    # units on every object, however large, though the texel density differs fourfold.
    style = stripes(period=12)
    mesh = scaled_quad(side)
    painting = paint_texture(
        mesh, style, style_scale=1.0, resolution=256, padding=2, config=PainterConfig(block=0.5), seed=0
    )
    texels_per_unit = texel_density(mesh, 256)
    period_world = dominant_period(painting.rgb) / texels_per_unit
    assert period_world == pytest.approx(0.125, rel=0.08)


def test_style_scale_sets_the_world_width_of_the_style():
    style = stripes(period=12)
    mesh = scaled_quad(2.0)
    periods = []
    for scale in (0.5, 1.0):
        painting = paint_texture(
            mesh, style, style_scale=scale, resolution=256, padding=2, config=PainterConfig(block=0.5), seed=0
        )
        periods.append(dominant_period(painting.rgb) / texel_density(mesh, 256))
    assert periods[1] / periods[0] == pytest.approx(2.0, rel=0.1)


def orientation_deg(texture: np.ndarray) -> float:
    """Dominant direction of the lines in a texture (degrees from horizontal, counter-clockwise
    with image y up), from the structure tensor."""
    lum = luminance(texture)
    gy, gx = np.gradient(lum)
    gy = -gy  # image rows grow downwards; y up
    jxx, jyy, jxy = (gx * gx).mean(), (gy * gy).mean(), (gx * gy).mean()
    gradient_angle = 0.5 * np.degrees(np.arctan2(2 * jxy, jxx - jyy))
    return (gradient_angle + 90.0 + 90.0) % 180.0 - 90.0  # lines run across the gradient


@pytest.mark.parametrize("angle", [30.0, -30.0])
def test_marks_keep_their_direction_upright_and_unmirrored(angle):
    # A quad facing +Z with st = (x, y): its texture is seen exactly as laid out, so a line at +30
    # degrees in the style must stay at +30 (a mirror would give -30, a transposition 60).
    style = stripes(size=128, period=16, width=4, angle_deg=angle)
    painting = paint_texture(
        scaled_quad(2.0), style, style_scale=1.0, resolution=256, padding=2, config=PainterConfig(block=0.5), seed=1
    )
    assert orientation_deg(painting.rgb) == pytest.approx(angle, abs=6.0)


def test_colors_are_the_styles_own():
    # A two-colour style painted at its own density: texels are those two colours, up to the thin
    # blends of bilinear reads and feathered cuts, never a third hue.
    style = stripes(period=12, width=4)
    style[..., 0] = np.where(style[..., 0] > 0.5, 0.9, 0.1)  # white -> pinkish, dark -> teal-ish
    painting = paint_texture(
        scaled_quad(1.0), style, style_scale=1.0, resolution=96, padding=2, config=PainterConfig(block=0.5), seed=2
    )
    colors = painting.rgb.reshape(-1, 3)
    palette = np.unique(style.reshape(-1, 3), axis=0)
    nearest = np.min(np.linalg.norm(colors[:, None, :] - palette[None, :, :], axis=2), axis=1)
    assert (nearest < 0.05).mean() > 0.8
    # Whatever blends there are lie between the two style colours (on the segment joining them).
    p, q = palette
    t = np.clip(((colors - p) @ (q - p)) / ((q - p) @ (q - p)), 0, 1)
    off_segment = np.linalg.norm(colors - (p + t[:, None] * (q - p)), axis=1)
    assert off_segment.max() < 0.02


def seam_pairs(mesh):
    """For every edge of the welded mesh shared by two triangles with different UVs there, the two
    sides' st at the edge midpoint."""
    from styletex_usd.painting.charts import welded_triangles

    tris = welded_triangles(mesh.points, mesh.triangles)
    uv = mesh.uv.corners
    sides = {}
    for t, tri in enumerate(tris):
        for k in range(3):
            i, j = int(tri[k]), int(tri[(k + 1) % 3])
            key = (min(i, j), max(i, j))
            mid = (uv[t, k] + uv[t, (k + 1) % 3]) / 2
            sides.setdefault(key, []).append(mid)
    out = [(s[0], s[1]) for s in sides.values() if len(s) == 2 and np.abs(s[0] - s[1]).max() > 1e-4]
    return np.array([a for a, _ in out]), np.array([b for _, b in out])


def test_uv_seams_show_one_colour_on_both_sides():
    # An xatlas-unwrapped sphere: each side of a UV island border reads the same surface point, so
    # the painting (a function of the point) agrees across it; the style pasted through the same
    # UVs does not.
    from pathlib import Path

    from styletex_usd.io.images import read_image_rgb

    ink = Path(__file__).resolve().parents[1] / "examples" / "styles" / "ink.png"
    style = read_image_rgb(ink, max_side=256)
    mesh = uv_sphere(16, 32, with_uv=True)
    painting = paint_texture(mesh, style, style_scale=1.0, resolution=256, padding=4, config=PainterConfig(), seed=3)
    a, b = seam_pairs(mesh)
    assert len(a) > 20
    painted = np.abs(sample_texture(painting.rgb, a) - sample_texture(painting.rgb, b)).mean()
    pasted_style = np.ascontiguousarray(style[:256, :256])
    pasted = np.abs(sample_texture(pasted_style, a) - sample_texture(pasted_style, b)).mean()
    assert painted < 0.35 * pasted


def chart_border_jump(mesh, painting_rgb, charts_of_texel, points):
    """Mean colour difference between 3-D neighbours across chart borders, over that inside charts."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(0.02, output_type="ndarray")
    colors = painting_rgb
    diff = np.abs(colors[pairs[:, 0]] - colors[pairs[:, 1]]).sum(axis=1)
    across = charts_of_texel[pairs[:, 0]] != charts_of_texel[pairs[:, 1]]
    return diff[across].mean() / diff[~across].mean()


def test_chart_borders_are_cut_where_the_paintings_agree():
    # The same sphere with and without the border cut: with it, colours change across chart borders
    # about as much as inside charts; without it, each border is a line where two paintings collide.
    from styletex_usd.painting.charts import assign_charts, chart_directions, welded_triangles
    from styletex_usd.uv_raster import rasterize_uv, surface_samples

    style = stripes(size=96, period=10, width=3, angle_deg=20)
    mesh = uv_sphere(24, 48, with_uv=True)
    raster = rasterize_uv(mesh.uv.corners, 256)
    points, _ = surface_samples(mesh, raster)
    charts = assign_charts(mesh.points, welded_triangles(mesh.points, mesh.triangles), chart_directions(14))
    texel_chart = charts.chart[raster.triangle[raster.covered]]
    jumps = {}
    for band in (0.0, 0.25):
        painting = paint_texture(
            mesh, style, style_scale=1.0, resolution=256, padding=2, config=PainterConfig(seam_band=band), seed=4
        )
        jumps[band] = chart_border_jump(mesh, painting.rgb[raster.covered], texel_chart, points)
    assert jumps[0.0] > 1.3
    assert jumps[0.25] < 0.8 * jumps[0.0]


def test_same_seed_same_bytes_other_seed_other_painting():
    style = stripes(size=64, period=8, angle_deg=15)
    mesh = uv_sphere(12, 24, with_uv=True)

    def run(seed):
        return paint_texture(
            mesh, style, style_scale=1.0, resolution=128, padding=2, config=PainterConfig(), seed=seed
        )

    first, again, other = run(5).rgb, run(5).rgb, run(6).rgb
    assert first.tobytes() == again.tobytes()
    assert not np.array_equal(first, other)


def test_content_guide_steers_dark_and_light_marks():
    # A guide that is dark on the left half of a quad and light on the right: with a weight, the
    # painting's luminance follows it; without, it does not.
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(0)
    blobs = gaussian_filter(rng.normal(size=(96, 96)), 6, mode="wrap")
    style = np.repeat(((blobs > 0) * 0.9 + 0.05)[..., None], 3, axis=2).astype(np.float32)  # dark and light blobs
    mesh = scaled_quad(2.0)

    def guide(triangle, barycentric):
        b = np.asarray(barycentric, np.float64)
        w = np.stack([1 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]], axis=1)
        x = np.einsum("nk,nk->n", w, mesh.points[mesh.triangles[triangle]][:, :, 0])
        return (x > 0).astype(np.float64)

    correlations = {}
    for weight in (0.0, 2.0):
        config = PainterConfig(block=0.15, guide_weight=weight)
        painting = paint_texture(
            mesh, style, style_scale=1.0, resolution=128, padding=2, config=config, seed=0, guide=guide
        )
        correlations[weight] = painting.stats["guide_correlation"]
    print(correlations)
    assert abs(correlations[0.0]) < 0.2
    assert correlations[2.0] > 0.5


def test_histogram_matching_gives_the_reference_distribution():
    values = np.linspace(0, 1, 1000) ** 3
    reference = np.random.default_rng(1).uniform(0.2, 0.6, 5000)
    out = match_histogram(values, reference)
    assert np.all(np.diff(out) >= 0)  # order kept
    assert np.quantile(out, [0.1, 0.5, 0.9]) == pytest.approx(np.quantile(reference, [0.1, 0.5, 0.9]), abs=0.02)


def test_bad_inputs_are_refused():
    style = stripes()
    with pytest.raises(ValueError, match="style_scale"):
        paint_texture(scaled_quad(1), style, style_scale=0.0, resolution=32, padding=1, config=PainterConfig(), seed=0)
    with pytest.raises(ValueError, match="block"):
        PainterConfig(block=0.0)
    with pytest.raises(ValueError, match="content_guide"):
        PainterConfig(content_guide="normals")
    flat = mesh_from([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], uv_corners=[[[0, 0], [1, 0], [1, 1]]])
    from styletex_usd.errors import MeshError

    with pytest.raises(MeshError, match="no area"):
        paint_texture(flat, style, style_scale=1.0, resolution=32, padding=1, config=PainterConfig(), seed=0)
