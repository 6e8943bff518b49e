"""The scene's texel density through the command line: printed, recorded in ``--json`` and in each
object's key; UDIM tiles written, bound and packaged; a ground plane repeating a tileable painting
that passes the palette check like the props; and the same bytes from one process, from worker
processes and from a farm plan."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, run_cli, textures, tree_digest, write_scene
from _texel_scenes import GROUND_SIZE, fence_tiles, write_ground_scene, write_texel_scene, write_udim_scene
from pxr import Sdf, Usd, UsdGeom, UsdShade

from benchmarks.evaluate.measures import palette_check
from styletex_usd.io.images import read_image_rgb
from styletex_usd.scene.material_edit import base_color_texture
from styletex_usd.uv_raster import rasterize_uv

pytestmark = pytest.mark.slow  # real runs of the tool

PAINT = ["--preset", "preview", "--resolution", "128"]  # small, yet a 100-unit ground is tiled


def stylize(scene: Path, out: Path, *extra) -> dict:
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *extra, "-o", out, "--json"])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def image_side(path: str) -> int:
    image = read_image_rgb(Path(path))
    assert image.shape[0] == image.shape[1]
    return image.shape[0]


def test_the_density_is_printed_recorded_and_part_of_every_objects_key(tmp_path):
    scene = write_scene(tmp_path / "scene" / "shot.usda", ["Crate", "Barrel", "Lamp"])
    out = tmp_path / "out"
    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out])  # the optimised guidance
    assert done.exit_code == 0, done.output
    assert "texel density: " in done.output and "per metre" in done.output and "shared out by area" in done.output
    first = stylize(scene, out, *FAST)
    density = first["texel_density"]
    assert density["per_metre"] == pytest.approx(density["value"] / 0.01)  # the scene is in centimetres
    assert all(o["cached"] for o in first["objects"])
    for obj in first["objects"]:
        texels = obj["texels"]
        assert texels["target"] == density["value"] and texels["size"] == image_side(obj["texture"][0])
        assert texels["layout"] == "single" and texels["capped"] in (None, "min", "max")
        assert texels["density"] >= density["value"] or texels["capped"] == "max"
    given = stylize(scene, out, *FAST, "--texel-density", "40")
    assert given["texel_density"] == {"value": 40.0, "per_metre": 4000.0, "source": "--texel-density"}
    assert not any(o["cached"] for o in given["objects"])  # another density redoes every object
    assert all(o["texels"]["size"] == image_side(o["texture"][0]) for o in given["objects"])
    assert all(40.0 <= o["texels"]["density"] < 80.0 for o in given["objects"] if not o["texels"]["capped"])


@pytest.mark.parametrize("guidance", ["quilting", "embedded"])
def test_udim_tiles_are_written_bound_through_udim_and_packaged(tmp_path, guidance):
    scene = write_udim_scene(tmp_path / "scene" / "udim.usda")
    preset = PAINT if guidance == "quilting" else FAST
    summary = stylize(scene, tmp_path / "out", *preset, "--usdz", "--format", "both")
    fence = next(o for o in summary["objects"] if o["prim"] == "/World/Fence")
    assert fence["uv"] == "existing:st" and fence["texels"]["layout"] == "udim"
    names = [Path(t).name for t in fence["texture"]]
    assert names == [f"basecolor.{tile}.{ext}" for ext in ("png", "exr") for tile in fence_tiles()]
    for path, tile in zip(fence["texture"], fence_tiles(), strict=False):
        assert image_side(path) == fence["texels"]["tiles"][str(tile)]["size"]
        assert read_image_rgb(Path(path)).std() > 0.02  # painted or baked, not left flat
    stage = Usd.Stage.Open(summary["output_layer"])
    shader = base_color_texture(UsdShade.Material(stage.GetPrimAtPath(fence["material"])))
    asset = shader.GetInput("file").Get()
    assert asset.path.endswith("basecolor.<UDIM>.png") and UsdShade.UdimUtils.IsUdimIdentifier(asset.path)
    layer = Sdf.Layer.FindOrOpen(summary["output_layer"])
    resolved = UsdShade.UdimUtils.ResolveUdimTilePaths(asset.path, layer)
    assert [Path(p).resolve() for p, _ in resolved] == [Path(t) for t in fence["texture"][: len(fence_tiles())]]
    exr = stage.GetPrimAtPath(fence["material"]).GetAttribute("styletex:basecolorExr").Get()
    assert exr.path.endswith("basecolor.<UDIM>.exr")  # the EXR masters, tile by tile, recorded too
    # The authored st is read as it is: no new UV set on the fence.
    assert not layer.GetPropertyAtPath("/World/Fence.primvars:st")
    packed = zipfile.ZipFile(summary["usdz"]).namelist()
    for tile in fence_tiles():
        assert any(name.endswith(f"basecolor.{tile}.png") and "Fence" in name for name in packed), tile
    assert not any(name.endswith(".exr") for name in packed)


def test_a_huge_ground_repeats_one_tileable_painting_that_passes_the_palette_check(tmp_path):
    scene = write_ground_scene(tmp_path / "scene" / "ground.usda")
    # The preset as shipped: at a far smaller texel budget every texture, props too, is too coarse for
    # the style's marks, and they blend (the check then fails everywhere, as it should).
    summary = stylize(scene, tmp_path / "out", "--preset", "preview")
    objects = {o["prim"]: o for o in summary["objects"]}
    ground = objects["/World/Ground"]
    repeat = ground["texels"]["repeat"]
    assert ground["uv"] == "tiled" and ground["texels"]["layout"] == "tiled"
    assert repeat == pytest.approx(2 * summary["style_scale"]["value"], rel=1e-5)
    assert ground["texels"]["density"] == pytest.approx(ground["texels"]["size"] / repeat)
    props = [o["texels"]["density"] for p, o in objects.items() if p != "/World/Ground"]
    assert max(props) / min(props) <= 2.0 and min(props) / 2 <= ground["texels"]["density"] <= 2 * max(props)

    stage = Usd.Stage.Open(summary["output_layer"])
    mesh = stage.GetPrimAtPath("/World/Ground")
    primvars = UsdGeom.PrimvarsAPI(mesh)
    source = Usd.Stage.Open(str(scene))
    authored = np.asarray(source.GetPrimAtPath("/World/Ground").GetAttribute("primvars:st").Get())
    np.testing.assert_array_equal(np.asarray(primvars.GetPrimvar("st").Get()), authored)  # untouched
    tiled = np.asarray(primvars.GetPrimvar("st_styletex").Get())
    assert np.ptp(tiled, axis=0) == pytest.approx([GROUND_SIZE / repeat] * 2, rel=1e-4)  # in repeats
    shader = base_color_texture(UsdShade.Material(stage.GetPrimAtPath(ground["material"])))
    assert shader.GetInput("wrapS").Get() == shader.GetInput("wrapT").Get() == "repeat"

    style = read_image_rgb(STYLE_IMAGE)
    plane = read_image_rgb(Path(ground["texture"][0]))
    check = palette_check([plane], [np.ones(plane.shape[:2], bool)], style)
    assert check["passes"], check
    # The tile continues across its own edges: the wrap seam is no stronger than the texture's own
    # neighbour differences.
    inner = np.abs(np.diff(plane, axis=1)).mean()
    assert np.abs(plane[:, 0] - plane[:, -1]).mean() < 2.0 * inner
    assert np.abs(plane[0] - plane[-1]).mean() < 2.0 * inner
    for prim, obj in objects.items():
        if prim == "/World/Ground":
            continue
        texture = read_image_rgb(Path(obj["texture"][0]))
        corners = _corners(stage, prim)
        covered = rasterize_uv(corners, texture.shape[0]).inside
        assert palette_check([texture], [covered], style)["passes"], prim


def _corners(stage, prim: str) -> np.ndarray:
    from styletex_usd.scene.extract import scan_stage

    mesh = next(m for m in scan_stage(stage, include=[prim], exclude=[], uv_name=None, time=None).objects)
    return mesh.uv.corners


def test_the_same_bytes_from_one_process_worker_processes_and_a_farm_plan(tmp_path):
    scene = write_texel_scene(tmp_path / "scene" / "texels.usda")
    args = ["--style", STYLE_IMAGE, *PAINT, "--seed", "5"]
    one = run_cli(["stylize", scene, *args, "-o", tmp_path / "one", "--workers", "1", "--json"], timeout=600)
    assert one.returncode == 0, one.stderr
    layouts = {o["prim"]: o["texels"]["layout"] for o in json.loads(one.stdout)["objects"]}
    uvs = {o["prim"]: o["texels"]["uv"] for o in json.loads(one.stdout)["objects"]}
    assert (layouts["/World/Ground"], layouts["/World/Fence"], uvs["/World/Post"]) == ("tiled", "udim", "repacked")
    two = run_cli(["stylize", scene, *args, "-o", tmp_path / "two", "--workers", "2"], timeout=600)
    assert two.returncode == 0, two.stderr
    planned = run_cli(["plan", scene, *args, "--tasks", "3", "-o", tmp_path / "farm", "--json"])
    assert planned.returncode == 0, planned.stderr
    manifest = json.loads(planned.stdout)
    assert manifest["texel_density"] == json.loads(one.stdout)["texel_density"]
    # Tasks are balanced by the texels each object will have (the painter runs no iterations).
    model = manifest["cost_model"]
    assert model["iterations"] == 0 and model["per_texel"] > 0
    texels = sum(_texels(o["texels"]) for o in json.loads(one.stdout)["objects"])
    expected = len(layouts) * model["per_object"] + model["per_texel"] * texels
    assert sum(t["cost"] for t in manifest["tasks"]) == pytest.approx(expected, rel=0.1)
    for task in manifest["tasks"]:
        done = run_cli(task["argv"][3:], timeout=600)
        assert done.returncode == 0, done.stderr
    assembled = run_cli(["assemble", tmp_path / "farm" / "manifest.json"])
    assert assembled.returncode == 0, assembled.stderr
    reference = textures(tmp_path / "one")
    assert len([k for k in reference if "Fence" in k]) == len(fence_tiles())
    assert textures(tmp_path / "two") == reference == textures(tmp_path / "farm")
    layer = "texels.styletex.usda"
    assert (tmp_path / "two" / layer).read_text() == (tmp_path / "one" / layer).read_text()
    farm_layer = (tmp_path / "farm" / layer).read_text()
    assert farm_layer == (tmp_path / "one" / layer).read_text()
    st = {k: v for k, v in tree_digest(tmp_path / "one").items() if k.endswith("st.npy")}
    assert st and st == {k: v for k, v in tree_digest(tmp_path / "farm").items() if k.endswith("st.npy")}


def _texels(texels: dict) -> int:
    if texels["layout"] == "udim":
        return sum(t["size"] ** 2 for t in texels["tiles"].values())
    return texels["size"] ** 2
