"""Result records of a run that did not run: what the layer writer and the previews read, for a
texture the caller has written in the run's layout (``objects/<slug>/basecolor.png``). The preview
bench and the layer and preview tests time or check those steps alone, on any scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from styletex_usd.results import ObjectResult
from styletex_usd.scene.write_layer import material_path_for


def stand_in_result(stage, mesh, texture: Path, rng: np.random.Generator, *, status: str = "ok", **fields):
    """``mesh``'s record as if a run had written ``texture``: a mesh without UVs gets random st values
    beside the texture (``st.npy``, drawn from ``rng``), as the run's new UVs would be."""
    values = None
    if mesh.uv is None:
        np.save(texture.parent / "st.npy", rng.uniform(0, 1, (mesh.face_vertex_count, 2)).astype(np.float32))
        values = "st.npy"
    return ObjectResult(
        prim=mesh.prim_path,
        name=mesh.name,
        key="k",
        status=status,
        texture=[str(texture)],
        material=material_path_for(stage, mesh.prim_path),
        uv="xatlas" if mesh.uv is None else mesh.uv.source,
        uv_primvar=mesh.uv.name if mesh.uv is not None else "st",
        uv_values=values,
        bind_targets=list(mesh.instance_roots) if mesh.instanced else [mesh.prim_path],
        subsets=[s.path for s in mesh.subsets if s.family == "materialBind"],
        **fields,
    )
