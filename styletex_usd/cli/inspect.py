"""``styletex-usd inspect``: what the tool would texture in a scene, and what it would skip and why.

Reads the scene exactly as ``stylize`` does (same scan, same prompt resolution), writes nothing.
The table goes to stderr; ``--json`` prints one object on stdout instead.
"""

from __future__ import annotations

import json
from typing import Any

import typer

from . import options as opt


def inspect_command(
    scene: opt.Scene,
    prim: opt.Prim = (),
    exclude: opt.Exclude = (),
    uv: opt.UV = None,
    time: opt.Time = None,
    style: opt.Style = (),
    prompt: opt.Prompt = "{name}, {style}",
    style_prompt: opt.StylePrompt = None,
    style_content: opt.StyleContent = "",
    json_out: opt.Json = False,
    debug: opt.Debug = False,
) -> None:
    """List every mesh of SCENE the tool would texture (triangles, UVs, instancing, subsets, material,
    prompt) and every prim it would skip, with the reason."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(json_mode=json_out)
    with handle_errors(out, debug):
        from ..scene.extract import scan_stage
        from ..scene.prompts import check_template
        from ..scene.stage_io import open_stage
        from .stylize import parse_style_options

        check_template(prompt)
        default_style, overrides = parse_style_options(list(style))
        stage = open_stage(scene)
        # Inspect shows no geometry, so it skips triangulating and transforming (same verdicts).
        scan = scan_stage(stage, include=list(prim), exclude=list(exclude), uv_name=uv, time=time, geometry=False)
        settings = object_settings(
            stage,
            scan.objects,
            default_style=default_style,
            overrides=overrides,
            default_content=style_content,
            prompt_template=prompt,
            style_prompt=style_prompt,
        )
        report = scan_report(scan, settings, looks=old_looks(stage, scan.objects, time))
        if json_out:
            out.print_json(json.dumps(report, indent=2))
        else:
            print_report(out, report)


def object_settings(
    stage, objects, *, default_style, overrides, default_content, prompt_template, style_prompt
) -> dict[str, dict[str, Any]]:
    """Style, content prompt and prompt per object, as stylize would resolve them.

    Without any style image the scan is still worth showing: the prompt is then filled with the
    --style-prompt words, or a "<style>" placeholder, and the missing style is said per object.
    """
    from ..errors import StyleTexError
    from ..scene.prompts import fill_template, object_name, resolve_object_texts

    def row(text) -> dict[str, Any]:
        return {
            "style": str(text.style_path),
            "style_source": text.style_source,
            "content_prompt": text.content_prompt,
            "prompt": text.prompt,
            "style_error": None,
        }

    options = {
        "default_style": default_style,
        "style_overrides": overrides,
        "default_content": default_content,
        "prompt_template": prompt_template,
        "style_prompt": style_prompt,
    }
    try:  # the usual case, in one pass (ancestor lookups are shared)
        return {path: row(text) for path, text in resolve_object_texts(stage, objects, **options).items()}
    except StyleTexError:
        pass
    rows: dict[str, dict[str, Any]] = {}
    for mesh in objects:  # some object has no style (or a bad one): say so per object
        try:
            rows[mesh.prim_path] = row(resolve_object_texts(stage, [mesh], **options)[mesh.prim_path])
        except StyleTexError as exc:
            rows[mesh.prim_path] = {
                "style": None,
                "style_source": None,
                "content_prompt": "",
                "prompt": fill_template(prompt_template, object_name(mesh.prim_path), style_prompt or "<style>"),
                "style_error": str(exc),
            }
    return rows


def old_looks(stage, objects, time) -> dict[str, dict[str, Any]]:
    """Where each object's old look comes from (its material's surface, displayColor, none) and the
    texture it reads, for the mesh and each of its material subsets; what ``stylize`` guides by."""
    from pxr import Usd

    from ..scene.look_source import describe

    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    looks: dict[str, dict[str, Any]] = {}
    for mesh in objects:
        for path in [mesh.prim_path, *(s.path for s in mesh.subsets if s.family == "materialBind")]:
            prim = stage.GetPrimAtPath(path)
            if prim:
                looks[path] = describe(stage, prim, time_code)
    return looks


def look_label(look: dict[str, Any] | None) -> str:
    if not look:
        return "-"
    return look["source"] + (f"\n{look['texture']}" if look.get("texture") else "")


def uv_label(mesh) -> str:
    return f"{mesh.uv.name} ({mesh.uv.interpolation})" if mesh.uv is not None else "none: xatlas"


def subset_triangles(subset) -> int:
    count = getattr(subset, "triangle_count", None)
    return int(count) if count is not None else int(subset.triangles.size)


def scan_report(scan, settings: dict[str, dict[str, Any]], looks: dict | None = None) -> dict[str, Any]:
    """The --json object: objects, skipped, invalid, warnings, up_axis, meters_per_unit."""
    looks = looks or {}
    objects = []
    for mesh in scan.objects:
        objects.append(
            {
                "prim": mesh.prim_path,
                "name": mesh.name,
                "triangles": mesh.triangle_count,
                "uv": None
                if mesh.uv is None
                else {"name": mesh.uv.name, "interpolation": mesh.uv.interpolation, "source": mesh.uv.source},
                "uv_label": uv_label(mesh),
                "instanced": mesh.instanced,
                "instance_roots": list(mesh.instance_roots),
                "prototype": mesh.prototype_key,
                "subsets": [
                    {"path": s.path, "family": s.family, "triangles": subset_triangles(s)}
                    | ({"look": looks[s.path]} if s.path in looks else {})
                    for s in mesh.subsets
                ],
                "bound_material": mesh.bound_material,
                "look": looks.get(mesh.prim_path),
                "double_sided": mesh.double_sided,
                **settings.get(mesh.prim_path, {}),
                "warnings": list(mesh.warnings),
            }
        )
    return {
        "objects": objects,
        "skipped": [{"prim": p, "reason": r} for p, r in scan.skipped],
        "invalid": [{"prim": p, "error": e} for p, e in scan.invalid],
        "warnings": list(scan.warnings),
        "up_axis": scan.up_axis,
        "meters_per_unit": scan.meters_per_unit,
    }


def print_report(out, report: dict[str, Any]) -> None:
    from rich.table import Table
    from rich.text import Text

    objects = report["objects"]
    table = Table(
        title=f"{len(objects)} mesh(es) to texture (upAxis {report['up_axis']}, "
        f"metersPerUnit {report['meters_per_unit']:g})",
        title_justify="left",
    )
    for column in ("prim", "tris", "UV", "instancing", "bind subsets", "bound material", "old look", "prompt"):
        table.add_column(column, overflow="fold")
    for row in objects:
        if row["instanced"]:
            roots = row["instance_roots"]
            instancing = (
                f"prototype mesh, {len(roots)} instance(s):\n"
                + "\n".join(roots[:3])
                + ("\n..." if len(roots) > 3 else "")
            )
        else:
            instancing = "-"
        binds = [s for s in row["subsets"] if s["family"] == "materialBind"]
        subsets = "\n".join(s["path"].rsplit("/", 1)[-1] for s in binds) or "-"
        prompt = row["prompt"] if row.get("style_error") is None else f"{row['prompt']} (no style image)"
        table.add_row(
            Text(row["prim"]),
            str(row["triangles"]),
            Text(row["uv_label"]),
            Text(instancing),
            Text(subsets),
            Text(row["bound_material"] or "-"),
            Text("\n".join([look_label(row.get("look"))] + [look_label(s.get("look")) for s in binds])),
            Text(prompt),
        )
    out.console.print(table)

    if report["skipped"]:
        skipped = Table(title=f"{len(report['skipped'])} skipped", title_justify="left")
        skipped.add_column("prim", overflow="fold")
        skipped.add_column("reason", overflow="fold")
        for row in report["skipped"]:
            skipped.add_row(Text(row["prim"]), Text(row["reason"]))
        out.console.print(skipped)
    if report["invalid"]:
        invalid = Table(title=f"{len(report['invalid'])} invalid (would fail)", title_justify="left")
        invalid.add_column("prim", overflow="fold")
        invalid.add_column("error", overflow="fold")
        for row in report["invalid"]:
            invalid.add_row(Text(row["prim"]), Text(row["error"]))
        out.console.print(invalid)
    errors = sorted({row["style_error"] for row in objects if row.get("style_error")})
    for message in errors[:1]:
        out.warn(message)
    for warning in report["warnings"]:
        out.warn(warning)


def register(app: typer.Typer) -> None:
    app.command("inspect")(inspect_command)
