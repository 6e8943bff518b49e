"""Every input that read the old base-colour image reads the new one, through whichever UsdUVTexture
of the material it read it: a glowing asset feeds ``emissiveColor`` from a second reader of the same
file, a cut-out its ``opacity`` from the alpha of a third, each writing the file's path its own way
(relative, ``./``, absolute, through ``..``). A reader of another image keeps it. Checked on the
composed output with usd-core, and in Blender 4.5's importer where it is installed."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from styletex_usd.io.images import write_texture
from styletex_usd.naming import prim_slug
from styletex_usd.results import ObjectResult
from styletex_usd.scene.validate import new_errors
from styletex_usd.scene.write_layer import material_path_for, write_output_layer

PRIM = "/World/Lamp"


def write_scene(folder: Path) -> Path:
    """A quad whose material reads ``textures/face.png`` through three UsdUVTextures (base colour,
    emission, opacity from alpha) and ``textures/rough.png`` through a fourth (roughness)."""
    (folder / "textures").mkdir(parents=True)
    write_texture(folder / "textures" / "face.png", np.full((8, 8, 3), 0.8, np.float32), "png")
    write_texture(folder / "textures" / "rough.png", np.full((8, 8, 3), 0.3, np.float32), "png")
    path = folder / "lamp.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    mesh = UsdGeom.Mesh.Define(stage, PRIM)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(1, 1, 0), Gf.Vec3f(0, 1, 0)]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set(Vt.Vec2fArray([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0), Gf.Vec2f(1, 1), Gf.Vec2f(0, 1)]))

    material = UsdShade.Material.Define(stage, "/World/Looks/M_Lamp")
    coords = UsdShade.Shader.Define(stage, "/World/Looks/M_Lamp/UV")
    coords.CreateIdAttr("UsdPrimvarReader_float2")
    coords.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    uv = coords.CreateOutput("result", Sdf.ValueTypeNames.Float2)

    def reader(name: str, file: str) -> UsdShade.Shader:
        shader = UsdShade.Shader.Define(stage, f"/World/Looks/M_Lamp/{name}")
        shader.CreateIdAttr("UsdUVTexture")
        shader.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
        shader.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(uv)
        return shader

    base = reader("BaseTex", "./textures/face.png")
    emit = reader("EmitTex", str((folder / "textures" / "face.png").absolute()))
    alpha = reader("AlphaTex", "textures/../textures/face.png")
    rough = reader("RoughTex", "./textures/rough.png")
    surface = UsdShade.Shader.Define(stage, "/World/Looks/M_Lamp/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        base.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        emit.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
        alpha.CreateOutput("a", Sdf.ValueTypeNames.Float)
    )
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(
        rough.CreateOutput("r", Sdf.ValueTypeNames.Float)
    )
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    stage.GetRootLayer().Save()
    return path


def write_layer(tmp_path: Path, *, alpha: bool) -> tuple[Path, Path, Path]:
    scene = write_scene(tmp_path / "scene")
    stage = Usd.Stage.Open(str(scene))
    out = tmp_path / "out"
    texture = out / "objects" / prim_slug(PRIM) / "basecolor.png"
    texture.parent.mkdir(parents=True)
    write_texture(texture, np.full((8, 8, 3), 0.1, np.float32), "png")
    result = ObjectResult(
        prim=PRIM,
        name="Lamp",
        key="k",
        status="ok",
        texture=[str(texture)],
        material=material_path_for(stage, PRIM),
        uv="existing:st",
        uv_primvar="st",
        bind_targets=[PRIM],
        alpha=alpha,
    )
    layer = out / "lamp.styletex.usda"
    write_output_layer(stage, scene, layer, [result])
    return scene, layer, texture


def read_through(layer: Path, name: str) -> Path:
    """The file the composed surface's input ``name`` reads (resolved)."""
    stage = Usd.Stage.Open(str(layer))
    material = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath(PRIM)).ComputeBoundMaterial()[0]
    surface = material.ComputeSurfaceSource()[0]
    source = surface.GetInput(name).GetConnectedSources()[0][0].source
    return Path(UsdShade.Shader(source.GetPrim()).GetInput("file").Get().resolvedPath).resolve()


@pytest.mark.parametrize("alpha", [True, False])
def test_emission_and_opacity_through_other_readers_of_the_same_file_read_the_new_texture(tmp_path, alpha):
    scene, layer, texture = write_layer(tmp_path, alpha=alpha)
    old = (scene.parent / "textures" / "face.png").resolve()
    assert read_through(layer, "diffuseColor") == texture.resolve()
    assert read_through(layer, "emissiveColor") == texture.resolve()
    # The alpha goes to the new texture only when it carries the cut-out's; otherwise the old one stays.
    assert read_through(layer, "opacity") == (texture.resolve() if alpha else old)
    assert read_through(layer, "roughness") == (scene.parent / "textures" / "rough.png").resolve()
    assert new_errors(Usd.Stage.Open(str(scene)), Usd.Stage.Open(str(layer))) == []


def test_blender_shows_the_new_texture_in_the_emission(tmp_path):
    from test_blender_clients import PROBE, blender_python

    python, why = blender_python()
    if python is None:
        pytest.skip(why)
    _scene, layer, texture = write_layer(tmp_path, alpha=True)
    report = tmp_path / "blender.json"
    done = subprocess.run(
        [str(python), str(PROBE), str(layer), str(report)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    (mesh,) = json.loads(report.read_text())["meshes"]
    (slot,) = mesh["slots"]
    surface = slot["surface"]
    for name in ("Base Color", "Emission Color"):  # the chain of nodes feeding it, to its image
        image = next(step for step in surface[name] if step.startswith("TEX_IMAGE:"))
        assert image.endswith(f":{texture.name}"), surface
    images = {Path(p).resolve() for p in slot["images"]}
    assert texture.resolve() in images and (tmp_path / "scene" / "textures" / "face.png").resolve() not in images
