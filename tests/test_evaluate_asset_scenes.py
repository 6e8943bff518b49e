"""The asset scenes (evaluate/asset_scenes.py) are valid USD and show what they claim: a face whose
eyes are darker than its skin inside white rings, blocks of distinct colours with frames, cut-out
cards, lava's emission from its base texture, a MaterialX prop the scene reader reads."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pxr import Sdr, Usd, UsdShade

from benchmarks.evaluate import asset_scenes as A
from benchmarks.evaluate.colours import hue_kept, object_colour
from benchmarks.evaluate.features import object_features
from benchmarks.evaluate.imageops import srgb_to_lab
from benchmarks.evaluate.looks import surface_points
from benchmarks.evaluate.methods import scene_meshes
from styletex_usd.io.images import read_image_alpha
from styletex_usd.scene.base_color import read_base_color
from styletex_usd.scene.stage_io import open_stage
from styletex_usd.scene.validate import validation_problems


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return A.write_asset_scenes(tmp_path_factory.mktemp("assets"))


@pytest.fixture(scope="module")
def looks(scenes):
    """{prim name: (mesh, base colour)} of every object of both scenes."""
    out = {}
    for scene in scenes.values():
        stage = open_stage(scene)
        for mesh in scene_meshes(scene):
            out[mesh.name] = (mesh, read_base_color(stage, mesh))
    return out


def _unknown_to_sdr(problem) -> bool:
    """A MaterialX node id that this usd-core's shader registry has no definition for (no MaterialX
    plugin): the scene is right, the registry cannot check it."""
    if not problem.identifier.endswith("MissingShaderIdInRegistry"):
        return False
    return all(site.endswith("info:id") for site in problem.sites) and "'ND_" in problem.message


def test_the_scenes_are_valid_usd(scenes):
    for name, path in scenes.items():
        problems = [p for p in validation_problems(Usd.Stage.Open(str(path))) if not _unknown_to_sdr(p)]
        assert problems == [], name
    known = Sdr.Registry().GetShaderNodeByIdentifier("ND_standard_surface_surfaceshader")
    if known is not None:  # with the MaterialX plugin the MaterialX nodes are checked too
        assert validation_problems(Usd.Stage.Open(str(scenes["blocks"]))) == []


def test_the_writers_are_deterministic(scenes, tmp_path):
    again = A.write_asset_scenes(tmp_path)
    for name, path in scenes.items():
        assert path.read_text() == again[name].read_text()
        for texture in (path.parent / "textures").iterdir():
            assert texture.read_bytes() == (again[name].parent / "textures" / texture.name).read_bytes()


def test_the_head_is_one_closed_mesh(looks):
    mesh, _ = looks["Head"]
    edges = np.sort(mesh.triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()  # every edge between two triangles: closed, manifold
    assert np.ptp(mesh.points[:, 1]) > 1.1 * 2 * A.HEAD_RADIUS  # the ears stand above the sphere


def _lightness_at(mesh, base, lon_lat) -> float:
    """L* of the old look on the head's surface nearest the direction (longitude, latitude)."""
    tri, bary, position = surface_points(mesh, 40000, 0)
    centre = np.array([0.0, A.HEAD_RADIUS, 0.0])
    dirs = (position - centre) / np.linalg.norm(position - centre, axis=1, keepdims=True)
    nearest = np.argmax(dirs @ A.direction(*lon_lat))
    return float(srgb_to_lab(base.color_at(tri[[nearest]], bary[[nearest]]))[0, 0])


def test_the_face_has_dark_eyes_in_white_rings_on_blue_skin(looks):
    mesh, base = looks["Head"]
    assert "face.png" in base.source
    (eye, pupil), (_, ring) = A.FACE["pupils"][0], A.FACE["rings"][0]
    middle_of_ring = (eye[0], eye[1] + (pupil + ring) / 2)
    skin_spot = (0.0, 0.6)  # the forehead
    pupil_l, ring_l, skin_l = (_lightness_at(mesh, base, p) for p in (eye, middle_of_ring, skin_spot))
    assert pupil_l < 25 < skin_l < ring_l - 20
    cheek = _lightness_at(mesh, base, A.FACE["cheeks"][0][0])
    ear = _lightness_at(mesh, base, A.FACE["ears"][0][0])
    assert cheek > skin_l and ear > skin_l  # pink is lighter than the blue skin
    # The eyes are features larger than a mark at the scene's own style scale (its size).
    scale = float(np.ptp(mesh.points, axis=0).max())
    textured = replace(mesh, uv=replace(mesh.uv, corners=base.texture_uv))
    features = object_features(textured, base, base.texture, style_scale=scale, queries=1500, per_disc=10)
    assert features.feature_points > 30


def test_the_blocks_have_their_colours_and_frames(looks):
    colours = {}
    for name in A.BLOCKS:
        mesh, base = looks[name]
        assert f"{name.lower()}.png" in base.source
        colours[name] = object_colour(mesh, base, base.texture, samples=1500)
    hue = {n: np.degrees(np.arctan2(c.old[2], c.old[1])) for n, c in colours.items()}
    assert 70 < hue["Gold"] < 100 and 170 < hue["Diamond"] + 360 * (hue["Diamond"] < 0) < 220
    assert -70 < hue["PurpleGlass"] < -20 and 30 < hue["Lava"] < 75
    assert colours["Iron"].old_chroma < 5 and colours["Stone"].old_chroma < 5
    share, _, saturated = hue_kept(list(colours.values()))
    assert saturated >= 7 and share == 1.0  # the old look against itself
    # Frames and bolts: the glass's border darker than its pane, a piston side's bolts darker than stone.
    glass = A.tile("glass")
    assert glass[0, 8].mean() < glass[8, 4].mean() - 0.2
    piston = A.tile("piston_side")
    assert piston[7, 3].mean() < 0.2 < piston[10, 8].mean()
    # The grass block: a green top, brown sides with a green fringe on top.
    grass = A.block_texture(*A.BLOCKS["Grass"])
    top, side = grass[4 * A.ENLARGE, 24 * A.ENLARGE], grass[12 * A.ENLARGE, 8 * A.ENLARGE]
    assert top[1] > top[0] and side[0] > side[2] and grass[A.ENLARGE // 2, 8 * A.ENLARGE][1] > 0.5


def test_the_cards_are_cut_outs(scenes, looks):
    for name in A.CARDS:
        mesh, base = looks[name]
        assert base.alpha is not None and base.opacity_threshold == A.CARD_THRESHOLD
        tri, bary, _ = surface_points(mesh, 4000, 0)
        shown = base.visibility_at(tri, bary) >= 0.5
        assert 0.05 < shown.mean() < 0.6
        assert mesh.triangle_count == 2
        # The file keeps magenta under its transparent texels (straight alpha), as exports often do.
        texture = A.CARDS[name]()
        assert np.allclose(texture[texture[..., 3] == 0, :3], A.MAGENTA)
        assert np.array_equal(
            read_image_alpha(scenes["blocks"].parent / f"textures/{name.lower()}.png") > 0.5, texture[..., 3] > 0.5
        )


def test_lava_glows_with_its_base_texture_and_the_bookshelf_is_materialx(scenes, looks):
    stage = Usd.Stage.Open(str(scenes["blocks"]))
    surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Lava/Surface"))
    (emission,) = surface.GetInput("emissiveColor").GetConnectedSources()[0]
    (diffuse,) = surface.GetInput("diffuseColor").GetConnectedSources()[0]
    assert emission.source.GetPath() == diffuse.source.GetPath()
    material = UsdShade.Material(stage.GetPrimAtPath("/World/Looks/Bookshelf"))
    assert material.GetSurfaceOutput("mtlx").HasConnectedSource()
    assert not material.GetSurfaceOutput().HasConnectedSource()  # no UsdPreviewSurface
    _, base = looks["Bookshelf"]
    assert "mtlx" in base.source and "bookshelf.png" in base.source
    assert base.texture is not None and base.texture.std() > 0.05
