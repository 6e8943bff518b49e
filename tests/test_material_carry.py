"""The new material is the old one with a new base colour: every other input, map and cut-out kept.

The assets (``benchmarks/evaluate/material_scene.py``) set what real exports set: normal, roughness, occlusion maps and
constants on a crate; an alpha cut-out with opacityThreshold on a fern card; emission from the base
texture on lava; a MaterialX board with a normal map. Checked through usd-core (every input of the
restyled material equals the old one's, the base colour aside) and through Blender 4.5's own USD
importer and a Cycles render (the maps arrive, the card keeps its silhouette).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import STYLE_IMAGE, invoke
from pxr import Sdf, Usd, UsdShade

from benchmarks.evaluate.material_scene import CRATE_INPUTS, FERN_THRESHOLD, leaf_alpha, write_material_scene
from styletex_usd.scene.material_edit import SOURCE_KEY, base_color_texture, plan_edit
from styletex_usd.scene.validate import new_errors

PREVIEWED = ("/World/Crate", "/World/Fern", "/World/Lava")


@pytest.fixture(scope="module")
def carried(tmp_path_factory):
    folder = tmp_path_factory.mktemp("materials")
    scene = write_material_scene(folder / "scene")
    out = folder / "out"
    result = invoke(
        ["stylize", scene, "--style", STYLE_IMAGE, "--preset", "preview", "--resolution", "64", "-o", out, "--json"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    return {
        "folder": folder,
        "scene": scene,
        "layer": Path(summary["output_layer"]),
        "objects": {o["prim"]: o for o in summary["objects"]},
        "input": Usd.Stage.Open(str(scene)),
        "output": Usd.Stage.Open(summary["output_layer"]),
    }


def bound_material(stage, prim_path: str) -> UsdShade.Material:
    return UsdShade.MaterialBindingAPI(stage.GetPrimAtPath(prim_path)).ComputeBoundMaterial()[0]


def signature(shader_input, depth: int = 0):
    """What an input shows, independent of paths: its value, or what feeds it (shader id, output,
    and that shader's inputs, recursively)."""
    sources = shader_input.GetConnectedSources()[0]
    if not sources:
        value = shader_input.Get()
        return value.path if isinstance(value, Sdf.AssetPath) else value
    source = sources[0]
    upstream = UsdShade.Shader(source.source.GetPrim())
    inputs = {i.GetBaseName(): signature(i, depth + 1) for i in upstream.GetInputs()} if depth < 4 else {}
    return (upstream.GetShaderId(), source.sourceName, inputs)


def surface_of(material: UsdShade.Material) -> UsdShade.Shader:
    shader, _, _ = material.ComputeSurfaceSource()
    assert shader and shader.GetShaderId() == "UsdPreviewSurface"
    return shader


def test_every_input_but_the_base_colour_is_carried(carried):
    """Normal/roughness/occlusion maps with their UV reader, wrap modes, scale/bias and colour
    spaces, and every constant: all as the old material had them, on every UsdPreviewSurface asset."""
    for prim in PREVIEWED:
        old = surface_of(bound_material(carried["input"], prim))
        new_material = bound_material(carried["output"], prim)
        assert new_material.GetPrim().GetCustomDataByKey(SOURCE_KEY) == str(
            bound_material(carried["input"], prim).GetPath()
        )
        new = surface_of(new_material)
        old_inputs = {i.GetBaseName(): i for i in old.GetInputs()}
        new_inputs = {i.GetBaseName(): i for i in new.GetInputs()}
        assert set(old_inputs) <= set(new_inputs), prim
        reads_base = {"diffuseColor", "emissiveColor"} if prim == "/World/Lava" else {"diffuseColor"}
        if prim == "/World/Fern":
            reads_base.add("opacity")
        for name, old_input in old_inputs.items():
            if name not in reads_base:
                assert signature(new_inputs[name]) == signature(old_input), (prim, name)
    crate = surface_of(bound_material(carried["output"], "/World/Crate"))
    for name, value in CRATE_INPUTS.items():
        assert crate.GetInput(name).Get() == pytest.approx(value)
    normal = signature(crate.GetInput("normal"))
    assert normal[0] == "UsdUVTexture" and normal[2]["wrapS"] == "mirror" and normal[2]["sourceColorSpace"] == "raw"
    assert normal[2]["st"][2]["varname"] == "st"  # the authored UVs, though the base colour reads new ones
    assert carried["objects"]["/World/Crate"]["uv"] == "xatlas"


def test_inputs_that_read_the_old_base_texture_read_the_new_one(carried):
    """An unlit asset's emission and a cut-out's opacity read what the base colour reads."""
    output = carried["output"]
    lava = surface_of(bound_material(output, "/World/Lava"))
    texture = base_color_texture(bound_material(output, "/World/Lava"))
    assert Path(texture.GetInput("file").Get().resolvedPath).parent.name.startswith("World__Lava")
    (emission,) = lava.GetInput("emissiveColor").GetConnectedSources()[0]
    assert emission.source.GetPrim().GetPath() == texture.GetPath() and emission.sourceName == "rgb"
    fern = surface_of(bound_material(output, "/World/Fern"))
    (opacity,) = fern.GetInput("opacity").GetConnectedSources()[0]
    assert opacity.source.GetPrim().GetPath() == base_color_texture(bound_material(output, "/World/Fern")).GetPath()
    assert opacity.sourceName == "a"
    assert fern.GetInput("opacityThreshold").Get() == pytest.approx(FERN_THRESHOLD)


def test_the_cut_out_keeps_its_silhouette_in_the_new_texture(carried):
    """The new texture's alpha, read through the card's UVs, is the old one: IoU >= 0.9."""
    import OpenImageIO as oiio

    fern = carried["objects"]["/World/Fern"]
    assert fern["uv"] == "existing:st"
    png = next(t for t in fern["texture"] if t.endswith(".png"))
    image = oiio.ImageInput.open(png)
    pixels = image.read_image(oiio.FLOAT)
    spec = image.spec()
    image.close()
    assert spec.nchannels == 4 and spec.alpha_channel == 3
    side = pixels.shape[0]
    new = pixels[..., 3] >= FERN_THRESHOLD
    old = leaf_alpha(side) >= FERN_THRESHOLD  # the card's st fills the square: texel for texel
    iou = (new & old).sum() / (new | old).sum()
    assert iou >= 0.9, iou
    # Visible texels are painted; the colours under the cut-out are no part of the old look.
    assert pixels[new][:, :3].std() > 0.01


def test_a_materialx_look_keeps_its_maps_on_the_new_surface(carried):
    board = bound_material(carried["output"], "/World/Board")
    assert board.GetPrim().GetCustomDataByKey(SOURCE_KEY) == "/World/Looks/BoardMat"
    surface = surface_of(board)
    assert surface.GetInput("roughness").Get() == pytest.approx(0.35)
    assert surface.GetInput("metallic").Get() == pytest.approx(0.1)
    assert tuple(surface.GetInput("emissiveColor").Get()) == pytest.approx((0.1, 0.05, 0.0))
    shader_id, output, inputs = signature(surface.GetInput("normal"))
    assert (shader_id, output, inputs["sourceColorSpace"]) == ("UsdUVTexture", "rgb", "raw")
    assert tuple(inputs["scale"]) == (2, 2, 2, 1) and tuple(inputs["bias"]) == (-1, -1, -1, 0)
    assert Path(inputs["file"]).name == "board_normal.png" and inputs["st"][2]["varname"] == "st"
    normal = surface.GetInput("normal").GetConnectedSources()[0][0].source
    assert Path(UsdShade.Shader(normal.GetPrim()).GetInput("file").Get().resolvedPath).is_file()


def test_the_input_is_untouched_and_the_output_adds_no_validation_error(carried):
    scene = carried["scene"]
    layer = Sdf.Layer.FindOrOpen(str(scene))
    assert not layer.dirty
    assert "StyleTex" not in scene.read_text()
    assert new_errors(carried["input"], carried["output"]) == []


def test_plan_edit_says_why_a_material_is_not_edited(carried):
    stage = carried["input"]
    assert "mtlx network" in plan_edit(stage, stage.GetPrimAtPath("/World/Board"))
    edit = plan_edit(stage, stage.GetPrimAtPath("/World/Crate"))
    assert edit.source == "/World/Looks/CrateMat" and "normal (texture)" in edit.carried


def test_the_usdz_package_keeps_the_carried_maps(carried, tmp_path):
    result = invoke(["package", carried["layer"], "-o", tmp_path / "review.usdz"])
    assert result.exit_code == 0, result.output
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "review.usdz").write_bytes((tmp_path / "review.usdz").read_bytes())
    stage = Usd.Stage.Open(str(alone / "review.usdz"))
    crate = surface_of(bound_material(stage, "/World/Crate"))
    normal = crate.GetInput("normal").GetConnectedSources()[0][0].source
    resolved = UsdShade.Shader(normal.GetPrim()).GetInput("file").Get().resolvedPath
    assert resolved and "review.usdz[" in resolved  # read from inside the package


# -- Blender 4.5 -------------------------------------------------------------------------------------


def _blender():
    from test_blender_clients import PROBE, blender_python

    return blender_python(), PROBE


def _probe(layer: Path, report: Path, *, render: Path | None = None) -> dict:
    (python, _), probe = _blender()
    args = [str(python), str(probe), str(layer), str(report)] + (["--render", str(render)] if render else [])
    run = subprocess.run(args, cwd=report.parent, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return json.loads(report.read_text())


@pytest.mark.slow
def test_blender_imports_every_carried_map(carried):
    (python, why), _ = _blender()
    if python is None:
        pytest.skip(why)
    report = _probe(carried["layer"], carried["folder"] / "blender-materials.json")
    surfaces = {m["name"]: m["slots"][0]["surface"] for m in report["meshes"]}
    crate, fern, lava, board = (surfaces[name] for name in ("Crate", "Fern", "Lava", "Board"))
    assert any(step.startswith("TEX_IMAGE") and "basecolor" in step for step in crate["Base Color"])
    assert crate["Normal"][0].startswith("NORMAL_MAP") and any("crate_normal" in s for s in crate["Normal"])
    assert any("crate_rough" in step for step in crate["Roughness"])
    assert crate["Metallic"] == pytest.approx(CRATE_INPUTS["metallic"])
    assert any(step.startswith("TEX_IMAGE:Alpha") and "basecolor" in step for step in fern["Alpha"])
    assert any("basecolor" in step for step in lava["Emission Color"])
    assert board["Normal"][0].startswith("NORMAL_MAP") and any("board_normal" in s for s in board["Normal"])
    assert board["Roughness"] == pytest.approx(0.35)


def _silhouette(exr: Path) -> np.ndarray:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(exr))
    names = buf.spec().channelnames
    alpha = next(i for i, n in enumerate(names) if n.endswith("Combined.A"))
    return buf.get_pixels(oiio.FLOAT)[..., alpha] > 0.5


@pytest.mark.slow
def test_blender_renders_the_cut_out_card_with_its_silhouette(carried, tmp_path):
    """Cycles, the card alone (the other props deactivated in a layer over each stage): the restyled
    card covers the pixels the old one covered, IoU >= 0.9."""
    (python, why), _ = _blender()
    if python is None:
        pytest.skip(why)
    masks = []
    for name, layer in (("before", carried["scene"]), ("after", carried["layer"])):
        alone = tmp_path / f"{name}.usda"
        over = Sdf.Layer.CreateNew(str(alone))
        over.subLayerPaths.append(str(layer))
        for prim in ("/World/Crate", "/World/Lava", "/World/Board"):
            Sdf.CreatePrimInLayer(over, prim).active = False
        over.Save()
        _probe(alone, tmp_path / f"{name}.json", render=tmp_path / f"{name}.exr")
        masks.append(_silhouette(tmp_path / f"{name}.exr"))
    before, after = masks
    assert before.sum() > 500, "the card should fill part of the frame"
    iou = (before & after).sum() / (before | after).sum()
    assert iou >= 0.9, iou
    # Not the whole card: the cut-out takes effect (the leaf covers ~42 % of it).
    assert after.sum() < 0.8 * (before.sum() / 0.42)


def test_inspect_says_what_each_new_material_keeps(carried):
    result = invoke(["inspect", carried["scene"], "--json"])
    assert result.exit_code == 0, result.output
    looks = {o["prim"]: o["look"]["new_material"] for o in json.loads(result.stdout)["objects"]}
    assert looks["/World/Crate"]["how"] == "edit" and looks["/World/Crate"]["source"] == "/World/Looks/CrateMat"
    assert {"normal (texture)", "roughness (texture)", "occlusion (texture)", "metallic"} <= set(
        looks["/World/Crate"]["inputs"]
    )
    assert looks["/World/Fern"]["inputs"] == ["opacity (texture)", "opacityThreshold"]
    assert looks["/World/Board"]["how"] == "new" and "mtlx" in looks["/World/Board"]["why"]
    assert "normal (texture)" in looks["/World/Board"]["inputs"]
    from typer.testing import CliRunner

    from styletex_usd.cli.main import app

    table = CliRunner().invoke(app, ["inspect", str(carried["scene"])], env={"COLUMNS": "400"}).stderr
    assert "keeps: clearcoat, clearcoatRoughness, ior, metallic, normal (texture)" in table
    assert "new surface, keeps: roughness, metallic, normal (texture), emissiveColor" in table


def _renamed(feed, base_file: str):
    """A Principled input's feed with the base colour's image named alike in both stages."""
    if isinstance(feed, list) and feed and isinstance(feed[0], str):
        # Blender numbers a second image of one file name (".002"): the name is what counts.
        return [re.sub(r"\.\d{3}$", "", step).replace(base_file, "BASE") for step in feed]
    return feed


@pytest.mark.slow
def test_blender_shows_the_old_material_but_its_base_colour(carried):
    """Blender's importer, on the input and on the output: every Principled BSDF input of each
    UsdPreviewSurface asset is fed the same way (the same nodes, the same image files, the same
    values), the base colour's texture, and what read it, aside."""
    (python, why), _ = _blender()
    if python is None:
        pytest.skip(why)
    before = _probe(carried["scene"], carried["folder"] / "blender-before.json")
    after = _probe(carried["layer"], carried["folder"] / "blender-after.json")
    old_base = {"Crate": "crate_base.png", "Fern": "fern.png", "Lava": "lava.png"}

    def surfaces(report, base_name):
        out = {}
        for mesh in report["meshes"]:
            if mesh["name"] not in old_base:
                continue
            surface = mesh["slots"][0]["surface"]
            out[mesh["name"]] = {
                name: _renamed(feed, base_name(mesh["name"])) for name, feed in surface.items() if name != "Base Color"
            }
        return out

    old = surfaces(before, lambda name: old_base[name])
    new = surfaces(after, lambda name: "basecolor.png")
    assert set(old) == set(old_base)
    for name in old_base:
        assert new[name] == old[name], name
