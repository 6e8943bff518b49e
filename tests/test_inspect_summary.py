"""``inspect``'s quick read of sound meshes gives exactly the summaries, skips, invalid meshes and
warnings of the full one-by-one read, and needs no numpy."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
from _paths import EXAMPLES_DIR, SCENES_DIR
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from styletex_usd.scene import extract
from styletex_usd.scene.stage_io import open_stage


def tricky_stage() -> Usd.Stage:
    """Sound meshes of every UV interpolation beside bad ones of every kind the quick read must leave
    to the full read, and one under an invisible parent."""
    stage = Usd.Stage.CreateInMemory()
    quad = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]

    def mesh(path, points=quad, counts=(4,), indices=(0, 1, 2, 3), st=None, interp="faceVarying", indexed=None):
        m = UsdGeom.Mesh.Define(stage, path)
        m.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points]))
        m.CreateFaceVertexCountsAttr(Vt.IntArray(list(counts)))
        m.CreateFaceVertexIndicesAttr(Vt.IntArray(list(indices)))
        if st is not None:
            primvar = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, interp)
            primvar.Set(Vt.Vec2fArray([Gf.Vec2f(*uv) for uv in st]))
            if indexed is not None:
                primvar.SetIndices(Vt.IntArray(indexed))
        return m

    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    mesh("/S/FaceVarying", st=corners)
    mesh("/S/Vertex", st=corners, interp="vertex")
    mesh("/S/Uniform", st=[(0.5, 0.5)], interp="uniform")  # one face, one value: "all the same"
    mesh(
        "/S/TwoFacesUniform",
        points=[*quad, (2, 0, 0)],
        counts=(4, 3),
        indices=(0, 1, 2, 3, 1, 4, 2),
        st=[(0, 0), (1, 1)],
        interp="uniform",
    )
    mesh("/S/Constant", st=[(0.2, 0.3)], interp="constant")
    mesh("/S/Indexed", st=[(0, 0), (1, 0), (1, 1), (0, 1)], indexed=[0, 1, 2, 3])
    mesh("/S/IndexedOut", st=[(0, 0), (1, 0)], indexed=[0, 1, 5, 1])
    mesh("/S/VertexUnusedPoint", points=[*quad, (9, 9, 9)], st=[*corners, (0.5, 0.5)], interp="vertex")
    mesh("/S/WrongCount", st=corners[:3])
    mesh("/S/NanUV", st=[(0, 0), (float("nan"), 0), (1, 1), (0, 1)])
    mesh("/S/ZeroUV", st=[(0, 0)] * 4)
    mesh("/S/NoUV")
    mesh("/S/Triangle", points=quad[:3], counts=(3,), indices=(0, 1, 2), st=corners[:3])
    mesh("/S/NanPoint", points=[(float("nan"), 0, 0), *quad[1:]], st=corners)
    mesh("/S/NanUnusedPoint", points=[*quad, (float("nan"), 0, 0)], st=corners)
    mesh("/S/IndexOut", indices=(0, 1, 2, 7), st=corners)
    mesh("/S/CountsShort", counts=(4, 3), st=corners)
    mesh("/S/TwoGon", counts=(2, 2), st=corners)
    mesh("/S/NoFaces", counts=(), indices=())
    mesh("/S/NoPoints", points=[], st=corners)
    subsetted = mesh(
        "/S/Subsets",
        points=[*quad, (2, 0, 0)],
        counts=(4, 3),
        indices=(0, 1, 2, 3, 1, 4, 2),
        st=[*corners, (0, 0), (1, 0), (1, 1)],
    )
    UsdGeom.Subset.CreateGeomSubset(subsetted, "top", UsdGeom.Tokens.face, Vt.IntArray([1, 1, 9]), "materialBind")
    far = mesh("/S/Far", st=corners)
    UsdGeom.Xformable(far).AddScaleOp().Set(Gf.Vec3f(float("inf"), 1, 1))
    UsdGeom.Imageable(mesh("/Hidden/Mesh", st=corners)).MakeInvisible()
    return stage


def full_read(monkeypatch, stage, **kwargs) -> extract.Scan:
    with monkeypatch.context() as patched:
        patched.setattr(extract, "_quick_summary", lambda *args: None)
        return extract.scan_stage(stage, geometry=False, **kwargs)


def as_data(scan: extract.Scan) -> dict:
    return {
        "objects": [dataclasses.asdict(o) for o in scan.objects],
        "skipped": scan.skipped,
        "invalid": scan.invalid,
        "warnings": scan.warnings,
    }


@pytest.mark.parametrize("uv_name", [None, "st", "map1"])
def test_the_quick_read_equals_the_full_read(monkeypatch, uv_name):
    stage = tricky_stage()
    quick = extract.scan_stage(stage, geometry=False, uv_name=uv_name)
    assert as_data(quick) == as_data(full_read(monkeypatch, stage, uv_name=uv_name))
    # The scene holds both kinds: sound meshes summarised, bad ones reported.
    assert {"/S/FaceVarying", "/S/Vertex", "/S/Subsets"} <= {o.prim_path for o in quick.objects}
    assert {"/S/NanPoint", "/S/IndexOut", "/S/CountsShort", "/S/Far"} <= {p for p, _ in quick.invalid}


def test_the_quick_read_takes_the_sound_meshes(monkeypatch):
    """Counted: the sound meshes of the usual kind never reach the full read."""
    stage = tricky_stage()
    full = []
    real = extract._MeshReader._summary

    def counting(self, prim, mesh, path, *args):
        full.append(path)
        return real(self, prim, mesh, path, *args)

    monkeypatch.setattr(extract._MeshReader, "_summary", counting)
    extract.scan_stage(stage, geometry=False)
    assert not {"/S/FaceVarying", "/S/Vertex", "/S/TwoFacesUniform", "/S/NoUV", "/S/Subsets"} & set(full)
    assert {"/S/NanUV", "/S/ZeroUV", "/S/Indexed", "/S/NanPoint", "/S/Far"} <= set(full)


REAL_SCENES = [
    EXAMPLES_DIR / "scenes" / "market" / "market.usda",
    SCENES_DIR / "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda",
    SCENES_DIR / "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda",
    SCENES_DIR / "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/4wd/asset/4wdFullAsset.usda",
]


@pytest.mark.parametrize("path", REAL_SCENES, ids=lambda p: p.stem)
def test_real_scenes_read_alike(monkeypatch, path: Path):
    if not path.is_file():
        pytest.skip(f"scene missing: {path}")
    stage = open_stage(path)
    assert as_data(extract.scan_stage(stage, geometry=False)) == as_data(full_read(monkeypatch, stage))


def test_scanning_a_sound_scene_imports_no_numpy(tmp_path):
    """The scan ``inspect`` runs first needs no numpy; only telling whether a UV set's islands
    overlap reads the triangles (``test_cli_told``)."""
    from _farm_scene import write_scene

    scene = write_scene(tmp_path / "props.usda", ["Crate", "Barrel", "Lamp"])
    code = (
        "import sys\nfrom styletex_usd.scene.extract import scan_stage\n"
        "from styletex_usd.scene.stage_io import open_stage\n"
        f"scan = scan_stage(open_stage({str(scene)!r}), geometry=False)\n"
        "assert [m.name for m in scan.objects] == ['Crate', 'Barrel', 'Lamp'], scan.objects\n"
        "print('numpy' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"
