"""Hand-off formats: ``--usdz`` / ``styletex-usd package`` (one self-contained package, USD's own
packaging, PNG textures) and ``--format tx`` (tiled, MIP-mapped textures from OpenImageIO's
``make_texture``), with ``bake.material_texture`` choosing the file the material reads."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import FAST, STYLE_IMAGE, TINY_PRESET, invoke
from _paths import EXAMPLES_DIR
from pxr import Usd

from styletex_usd.io.images import write_texture
from styletex_usd.scene.material_edit import base_color_texture
from styletex_usd.scene.validate import new_errors

pytestmark = pytest.mark.slow

# Run in a fresh process from the package's folder: no layer of the run is in its layer registry,
# so only what the package holds can resolve.
OPEN_ALONE = r"""
import json, sys
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdUtils
from styletex_usd.scene.material_edit import base_color_texture
stage = Usd.Stage.Open(sys.argv[1])
meshes = []
for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
    if prim.IsA(UsdGeom.Mesh):
        material = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        texture = base_color_texture(material)
        value = texture.GetInput("file").Get()
        meshes.append({"prim": str(prim.GetPath()), "material": material.GetPath().name, "file": value.path,
                       "resolved": value.resolvedPath, "space": texture.GetInput("sourceColorSpace").Get()})
instances = [p for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))
             if p.IsInstance()]
unresolved = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(sys.argv[1]))[2]
print(json.dumps({"meshes": meshes, "instances": len(instances), "prototypes": len(stage.GetPrototypes()),
                  "unresolved": list(unresolved)}))
"""


def stylize(tmp_path: Path, *extra) -> dict:
    if not (tmp_path / "scene").exists():
        shutil.copytree(EXAMPLES_DIR / "scenes" / "market", tmp_path / "scene")
    args = ["stylize", tmp_path / "scene" / "market.usda", "--style", STYLE_IMAGE, "-o", tmp_path / "out"]
    result = invoke([*args, "--json", "--quiet", *extra])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def open_alone(package: Path, folder: Path) -> dict:
    folder.mkdir()
    copy = Path(shutil.copy2(package, folder))
    result = subprocess.run(
        [sys.executable, "-c", OPEN_ALONE, copy.name], cwd=folder, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def mip_levels(path: Path) -> list[np.ndarray]:
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    levels = []
    while inp.seek_subimage(0, len(levels)):
        levels.append(inp.read_image(0, len(levels), 0, 3, oiio.UINT8))
    inp.close()
    return levels


def tiny_preset(folder: Path, **bake: str) -> Path:
    text = TINY_PRESET
    for key, value in bake.items():
        text = text.replace('formats = ["png"]', f'formats = ["png"]\n{key} = {value}')
    path = folder / "preset.toml"
    path.write_text(text)
    return path


def test_usdz_holds_the_input_every_texture_as_png_and_opens_alone(tmp_path):
    summary = stylize(tmp_path, *FAST, "--format", "tx", "--usdz")
    package = Path(summary["usdz"])
    assert package.resolve() == (tmp_path / "out" / "market.styletex.usdz").resolve()
    names = [info.filename for info in zipfile.ZipFile(package).infolist()]
    assert names[0] == "market.styletex.usda"  # the root layer first, named as the output layer
    assert {"0/market.usda", "1/apple.usda", "1/lantern.usda"} <= set(names)  # the input's layers
    textures = [n for n in names if not n.endswith(".usda")]
    # Each its own file name (Blender unpacks a package's images into one folder by name).
    assert len(textures) == len(summary["objects"]) and all(n.endswith("_basecolor.png") for n in textures)
    assert len({n.rsplit("/", 1)[-1] for n in textures}) == len(textures)
    assert not list((tmp_path / "out").glob(".tmp-*"))

    opened = open_alone(package, tmp_path / "alone")
    assert opened["unresolved"] == []
    output = Usd.Stage.Open(summary["output_layer"])
    assert opened["prototypes"] == len(output.GetPrototypes()) == 1 and opened["instances"] == 4
    assert opened["meshes"] and all(m["material"].startswith("StyleTex_") for m in opened["meshes"])
    for mesh in opened["meshes"]:
        assert mesh["file"].endswith(".png") and ".usdz[" in mesh["resolved"], mesh
    assert new_errors(Usd.Stage.Open(str(tmp_path / "scene" / "market.usda")), Usd.Stage.Open(str(package))) == []


def test_format_tx_writes_tiled_mipmapped_textures_beside_the_png(tmp_path):
    summary = stylize(tmp_path, *FAST, "--format", "tx")
    import OpenImageIO as oiio

    for obj in summary["objects"]:
        png, tx = (Path(t) for t in obj["texture"])
        assert (png.suffix, tx.suffix) == (".png", ".tx")
        spec = oiio.ImageInput.open(str(tx)).spec()
        assert spec.tile_width > 0 and spec.getattribute("wrapmodes") == "periodic"
        levels = mip_levels(tx)
        side = obj["texels"]["size"]  # each texture's own size, from the scene's texel density
        assert [level.shape[0] for level in levels] == [side >> k for k in range(side.bit_length())]  # to 1x1
        assert np.array_equal(levels[0], oiio.ImageBuf(str(png)).get_pixels(oiio.UINT8)[..., :3])
    # By default the material still reads the PNG.
    layer = (tmp_path / "out" / "market.styletex.usda").read_text()
    assert "basecolor.png@" in layer and "basecolor.tx@" not in layer


def test_a_preset_points_the_material_at_the_tx_and_the_package_still_holds_png(tmp_path):
    preset = (
        tiny_preset(tmp_path, material_texture='"tx"')
        .read_text()
        .replace('formats = ["png"]', 'formats = ["png", "exr", "tx"]')
    )
    (tmp_path / "tx.toml").write_text(preset)
    summary = stylize(tmp_path, "--preset", tmp_path / "tx.toml")
    output = Usd.Stage.Open(summary["output_layer"])
    from pxr import UsdShade

    for obj in summary["objects"]:
        texture = base_color_texture(UsdShade.Material(output.GetPrimAtPath(obj["material"])))
        assert texture.GetInput("file").Get().path.endswith("/basecolor.tx")
        assert texture.GetInput("sourceColorSpace").Get() == "sRGB"
        assert output.GetPrimAtPath(obj["material"]).GetAttribute("styletex:basecolorExr").Get().path.endswith(".exr")
    result = invoke(["package", summary["output_layer"], "-o", tmp_path / "review.usdz"])
    assert result.exit_code == 0, result.output
    names = zipfile.ZipFile(tmp_path / "review.usdz").namelist()
    assert not [n for n in names if n.endswith((".tx", ".exr"))]
    opened = open_alone(tmp_path / "review.usdz", tmp_path / "alone")
    assert all(m["file"].endswith(".png") and m["space"] == "sRGB" for m in opened["meshes"])
    # A second packaging overwrites the tool's own package; a file the tool did not write is refused.
    assert invoke(["package", summary["output_layer"], "-o", tmp_path / "review.usdz"]).exit_code == 0
    (tmp_path / "theirs.usdz").write_bytes(b"not ours")
    refused = invoke(["package", summary["output_layer"], "-o", tmp_path / "theirs.usdz"])
    assert refused.exit_code == 2 and "did not write it" in refused.stderr
    assert (tmp_path / "theirs.usdz").read_bytes() == b"not ours"


def test_material_texture_must_be_a_written_format(tmp_path):
    preset = tiny_preset(tmp_path, material_texture='"tx"')
    shutil.copytree(EXAMPLES_DIR / "scenes" / "market", tmp_path / "scene")
    result = invoke(["stylize", tmp_path / "scene" / "market.usda", "--style", STYLE_IMAGE, "--preset", preset])
    assert result.exit_code == 2 and "bake.material_texture" in result.stderr, result.output
    assert not (tmp_path / "styletex-out").exists()


@pytest.mark.parametrize(
    "extra, words", [(["--format", "exr"], "PNG textures"), (["--task", "manifest.json:t0000"], "after `assemble`")]
)
def test_usdz_usage_errors_say_what_to_do(tmp_path, extra, words):
    shutil.copytree(EXAMPLES_DIR / "scenes" / "market", tmp_path / "scene")
    args = ["stylize", tmp_path / "scene" / "market.usda", "--style", STYLE_IMAGE, "-o", tmp_path / "out"]
    result = invoke([*args, "--usdz", *extra])
    assert result.exit_code == 2 and words in result.stderr, result.output
    assert not (tmp_path / "out").exists()


def test_tx_pixels_are_the_same_for_the_same_texture(tmp_path):
    rgb = np.random.default_rng(3).uniform(0, 1, (16, 16, 3)).astype(np.float32)
    write_texture(tmp_path / "a.tx", rgb, "tx")
    write_texture(tmp_path / "b.tx", rgb, "tx")
    first, second = mip_levels(tmp_path / "a.tx"), mip_levels(tmp_path / "b.tx")
    assert len(first) == 5 and all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert not list(tmp_path.glob(".tmp-*"))
