"""Preview contact sheets: a textured quad shows each texture quadrant where it must be, seen from
the front and (mirrored) from behind; what the layer does not texture is grey; instances are placed
by their own transforms; the example scene gets one sheet per textured object plus the scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _paths import EXAMPLES_DIR
from pxr import Sdf, Usd, UsdGeom, Vt

from benchmarks.evaluate.stand_ins import stand_in_result
from styletex_usd.datatypes import MeshData, UVSet
from styletex_usd.io.images import read_image_rgb, write_texture
from styletex_usd.naming import prim_slug
from styletex_usd.preview import GREY, PreviewConfig, _instance_placements, write_previews
from styletex_usd.results import ObjectResult
from styletex_usd.scene.write_layer import material_path_for, write_output_layer

QUADRANTS = {  # texture quadrant -> color; st (0, 0) is the image's bottom-left
    "bottom_left": (0.9, 0.1, 0.1),
    "bottom_right": (0.1, 0.1, 0.9),
    "top_left": (0.1, 0.8, 0.1),
    "top_right": (0.9, 0.9, 0.1),
}
CONFIG = PreviewConfig(view_size=128)


def quadrant_texture(size: int = 64) -> np.ndarray:
    rgb = np.zeros((size, size, 3), dtype=np.float32)
    half = size // 2
    rgb[half:, :half] = QUADRANTS["bottom_left"]  # rows at the bottom of the image: small t
    rgb[half:, half:] = QUADRANTS["bottom_right"]
    rgb[:half, :half] = QUADRANTS["top_left"]
    rgb[:half, half:] = QUADRANTS["top_right"]
    return rgb


def quad_scene(folder: Path) -> tuple[Path, MeshData]:
    """A 2x2 quad in the XY plane of a Y-up stage, facing +Z, st (0, 0) at its bottom-left corner."""
    folder.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(folder / "quad.usda"))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/World"))
    mesh = UsdGeom.Mesh.Define(stage, "/World/Quad")
    points = np.array([(-1, 0, 0), (1, 0, 0), (1, 2, 0), (-1, 2, 0)], dtype=np.float64)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateExtentAttr([(-1, 0, 0), (1, 2, 0)])
    st = [(0, 0), (1, 0), (1, 1), (0, 1)]
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying").Set(st)
    stage.GetRootLayer().Save()
    corners = np.array([[st[0], st[1], st[2]], [st[0], st[2], st[3]]], dtype=np.float32)
    data = MeshData(
        prim_path="/World/Quad",
        name="Quad",
        points=points,
        triangles=np.array([[0, 1, 2], [0, 2, 3]]),
        corner_face_vertex=np.array([[0, 1, 2], [0, 2, 3]]),
        triangle_face=np.array([0, 0]),
        face_vertex_count=4,
        uv=UVSet("st", "faceVarying", corners, "existing:st"),
        up_axis="Y",
    )
    return folder / "quad.usda", data


def textured_quad(tmp_path, status: str = "ok"):
    scene, mesh = quad_scene(tmp_path / "in")
    stage = Usd.Stage.Open(str(scene))
    outdir = tmp_path / "out"
    texture = outdir / "objects" / prim_slug(mesh.prim_path) / "basecolor.png"
    write_texture(texture, quadrant_texture(), "png")
    result = ObjectResult(
        prim=mesh.prim_path,
        name="Quad",
        key="k",
        status=status,
        texture=[str(texture)],
        material=material_path_for(stage, mesh.prim_path),
        uv="existing:st",
        uv_primvar="st",
        bind_targets=[mesh.prim_path],
        guidance="embedded",
    )
    layer = outdir / "quad.styletex.usda"
    write_output_layer(stage, scene, layer, [result])
    return layer, mesh, result, outdir, texture


def view(sheet: np.ndarray, index: int, size: int, gap: int = 4) -> np.ndarray:
    row, col = divmod(index, 2)
    y, x = gap + row * (size + gap), gap + col * (size + gap)
    return sheet[y : y + size, x : x + size]


def centroid_of(image: np.ndarray, color) -> np.ndarray:
    """Mean (row, col) of pixels whose chromaticity matches ``color`` (shading scales brightness)."""
    chroma = image / np.maximum(image.max(axis=-1, keepdims=True), 1e-6)
    target = np.asarray(color) / max(color)
    match = np.linalg.norm(chroma - target, axis=-1) < 0.12
    match &= image.max(axis=-1) > 0.15
    assert match.sum() > 50, f"color {color} not found"
    rows, cols = np.nonzero(match)
    return np.array([rows.mean(), cols.mean()])


def test_textured_quad_sheet_shows_each_quadrant_where_expected(tmp_path):
    layer, mesh, result, outdir, _ = textured_quad(tmp_path)
    paths = write_previews(layer, [mesh], [result], outdir / "preview", CONFIG)
    assert [Path(p).name for p in paths] == [f"{prim_slug(mesh.prim_path)}.png", "scene.png"]
    assert all(Path(p).is_absolute() and Path(p).is_file() for p in paths)
    sheet = read_image_rgb(Path(paths[0]))
    assert sheet.shape == (2 * 128 + 3 * 4, 2 * 128 + 3 * 4, 3)
    assert np.allclose(sheet[0, 0], CONFIG.background, atol=1 / 255)

    front = view(sheet, 0, 128)  # azimuth 30: the quad's front (+Z), its left on the image's left
    c = {name: centroid_of(front, color) for name, color in QUADRANTS.items()}
    assert c["bottom_left"][1] < c["bottom_right"][1] and c["top_left"][1] < c["top_right"][1]
    assert c["top_left"][0] < c["bottom_left"][0] and c["top_right"][0] < c["bottom_right"][0]
    back = view(sheet, 1, 128)  # azimuth 120: seen from behind, left and right swap
    c = {name: centroid_of(back, color) for name, color in QUADRANTS.items()}
    assert c["bottom_left"][1] > c["bottom_right"][1] and c["top_left"][0] < c["bottom_left"][0]

    # Shading: the color is the albedo's, darkened by light but never brightened or tinted.
    chroma = front / np.maximum(front.max(axis=-1, keepdims=True), 1e-6)
    reds = front[np.linalg.norm(chroma - np.array([1.0, 0.111, 0.111]), axis=-1) < 0.05]
    assert len(reds) > 50
    assert np.all(reds[:, 0] <= 0.9 + 2 / 255) and reds[:, 0].max() > 0.5


def test_failed_or_unresolvable_textures_preview_grey(tmp_path):
    layer, mesh, result, outdir, texture = textured_quad(tmp_path)
    failed = ObjectResult(prim=mesh.prim_path, name="Quad", key="k", status="failed", error="x")
    small = PreviewConfig(view_size=64, scene_view_size=64)
    paths = write_previews(layer, [mesh], [failed], outdir / "failed", small)
    assert [Path(p).name for p in paths] == ["scene.png"]  # no sheet of its own

    texture.unlink()  # the layer now points at a missing file: what a renderer shows is grey
    paths = write_previews(layer, [mesh], [result], outdir / "missing", small)
    for path in paths:
        sheet = read_image_rgb(Path(path))
        surface = np.abs(sheet - CONFIG.background).max(axis=-1) > 0.02
        assert surface.sum() > 100
        pixels = sheet[surface]
        assert np.ptp(pixels, axis=-1).max() < 2 / 255  # neutral grey
        assert pixels.max() <= GREY + 2 / 255


def test_instances_are_placed_by_their_own_transforms():
    stage = Usd.Stage.Open(str(EXAMPLES_DIR / "scenes" / "market" / "market.usda"))
    roots = [f"/Market/Apples/Apple_{n:02d}" for n in range(1, 5)]
    time = Usd.TimeCode.Default()

    def world_points(path):
        prim = stage.GetPrimAtPath(path)
        local = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
        matrix = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time))
        return np.c_[local, np.ones(len(local))] @ matrix  # Gf: row vectors

    first = world_points(roots[0] + "/Apple")[:, :3]
    mesh = MeshData(
        prim_path=roots[0] + "/Apple",
        name="Apple",
        points=first,
        triangles=np.zeros((0, 3), int),
        corner_face_vertex=np.zeros((0, 3), int),
        triangle_face=np.zeros(0, int),
        face_vertex_count=0,
        instanced=True,
        instance_roots=list(reversed(roots)),
    )
    placements = _instance_placements(stage, mesh)
    assert len(placements) == 3
    for root, matrix in zip(roots[1:], placements, strict=True):
        moved = (np.c_[first, np.ones(len(first))] @ matrix.T)[:, :3]
        np.testing.assert_allclose(moved, world_points(root + "/Apple")[:, :3], atol=1e-6)
        assert np.abs(moved - first).max() > 1.0  # they really are elsewhere


def test_example_scene_gets_one_sheet_per_textured_object_and_one_for_the_scene(tmp_path):
    from styletex_usd.scene.extract import scan_stage

    scene = EXAMPLES_DIR / "scenes" / "market" / "market.usda"
    stage = Usd.Stage.Open(str(scene))
    objects = scan_stage(stage).objects
    outdir = tmp_path / "out"
    rng = np.random.default_rng(0)
    results = []
    for n, mesh in enumerate(objects):
        texture = outdir / "objects" / prim_slug(mesh.prim_path) / "basecolor.png"
        write_texture(texture, np.tile(np.float32([0.9, 0.3, 0.1]), (8, 8, 1)), "png")
        results.append(stand_in_result(stage, mesh, texture, rng, status="failed" if n == 0 else "ok"))
    layer = outdir / "market.styletex.usda"
    write_output_layer(stage, scene, layer, results)
    paths = write_previews(
        layer, objects, results, outdir / "preview", PreviewConfig(view_size=48, scene_view_size=96)
    )
    expected = [*sorted(f"{prim_slug(r.prim)}.png" for r in results if r.status == "ok"), "scene.png"]
    assert [Path(p).name for p in paths] == expected
    for path in paths[:-1]:
        sheet = read_image_rgb(Path(path))
        # Each object's sheet shows its (flat orange) texture, shaded: the layer's binding works.
        surface = np.abs(sheet - CONFIG.background).max(axis=-1) > 0.05
        assert surface.mean() > 0.03, path
        pixels = sheet[surface]
        chroma = pixels / np.maximum(pixels.max(axis=-1, keepdims=True), 1e-6)
        assert np.median(chroma[:, 2]) < 0.3 and np.median(chroma[:, 0]) > 0.99, path
    assert read_image_rgb(Path(paths[-1])).shape == (2 * 96 + 12, 2 * 96 + 12, 3)


def test_the_style_image_is_shown_beside_the_views(tmp_path):
    layer, mesh, result, outdir, _ = textured_quad(tmp_path)
    style = np.zeros((40, 60, 3), np.float32)
    style[:, :30] = [0.1, 0.8, 0.2]  # green left half, blue right half: the orientation shows
    style[:, 30:] = [0.1, 0.2, 0.8]
    plain = write_previews(layer, [mesh], [result], outdir / "plain", CONFIG)
    paths = write_previews(layer, [mesh], [result], outdir / "styled", CONFIG, styles={mesh.prim_path: style})
    for before, after in zip(plain, paths, strict=True):
        old, new = read_image_rgb(Path(before)), read_image_rgb(Path(after))
        assert new.shape[0] == old.shape[0] and new.shape[1] > old.shape[1]
        # The views are unchanged, on the right; the style is on the left, right way round.
        assert np.array_equal(new[:, -old.shape[1] :], old)
        column = new[:, : new.shape[1] - old.shape[1]]
        assert centroid_of(column, (0.1, 0.8, 0.2))[1] < centroid_of(column, (0.1, 0.2, 0.8))[1]
