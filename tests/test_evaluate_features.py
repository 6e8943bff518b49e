"""The feature measure (evaluate/features.py) against hand computations on a flat square whose old
look is a texture: a look against itself, its negative, a flat colour, a cut-out."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.evaluate import features as F
from styletex_usd.datatypes import BaseColor, MeshData, UVSet

SIDE = 64  # texels of the test textures


def square(size: float = 1.0, uv_scale: float = 1.0) -> MeshData:
    """A flat square in the XY plane, two triangles, st = position / size * uv_scale."""
    points = np.array([[0, 0, 0], [size, 0, 0], [size, size, 0], [0, size, 0]], np.float64)
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    corners = (points[triangles][..., :2] / size * uv_scale).astype(np.float32)
    return MeshData(
        prim_path="/World/Square",
        name="Square",
        points=points,
        triangles=triangles,
        corner_face_vertex=np.array([[0, 1, 2], [0, 2, 3]]),
        triangle_face=np.array([0, 0]),
        face_vertex_count=1,
        up_axis="Y",
        uv=UVSet(name="st", interpolation="faceVarying", corners=corners, source="existing:st"),
    )


def checker(squares: int = 4, dark: float = 0.1, light: float = 0.9) -> np.ndarray:
    y, x = np.mgrid[0:SIDE, 0:SIDE] * squares // SIDE
    value = np.where((x + y) % 2 == 0, dark, light)
    return np.repeat(value[..., None], 3, axis=2).astype(np.float32)


def textured(texture: np.ndarray, mesh: MeshData, alpha=None, threshold: float = 0.0) -> BaseColor:
    return BaseColor(
        source="diffuse texture",
        identity="test",
        corner_colors=np.full((mesh.triangle_count, 3, 3), 0.5, np.float32),
        texture=texture,
        texture_uv=np.asarray(mesh.uv.corners),
        alpha=alpha,
        opacity_threshold=threshold,
    )


def test_a_look_against_itself_agrees_everywhere_and_correlates_fully():
    mesh = square()
    base = textured(checker(), mesh)
    result = F.object_features(mesh, base, checker(), style_scale=1.0, queries=1500, per_disc=12)
    assert result.feature_points > 100  # a checker of 0.25-unit squares is larger than a mark (1/32)
    assert result.agreement == pytest.approx(1.0)
    assert result.structure == pytest.approx(1.0)


def test_the_negative_disagrees_everywhere_and_anticorrelates():
    mesh = square()
    base = textured(checker(), mesh)
    # Two levels: the negative's L* is (L*(0.1) + L*(0.9)) - the old L*, so every feature flips sign.
    result = F.object_features(mesh, base, 1.0 - checker(), style_scale=1.0, queries=1500, per_disc=12)
    assert result.agreement == pytest.approx(0.0)
    assert result.structure == pytest.approx(-1.0, abs=0.005)  # bilinear reads at the squares' edges blend


def test_a_flat_colour_has_no_feature_point():
    mesh = square()
    flat = np.full((SIDE, SIDE, 3), 0.4, np.float32)
    result = F.object_features(mesh, textured(flat, mesh), checker(), style_scale=1.0, queries=800, per_disc=8)
    assert result.feature_points == 0
    assert result.agreement is None and result.structure is None


def test_features_below_a_mark_do_not_count():
    mesh = square()
    fine = checker(squares=64)  # squares of 1/64 unit: a fifth of a mark at style scale 10 (10/32)
    result = F.object_features(mesh, textured(fine, mesh), fine, style_scale=10.0, queries=800, per_disc=8)
    assert result.feature_points == 0


def test_a_new_look_read_through_other_uvs_is_read_where_they_point():
    mesh = square()
    base = textured(checker(), mesh)
    # The new texture is the old one shifted by one square; the new UVs shift back: the same look.
    shifted = np.roll(checker(), SIDE // 4, axis=1)
    corners = np.asarray(mesh.uv.corners).copy()
    corners[..., 0] += 0.25
    from dataclasses import replace

    moved = replace(mesh, uv=replace(mesh.uv, corners=corners))
    result = F.object_features(moved, base, shifted, style_scale=1.0, queries=1000, per_disc=10)
    assert result.agreement == pytest.approx(1.0)
    assert result.structure > 0.99
    # ... and the same texture through the old UVs is the negative (a checker shifted by one square).
    result = F.object_features(mesh, base, shifted, style_scale=1.0, queries=1000, per_disc=10)
    assert result.structure < -0.99


def test_box_means_are_the_mean_over_the_neighbours_within_the_radius():
    rng = np.random.default_rng(1)
    positions = rng.random((500, 3))
    values = rng.random(500)
    queries = positions[:20]
    means = F.box_means(positions, values, queries, 0.2)
    for q, mean in zip(queries, means, strict=True):
        near = np.linalg.norm(positions - q, axis=1) <= 0.2
        assert mean == pytest.approx(values[near].mean())


def test_agreement_and_structure_by_hand():
    old = np.array([10.0, -12.0, 9.0, -20.0, 1.0, -2.0])
    new = np.array([3.0, 4.0, 0.0, -1.0, 5.0, -5.0])
    agreement, structure, strong = F.agreement_and_structure(old, new)
    # feature points: 10 (+3 agrees), -12 (+4 no), 9 (0 a tie: a half), -20 (-1 agrees)
    assert strong == 4
    assert agreement == pytest.approx((1 + 0 + 0.5 + 1) / 4)
    assert structure == pytest.approx(np.corrcoef(old, new)[0, 1])


def test_cut_out_points_are_no_part_of_the_look():
    mesh = square()
    alpha = np.zeros((SIDE, SIDE), np.float32)
    alpha[:, 16:48] = 1.0  # the middle half is shown
    # The hidden sides are a checker, the shown half flat: the look has no features.
    texture = checker()
    texture[:, 14:50] = 0.5  # flat a little past the edges, where bilinear reads blend
    base = textured(texture, mesh, alpha=alpha, threshold=0.5)
    result = F.object_features(mesh, base, texture, style_scale=1.0, queries=800, per_disc=8)
    assert result.feature_points == 0
    assert 0 < result.points <= 800


def test_cutout_iou_of_the_same_and_of_an_opaque_card():
    mesh = square()
    alpha = np.zeros((SIDE, SIDE), np.float32)
    alpha[16:48, 16:48] = 1.0  # a quarter of the card is shown
    base = textured(checker(), mesh, alpha=alpha, threshold=0.5)
    assert F.cutout_iou(mesh, base, alpha, samples=5000) == pytest.approx(1.0)
    # No alpha in the new texture: the whole card shows, IoU = the shown share (a quarter).
    assert F.cutout_iou(mesh, base, None, samples=20000) == pytest.approx(0.25, abs=0.02)
    # Half the shown square moved: IoU = 16x32 / (32x32 + 16x32) = 1/3.
    moved = np.zeros_like(alpha)
    moved[16:48, 32:64] = 1.0
    assert F.cutout_iou(mesh, base, moved, samples=20000) == pytest.approx(1 / 3, abs=0.02)
    assert F.cutout_iou(mesh, textured(checker(), mesh), alpha) is None  # nothing cut out
