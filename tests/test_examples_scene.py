"""The bundled example scene: generated deterministically, committed as generated, and holding the
features the pipeline must handle (checked through pxr, not by reading the generator)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from _paths import EXAMPLES_DIR
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade

SCENE_DIR = EXAMPLES_DIR / "scenes" / "market"
ROOT = SCENE_DIR / "market.usda"
FILES = ["market.usda", "props/apple.usda", "props/lantern.usda"]


def load_generator():
    spec = importlib.util.spec_from_file_location("make_example_scene", EXAMPLES_DIR / "make_example_scene.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def stage():
    return Usd.Stage.Open(str(ROOT))


def meshes(stage):
    return [p for p in stage.Traverse(Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Mesh)]


def test_generator_is_deterministic_and_matches_the_committed_files(tmp_path):
    generator = load_generator()
    first = generator.generate(tmp_path / "a")
    generator.generate(tmp_path / "b")
    assert [p.relative_to(tmp_path / "a").as_posix() for p in first] == FILES
    for name in FILES:
        fresh = (tmp_path / "a" / name).read_bytes()
        assert fresh == (tmp_path / "b" / name).read_bytes(), name
        assert fresh == (SCENE_DIR / name).read_bytes(), f"{name} is stale: rerun examples/make_example_scene.py"
    assert not list((tmp_path / "a").rglob(".tmp-*"))


def test_root_layer_metadata_and_kinds(stage):
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    market = stage.GetDefaultPrim()
    assert market.GetPath() == Sdf.Path("/Market")
    assert Usd.ModelAPI(market).GetKind() == Kind.Tokens.assembly
    components = [p for p in market.GetChildren() if Usd.ModelAPI(p).GetKind() == Kind.Tokens.component]
    assert len(components) >= 6


def test_at_least_six_props_of_reasonable_size_and_a_few_thousand_triangles(stage):
    prims = meshes(stage)
    editable = [p for p in prims if not p.IsInstanceProxy()]
    assert len(editable) >= 6 and len(prims) > len(editable)  # plus the instanced prop
    triangles = 0
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    for prim in prims:
        counts = np.asarray(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
        triangles += int((counts - 2).sum())
        size = cache.ComputeWorldBound(prim).ComputeAlignedRange().GetSize()
        assert 5.0 < max(size) < 300.0, (prim.GetPath(), size)  # centimetres: props, not planets
    assert 1000 < triangles < 5000


def test_uv_variety(stage):
    kinds = {}
    for prim in meshes(stage):
        uv_sets = [
            pv
            for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvars()
            if pv.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
        ]
        kinds[str(prim.GetPath())] = uv_sets
    with_uvs = {p: s for p, s in kinds.items() if s}
    without = [p for p, s in kinds.items() if not s]
    assert len(without) >= 2
    st_sets = [pv for sets in with_uvs.values() for pv in sets if pv.GetPrimvarName() == "st"]
    assert all(pv.GetInterpolation() == UsdGeom.Tokens.faceVarying for sets in with_uvs.values() for pv in sets)
    assert any(pv.IsIndexed() for pv in st_sets)
    assert any(not pv.IsIndexed() for pv in st_sets)
    assert any(pv.GetPrimvarName() != "st" for sets in with_uvs.values() for pv in sets)
    for sets in with_uvs.values():  # every UV lies in [0, 1]^2, flattened to one value per corner
        for pv in sets:
            flat = np.asarray(pv.ComputeFlattened())
            assert flat.min() >= 0.0 and flat.max() <= 1.0


def test_ngons_including_concave_ones(stage):
    concave = 0
    ngons = 0
    for prim in meshes(stage):
        mesh = UsdGeom.Mesh(prim)
        points = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
        counts = mesh.GetFaceVertexCountsAttr().Get()
        indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        offset = 0
        for count in counts:
            face = points[indices[offset : offset + count]]
            offset += count
            if count <= 4:
                continue
            ngons += 1
            normal = sum(np.cross(face[i], face[(i + 1) % count]) for i in range(count))
            turns = [
                np.dot(np.cross(face[i] - face[i - 1], face[(i + 1) % count] - face[i]), normal) for i in range(count)
            ]
            concave += any(t < -1e-9 for t in turns)
    assert ngons >= 4 and concave >= 2


def test_material_bind_subsets_with_their_own_materials(stage):
    found = []
    for prim in meshes(stage):
        for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
            material, _ = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()
            found.append(str(material.GetPath()))
    assert len(found) >= 2 and len(set(found)) == len(found)


def test_instanced_prop_has_one_mesh_with_uvs_in_its_prototype(stage):
    instances = [p for p in stage.Traverse() if p.IsInstance()]
    assert len(instances) >= 3
    prototypes = {p.GetPrototype() for p in instances}
    assert len(prototypes) == 1
    (prototype,) = prototypes
    inside = [p for p in Usd.PrimRange(prototype) if p.IsA(UsdGeom.Mesh)]
    assert len(inside) == 1
    assert UsdGeom.PrimvarsAPI(inside[0]).HasPrimvar("st")
    for inst in instances:
        arcs = inst.GetMetadata("references")
        items = list(arcs.prependedItems) + list(arcs.explicitItems) + list(arcs.appendedItems)
        assert any(r.assetPath.endswith("apple.usda") for r in items)


def test_zup_inch_layer_is_referenced_and_stood_up(stage):
    layer = Sdf.Layer.FindOrOpen(str(SCENE_DIR / "props" / "lantern.usda"))
    assert layer.pseudoRoot.GetInfo("upAxis") == "Z"
    assert layer.pseudoRoot.GetInfo("metersPerUnit") == pytest.approx(0.0254)
    lantern = [p for p in meshes(stage) if "Lantern" in str(p.GetPath())]
    assert len(lantern) == 1
    local = np.asarray(UsdGeom.Mesh(lantern[0]).GetPointsAttr().Get(), dtype=np.float64)
    world = UsdGeom.Xformable(lantern[0]).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    # The asset's +Z (its up) must map to the root's +Y, and inches to centimetres.
    up = world.TransformDir(Gf.Vec3d(0, 0, 1))
    assert up[1] == pytest.approx(2.54) and abs(up[0]) < 1e-9 and abs(up[2]) < 1e-9
    height = np.ptp(local[:, 2]) * 2.54
    bounds = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(lantern[0])
    assert bounds.ComputeAlignedRange().GetSize()[1] == pytest.approx(height, rel=1e-4)


def test_existing_materials_and_a_mesh_without_any(stage):
    bound = {}
    for prim in meshes(stage):
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        bound[str(prim.GetPath())] = material
    assert sum(1 for m in bound.values() if m) >= 3
    assert any(not m for m in bound.values())
    for material in (m for m in bound.values() if m):
        surface = material.ComputeSurfaceSource()[0]
        assert surface and surface.GetIdAttr().Get() == "UsdPreviewSurface"
