"""What ``stylize`` will do with each object's UVs, said before it runs (``inspect``).

The forecast reads the scene as ``prepare_run`` does (the same scan, style scale and texel density,
for the same preset and options) and lays each mesh out as ``stylize_object`` does (validated and
cleaned), then asks the one decision both use, ``geometry.texture_layout.choose_uvs``: the authored
set as it is, a UDIM set, new xatlas UVs, the authored islands repacked, or tile units. Nothing is
unwrapped: a layout the run would make (xatlas, repacked) is taken to fill ``PACKED_FILL`` of its
square, as the texel density takes it, so only a surface on the edge of ``max_resolution`` can be
told "estimated" and turn out otherwise.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import PipelineConfig
from ..errors import StyleTexError
from ..geometry.clean import clean_mesh, validate_mesh
from ..geometry.texture_layout import choose_uvs
from ..geometry.uv_unwrap import uv_problem


@dataclass(frozen=True)
class UVForecast:
    """Per prim: ``uv`` as the result will record it (``existing:st``, ``xatlas``,
    ``repacked:st``, ``tiled``), the ``primvar`` its new material reads, the ``layout`` kind of
    ``choose_uvs``, ``why`` (None for an authored set used as it is), ``estimated``; or ``error``
    (a mesh the run will fail on). ``texel_density`` is the run's (``TexelDensity.to_json``)."""

    objects: dict[str, dict[str, Any]]
    texel_density: dict[str, Any]
    # Per prim with a UV set that the run reads and lays out: ``uv_problem`` of it, the check's verdict
    # (None: usable). ``inspect``'s UV column says the same, from this one check.
    uv_problems: dict[str, str | None] = field(default_factory=dict)


def forecast_config(
    preset: str = "default",
    *,
    resolution: int | None = None,
    guidance: str | None = None,
    uv_repack: str | None = None,
) -> PipelineConfig:
    """The preset with the options that change how objects are laid out, as ``stylize`` takes them."""
    from ..config import load_preset

    return load_preset(preset).with_overrides(resolution=resolution, guidance=guidance, uv_repack=uv_repack)


def forecast_uvs(
    stage,
    config: PipelineConfig,
    *,
    include: list[str] | None = None,
    exclude: list[str] | None = None,
    uv_name: str | None = None,
    time: float | None = None,
    texel_density: float | None = None,
    style_scale: float | None = None,
    scan=None,
) -> UVForecast:
    """The UV decision ``stylize`` will take for every object of ``stage`` (see the module).
    ``scan``: the ``scan_stage(geometry=False)`` of the same options, when the caller has it.

    Copies are read once: meshes alike in what a layout depends on (their points, faces and UV set
    as authored, and the linear part of their world transform; a translation changes no area) share
    one read mesh, one estimate in the texel density and one decision."""
    from pxr import Usd, UsdGeom

    from ..guidance.registry import GUIDANCES
    from ..scene.extract import read_mesh, scan_stage
    from ..scene.uv_names import new_uv_names
    from .prepared import choose_style_scale, texel_density_of

    if scan is None:
        scan = scan_stage(stage, include=include, exclude=exclude, uv_name=uv_name, time=time, geometry=False)
    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    xforms = UsdGeom.XformCache(time_code)
    read: dict[bytes, object] = {}  # content key -> MeshData, or the error reading it
    meshes: dict[str, bytes] = {}
    for summary in scan.objects:
        prim = stage.GetPrimAtPath(summary.prim_path)
        key = _content_key(prim, summary.uv.name if summary.uv is not None else None, time_code, xforms)
        meshes[summary.prim_path] = key
        if key not in read:
            read[key] = read_mesh(stage, summary.prim_path, uv_name=uv_name, time=time, xform_cache=xforms)
    objects = [read[meshes[s.prim_path]] for s in scan.objects if read[meshes[s.prim_path]] is not None]
    scale, _ = choose_style_scale(objects, style_scale)
    density = texel_density_of(objects, config, texel_density, scale)
    tileable = bool(GUIDANCES.find(config.guidance).paints_texture)
    problems: dict[bytes, str | None] = {}  # the overlap check once per distinct UV layout
    decided: dict[bytes, dict[str, Any]] = {}
    out: dict[str, dict[str, Any]] = {}
    checked: dict[str, str | None] = {}
    for summary in scan.objects:
        key = meshes[summary.prim_path]
        mesh = read[key]
        if mesh is None:
            continue
        if key not in decided:
            decided[key] = _decide(mesh, density.value, config, tileable=tileable, problems=problems)
        plan = dict(decided[key])
        if plan.pop("checked", False):
            checked[summary.prim_path] = plan["problem"]
        plan.pop("problem", None)
        if "error" not in plan and not plan["uv"].startswith("existing:"):
            xatlas_name, other = new_uv_names(stage, summary.prim_path)
            plan["primvar"] = xatlas_name if plan["uv"] == "xatlas" else other
        out[summary.prim_path] = plan
    return UVForecast(out, density.to_json(), checked)


def _decide(mesh, density: float, config: PipelineConfig, *, tileable: bool, problems: dict) -> dict[str, Any]:
    """One mesh's forecast, laid out as ``stylize_object`` lays it out (validated, cleaned), with
    ``problem`` (its ``uv_problem``) and ``checked`` (whether the check ran) for ``forecast_uvs``.
    The cleaning's non-manifold count is skipped: it only adds a warning, never drops a triangle."""
    try:
        validate_mesh(mesh)
        mesh = clean_mesh(mesh, count_nonmanifold=False)
    except StyleTexError as exc:
        return {"error": str(exc)}
    problem: str | None = "no UVs"
    if mesh.uv is not None:
        corners = np.ascontiguousarray(mesh.uv.corners)
        digest = hashlib.sha1(f"{corners.dtype.str}{corners.shape}".encode() + corners.tobytes()).digest()
        if digest not in problems:
            problems[digest] = uv_problem(mesh)
        problem = problems[digest]
    choice = choose_uvs(mesh, density, config.bake, tileable=tileable, problem=problem)
    authored = mesh.uv.name if mesh.uv is not None else None
    return {
        "uv": choice.source(authored),
        "primvar": authored,  # a new set's primvar is named per prim (new_uv_names)
        "layout": choice.kind,
        "why": choice.why or None,
        "estimated": choice.estimated,
        "problem": problem,
        "checked": mesh.uv is not None,
    }


def _content_key(prim, uv: str | None, time_code, xforms) -> bytes:
    """What a mesh's layout depends on, read raw: points, faces, its UV set (values, indices,
    interpolation) and the linear part of its world transform."""
    digest = hashlib.sha1(str(prim.GetTypeName()).encode())
    names = ["points", "faceVertexCounts", "faceVertexIndices", "orientation", "holeIndices"]
    if uv is not None:
        names += [f"primvars:{uv}", f"primvars:{uv}:indices"]
    for name in names:
        attr = prim.GetAttribute(name)
        value = attr.Get(time_code) if attr else None
        try:  # USD's arrays hashed through the buffer protocol, not copied
            digest.update(memoryview(value) if value is not None else b"-")
        except (TypeError, BufferError):
            digest.update(repr(value).encode("utf-8"))
        digest.update(b"|")
    if uv is not None:
        attr = prim.GetAttribute(f"primvars:{uv}")
        digest.update(str(attr.GetMetadata("interpolation") if attr else "").encode("utf-8"))
    matrix = xforms.GetLocalToWorldTransform(prim)
    digest.update(repr([matrix[i][j] for i in range(3) for j in range(3)]).encode())
    return digest.digest()


def forecast_label(forecast: dict[str, Any] | None) -> str:
    """One line for the table where the run makes UVs the scan alone does not show (repacked,
    tiled): ``stylize: repacked:st -> new primvars:st_styletex (why)``."""
    if not forecast:
        return ""
    if "error" in forecast:
        return f"stylize: fails ({forecast['error']})"
    if forecast["uv"].startswith("existing:") or forecast["uv"] == "xatlas":
        return ""  # the UV column says so already, with why
    why = f" ({forecast['why']}{', estimated' if forecast['estimated'] else ''})" if forecast["why"] else ""
    return f"stylize: {forecast['uv']} -> new primvars:{forecast['primvar']}{why}"


def add_to_report(report: dict[str, Any], forecast: UVForecast) -> None:
    """``inspect``'s --json with the forecast: each object's ``uv_plan`` (``UVForecast.objects``),
    its ``new_uv`` (the set the output layer writes: xatlas, repacked or tiled, and its primvar;
    None when the authored set is read as it is) and the run's ``texel_density``."""
    for row in report["objects"]:
        plan = forecast.objects.get(row["prim"])
        row["uv_plan"] = plan
        if plan is not None and "error" not in plan:
            made = not plan["uv"].startswith("existing:")
            row["new_uv"] = {"source": plan["uv"], "primvar": plan["primvar"]} if made else None
    report["texel_density"] = forecast.texel_density
