"""The output layer over real third-party scenes (``../shared/scenes``): with a fake result for every
mesh the scan finds, every one ends up bound to its new material (through its instance roots when
instanced, material-bind subsets included), the texture resolves, the UV primvar the material reads
exists, and validation reports nothing the input did not already report. No optimisation runs, so
this checks the writer against what real USD looks like, quickly."""

from __future__ import annotations

import numpy as np
import pytest
from _paths import SCENES_DIR
from pxr import Usd, UsdGeom, UsdShade

from benchmarks.evaluate.stand_ins import stand_in_result
from styletex_usd.io.images import write_texture
from styletex_usd.naming import prim_slug
from styletex_usd.results import ObjectResult
from styletex_usd.scene.material_edit import base_color_texture
from styletex_usd.scene.validate import new_errors
from styletex_usd.scene.write_layer import write_output_layer

SCENES = [
    "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/vehicleVariants.usda",
    "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda",
    "docs/PrimvarInterpolation/primvar_interpolation.usda",
    "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda",
    "test_assets/schemaTests/usdGeom/meshes/mixed_faceVertexCounts/mixed.usda",
]


def results_for(stage: Usd.Stage, objects, outdir) -> list[ObjectResult]:
    results = []
    color = np.full((4, 4, 3), 0.6, dtype=np.float32)
    for mesh in objects:
        folder = outdir / "objects" / prim_slug(mesh.prim_path)
        write_texture(folder / "basecolor.png", color, "png")
        texture = (folder / "basecolor.png").resolve()
        results.append(stand_in_result(stage, mesh, texture, np.random.default_rng(1), guidance="embedded"))
    return results


@pytest.mark.parametrize("relative", SCENES, ids=lambda p: p.rsplit("/", 1)[-1])
def test_every_scanned_mesh_renders_with_its_new_material(tmp_path, relative):
    from styletex_usd.scene.extract import scan_stage

    scene = SCENES_DIR / relative
    if not scene.is_file():
        pytest.skip(f"shared scene missing: {scene}")
    stage = Usd.Stage.Open(str(scene))
    objects = scan_stage(stage).objects
    assert objects
    outdir = tmp_path / "out"
    results = results_for(stage, objects, outdir)
    layer = outdir / f"{scene.stem}.styletex.usda"
    write_output_layer(stage, scene, layer, results)
    out = Usd.Stage.Open(str(layer))
    for mesh, result in zip(objects, results, strict=True):
        prims = [out.GetPrimAtPath(result.prim)]
        if mesh.instanced:  # every instance, through its proxy of the prototype mesh
            first = next(r for r in mesh.instance_roots if result.prim.startswith(r + "/"))
            prims = [out.GetPrimAtPath(root + result.prim[len(first) :]) for root in mesh.instance_roots]
        for prim in prims:
            material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            assert material and str(material.GetPath()) == result.material, prim.GetPath()
            assert UsdGeom.PrimvarsAPI(prim).HasPrimvar(result.uv_primvar), prim.GetPath()
        for subset in result.subsets:
            material, _ = UsdShade.MaterialBindingAPI(out.GetPrimAtPath(subset)).ComputeBoundMaterial()
            assert material.GetPrim().GetCustomDataByKey("styletex:sourcePrim") == result.prim, subset
        shader = base_color_texture(UsdShade.Material(out.GetPrimAtPath(result.material)))
        assert shader.GetInput("file").Get().resolvedPath, result.prim
    assert new_errors(stage, out) == []
