"""Property-based: random polygon soups authored in USD (any face sizes, shared or loose vertices,
indices sometimes out of range, counts sometimes not matching, UVs faceVarying / vertex / indexed)
go through ``scan_stage`` into a valid triangle mesh whose UVs match the authored ones corner by
corner, or into a clear one-line refusal naming the prim; never an exception."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from styletex_usd.scene.extract import scan_stage

PRIM = "/Soup"


@st.composite
def soups(draw):
    n_points = draw(st.integers(0, 9))
    counts = draw(st.lists(st.integers(0, 7), min_size=0, max_size=6))
    total = sum(counts)
    broken = draw(st.sampled_from(["none", "none", "none", "index", "count"]))
    high = n_points - 1 if broken != "index" else n_points + 2
    indices = draw(st.lists(st.integers(0, max(high, 0)), min_size=total, max_size=total)) if high >= 0 else []
    if broken == "count" and indices:
        indices = indices[:-1]
    points = draw(
        st.lists(st.tuples(*[st.floats(-10, 10, allow_nan=False, width=32)] * 3), min_size=n_points, max_size=n_points)
    )
    uv_mode = draw(st.sampled_from(["none", "faceVarying", "vertex", "faceVarying-indexed"]))
    seed = draw(st.integers(0, 2**16))
    return points, counts, indices, uv_mode, seed


def author(points, counts, indices, uv_mode, seed):
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, PRIM)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(indices))
    rng = np.random.default_rng(seed)
    authored = None
    if uv_mode != "none":
        interpolation = "vertex" if uv_mode == "vertex" else "faceVarying"
        size = len(points) if uv_mode == "vertex" else len(indices)
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, interpolation)
        if uv_mode == "faceVarying-indexed":
            table = rng.uniform(0.05, 0.95, (4, 2)).astype(np.float32)
            which = rng.integers(0, 4, size)
            primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*map(float, uv)) for uv in table]))
            primvar.SetIndices(Vt.IntArray([int(i) for i in which]))
            authored = table[which]
        else:
            authored = rng.uniform(0.05, 0.95, (size, 2)).astype(np.float32)
            primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*map(float, uv)) for uv in authored]))
    return stage, authored


def valid_topology(points, counts, indices) -> bool:
    """What USD calls a well-formed mesh, with every face a polygon (3 or more corners)."""
    return sum(counts) == len(indices) and all(0 <= i < len(points) for i in indices) and all(c >= 3 for c in counts)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(soups())
def test_polygon_soups_become_valid_triangle_meshes_or_clear_errors(soup):
    points, counts, indices, uv_mode, _seed = soup
    stage, authored = author(*soup)
    scan = scan_stage(stage, include=[], exclude=[], uv_name=None, time=None)
    found = [m for m in scan.objects if m.prim_path == PRIM]
    invalid = [message for path, message in scan.invalid if path == PRIM]
    skipped = [reason for path, reason in scan.skipped if path == PRIM]
    assert len(found) + len(invalid) + len(skipped) == 1  # exactly one verdict

    if invalid:  # refused: only a mesh that is not well formed, with a line naming it and the fix
        assert invalid[0].startswith(f"<{PRIM}>: ") and "\n" not in invalid[0] and "fix" in invalid[0]
        assert not valid_topology(points, counts, indices)
        return
    if skipped:  # only a mesh without face-vertices is skipped
        assert indices == [] and "empty" in skipped[0]
        return

    mesh = found[0]
    assert valid_topology(points, counts, indices) and counts
    fvi = np.asarray(indices, dtype=np.int64)
    tris, cfv = mesh.triangles, mesh.corner_face_vertex
    # Every polygon of n >= 3 corners gives n - 2 triangles; smaller ones give none.
    assert len(tris) == sum(c - 2 for c in counts if c >= 3)
    assert tris.dtype == np.int64 and tris.shape == (len(tris), 3)
    assert np.array_equal(tris, fvi[cfv])  # triangles are the authored corners
    assert ((tris >= 0) & (tris < len(points))).all()
    # Each triangle's corners belong to the polygon it says it came from.
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) if counts else np.zeros(0, np.int64)
    start = starts[mesh.triangle_face]
    end = start + np.asarray(counts)[mesh.triangle_face]
    assert ((cfv >= start[:, None]) & (cfv < end[:, None])).all()
    assert mesh.face_vertex_count == len(indices)
    if authored is None or len(tris) == 0:
        return
    if mesh.uv is None:  # unusable authored UVs (all one value): xatlas later, with a warning
        assert any("using automatic UVs" in w for w in mesh.warnings), mesh.warnings
        assert np.ptp(authored[tris] if uv_mode == "vertex" else authored[cfv], axis=(0, 1)).max() < 1e-6
        return
    assert mesh.uv.corners.shape == (len(tris), 3, 2)
    expected = authored[tris] if uv_mode == "vertex" else authored[cfv]
    np.testing.assert_allclose(mesh.uv.corners, expected, rtol=0, atol=1e-6)
