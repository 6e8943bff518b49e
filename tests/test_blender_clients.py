"""A real client opens the output: Blender 4.5 (the ``bpy`` module) imports the layer with its own
USD importer and renders it with Cycles on the CPU.

Blender runs in a subprocess with its own Python environment (``.venv-blender`` beside the
checkout, or ``$STYLETEX_BLENDER_PYTHON``): bpy bundles its own USD and needs numpy < 2, which the
project's OpenImageIO cannot share. The tests skip, saying how to install it, where it is missing.

For the example market and the shared third-party scenes, after a ``stylize`` run:

- imported both ways Blender offers (USD instances as collection instances, its default, and
  expanded), every mesh object, every instance included, has only the run's materials, each
  with the image texture file the JSON summary names for it and a UV map the mesh has; there are
  as many such objects as USD has visible textured meshes (instance proxies included);
- each texture is repainted in a flat colour of its own, far from every colour the scene's old
  materials have, and a small Cycles render shows, in every object's pixels of the Diffuse Color
  pass, that colour: the texture, not the old material.
"""

from __future__ import annotations

import colorsys
import functools
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke
from _paths import EXAMPLES_DIR, REPO_ROOT, SCENES_DIR
from pxr import Gf, Usd, UsdGeom, UsdShade

PROBE = Path(__file__).with_name("_blender_probe.py")
INSTALL = "python3.11 -m venv .venv-blender && .venv-blender/bin/pip install 'bpy==4.5.*'"
SHARED_SCENES = [
    "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/vehicleVariants.usda",
    "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda",
    "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda",
]
MIN_PIXELS = 6  # objects smaller than this in the render are not judged by colour
TOLERANCE = 0.03  # linear RGB: 8-bit quantisation and anti-aliased edges, measured as a median


@functools.cache
def blender_python() -> tuple[Path | None, str]:
    """The Python that has bpy 4.5, or None and why not."""
    candidate = Path(os.environ.get("STYLETEX_BLENDER_PYTHON") or REPO_ROOT / ".venv-blender" / "bin" / "python")
    if not candidate.exists():
        return None, f"no Blender Python at {candidate}: install it with `{INSTALL}` or set STYLETEX_BLENDER_PYTHON"
    probe = subprocess.run(
        [str(candidate), "-c", "import bpy; print(bpy.app.version_string)"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    version = probe.stdout.strip()
    if probe.returncode != 0 or not version.startswith("4.5"):
        return None, f"{candidate} has no bpy 4.5 ({version or probe.stderr.strip()[-200:]}): `{INSTALL}`"
    return candidate, version


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(blender_python()[0] is None, reason=blender_python()[1]),
]


def probe(layer: Path, folder: Path, *, instancing: bool, render: bool = False) -> dict:
    name = "instancing" if instancing else "expanded"
    report = folder / f"blender-{name}.json"
    args = [str(blender_python()[0]), str(PROBE), str(layer), str(report)]
    if instancing:
        args.append("--instancing")
    if render:
        args += ["--render", str(folder / f"blender-{name}.exr")]
    result = subprocess.run(args, cwd=folder, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    return json.loads(report.read_text())


def linear(srgb: np.ndarray) -> np.ndarray:
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def old_colours(stage: Usd.Stage) -> list[np.ndarray]:
    """The diffuse colours the input's own materials show (constants and the displayColor default)."""
    colours = [np.array([0.18, 0.18, 0.18])]
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        shader = UsdShade.Shader(prim)
        if shader and shader.GetIdAttr().Get() == "UsdPreviewSurface":
            value = shader.GetInput("diffuseColor").Get() if shader.GetInput("diffuseColor") else None
            if isinstance(value, Gf.Vec3f):
                colours.append(np.array(value, dtype=np.float64))
    return colours


def flat_palette(count: int, avoid: list[np.ndarray]) -> list[np.ndarray]:
    """``count`` distinct saturated sRGB colours whose linear values are far from every ``avoid``."""
    palette = []
    for step in range(count * 40):
        hue = (step * 0.618034) % 1.0
        srgb = np.round(np.array(colorsys.hsv_to_rgb(hue, 0.85, 0.95)) * 255) / 255
        lin = linear(srgb)
        if all(np.abs(lin - a).max() > 0.35 for a in avoid) and all(
            np.abs(lin - linear(p)).max() > 0.08 for p in palette
        ):
            palette.append(srgb)
        if len(palette) == count:
            return palette
    raise AssertionError("no palette far enough from the scene's own colours")


def repaint(path: Path, srgb: np.ndarray) -> None:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    spec = buf.spec()
    pixels = np.tile(np.round(srgb * 255).astype(np.uint8), (spec.height, spec.width, 1))
    out = oiio.ImageBuf(oiio.ImageSpec(spec.width, spec.height, 3, oiio.UINT8))
    out.set_pixels(oiio.ROI(0, spec.width, 0, spec.height, 0, 1, 0, 3), pixels)
    assert out.write(str(path)), oiio.geterror()


def textured_meshes(stage: Usd.Stage) -> int:
    """Visible meshes (instance proxies included) bound to a material the tool wrote."""
    count = 0
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsA(UsdGeom.Mesh) and UsdGeom.Imageable(prim).ComputeVisibility() != UsdGeom.Tokens.invisible:
            material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            count += bool(material) and material.GetPath().name.startswith("StyleTex_")
    return count


def new_materials(stage: Usd.Stage) -> dict[str, Path]:
    """Every material the tool wrote, by name, with the texture file its base colour reads."""
    from styletex_usd.scene.material_edit import base_color_texture

    found = {}
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsA(UsdShade.Material) and prim.GetName().startswith("StyleTex_"):
            texture = base_color_texture(UsdShade.Material(prim))
            found[prim.GetName()] = Path(texture.GetInput("file").Get().resolvedPath).resolve()
    return found


def base(name: str) -> str:
    return re.sub(r"\.\d{3}$", "", name)


@pytest.fixture(scope="module", params=["market", *SHARED_SCENES], ids=lambda p: Path(p).stem)
def styled(request, tmp_path_factory):
    root = tmp_path_factory.mktemp(Path(request.param).stem)
    if request.param == "market":
        shutil.copytree(EXAMPLES_DIR / "scenes" / "market", root / "scene")
        scene = root / "scene" / "market.usda"
    else:
        scene = SCENES_DIR / request.param
        if not scene.is_file():
            pytest.skip(f"shared scene missing: {scene} (the third-party scenes live in ../shared)")
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", root / "out", "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["failed"] == []
    layer = Path(summary["output_layer"])
    # Every new material (a subset of another old material has its own) and the texture it reads.
    textures = new_materials(Usd.Stage.Open(str(layer)))
    assert {Path(o["material"]).name for o in summary["objects"]} <= set(textures)
    files = sorted(set(textures.values()))
    palette = dict(zip(files, flat_palette(len(files), old_colours(Usd.Stage.Open(str(scene)))), strict=True))
    for texture, srgb in palette.items():
        repaint(texture, srgb)
    colours = {material: linear(palette[texture]) for material, texture in textures.items()}
    return {
        "name": request.param,
        "folder": root,
        "layer": layer,
        "textures": textures,
        "colours": colours,
        "textured": textured_meshes(Usd.Stage.Open(str(layer))),
    }


def check_materials(styled, report: dict) -> dict[str, dict]:
    """Every mesh object's slots hold only the run's materials with their own texture; returns
    the objects by name."""
    meshes = {m["name"]: m for m in report["meshes"]}
    for mesh in report["meshes"]:
        names = [base(s["material"] or "") for s in mesh["slots"]]
        ours = [n for n in names if n in styled["textures"]]
        if not ours:
            continue  # a mesh the run did not texture (skipped with a reason): counted below
        assert ours == names, f"{mesh['name']} mixes old and new materials: {names}"
        for slot in mesh["slots"]:
            expected = styled["textures"][base(slot["material"])]
            assert [Path(p).resolve() for p in slot["images"]] == [expected], (mesh["name"], slot)
            assert slot["uv_maps"] and all(uv in mesh["uv_layers"] for uv in slot["uv_maps"]), (mesh["name"], slot)
    return meshes


def ours(mesh: dict, styled) -> bool:
    return any(base(s["material"] or "") in styled["textures"] for s in mesh["slots"])


def test_blender_expanded_import_shows_the_new_look_on_every_mesh(styled):
    report = probe(styled["layer"], styled["folder"], instancing=False)
    meshes = check_materials(styled, report)
    assert sum(ours(m, styled) for m in meshes.values()) == styled["textured"]


def test_blender_instancing_import_and_cycles_render_show_the_textures(styled):
    report = probe(styled["layer"], styled["folder"], instancing=True, render=True)
    meshes = check_materials(styled, report)
    standalone = [
        m for m in meshes.values() if m["name"] not in {p for i in report["instances"] for p in i["prototype_meshes"]}
    ]
    shown = sum(ours(m, styled) for m in standalone) + sum(
        ours(meshes[p], styled) for i in report["instances"] for p in i["prototype_meshes"]
    )
    assert shown == styled["textured"]  # every instance shows its prototype's new look
    if styled["name"] == "market":
        apple = meshes["Apple"]  # the prototype's mesh, shown by the four instances
        assert sum("Apple" in p for i in report["instances"] for p in i["prototype_meshes"]) == 4
        assert ours(apple, styled), apple

    import OpenImageIO as oiio

    buf = oiio.ImageBuf(report["render"]["path"])
    channels = buf.spec().channelnames
    pixels = buf.get_pixels(oiio.FLOAT)
    layer = report["render"]["layer"]
    albedo = pixels[..., [channels.index(f"{layer}.DiffCol.{c}") for c in "RGB"]]
    index = np.round(pixels[..., channels.index(f"{layer}.IndexOB.X")]).astype(int)
    judged = []
    for mesh in meshes.values():
        if not ours(mesh, styled):
            continue
        mask = index == mesh["pass_index"]
        if mask.sum() < MIN_PIXELS:
            continue
        expected = styled["colours"][base(mesh["slots"][0]["material"])]
        shown = np.median(albedo[mask], axis=0)
        # The new material keeps the old one's roughness and specular, and Cycles' diffuse colour
        # pass leaves out what a glossier dielectric layer reflects (a few per cent): the colour is
        # the texture's, at 80-100 % of its strength.
        strength = float(shown @ expected / (expected @ expected))
        assert 0.8 <= strength <= 1.0 + TOLERANCE, (mesh["name"], shown, expected)
        assert np.abs(shown / strength - expected).max() < TOLERANCE, (mesh["name"], shown, expected)
        judged.append(mesh["name"])
    assert judged, "no textured object was big enough in the render to judge"
    if styled["name"] == "market":
        assert "Apple" in judged and len(judged) >= 7


def test_blender_opens_the_usdz_package_alone(tmp_path):
    """``--usdz``: the package, copied alone into an empty folder, imports with every mesh showing
    a new material whose image Blender loads from inside the package."""
    shutil.copytree(EXAMPLES_DIR / "scenes" / "market", tmp_path / "scene")
    result = invoke(
        ["stylize", tmp_path / "scene" / "market.usda", "--style", STYLE_IMAGE, *FAST, "-o", tmp_path / "out"]
        + ["--usdz", "--json", "--quiet"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    alone = tmp_path / "alone"
    alone.mkdir()
    package = Path(shutil.copy2(summary["usdz"], alone))
    report = probe(package, alone, instancing=True)
    materials = set(new_materials(Usd.Stage.Open(summary["output_layer"])))
    assert {Path(o["material"]).name for o in summary["objects"]} <= materials
    assert {m["name"] for m in report["meshes"]} >= {"Apple", "Counter", "Crate"}
    for mesh in report["meshes"]:
        for slot in mesh["slots"]:
            assert base(slot["material"]) in materials, (mesh["name"], slot)
            assert slot["sizes"] and all(w > 0 and h > 0 for w, h in slot["sizes"]), (mesh["name"], slot)


def test_blender_reads_a_udim_set_as_one_tiled_image_and_new_uv_sets_by_name(tmp_path):
    """A prop laid out over UDIM tiles 1001-1013 keeps its UVs and imports as one tiled image of 13
    tiles, each tile's file the one Cycles shows on its board; a repacked prop and a ground plane
    read their new UV set by its own name, the authored ``st`` still beside it."""
    from _texel_scenes import fence_tiles, write_ground_scene, write_udim_scene

    scene = write_udim_scene(tmp_path / "scene" / "udim.usda")
    out = tmp_path / "out"
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *TEXEL_RUN, "-o", out, "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    objects = {Path(o["prim"]).name: o for o in summary["objects"]}
    assert objects["Fence"]["texels"]["layout"] == "udim" and objects["Post"]["texels"]["uv"] == "repacked"
    palette = flat_palette(len(objects) + 1, old_colours(Usd.Stage.Open(str(scene))))
    colours = {}
    for (name, obj), srgb in zip(sorted(objects.items()), palette, strict=False):
        for texture in obj["texture"]:
            repaint(Path(texture), srgb)
        colours[name] = linear(srgb)
    first_tile = next(t for t in objects["Fence"]["texture"] if ".1001." in t)
    repaint(Path(first_tile), palette[-1])  # one board of 13 in another colour: tiles are read one by one

    report = probe(Path(summary["output_layer"]), tmp_path, instancing=False, render=True)
    meshes = {m["name"]: m for m in report["meshes"]}
    fence = meshes["Fence"]["slots"][0]
    assert fence["tiles"] == [["TILED", fence_tiles()]], fence
    assert fence["images"][0].endswith("basecolor.<UDIM>.png") and fence["uv_maps"] == ["st"]
    post = meshes["Post"]
    assert post["slots"][0]["uv_maps"] == ["st_styletex"] and set(post["uv_layers"]) == {"st", "st_styletex"}

    import OpenImageIO as oiio

    buf = oiio.ImageBuf(report["render"]["path"])
    channels = buf.spec().channelnames
    pixels = buf.get_pixels(oiio.FLOAT)
    layer = report["render"]["layer"]
    albedo = pixels[..., [channels.index(f"{layer}.DiffCol.{c}") for c in "RGB"]]
    index = np.round(pixels[..., channels.index(f"{layer}.IndexOB.X")]).astype(int)
    for name in ("Fence", "Box", "Post"):
        mask = index == meshes[name]["pass_index"]
        assert mask.sum() >= MIN_PIXELS, name
        shown = np.median(albedo[mask], axis=0)
        assert np.abs(shown - colours[name]).max() < TOLERANCE, (name, shown, colours[name])
    fence_pixels = albedo[index == meshes["Fence"]["pass_index"]]
    other = np.abs(fence_pixels - linear(palette[-1])).max(axis=1) < TOLERANCE
    assert 0 < other.mean() < 0.25  # the first board, and only it, shows tile 1001's colour

    ground_scene = write_ground_scene(tmp_path / "ground" / "ground.usda")
    result = invoke(
        ["stylize", ground_scene, "--style", STYLE_IMAGE, *TEXEL_RUN, "-o", tmp_path / "gout", "--json", "--quiet"]
    )
    assert result.exit_code == 0, result.output
    ground = probe(Path(json.loads(result.stdout)["output_layer"]), tmp_path / "gout", instancing=False)
    plane = {m["name"]: m for m in ground["meshes"]}["Ground"]
    assert plane["slots"][0]["uv_maps"] == ["st_styletex"] and set(plane["uv_layers"]) == {"st", "st_styletex"}


TEXEL_RUN = ["--preset", "preview", "--resolution", "128"]  # small, yet the ground is tiled
