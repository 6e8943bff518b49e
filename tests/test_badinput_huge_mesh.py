"""A mesh of a million triangles is textured, within bounded memory (peak resident size measured)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import FAST, STYLE_IMAGE, styletex_exe

pytestmark = pytest.mark.slow

#: Generous for a 1M-triangle mesh (points, triangles, UV corners, keys, G-buffers); measured ~1 GiB.
PEAK_LIMIT_MIB = 3072


def write_terrain(path: Path, quads_per_side: int) -> int:
    from pxr import Sdf, Usd, UsdGeom, Vt

    n = quads_per_side
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    zs, xs = np.mgrid[0 : n + 1, 0 : n + 1]
    x, z = xs.ravel() / n, zs.ravel() / n
    points = np.stack([x, 0.1 * np.sin(6 * x) * np.cos(5 * z), z], axis=1).astype(np.float32)
    first = (np.arange(n)[None, :] + (n + 1) * np.arange(n)[:, None]).ravel()
    quads = np.stack([first, first + n + 1, first + n + 2, first + 1], axis=1).astype(np.int32)
    mesh = UsdGeom.Mesh.Define(stage, "/World/Terrain")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(quads), 4, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(quads.ravel()))
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray.FromNumpy(np.stack([x, z], axis=1).astype(np.float32)))
    stage.GetRootLayer().Save()
    return 2 * len(quads)


def test_a_million_triangles_work_within_memory(tmp_path):
    scene = tmp_path / "terrain.usdc"
    assert write_terrain(scene, 708) > 1_000_000
    command = [
        *styletex_exe(),
        "stylize",
        str(scene),
        "--style",
        str(STYLE_IMAGE),
        *FAST,
        "-o",
        str(tmp_path / "out"),
        "--json",
        "--quiet",
    ]
    # A wrapper process whose only child is the run: its RUSAGE_CHILDREN maxrss is the run's peak.
    wrapper = (
        "import json, resource, subprocess, sys; p = subprocess.run(sys.argv[1:], capture_output=True, "
        "text=True); print(json.dumps({'rc': p.returncode, 'out': p.stdout, 'err': p.stderr, "
        "'peak_mib': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))"
    )
    done = json.loads(
        subprocess.run(
            [sys.executable, "-c", wrapper, *command], capture_output=True, text=True, check=True, timeout=600
        ).stdout
    )
    assert done["rc"] == 0, done["err"]
    (record,) = json.loads(done["out"])["objects"]
    assert record["status"] == "ok" and record["uv"] == "existing:st"
    assert all(Path(t).is_file() for t in record["texture"])
    assert done["peak_mib"] < PEAK_LIMIT_MIB, f"peak resident memory {done['peak_mib']:.0f} MiB"
