"""What a mesh showed before restyling: materials (constant, textured, per GeomSubset, through
instances), displayColor in every interpolation, nothing at all, and broken textures, each read from
a small stage through ``scan_stage`` and checked against colours computed here by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from benchmarks.evaluate.authoring import bind
from benchmarks.evaluate.authoring import diffuse_material as preview_material
from styletex_usd.datatypes import BaseColor
from styletex_usd.io.images import write_texture
from styletex_usd.scene.base_color import read_base_color
from styletex_usd.scene.extract import scan_stage

# Two unit quads side by side (faces 0, 1) and a triangle (face 2) on the right: fan triangulation
# gives two triangles per quad and one for the triangle.
POINTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0), (3, 0.5, 0)]
COUNTS = [4, 4, 3]
INDICES = [0, 1, 2, 3, 1, 4, 5, 2, 4, 6, 5]
# st = the points' (x / 3, y): the whole mesh spans the texture once in s.
ST = [(x / 3.0, y) for x, y, _ in POINTS]

# A 4 x 3 texture of distinct 8-bit colours (row 0 = top), stored exactly by an 8-bit PNG.
TEXELS = np.arange(4 * 3 * 3, dtype=np.float64).reshape(3, 4, 3) * 7.0 / 255.0


def srgb(linear) -> np.ndarray:
    """The sRGB encoding of linear values, written out independently of the package."""
    c = np.asarray(linear, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0.0), 1.0 / 2.4) - 0.055)


def new_stage(path: Path) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    return stage


def define_mesh(stage, path: str, *, st: bool = True) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in POINTS]))
    mesh.CreateFaceVertexCountsAttr(COUNTS)
    mesh.CreateFaceVertexIndicesAttr(INDICES)
    mesh.CreateSubdivisionSchemeAttr("none")
    if st:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "vertex")
        primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*p) for p in ST]))
    return mesh


def add_subset(mesh, name: str, faces: list[int], material) -> None:
    subset = UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset(name, Vt.IntArray(faces))
    bind(subset.GetPrim(), material)


def only_mesh(stage):
    scan = scan_stage(stage)
    assert len(scan.objects) == 1, scan.skipped
    return scan.objects[0]


def write_texels(path: Path, texels: np.ndarray = TEXELS) -> None:
    write_texture(path, texels.astype(np.float32), "png")


def locate(corners: np.ndarray, st) -> tuple[int, np.ndarray] | None:
    """The triangle whose (F, 3, 2) corners contain ``st`` and its barycentric (u, v); None when the
    mesh does not reach ``st``."""
    for index, (a, b, c) in enumerate(np.asarray(corners, dtype=np.float64)):
        m = np.array([b - a, c - a]).T
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        u, v = np.linalg.solve(m, np.asarray(st, dtype=np.float64) - a)
        if u >= -1e-9 and v >= -1e-9 and u + v <= 1 + 1e-9:
            return index, np.array([u, v])
    return None


def texel_centres(texels: np.ndarray):
    """(st, expected colour) at the centre of every texel: row i is at t = 1 - (i + 0.5) / H."""
    h, w = texels.shape[:2]
    for i in range(h):
        for j in range(w):
            yield ((j + 0.5) / w, 1.0 - (i + 0.5) / h), texels[i, j]


def check_texel_centres(base: BaseColor, corners: np.ndarray, texels: np.ndarray = TEXELS) -> None:
    """Every texel centre the mesh reaches reads that texel's colour. The triangle at the right
    reaches only the middle centre of the last column: 10 of the 12 in all."""
    reached = 0
    for st, expected in texel_centres(texels):
        found = locate(corners, st)
        if found is None:
            continue
        reached += 1
        np.testing.assert_allclose(sample(base, *found), expected, atol=1e-5, err_msg=f"st {st}")
    assert reached == 10


def sample(base: BaseColor, triangle: int, barycentric) -> np.ndarray:
    return base.color_at(np.array([triangle]), np.asarray([barycentric], dtype=np.float32))[0]


def faces_triangles(mesh, face: int) -> np.ndarray:
    return np.flatnonzero(mesh.triangle_face == face)


# --- (a) a constant diffuseColor ----------------------------------------------------------------


def test_constant_diffuse_color_is_the_value_in_srgb(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/Red", diffuse=(0.8, 0.1, 0.05)))
    data = only_mesh(stage)

    base = read_base_color(stage, data)

    assert base.source == "diffuseColor (constant)"
    assert base.texture is None and base.corner_colors.shape == (data.triangle_count, 3, 3)
    rng = np.random.default_rng(1)
    bary = rng.dirichlet([1, 1, 1], size=20)[:, 1:]
    tris = rng.integers(0, data.triangle_count, size=20)
    np.testing.assert_allclose(base.color_at(tris, bary), np.tile(srgb((0.8, 0.1, 0.05)), (20, 1)), atol=1e-6)


def test_an_unauthored_diffuse_color_is_the_preview_surface_default(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/Plain"))
    base = read_base_color(stage, only_mesh(stage))
    assert base.source == "diffuseColor (default)"
    np.testing.assert_allclose(sample(base, 0, (0.2, 0.2)), srgb([0.18] * 3), atol=1e-6)


# --- (b) a texture through a primvar reader -----------------------------------------------------


def test_texture_reproduces_its_pixels_at_texel_centres(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/Tex", diffuse=(0.5, 0.5, 0.5), texture="tex.png"))
    data = only_mesh(stage)

    base = read_base_color(stage, data)

    assert base.source == "diffuse texture @tex.png@"
    assert base.texture.shape == (3, 4, 3) and base.textured is None
    np.testing.assert_allclose(base.texture_uv, data.uv.corners, atol=1e-7)
    check_texel_centres(base, data.uv.corners)


def test_texture_lookups_blend_between_texel_centres_and_wrap(tmp_path) -> None:
    texels = np.zeros((2, 2, 3))
    texels[0, 0], texels[0, 1] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)  # top row: red, green
    write_texels(tmp_path / "tex.png", texels)
    stage = new_stage(tmp_path / "scene.usda")
    bind(define_mesh(stage, "/M").GetPrim(), preview_material(stage, "/Looks/Tex", texture="tex.png"))
    data = only_mesh(stage)
    base = read_base_color(stage, data)

    # Halfway between the top-left and top-right centres: half red, half green.
    triangle, bary = locate(data.uv.corners, (0.5, 0.75))
    np.testing.assert_allclose(sample(base, triangle, bary), (0.5, 0.5, 0.0), atol=1e-5)
    # At s = 0 the left edge blends with the right column (wrap): half green too.
    triangle, bary = locate(data.uv.corners, (0.0, 0.75))
    np.testing.assert_allclose(sample(base, triangle, bary), (0.5, 0.5, 0.0), atol=1e-5)


def test_texture_scale_and_bias_apply_in_linear(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    material = preview_material(stage, "/Looks/Tex", texture="tex.png", scale=(0.5, 1, 2, 1), bias=(0.1, 0, 0, 0))
    bind(define_mesh(stage, "/M").GetPrim(), material)
    data = only_mesh(stage)
    base = read_base_color(stage, data)

    def linear(c):
        return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)

    expected = np.clip(srgb(linear(TEXELS) * (0.5, 1.0, 2.0) + (0.1, 0.0, 0.0)), 0.0, 1.0)
    check_texel_centres(base, data.uv.corners, expected)


def test_a_transform2d_between_reader_and_texture_scales_rotates_then_translates(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    material = preview_material(stage, "/Looks/Tex", texture="tex.png")
    transform = UsdShade.Shader.Define(stage, "/Looks/Tex/Transform")
    transform.CreateIdAttr("UsdTransform2d")
    reader = UsdShade.Shader(stage.GetPrimAtPath("/Looks/Tex/StReader"))
    transform.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    transform.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(2.0, 1.0))
    transform.CreateInput("rotation", Sdf.ValueTypeNames.Float).Set(90.0)
    transform.CreateInput("translation", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(0.25, 0.0))
    texture = UsdShade.Shader(stage.GetPrimAtPath("/Looks/Tex/Texture"))
    texture.GetInput("st").ConnectToSource(transform.ConnectableAPI(), "result")
    bind(define_mesh(stage, "/M").GetPrim(), material)
    data = only_mesh(stage)
    base = read_base_color(stage, data)

    # st' = rotate90(2 s, t) + (0.25, 0) = (0.25 - t, 2 s): texel centre (a, b) is at mesh
    # st (b / 2, 0.25 - a), up to whole turns of the texture.
    for (a, b), expected in texel_centres(TEXELS):
        triangle, bary = locate(data.uv.corners, (b / 2.0, (0.25 - a) % 1.0))
        np.testing.assert_allclose(sample(base, triangle, bary), expected, atol=1e-5, err_msg=f"st {(a, b)}")


def test_a_diffuse_color_from_the_material_interface(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    material = preview_material(stage, "/Looks/Tinted")
    tint = material.CreateInput("tint", Sdf.ValueTypeNames.Color3f)
    tint.Set(Gf.Vec3f(0.05, 0.5, 0.9))
    UsdShade.Shader(stage.GetPrimAtPath("/Looks/Tinted/Surface")).GetInput("diffuseColor").ConnectToSource(tint)
    bind(define_mesh(stage, "/M").GetPrim(), material)
    base = read_base_color(stage, only_mesh(stage))
    assert base.source == "diffuseColor (constant)"
    np.testing.assert_allclose(sample(base, 2, (0.5, 0.1)), srgb((0.05, 0.5, 0.9)), atol=1e-6)


# --- (c) displayColor ---------------------------------------------------------------------------


def display_stage(tmp_path, interpolation: str, values, indices=None):
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M", st=False)
    primvar = mesh.CreateDisplayColorPrimvar(interpolation)
    primvar.Set(Vt.Vec3fArray([Gf.Vec3f(*v) for v in values]))
    if indices is not None:
        primvar.SetIndices(Vt.IntArray(indices))
    return stage


CORNERS = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]  # barycentric (u, v) of corners 0, 1, 2


def test_vertex_display_color_follows_the_points_through_triangulation(tmp_path) -> None:
    colors = np.linspace(0.05, 0.95, len(POINTS) * 3).reshape(-1, 3)
    stage = display_stage(tmp_path, "vertex", colors)
    data = only_mesh(stage)
    base = read_base_color(stage, data)

    assert base.source == "displayColor (vertex)"
    assert data.triangle_count == 5  # two per quad, one for the triangle
    for triangle in range(data.triangle_count):
        for corner, bary in enumerate(CORNERS):
            expected = srgb(colors[data.triangles[triangle, corner]])
            np.testing.assert_allclose(sample(base, triangle, bary), expected, atol=1e-6)
    # Inside a triangle the corners' sRGB colours blend linearly.
    centre = srgb(colors[data.triangles[4]]).mean(axis=0)
    np.testing.assert_allclose(sample(base, 4, (1 / 3, 1 / 3)), centre, atol=1e-6)


def test_face_varying_indexed_display_color_follows_the_face_vertices(tmp_path) -> None:
    palette = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    indices = [0, 1, 2, 0, 2, 1, 0, 1, 1, 2, 0]  # one per face-vertex, 11 in all
    stage = display_stage(tmp_path, "faceVarying", palette, indices)
    data = only_mesh(stage)
    base = read_base_color(stage, data)

    assert base.source == "displayColor (faceVarying)"
    # The triangle (face 2) has face-vertices 8, 9, 10 whatever order its corners take.
    (triangle,) = faces_triangles(data, 2)
    seen = {tuple(np.round(sample(base, triangle, b), 6)) for b in CORNERS}
    assert seen == {tuple(np.round(srgb(palette[indices[k]]), 6)) for k in (8, 9, 10)}
    for triangle in range(data.triangle_count):
        for corner, bary in enumerate(CORNERS):
            expected = srgb(palette[indices[data.corner_face_vertex[triangle, corner]]])
            np.testing.assert_allclose(sample(base, triangle, bary), expected, atol=1e-6)


@pytest.mark.parametrize("interpolation", ["uniform", "constant"])
def test_uniform_and_constant_display_color(tmp_path, interpolation) -> None:
    values = [(0.2, 0.3, 0.4), (0.9, 0.1, 0.1), (0.1, 0.9, 0.1)]
    stage = display_stage(tmp_path, interpolation, values if interpolation == "uniform" else values[:1])
    data = only_mesh(stage)
    base = read_base_color(stage, data)
    assert base.source == f"displayColor ({interpolation})"
    for triangle in range(data.triangle_count):
        face = int(data.triangle_face[triangle]) if interpolation == "uniform" else 0
        np.testing.assert_allclose(sample(base, triangle, (0.3, 0.3)), srgb(values[face]), atol=1e-6)


def test_display_color_with_a_wrong_element_count_is_none_and_says_why(tmp_path) -> None:
    stage = display_stage(tmp_path, "vertex", [(1, 0, 0), (0, 1, 0)])
    base = read_base_color(stage, only_mesh(stage))
    assert base.source == "none (displayColor (vertex) has 2 elements where vertex needs 7)"
    assert base.corner_colors is None


# --- (d) GeomSubset bindings ----------------------------------------------------------------------


def test_subset_bindings_override_the_mesh_binding_per_triangle(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    green = preview_material(stage, "/Looks/Green", diffuse=(0.1, 0.7, 0.1))
    red = preview_material(stage, "/Looks/Red", diffuse=(0.8, 0.05, 0.05))
    textured = preview_material(stage, "/Looks/Tex", diffuse=(0.3, 0.3, 0.3), texture="tex.png")
    bind(mesh.GetPrim(), green)  # shown by the triangle, which no subset lists
    add_subset(mesh, "Left", [0], red)
    add_subset(mesh, "Right", [1], textured)
    data = only_mesh(stage)

    base = read_base_color(stage, data)

    assert base.source == "diffuseColor (constant) + diffuse texture @tex.png@"
    left, right, tip = faces_triangles(data, 0), faces_triangles(data, 1), faces_triangles(data, 2)
    assert base.textured is not None and base.textured.tolist() == np.isin(np.arange(5), right).tolist()
    for triangle in left:
        np.testing.assert_allclose(sample(base, triangle, (0.2, 0.3)), srgb((0.8, 0.05, 0.05)), atol=1e-6)
    for triangle in tip:
        np.testing.assert_allclose(sample(base, triangle, (0.2, 0.3)), srgb((0.1, 0.7, 0.1)), atol=1e-6)
    # The right quad spans s in [1/3, 2/3]: texture column 2 (centre s = 0.625) lies on it.
    for st, expected in texel_centres(TEXELS):
        if 1 / 3 < st[0] < 2 / 3:
            triangle, bary = locate(data.uv.corners, st)
            assert triangle in right
            np.testing.assert_allclose(sample(base, triangle, bary), expected, atol=1e-5, err_msg=f"st {st}")


def test_a_second_texture_on_one_mesh_falls_back_and_says_so(tmp_path) -> None:
    write_texels(tmp_path / "a.png")
    write_texels(tmp_path / "b.png", TEXELS[::-1])
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/A", texture="a.png"))
    add_subset(mesh, "Right", [1], preview_material(stage, "/Looks/B", diffuse=(0.6, 0.2, 0.2), texture="b.png"))
    data = only_mesh(stage)

    base = read_base_color(stage, data)

    assert base.source == "diffuse texture @a.png@ + diffuseColor (texture @b.png@ not used: one texture per mesh)"
    right = faces_triangles(data, 1)
    assert not base.textured[right].any() and base.textured[np.setdiff1d(np.arange(5), right)].all()
    for triangle in right:
        np.testing.assert_allclose(sample(base, triangle, (0.2, 0.3)), srgb((0.6, 0.2, 0.2)), atol=1e-6)


# --- (e) instancing ---------------------------------------------------------------------------------


def test_instanced_prototype_is_read_through_the_instance_proxy(tmp_path) -> None:
    props = tmp_path / "props"
    (props / "tex").mkdir(parents=True)
    write_texels(props / "tex" / "wood.png")
    prop = new_stage(props / "prop.usda")
    root = UsdGeom.Xform.Define(prop, "/Prop")
    prop.SetDefaultPrim(root.GetPrim())
    mesh = define_mesh(prop, "/Prop/Body")
    bind(mesh.GetPrim(), preview_material(prop, "/Prop/Looks/Wood", texture="./tex/wood.png"))
    prop.Save()

    stage = new_stage(tmp_path / "scene.usda")
    for name in ("A", "B"):
        instance = UsdGeom.Xform.Define(stage, f"/World/{name}").GetPrim()
        instance.GetReferences().AddReference("./props/prop.usda")
        instance.SetInstanceable(True)
    data = only_mesh(stage)
    assert data.instanced and stage.GetPrimAtPath(data.prim_path).IsInstanceProxy()

    base = read_base_color(stage, data)

    assert base.source == "diffuse texture @./tex/wood.png@"
    check_texel_centres(base, data.uv.corners)


# --- (f) nothing shown ------------------------------------------------------------------------------


def test_nothing_bound_and_no_display_color_is_none_grey(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    define_mesh(stage, "/M")
    data = only_mesh(stage)
    base = read_base_color(stage, data)
    assert base.source == "none"
    assert base.corner_colors is None and base.texture is None
    colors = base.color_at(np.arange(data.triangle_count), np.full((data.triangle_count, 2), 0.25))
    assert colors.dtype == np.float32 and (colors == BaseColor.NONE_GREY).all()


def test_a_material_without_preview_surface_shows_display_color(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    mesh.CreateDisplayColorPrimvar("constant").Set(Vt.Vec3fArray([Gf.Vec3f(0.2, 0.4, 0.6)]))
    bind(mesh.GetPrim(), UsdShade.Material.Define(stage, "/Looks/Empty"))
    base = read_base_color(stage, only_mesh(stage))
    assert base.source == "displayColor (constant; </Looks/Empty> has no UsdPreviewSurface)"
    np.testing.assert_allclose(sample(base, 0, (0.1, 0.1)), srgb((0.2, 0.4, 0.6)), atol=1e-6)


# --- (g) textures that cannot be shown ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("content", "texture_fallback", "source"),
    [
        (None, None, "diffuseColor (texture @missing.png@ not found)"),
        (b"not a png", None, "diffuseColor (texture @missing.png@ unreadable)"),
        (None, (0.0, 0.5, 1.0, 1.0), "texture fallback (texture @missing.png@ not found)"),
    ],
)
def test_a_texture_that_cannot_be_read_falls_back_and_the_source_says_so(
    tmp_path, content, texture_fallback, source
) -> None:
    if content is not None:
        (tmp_path / "missing.png").write_bytes(content)
    stage = new_stage(tmp_path / "scene.usda")
    inputs = {"fallback": texture_fallback} if texture_fallback else {}
    material = preview_material(stage, "/Looks/Tex", diffuse=(0.3, 0.2, 0.1), texture="missing.png", **inputs)
    bind(define_mesh(stage, "/M").GetPrim(), material)

    base = read_base_color(stage, only_mesh(stage))

    assert base.source == source
    assert base.texture is None
    expected = srgb(texture_fallback[:3] if texture_fallback else (0.3, 0.2, 0.1))
    np.testing.assert_allclose(sample(base, 1, (0.4, 0.4)), expected, atol=1e-6)


def test_a_texture_on_a_primvar_the_mesh_lacks_falls_back(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    bind(define_mesh(stage, "/M", st=False).GetPrim(), preview_material(stage, "/Looks/Tex", texture="tex.png"))
    base = read_base_color(stage, only_mesh(stage))
    reason = "needs primvar 'st', which the mesh does not have"
    assert base.source == f"diffuseColor default (texture @tex.png@ {reason})"
    np.testing.assert_allclose(sample(base, 0, (0.1, 0.1)), srgb([0.18] * 3), atol=1e-6)


# --- (h) identity -----------------------------------------------------------------------------------------


def test_identity_follows_the_colours_not_the_reads_or_the_paths(tmp_path) -> None:
    write_texels(tmp_path / "tex.png")
    stage = new_stage(tmp_path / "scene.usda")
    a = define_mesh(stage, "/A")
    b = define_mesh(stage, "/B")
    material = preview_material(stage, "/Looks/Red", diffuse=(0.8, 0.1, 0.1))
    bind(a.GetPrim(), material)
    bind(b.GetPrim(), preview_material(stage, "/Looks/AlsoRed", diffuse=(0.8, 0.1, 0.1)))
    meshes = {m.prim_path: m for m in scan_stage(stage).objects}

    first = read_base_color(stage, meshes["/A"])
    assert read_base_color(stage, meshes["/A"]).identity == first.identity
    assert read_base_color(stage, meshes["/B"]).identity == first.identity  # same colours elsewhere
    assert len(first.identity) == 64 and int(first.identity, 16) >= 0

    UsdShade.Shader(stage.GetPrimAtPath("/Looks/Red/Surface")).GetInput("diffuseColor").Set(Gf.Vec3f(0.8, 0.1, 0.2))
    changed = read_base_color(stage, meshes["/A"])
    assert changed.identity != first.identity

    tex = preview_material(stage, "/Looks/Tex", texture="tex.png")
    bind(a.GetPrim(), tex)
    textured = read_base_color(stage, meshes["/A"])
    write_texels(tmp_path / "tex.png", TEXELS[::-1])
    assert read_base_color(stage, meshes["/A"]).identity not in (textured.identity, changed.identity)


def test_time_samples_are_read_at_the_given_time(tmp_path) -> None:
    stage = new_stage(tmp_path / "scene.usda")
    mesh = define_mesh(stage, "/M")
    material = preview_material(stage, "/Looks/Animated")
    color = UsdShade.Shader(stage.GetPrimAtPath("/Looks/Animated/Surface")).GetInput("diffuseColor")
    color.Set(Gf.Vec3f(1.0, 0.0, 0.0), 1.0)
    color.Set(Gf.Vec3f(0.0, 0.0, 1.0), 2.0)
    bind(mesh.GetPrim(), material)
    data = only_mesh(stage)
    np.testing.assert_allclose(sample(read_base_color(stage, data, time=1.0), 0, (0.2, 0.2)), (1, 0, 0), atol=1e-6)
    np.testing.assert_allclose(sample(read_base_color(stage, data, time=2.0), 0, (0.2, 0.2)), (0, 0, 1), atol=1e-6)
