"""The whole tool on real third-party scenes (``../shared/scenes``, USD Working Group assets).

Each scene is stylized through the CLI with a trivial preset (every stage runs: scan, UVs, ray
casting, optimisation, bake, write). Afterwards every mesh the scan offered for texturing is bound,
in the composed output stage, to a material whose texture file exists, through the UV primvar the
material reads; and UsdValidation reports nothing on the output that it does not report on the input.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _farm_scene import FAST, invoke
from _paths import SCENES_DIR
from pxr import Sdf, Usd, UsdShade

REAL_SCENES = [
    "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/vehicleVariants.usda",
    "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda",
    "docs/PrimvarInterpolation/primvar_interpolation.usda",
    "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda",
    "test_assets/schemaTests/usdGeom/meshes/5_face/5_face.usda",
    "test_assets/schemaTests/usdGeom/transforms/complex_transform.usda",
]


def _texture_of(material: UsdShade.Material) -> tuple[Path, str]:
    """Follow diffuseColor back to the UsdUVTexture file and the primvar its reader reads."""
    shader = material.ComputeSurfaceSource()[0]
    source = shader.GetInput("diffuseColor").GetConnectedSources()[0][0].source
    texture = UsdShade.Shader(source.GetPrim())
    file_value = texture.GetInput("file").Get()
    reader_src = texture.GetInput("st").GetConnectedSources()[0][0].source
    varname = UsdShade.Shader(reader_src.GetPrim()).GetInput("varname").Get()
    layer = material.GetPrim().GetPrimStack()[0].layer
    resolved = Path(file_value.resolvedPath or Path(layer.realPath).parent / file_value.path)
    return resolved, str(varname)


@pytest.mark.slow
@pytest.mark.parametrize("relative", REAL_SCENES, ids=lambda p: p.rsplit("/", 1)[-1])
def test_stylize_binds_every_texturable_mesh_of_a_real_scene(tmp_path, relative):
    from styletex_usd.scene.extract import scan_stage
    from styletex_usd.scene.validate import new_errors

    scene = SCENES_DIR / relative
    if not scene.is_file():
        pytest.skip(f"shared scene missing: {scene}")
    before = {p: p.read_bytes() for p in scene.parent.rglob("*") if p.is_file()}
    out = tmp_path / "out"

    result = invoke(
        [
            "stylize",
            str(scene),
            "--style",
            str(Path(__file__).parents[1] / "examples/styles/ink.png"),
            *FAST,
            "--resolution",
            "32",
            "-o",
            str(out),
            "--json",
            "--quiet",
        ]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["guidance"] == "embedded" and summary["failed"] == []

    input_stage = Usd.Stage.Open(str(scene))
    offered = scan_stage(input_stage).objects
    assert offered, "the scene should have texturable meshes"
    output = Usd.Stage.Open(summary["output_layer"])
    for mesh in offered:
        targets = mesh.instance_roots if mesh.instanced else [mesh.prim_path]
        for target in targets:
            # For instances, look at the mesh inside each instance (an instance proxy).
            inner = mesh.prim_path[len(mesh.instance_roots[0]) :] if mesh.instanced else ""
            prim = output.GetPrimAtPath(Sdf.Path(target + inner))
            material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            assert material, f"<{prim.GetPath()}> has no bound material"
            assert material.GetPath().name.startswith("StyleTex_"), f"<{prim.GetPath()}> kept {material.GetPath()}"
            texture, varname = _texture_of(material)
            assert texture.is_file(), texture
            assert prim.GetAttribute(f"primvars:{varname}").HasValue(), f"<{prim.GetPath()}> lacks {varname}"
    assert new_errors(input_stage, output) == []
    # The input folder is untouched, byte for byte.
    assert {p: p.read_bytes() for p in scene.parent.rglob("*") if p.is_file()} == before
