"""The .usdz reads as the layer looks, in every client: each image has a file name of its own in the
package (Blender's importer unpacks images by file name into one folder), every file a layer of the
package names is in it, and the package adds no validation problem the input and the output layer
do not have. A MaterialX document no prim binds any more is left out; one still bound stays, with
the images it reads beside it. Blender 4.5 opens the package and each material's base-colour image
holds the texels of its own object's texture."""

from __future__ import annotations

import hashlib
import json
import posixpath
import subprocess
import zipfile
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke
from _mtlx_scene import write_mtlx_scene
from pxr import Sdf, Usd, UsdUtils

from styletex_usd.scene.validate import validation_problems

pytestmark = pytest.mark.slow  # real runs of the tool on a three-mesh MaterialX asset


def stylize(tmp_path: Path, *extra) -> dict:
    scene = write_mtlx_scene(tmp_path / "scene")
    done = invoke(
        ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", tmp_path / "out", "--json", "--quiet", *extra]
    )
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def images(package: Path) -> list[str]:
    return [
        n for n in zipfile.ZipFile(package).namelist() if posixpath.splitext(n)[1] not in (".usda", ".usdc", ".usd")
    ]


def problem_kinds(path: Path) -> set[str]:
    return {p.identifier for p in validation_problems(Usd.Stage.Open(str(path)), errors_only=False)}


def rgb_digest(path: Path) -> str:
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(str(path))
    texels = image.read_image(format=oiio.UINT8)
    image.close()
    return hashlib.sha256(texels[:, :, :3].copy().tobytes()).hexdigest()


def test_every_image_has_its_own_name_and_the_package_adds_no_problem(tmp_path):
    summary = stylize(tmp_path, "--usdz")
    package = Path(summary["usdz"])
    names = images(package)
    assert not [n for n in names if n.endswith(".mtlx")]  # nothing binds the old looks any more
    textures = [n for n in names if n.startswith("objects/")]
    assert len(textures) == len(summary["objects"]) == 3
    assert len({posixpath.basename(n).lower() for n in names}) == len(names)
    for name in textures:  # <object folder>/<object folder>_basecolor.png
        folder, file = posixpath.split(name)
        assert file == f"{posixpath.basename(folder)}_basecolor.png", name
    assert UsdUtils.ComputeAllDependencies(Sdf.AssetPath(str(package)))[2] == []

    before = problem_kinds(tmp_path / "scene" / "props.usda") | problem_kinds(Path(summary["output_layer"]))
    assert problem_kinds(package) <= before, problem_kinds(package) - before
    # The texels are the output folder's, byte for byte.
    archive = zipfile.ZipFile(package)
    by_folder = {Path(t).parent.name: Path(t).read_bytes() for o in summary["objects"] for t in o["texture"]}
    for name in textures:
        assert archive.read(name) == by_folder[posixpath.basename(posixpath.dirname(name))]


def test_a_document_still_bound_stays_with_the_images_it_reads(tmp_path):
    summary = stylize(tmp_path, "--usdz", "--prim", "/Props/Board")  # the pieces keep their old looks
    names = images(Path(summary["usdz"]))
    assert "props.mtlx" in names and "textures/checker.png" in names, names
    archive = zipfile.ZipFile(summary["usdz"])
    assert archive.read("textures/checker.png") == (tmp_path / "scene" / "textures" / "checker.png").read_bytes()


def test_blender_reads_each_material_of_the_package_with_its_own_texture(tmp_path):
    from test_blender_clients import PROBE, blender_python

    python, why = blender_python()
    if python is None:
        pytest.skip(why)
    summary = stylize(tmp_path, "--usdz")
    report = tmp_path / "blender.json"
    done = subprocess.run(
        [str(python), str(PROBE), summary["usdz"], str(report), "--pixels"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    slots = {slot["material"]: slot for mesh in json.loads(report.read_text())["meshes"] for slot in mesh["slots"]}
    expected = {o["material"].rsplit("/", 1)[-1]: rgb_digest(Path(o["texture"][0])) for o in summary["objects"]}
    assert len(set(expected.values())) == 3  # three different textures, so a mix-up shows
    for material, digest in expected.items():
        slot = slots[material]
        image = next(s for s in slot["surface"]["Base Color"] if s.startswith("TEX_IMAGE:")).split(":", 2)[2]
        assert slot["pixels"][image] == digest, (material, image)
