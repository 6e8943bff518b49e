"""Texture-coordinate primvars: which one to use, and its values at every triangle corner.

Choice order: the ``--uv`` name when the mesh has it; ``st``; then any texCoord2 primvar; then a
float2 primvar named like a UV set (``st*``, ``uv*``, ``map*``). Ties go by name, so the choice
never depends on authoring order. Flattening handles every interpolation, indexed or not, without
``ComputeFlattened`` so that the authored element counts can be checked and reported.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pxr import Sdf, UsdGeom

from ..datatypes import UVSet

if TYPE_CHECKING:  # numpy is imported where values are flattened: choosing a primvar needs none
    import numpy as np

UV_LIKE_NAMES = ("st*", "uv*", "map*", "UV*", "Map*")


@dataclass
class UVCandidate:
    name: str  # without "primvars:"
    primvar: object  # UsdGeom.Primvar
    type_name: str


TEXCOORD_TYPES = frozenset(
    {Sdf.ValueTypeNames.TexCoord2fArray, Sdf.ValueTypeNames.TexCoord2dArray, Sdf.ValueTypeNames.TexCoord2hArray}
)
FLOAT2_TYPES = frozenset(
    {Sdf.ValueTypeNames.Float2Array, Sdf.ValueTypeNames.Double2Array, Sdf.ValueTypeNames.Half2Array}
)
UV_TYPES = TEXCOORD_TYPES | FLOAT2_TYPES


def uv_candidates(mesh_prim) -> list[UVCandidate]:
    """Every primvar of the prim that can hold texture coordinates, in choice order (minus --uv)."""
    texcoord_types, float2_types = TEXCOORD_TYPES, FLOAT2_TYPES
    st, texcoords, named = [], [], []
    for primvar in UsdGeom.PrimvarsAPI(mesh_prim).GetPrimvarsWithValues():
        type_name = primvar.GetTypeName()
        if type_name not in texcoord_types and type_name not in float2_types:
            continue
        name = str(primvar.GetPrimvarName())
        candidate = UVCandidate(name, primvar, str(type_name))
        if name == "st":
            st.append(candidate)
        elif type_name in texcoord_types:
            texcoords.append(candidate)
        elif any(fnmatch.fnmatchcase(name, pattern) for pattern in UV_LIKE_NAMES):
            named.append(candidate)
    return st + sorted(texcoords, key=lambda c: c.name) + sorted(named, key=lambda c: c.name)


def choose_uv(mesh_prim, uv_name: str | None) -> tuple[UVCandidate | None, list[str]]:
    """The primvar to texture through, and warnings (a requested --uv name the mesh lacks)."""
    warnings: list[str] = []
    if not uv_name:
        # Fast path for the usual case: "st" is there and holds texture coordinates.
        attr = mesh_prim.GetAttribute("primvars:st")
        if attr and attr.HasValue() and attr.GetTypeName() in UV_TYPES:
            return UVCandidate("st", UsdGeom.Primvar(attr), str(attr.GetTypeName())), warnings
    candidates = uv_candidates(mesh_prim)
    if uv_name:
        primvar = UsdGeom.PrimvarsAPI(mesh_prim).GetPrimvar(uv_name)
        if primvar and primvar.HasValue():
            return UVCandidate(uv_name, primvar, str(primvar.GetTypeName())), warnings
        has = ", ".join(c.name for c in candidates) or "none"
        fallback = candidates[0].name if candidates else "xatlas"
        warnings.append(
            f"<{mesh_prim.GetPath()}> has no primvar '{uv_name}' (--uv); its UV primvars: "
            f"{has}; using {fallback} instead"
        )
    return (candidates[0] if candidates else None), warnings


@dataclass
class UVSummary:
    """What ``scan_stage(geometry=False)`` knows of a usable UV set: no corners computed."""

    name: str
    interpolation: str
    source: str


def read_uv_set(
    candidate: UVCandidate,
    time,
    *,
    point_count: int,
    face_count: int,
    face_vertex_count: int,
    triangles: np.ndarray | None,
    corner_face_vertex: np.ndarray | None,
    triangle_face: np.ndarray | None,
    prim_path: str,
    face_vertex_indices: np.ndarray | None = None,
) -> tuple[UVSet | UVSummary | None, list[str]]:
    """Flatten the primvar through the triangulation into (F, 3, 2) corners.

    Returns (None, [warning]) when the values cannot be used (wrong element count, bad indices,
    NaN/inf, all identical such as all-zero): the mesh then gets automatic UVs.

    Without a triangulation (``triangles is None``; ``face_vertex_indices`` given instead) the same
    checks run on the values the corners would take (every face-vertex, face or referenced point
    appears in some triangle corner), and a UVSummary is returned: same verdict, no corners.
    """
    import numpy as np

    # Read through the attributes rather than the Primvar wrapper: half the calls, and a scene of
    # many small meshes spends its time in exactly these calls.
    attr = candidate.primvar.GetAttr()
    element_values, interpolation, problem = primvar_elements(
        attr, time, 2, point_count=point_count, face_count=face_count, face_vertex_count=face_vertex_count
    )
    label = f"<{prim_path}> UV primvar '{candidate.name}' ({interpolation})"
    if problem:
        return None, [f"{label} {problem}; using automatic UVs"]

    if triangles is None:
        if interpolation in ("vertex", "varying"):
            used = element_values[face_vertex_indices]
        else:
            used = element_values[:1] if interpolation == "constant" else element_values
        problem = _unusable(used, label)
        if problem:
            return None, [problem]
        return UVSummary(candidate.name, interpolation, f"existing:{candidate.name}"), []

    corners = flatten_to_corners(element_values, interpolation, triangles, corner_face_vertex, triangle_face)
    problem = _unusable(corners.reshape(-1, 2), label)
    if problem:
        return None, [problem]
    uv = UVSet(
        name=candidate.name,
        interpolation=interpolation,
        corners=corners.astype(np.float32),
        source=f"existing:{candidate.name}",
    )
    return uv, []


def primvar_elements(
    attr, time, width: int, *, point_count: int, face_count: int, face_vertex_count: int
) -> tuple[np.ndarray | None, str, str | None]:
    """A primvar attribute's values per element of its interpolation, indices applied.

    Returns ``(values (N, width) float64, interpolation, None)``, or ``(None, interpolation,
    problem)`` where ``problem`` completes a sentence about the primvar ("has no value at this
    time"): no value, values that are not ``width``-vectors of numbers, indices out of range, an
    unknown interpolation, or an element count the interpolation does not allow.
    """
    import numpy as np

    interpolation = str(attr.GetMetadata("interpolation") or UsdGeom.Tokens.constant)
    raw = attr.Get(time)
    if raw is None:
        return None, interpolation, "has no value at this time"
    try:
        values = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        values = None
    if values is None or values.ndim > 2 or values.size % width or (values.ndim == 2 and values.shape[1] != width):
        return None, interpolation, f"holds {attr.GetTypeName()} values where {width}-vectors are needed"
    values = values.reshape(-1, width)
    indices_attr = attr.GetPrim().GetAttribute(attr.GetName() + ":indices")
    indices = indices_attr.Get(time) if indices_attr and indices_attr.HasValue() else None
    if indices is not None:
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        if indices.size and (indices.min() < 0 or indices.max() >= values.shape[0]):
            return None, interpolation, f"has indices outside its {values.shape[0]} values"
        values = values[indices]

    expected = {
        "faceVarying": face_vertex_count,
        "vertex": point_count,
        "varying": point_count,
        "uniform": face_count,
        "constant": 1,
    }.get(interpolation)
    if expected is None:
        return None, interpolation, "has an unknown interpolation"
    count = values.shape[0]
    if count < expected or (interpolation != "constant" and count != expected):
        return None, interpolation, f"has {count} elements where {interpolation} needs {expected}"
    return values, interpolation, None


def flatten_to_corners(
    element_values: np.ndarray,
    interpolation: str,
    triangles: np.ndarray,
    corner_face_vertex: np.ndarray,
    triangle_face: np.ndarray,
) -> np.ndarray:
    """(F, 3, width) values at every triangle corner, from ``primvar_elements``'s checked values."""
    import numpy as np

    if interpolation == "faceVarying":
        return element_values[corner_face_vertex]
    if interpolation in ("vertex", "varying"):
        return element_values[triangles]
    if interpolation == "uniform":
        return np.repeat(element_values[triangle_face][:, None, :], 3, axis=1)
    width = element_values.shape[1]
    return np.broadcast_to(element_values[0], (triangles.shape[0], 3, width)).copy()  # constant


def _unusable(values: np.ndarray, label: str) -> str | None:
    """Why (N, 2) UV values cannot texture anything (NaN/inf, all one value such as all zero)."""
    import numpy as np

    if not values.size:
        return None
    if not np.isfinite(values).all():
        return f"{label} holds NaN or infinite values; using automatic UVs"
    if (values == values[0]).all():
        what = "all zero" if not values.any() else "all the same value"
        return f"{label} is {what}; using automatic UVs"
    return None
