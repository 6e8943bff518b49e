"""One texel density across the scene: the measure against counted texels, power-of-two sizing
between the bounds, the default density that keeps the preset's texel budget, and every layout a
mesh can get (authored, repacked, xatlas, UDIM tiles, tile units on a huge surface)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from _meshes import unit_quad, uv_sphere
from _paths import EXAMPLES_DIR
from _texel_scenes import fence_tiles, write_ground_scene, write_udim_scene

from styletex_usd.config import BakeConfig, load_preset
from styletex_usd.datatypes import UVSet
from styletex_usd.geometry.clean import clean_mesh
from styletex_usd.geometry.texel_density import (
    TexelEstimate,
    choose_texel_density,
    layout_density,
    power_of_two_at_least,
    scene_density,
    scene_texels,
    size_texture,
    triangle_uv_areas,
    triangle_world_areas,
)
from styletex_usd.geometry.texture_layout import plan_texture
from styletex_usd.geometry.tiled_uv import world_tile_uvs
from styletex_usd.geometry.uv_unwrap import ensure_uvs, repack_uvs, uv_problem
from styletex_usd.uv_coverage import coverage_counts

MARKET = EXAMPLES_DIR / "scenes" / "market" / "market.usda"


def scan(path: Path):
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.stage_io import open_stage

    objects = scan_stage(open_stage(path), include=[], exclude=[], uv_name=None, time=None).objects
    return {m.prim_path: clean_mesh(m) for m in objects}


def density_of(objects, bake: BakeConfig, *, tileable: bool, tile_world: float = 1.0):
    return choose_texel_density(
        list(objects),
        given=None,
        resolution=bake.resolution,
        min_resolution=bake.min_resolution,
        max_resolution=bake.max_resolution,
        repack=bake.uv_repack,
        repack_below=bake.repack_below,
        tileable=tileable,
        tile_world=tile_world,
    )


def test_the_density_measure_is_the_texel_count_a_raster_finds():
    sphere = ensure_uvs(uv_sphere(rings=16, segments=32, radius=0.7))
    side = 256
    counted = int((coverage_counts(sphere.uv.corners, side) > 0).sum())  # texel centres on the layout
    area = float(triangle_world_areas(sphere).sum())
    expected = math.sqrt(counted / area)
    measured = layout_density(side, float(triangle_uv_areas(sphere.uv.corners).sum()), area)
    assert measured == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize(
    "need, lo, hi, side, capped",
    [(100.0, 64, 4096, 128, None), (128.0, 64, 4096, 128, None), (128.0001, 64, 4096, 256, None)]
    + [(10.0, 64, 4096, 64, "min"), (5000.0, 64, 4096, 4096, "max"), (64.0, 64, 64, 64, None)],
)
def test_each_texture_is_the_power_of_two_that_reaches_the_density_within_the_bounds(need, lo, hi, side, capped):
    sized = size_texture(need, 1.0, 1.0, lo, hi)  # a unit surface through the whole square
    assert (sized.side, sized.capped) == (side, capped)
    assert sized.density == pytest.approx(side)
    if capped is None:
        assert need <= sized.density < 2 * need  # reached, by less than one power of two too many
    assert power_of_two_at_least(1.0) == 1 and power_of_two_at_least(1025) == 2048


def test_the_default_density_is_the_one_whose_textures_hold_the_budget_nearest():
    rng = np.random.default_rng(4)
    estimates = [
        TexelEstimate(((float(area), float(fill)),))
        for area, fill in zip(rng.lognormal(2.0, 1.5, 40), rng.uniform(0.05, 0.9, 40), strict=True)
    ]
    lo, hi, budget = 32, 4096, 40 * 512.0**2
    chosen = scene_density(estimates, budget, lo, hi, 1.0)

    def gap(density: float) -> float:
        return abs(math.log(sum(e.texels(density, lo, hi, 1.0) for e in estimates) / budget))

    grid = np.geomspace(chosen / 8, chosen * 8, 4001)
    assert gap(chosen) <= min(gap(d) for d in grid) + 1e-9  # no density on a fine grid does better
    assert gap(chosen) < math.log(1.5)


def test_the_scene_total_is_each_estimates_own_count_summed():
    """``scene_texels`` (one numpy pass) against ``TexelEstimate.texels`` summed in Python, at every
    breakpoint and just either side of it, over authored, repacked, repeating and UDIM estimates and
    copies of one estimate."""
    rng = np.random.default_rng(9)
    for trial in range(40):
        estimates = []
        for _ in range(int(rng.integers(1, 30))):
            area, fill = float(rng.lognormal(1.0, 2.0)), float(rng.choice([rng.uniform(1e-4, 1.0), 0.5, 0.25]))
            kind = trial % 4 if rng.uniform() < 0.5 else int(rng.integers(0, 4))
            if kind == 0:
                parts = tuple((float(rng.lognormal(1.0, 2.0)), float(rng.uniform(0.01, 1))) for _ in range(3))
                estimates.append(TexelEstimate(parts, udim=True))
            else:
                estimates.append(TexelEstimate(((area, fill),), 0.55 if kind > 1 else None, kind == 3))
        estimates += estimates[: int(rng.integers(0, 4))]  # copies
        lo, hi = [(32, 4096), (64, 1024), (16, 8192)][trial % 3]
        tile_world = [1.0, 88.0, 3.3][trial % 3]
        points = sorted({d for e in estimates for d in e.breakpoints(lo, hi, tile_world)})
        densities = points + [d * (1 + 1e-9) for d in points] + [d * (1 - 1e-10) for d in points]
        expected = [sum(e.texels(d, lo, hi, tile_world) for e in estimates) for d in densities]
        assert scene_texels(estimates, densities, lo, hi, tile_world) == expected


@pytest.mark.parametrize("preset", ["default", "preview"])
def test_the_example_scene_gets_one_density_at_about_todays_cost(preset):
    bake = load_preset(preset).bake
    meshes = scan(MARKET)
    chosen = density_of(meshes.values(), bake, tileable=True, tile_world=88.0)
    assert "shared out by area" in chosen.source and chosen.per_metre == pytest.approx(chosen.value * 100)
    layouts = {p: plan_texture(m, chosen.value, bake, tileable=True, tile_world=88.0) for p, m in meshes.items()}
    achieved = {p: layout.density for p, (_, layout) in layouts.items()}
    assert max(achieved.values()) / min(achieved.values()) <= 2.0
    counter = "/Market/Counter/Counter"
    assert achieved[counter] >= 0.7 * float(np.median(list(achieved.values())))
    total = sum(layout.texels for _, layout in layouts.values())
    assert abs(total / (len(meshes) * bake.resolution**2) - 1.0) <= 0.2
    # The counter's authored UVs use 8 % of their square: packed anew, into a new set.
    mesh, layout = layouts[counter]
    assert layout.uv == "repacked" and mesh.uv.source == "repacked:st"
    assert all(layouts[p][1].uv != "repacked" for p in meshes if p != counter)
    # Today's fixed size through the same layouts: the spread the density removes.
    before = {
        p: layout_density(bake.resolution, float(triangle_uv_areas(ensure_uvs(m).uv.corners).sum()), 1.0)
        / math.sqrt(float(triangle_world_areas(m).sum()))
        for p, m in meshes.items()
    }
    assert max(before.values()) / min(before.values()) > 20


def islands(corners: np.ndarray) -> list[np.ndarray]:
    """Triangles grouped by UV connectivity (a shared st corner)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    st = np.asarray(corners, np.float32).reshape(-1, 2)
    _, vertex = np.unique(st, axis=0, return_inverse=True)
    vertex = vertex.reshape(-1, 3)
    rows = np.repeat(np.arange(len(vertex)), 3)
    graph = coo_matrix((np.ones(rows.size), (rows, vertex.ravel() + len(vertex))))
    size = len(vertex) + int(vertex.max()) + 1
    graph.resize((size, size))
    _, label = connected_components(graph, directed=False)
    tri = label[: len(vertex)]
    return [np.flatnonzero(tri == k) for k in np.unique(tri)]


def test_repacking_moves_whole_islands_without_bending_them():
    counter = scan(MARKET)["/Market/Counter/Counter"]
    packed = repack_uvs(counter)
    assert packed.uv.source == "repacked:st" and counter.uv.source == "existing:st"  # the input is untouched
    before, after = np.asarray(counter.uv.corners, np.float64), np.asarray(packed.uv.corners, np.float64)
    fill_before, fill_after = triangle_uv_areas(before).sum(), triangle_uv_areas(after).sum()
    assert fill_after > 5 * fill_before and fill_after <= 1.0
    assert after.min() >= 0.0 and after.max() <= 1.0
    found = islands(before)
    assert len(found) > 10
    for island in found:
        a, b = before[island].reshape(-1, 2), after[island].reshape(-1, 2)
        design = np.hstack([a, np.ones((len(a), 1))])
        fit, *_ = np.linalg.lstsq(design, b, rcond=None)
        assert np.abs(design @ fit - b).max() < 2e-3  # one affine placement per island: the cut kept
        if np.ptp(a, axis=0).min() > 0.02:  # (xatlas rounds a sliver's width up to whole texels)
            singular = np.linalg.svd(fit[:2], compute_uv=False)
            assert singular[0] / singular[1] < 1.03  # turned (or flipped) and scaled, not stretched
    assert uv_problem(packed) is None


def test_uv_repack_never_and_always():
    meshes = scan(MARKET)
    counter, barrel = meshes["/Market/Counter/Counter"], meshes["/Market/Barrel/Barrel"]
    auto = load_preset("default").bake
    _, kept = plan_texture(counter, 6.0, dataclasses.replace(auto, uv_repack="never"), tileable=True, tile_world=88)
    assert kept.uv == "authored" and kept.tiles[0].side == 4096  # the 8 % layout needs 3,700 texels a side
    _, repacked = plan_texture(counter, 6.0, auto, tileable=True, tile_world=88)
    assert repacked.uv == "repacked" and repacked.tiles[0].side == 2048
    _, always = plan_texture(barrel, 6.0, dataclasses.replace(auto, uv_repack="always"), tileable=True, tile_world=88)
    assert always.uv == "repacked"
    _, plain = plan_texture(barrel, 6.0, auto, tileable=True, tile_world=88)
    assert plain.uv == "authored"  # 74 % of its square: nothing to gain


def test_a_udim_set_is_kept_and_sized_tile_by_tile(tmp_path):
    meshes = scan(write_udim_scene(tmp_path / "udim.usda"))
    fence = meshes["/World/Fence"]
    assert uv_problem(fence) is None  # not "repeating" UVs
    bake = load_preset("preview").bake
    mesh, layout = plan_texture(fence, 200.0, bake, tileable=True, tile_world=2.0)
    assert mesh.uv.source == "existing:st" and layout.kind == "udim"
    assert [t.number for t in layout.tiles] == fence_tiles()
    assert sorted(np.concatenate([t.triangles for t in layout.tiles]).tolist()) == list(range(fence.triangle_count))
    for tile in layout.tiles:
        local = layout.tile_corners(mesh, tile)
        assert local.min() >= -1e-6 and local.max() <= 1 + 1e-6
        uv, world = float(triangle_uv_areas(local).sum()), float(triangle_world_areas(mesh)[tile.triangles].sum())
        assert tile.side == power_of_two_at_least(200.0 * math.sqrt(world / uv))
        assert 200.0 <= tile.density < 400.0
    summary = layout.describe()
    assert summary["layout"] == "udim" and sorted(summary["tiles"]) == [str(t) for t in fence_tiles()]


def test_uvs_crossing_tiles_or_overlapping_inside_one_are_still_replaced(tmp_path):
    fence = scan(write_udim_scene(tmp_path / "udim.usda"))["/World/Fence"]
    corners = np.array(fence.uv.corners)
    crossing = corners.copy()
    crossing[0, 0] = crossing[0, 1] + np.array([1.5, 0.0], np.float32)  # one triangle over two tiles
    assert "repeating" in uv_problem(dataclasses.replace(fence, uv=dataclasses.replace(fence.uv, corners=crossing)))
    stacked = corners.copy()
    first = np.flatnonzero(np.floor(corners.mean(axis=1))[:, 0] == 1)  # tile 1002 onto tile 1001
    stacked[first] -= np.array([1.0, 0.0], np.float32)
    problem = uv_problem(dataclasses.replace(fence, uv=dataclasses.replace(fence.uv, corners=stacked)))
    assert problem is not None and "UDIM tile 1001" in problem


def test_a_huge_surface_gets_uvs_in_tile_units_or_is_capped_with_a_warning(tmp_path):
    meshes = scan(write_ground_scene(tmp_path / "ground.usda"))
    ground = meshes["/World/Ground"]
    bake = load_preset("preview").bake
    chosen = density_of(meshes.values(), bake, tileable=True, tile_world=2.1)
    mesh, layout = plan_texture(ground, chosen.value, bake, tileable=True, tile_world=2.1)
    assert layout.kind == "tiled" and mesh.uv.source == "tiled" and layout.tile_world == 2.1
    assert layout.tiles[0].side == power_of_two_at_least(chosen.value * 2.1)
    span = mesh.uv.corners.reshape(-1, 2).max(axis=0) - mesh.uv.corners.reshape(-1, 2).min(axis=0)
    assert span == pytest.approx([100 / 2.1, 100 / 2.1], rel=1e-4)  # one st unit = one repeat of 2.1 units
    # A guidance that cannot paint a tileable texture keeps the authored UVs, capped and warned about.
    kept, capped = plan_texture(ground, chosen.value, bake, tileable=False, tile_world=2.1)
    assert capped.kind == "single" and capped.tiles[0].capped == "max" and capped.tiles[0].side == bake.max_resolution
    assert kept.uv.source == "existing:st" and any("capped at max_resolution" in w for w in kept.warnings)
    # A tiny prop gets the smallest texture, more than the density asks.
    crate = meshes["/World/Crate"]
    _, tiny = plan_texture(crate, 1.0, bake, tileable=True, tile_world=2.1)
    assert tiny.tiles[0].side == bake.min_resolution and tiny.tiles[0].capped == "min"


def test_tile_units_are_upright_unmirrored_world_lengths():
    quad = unit_quad()  # facing +Z in a Y-up stage
    quad = dataclasses.replace(quad, points=np.asarray(quad.points) * 3.0)
    st = world_tile_uvs(quad, tile_world=1.5).astype(np.float64)
    points = np.asarray(quad.points, np.float64)[np.asarray(quad.triangles)]
    # s grows with +X and t with +Y (seen from the front), and one st unit is 1.5 scene units.
    ds, dp = st[:, 1] - st[:, 0], points[:, 1] - points[:, 0]
    np.testing.assert_allclose(ds, dp[:, :2] / 1.5, atol=1e-6)
    flat = dataclasses.replace(quad, uv=UVSet("st", "faceVarying", st.astype(np.float32), "tiled"))
    assert float(triangle_uv_areas(flat.uv.corners).sum()) == pytest.approx(16.0)  # (6 / 1.5)^2 repeats


def test_the_scene_total_by_steps_is_the_total_everywhere():
    """``scene_texels`` sizes each part only near the densities where its size can step: the same
    totals as sizing every part at every density, and as ``TexelEstimate.texels`` summed, at
    densities on, just off and near the edge of those windows, and random ones; parts with next to no UV
    area, UDIM tiles without surface, repeating and repacked parts, copies."""
    from styletex_usd.geometry import texel_density

    rng = np.random.default_rng(17)
    for trial in range(60):
        estimates = []
        for _ in range(int(rng.integers(1, 25))):
            area = float(rng.choice([rng.lognormal(1.0, 2.5), 4.0, 0.25]))
            fill = float(rng.choice([rng.uniform(1e-4, 1.0), 0.5, 0.25, 1e-9]))
            kind = int(rng.integers(0, 4))
            if kind == 0:
                parts = tuple(
                    (float(rng.choice([rng.lognormal(), 0.0])), float(rng.uniform(0.01, 1))) for _ in range(2)
                )
                estimates.append(TexelEstimate(parts, udim=True))
            else:
                estimates.append(TexelEstimate(((area, fill),), 0.55 if kind > 1 else None, kind == 3))
        estimates += estimates[: int(rng.integers(0, 4))]
        lo, hi = [(32, 4096), (64, 1024), (16, 8192), (48, 3000)][trial % 4]
        tile_world = [1.0, 88.0, 3.3, 0.0][trial % 4]
        points = sorted({d for e in estimates for d in e.breakpoints(lo, hi, tile_world)} | {1.0, 2.0, 4.0})
        near = [d * (1 + f) for d in points for f in (1e-12, -1e-12, 1e-9, -1e-10, 9.9e-7, -1.01e-6, 3e-6, 0.37)]
        densities = points + near + list(rng.lognormal(0.0, 3.0, 50))
        rng.shuffle(densities)
        expected = [sum(e.texels(d, lo, hi, tile_world) for e in estimates) for d in densities]
        assert scene_texels(estimates, densities, lo, hi, tile_world) == expected
        counted = {}
        for e in estimates:
            for w, u in e.parts:
                key = (w, u, e.repack_fill, e.tileable, e.udim)
                counted[key] = counted.get(key, 0) + 1
        parts = texel_density._Parts(list(counted), np.array(list(counted.values()), np.int64), tile_world)
        assert texel_density._scene_texels_everywhere(parts, np.asarray(densities), lo, hi) == expected


def test_props_of_one_shape_at_other_sizes_are_sized_as_one_part():
    """Parts whose sizing reads the same factors (one shape at two sizes, no repack) become one part
    with their copies added; the totals are those of each estimate summed."""
    from styletex_usd.geometry import texel_density

    estimates = [
        TexelEstimate(((8.0, 1.0),), None, True),
        TexelEstimate(((1.0, 0.125),), None, True),  # the same sqrt(world / uv): one part with the first
        TexelEstimate(((4.0, 0.5),), 0.55, False),
        TexelEstimate(((2.0, 0.25),), 0.55, False),  # same scale, another repacked one: a part of its own
    ]
    keys = [(w, u, e.repack_fill, e.tileable, e.udim) for e in estimates for w, u in e.parts]
    parts = texel_density._Parts(keys, np.ones(len(keys), np.int64), 3.0)
    assert len(parts) == 3 and sorted(parts.copies.tolist()) == [1, 1, 2]
    densities = sorted({d for e in estimates for d in e.breakpoints(64, 4096, 3.0)})
    expected = [sum(e.texels(d, 64, 4096, 3.0) for e in estimates) for d in densities]
    assert scene_texels(estimates, densities, 64, 4096, 3.0) == expected
