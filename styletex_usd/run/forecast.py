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

from dataclasses import dataclass
from typing import Any

from ..config import PipelineConfig


@dataclass(frozen=True)
class UVForecast:
    """Per prim: ``uv`` as the result will record it (``existing:st``, ``xatlas``,
    ``repacked:st``, ``tiled``), the ``primvar`` its new material reads, the ``layout`` kind of
    ``choose_uvs``, ``why`` (None for an authored set used as it is), ``estimated``; or ``error``
    (a mesh the run will fail on). ``texel_density`` is the run's (``TexelDensity.to_json``)."""

    objects: dict[str, dict[str, Any]]
    texel_density: dict[str, Any]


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
) -> UVForecast:
    """The UV decision ``stylize`` will take for every object of ``stage`` (see the module)."""
    import hashlib

    import numpy as np

    from ..errors import StyleTexError
    from ..geometry.clean import clean_mesh, validate_mesh
    from ..geometry.texture_layout import choose_uvs
    from ..geometry.uv_unwrap import uv_problem
    from ..guidance.registry import GUIDANCES
    from ..scene.extract import scan_stage
    from ..scene.write_layer import new_uv_names
    from .prepared import choose_style_scale, texel_density_of

    scan = scan_stage(stage, include=include, exclude=exclude, uv_name=uv_name, time=time)
    scale, _ = choose_style_scale(scan.objects, style_scale)
    density = texel_density_of(scan.objects, config, texel_density, scale)
    tileable = bool(GUIDANCES.find(config.guidance).paints_texture)
    problems: dict[bytes, str | None] = {}  # the overlap check once per distinct UV layout
    objects: dict[str, dict[str, Any]] = {}
    for mesh in scan.objects:
        try:
            validate_mesh(mesh)
            mesh = clean_mesh(mesh)
        except StyleTexError as exc:
            objects[mesh.prim_path] = {"error": str(exc)}
            continue
        problem: str | None = "no UVs"
        if mesh.uv is not None:
            corners = np.ascontiguousarray(mesh.uv.corners)
            key = hashlib.sha1(f"{corners.dtype.str}{corners.shape}".encode() + corners.tobytes()).digest()
            if key not in problems:
                problems[key] = uv_problem(mesh)
            problem = problems[key]
        choice = choose_uvs(mesh, density.value, config.bake, tileable=tileable, problem=problem)
        authored = mesh.uv.name if mesh.uv is not None else None
        source = choice.source(authored)
        if source.startswith("existing:"):
            primvar = authored
        else:
            xatlas_name, other = new_uv_names(stage, mesh.prim_path)
            primvar = xatlas_name if source == "xatlas" else other
        objects[mesh.prim_path] = {
            "uv": source,
            "primvar": primvar,
            "layout": choice.kind,
            "why": choice.why or None,
            "estimated": choice.estimated,
        }
    return UVForecast(objects, density.to_json())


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
