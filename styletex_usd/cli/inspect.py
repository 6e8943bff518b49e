"""``styletex-usd inspect``: what the tool would texture in a scene, and what it would skip and why.

Reads the scene exactly as ``stylize`` does (same scan, same prompt resolution), writes nothing.
The table goes to stderr; ``--json`` prints one object on stdout instead.
"""

from __future__ import annotations

import contextlib
from typing import Any

import typer

from . import options as opt


def inspect_command(
    scene: opt.Scene,
    prim: opt.Prim = (),
    exclude: opt.Exclude = (),
    uv: opt.UV = None,
    time: opt.Time = None,
    variant: opt.Variant = (),
    style: opt.Style = (),
    prompt: opt.Prompt = "{name}, {style}",
    style_prompt: opt.StylePrompt = None,
    style_content: opt.StyleContent = "",
    preset: opt.Preset = "default",
    resolution: opt.Resolution = None,
    guidance: opt.Guidance = None,
    uv_repack: opt.UVRepack = None,
    texel_density: opt.TexelDensity = None,
    style_scale: opt.StyleScale = None,
    verbose: opt.Verbose = False,
    json_out: opt.Json = False,
    debug: opt.Debug = False,
) -> None:
    """List every mesh of SCENE the tool would texture (triangles, UVs and the ones it will not use,
    instancing, subsets, material, prompt) and what it would skip, with the reason (one row per
    reason and count; every prim with --verbose or --json). The UV set stylize will texture
    through is forecast for the --preset and layout options given, as stylize takes them."""
    from ..console import make_output
    from .common import handle_errors

    _one_blas_thread()
    out = make_output(json_mode=json_out)
    with handle_errors(out, debug), contextlib.ExitStack() as opened:
        from pxr import Usd

        from ..run.forecast import add_to_report, forecast_config, forecast_uvs
        from ..scene.extract import scan_stage
        from ..scene.point_instancers import add_to_report as add_point_instancers
        from ..scene.prompts import check_template
        from ..scene.stage_io import open_stage
        from .stylize import parse_style_options

        check_template(prompt)
        config = forecast_config(preset, resolution=resolution, guidance=guidance, uv_repack=uv_repack)
        default_style, overrides = parse_style_options(list(style))
        stage = open_stage(scene, list(variant))
        opened.enter_context(_serial_usd())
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
        # One read and one UV check per distinct mesh: the forecast's verdicts fill the UV column too.
        forecast = forecast_uvs(
            stage, config, include=list(prim), exclude=list(exclude), uv_name=uv, time=time,
            texel_density=texel_density, style_scale=style_scale, scan=scan,
        )  # fmt: skip
        report = scan_report(
            scan,
            settings,
            looks=old_looks(stage, scan.objects, time),
            uvs=uv_verdicts(
                stage,
                scan.objects,
                uv_name=uv,
                time=time,
                checked=forecast.uv_problems,
                xatlas_names={p: f["primvar"] for p, f in forecast.objects.items() if f.get("uv") == "xatlas"},
            ),
        )
        add_to_report(report, forecast)
        add_point_instancers(report, stage, Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time)))
        report |= variants_report(stage)
        if json_out:
            from ..io.json_text import dumps  # json.dumps(indent=2)'s text, in a third less time

            out.print_json(dumps(report))
        else:
            print_report(out, report, verbose=verbose)
            print_variants(out, report)


@contextlib.contextmanager
def _serial_usd():
    """USD's work on one thread inside the block, the limit it had restored after. Once the stage
    is open, inspect asks USD for one prim at a time, and its worker threads, left waiting for work
    between those calls, took about a fifth more CPU than the whole command on 1,000 meshes (the
    open itself keeps every thread)."""
    from pxr import Work

    before = Work.GetConcurrencyLimit()
    Work.SetConcurrencyLimit(1)
    try:
        yield
    finally:
        Work.SetConcurrencyLimit(before)


def _one_blas_thread() -> None:
    """Have numpy's BLAS (and OpenMP) load with one thread, as ``stylize`` computes each object
    (``parallel.one_thread``): inspect's arrays are small, and the idle threads of a second one spin
    for CPU the command never uses. Only before numpy loads (the CLI, not a process that has it
    already), and never over a count the user set."""
    import os
    import sys

    if "numpy" in sys.modules:
        return
    from ..parallel import THREAD_VARIABLES

    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def variants_report(stage) -> dict[str, Any]:
    """The --json parts on variants: every variant set (names, the selection composed) and the
    --variant selections made."""
    from ..scene.variants import stage_selections, variant_sets

    return {"variant_sets": variant_sets(stage), "variants": [s.to_json() for s in stage_selections(stage)]}


def print_variants(out, report: dict[str, Any]) -> None:
    """One line: the --variant selections made, or else the variant sets there are to choose from
    (per set name, however many prims carry it)."""
    if report["variants"]:
        chosen = ", ".join(f"<{v['prim']}> {v['set']}={v['name']}" for v in report["variants"])
        out.info(f"variants selected: {chosen}")
    elif report["variant_sets"]:
        by_set: dict[str, set[str]] = {}
        for row in report["variant_sets"]:
            by_set.setdefault(row["set"], set()).update(row["names"])
        sets = "; ".join(f"{name} ({', '.join(sorted(names))})" for name, names in by_set.items())
        out.info(f"variant sets: {sets}; choose with --variant SET=NAME (--json lists every prim's)")


def object_settings(
    stage, objects, *, default_style, overrides, default_content, prompt_template, style_prompt
) -> dict[str, dict[str, Any]]:
    """Style, content prompt and prompt per object, as stylize would resolve them.

    Without any style image the scan is still worth showing: the prompt is then filled with the
    --style-prompt words, or a "<style>" placeholder, and the missing style is said per object.
    """
    from ..errors import StyleTexError
    from ..scene.prompts import fill_template, object_name, resolve_object_texts
    from ..scene.schema import InheritedLookup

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
        "lookup": InheritedLookup(),  # one for every call below: each ancestor is read once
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
    from ..scene.material_edit import carried_summary

    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    looks: dict[str, dict[str, Any]] = {}
    carried: dict[str | None, dict[str, Any]] = {}  # per old material: many meshes share one
    for mesh in objects:
        for path in [mesh.prim_path, *(s.path for s in mesh.subsets if s.family == "materialBind")]:
            prim = stage.GetPrimAtPath(path)
            if prim:
                look = describe(stage, prim, time_code)
                # Without a bound material (None) every prim's summary is the same: nothing read.
                if look["material"] not in carried:
                    carried[look["material"]] = carried_summary(stage, prim, time_code)
                looks[path] = look | {"new_material": carried[look["material"]]}
    return looks


def look_label(look: dict[str, Any] | None) -> str:
    if not look:
        return "-"
    label = look["source"] + (f"\n{look['texture']}" if look.get("texture") else "")
    if look.get("color_input") == "transmission_color":  # a glass: painted from what it shows
        label += "\ncolour: transmission_color"
    if look.get("texture_status") == "missing":  # stylize warns and paints from the rest of the look
        label += f" (missing: {look['texture_problem']})"
    if look.get("mtlx_file_status") == "missing":
        label += f"\n{look['mtlx_file']} (missing: {look['mtlx_file_problem']})"
    new = look.get("new_material")
    if new:
        kept = ", ".join(new["inputs"]) or "nothing else"
        label += f"\nkeeps: {kept}" if new["how"] == "edit" else f"\nnew surface, keeps: {kept}"
        if new["not_carried"]:
            label += f"\nnot carried: {'; '.join(new['not_carried'])}"
    return label


def uv_verdicts(
    stage,
    objects,
    *,
    uv_name: str | None,
    time,
    checked: dict[str, str | None] | None = None,
    xatlas_names: dict[str, str] | None = None,
) -> dict[str, dict[str, Any]]:
    """Per mesh, what ``stylize`` does with its UV sets: the set it textures through (``uv``, None
    when it can use none), every UV set it leaves unused and why (``uv_unused``: the one it reads
    when that is unusable, at the scan or, overlapping islands, on the triangles; and any other set,
    which it never reads without --uv), and the set it makes instead (``new_uv``: xatlas UVs and the
    primvar the output layer writes them as, ``scene.uv_names.new_uv_names``).

    ``checked``: per prim, the verdict of the check already made on it (``run.forecast``'s
    ``uv_problems``); the others are read and checked here, once per distinct mesh. ``xatlas_names``:
    per prim, the xatlas primvar the forecast named already (``new_uv_names``' first)."""
    from ..scene.primvars import uv_candidates
    from ..scene.uv_names import new_uv_names

    checked = checked or {}
    xatlas_names = xatlas_names or {}

    verdicts: dict[str, dict[str, Any]] = {}
    problems: dict[bytes, str | None] = {}  # one check per distinct mesh and UV set (duplicated props)
    for mesh in objects:
        prim = stage.GetPrimAtPath(mesh.prim_path)
        candidates = uv_candidates(prim) if prim else []
        uv = None if mesh.uv is None else {"name": mesh.uv.name, "interpolation": mesh.uv.interpolation}
        unused: list[dict[str, str]] = []
        if uv is None:
            rejected = _rejected_at_scan(mesh)
            if rejected is not None:
                unused.append(rejected)
        elif mesh.prim_path in checked:
            problem = checked[mesh.prim_path]
        else:
            key = _uv_key(prim, uv["name"], time)
            if key not in problems:
                problems[key] = _layout_problem(stage, mesh.prim_path, uv_name, time)
            problem = problems[key]
        if uv is not None and problem is not None:
            unused.append(_unused(uv["name"], uv["interpolation"], problem))
            uv = None
        read = unused[0]["name"] if unused else (uv["name"] if uv else None)
        for candidate in candidates:
            if candidate.name != read:
                which = f", '{read}'" if read else ""
                reason = f"not read: stylize reads one UV set{which}; --uv {candidate.name} reads this one"
                unused.append(_unused(candidate.name, str(candidate.primvar.GetInterpolation()), reason, "not read"))
        new_uv = None
        if uv is None:
            name = xatlas_names.get(mesh.prim_path) or new_uv_names(stage, mesh.prim_path)[0]
            new_uv = {"source": "xatlas", "primvar": name}
        verdicts[mesh.prim_path] = {"uv": uv, "uv_unused": unused, "new_uv": new_uv}
    return verdicts


def _unused(name: str, interpolation: str, reason: str, kind: str | None = None) -> dict[str, str]:
    from ..run.reporting import uv_problem_kind

    return {"name": name, "interpolation": interpolation, "reason": reason, "kind": kind or uv_problem_kind(reason)}


def _rejected_at_scan(mesh) -> dict[str, str] | None:
    """The UV set the scan read and refused (NaN, all zero, a wrong element count...), from the
    warning ``scene.primvars.read_uv_set`` gave it."""
    prefix = f"<{mesh.prim_path}> UV primvar '"
    for warning in mesh.warnings:
        if warning.startswith(prefix):
            name, _, rest = warning[len(prefix) :].partition("' (")
            interpolation, _, problem = rest.partition(") ")
            return _unused(name, interpolation, problem.removesuffix("; using automatic UVs"))
    return None


def _uv_key(prim, uv_name: str, time) -> bytes:
    """A digest of what ``uv_problem`` reads of a mesh: its points, faces and UV set (values,
    indices, interpolation), read raw; meshes alike in all of them share one verdict."""
    import hashlib

    from pxr import Usd

    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    digest = hashlib.sha1(uv_name.encode("utf-8"))
    uv = prim.GetAttribute(f"primvars:{uv_name}")
    names = ("points", "faceVertexCounts", "faceVertexIndices", f"primvars:{uv_name}:indices")
    for attr in [prim.GetAttribute(name) for name in names] + [uv]:
        value = attr.Get(time_code) if attr else None
        try:  # USD's arrays hashed through the buffer protocol, not copied
            digest.update(memoryview(value) if value is not None else b"-")
        except (TypeError, BufferError):  # not an array of plain numbers: the check says what it is
            digest.update(repr(value).encode("utf-8"))
        digest.update(b"|")
    digest.update(str(uv.GetMetadata("interpolation") if uv else "").encode("utf-8"))
    return digest.digest()


def _layout_problem(stage, prim_path: str, uv_name: str | None, time) -> str | None:
    """Why stylize will not texture through the mesh's UV set when it lays its texture out
    (``geometry.uv_unwrap.uv_problem``: overlapping islands, repeating UVs, zero area), read on the
    mesh's triangles as stylize reads them; None when it will."""
    from ..errors import MeshError
    from ..geometry.clean import clean_mesh
    from ..geometry.uv_unwrap import uv_problem
    from ..scene.extract import read_mesh

    try:
        mesh = read_mesh(stage, prim_path, uv_name=uv_name, time=time)
        if mesh is None or mesh.uv is None:
            return None
        return uv_problem(clean_mesh(mesh))
    except MeshError:
        return None  # a mesh stylize cannot read is listed as invalid already


def uv_label(mesh, verdict: dict[str, Any] | None = None) -> str:
    """The UV set stylize textures through, or the new one it writes: ``st (faceVarying)``,
    ``xatlas, new primvars:st_styletex``."""
    if verdict is None:
        return f"{mesh.uv.name} ({mesh.uv.interpolation})" if mesh.uv is not None else "none: xatlas"
    if verdict["uv"] is not None:
        return f"{verdict['uv']['name']} ({verdict['uv']['interpolation']})"
    new = f"xatlas, new primvars:{verdict['new_uv']['primvar']}"
    return new if verdict["uv_unused"] else f"none: {new}"


def subset_triangles(subset) -> int:
    count = getattr(subset, "triangle_count", None)
    return int(count) if count is not None else int(subset.triangles.size)


def scan_report(
    scan, settings: dict[str, dict[str, Any]], looks: dict | None = None, uvs: dict | None = None
) -> dict[str, Any]:
    """The --json object: objects (one dict per mesh), skipped (every prim), skipped_summary (one
    entry per reason; instance proxies: one per prototype), invalid, warnings, up_axis,
    meters_per_unit."""
    looks = looks or {}
    uvs = uvs or {}
    objects = []
    for mesh in scan.objects:
        verdict = uvs.get(mesh.prim_path)
        usable = mesh.uv is not None and (verdict is None or verdict["uv"] is not None)
        objects.append(
            {
                "prim": mesh.prim_path,
                "name": mesh.name,
                "triangles": mesh.triangle_count,
                "uv": {"name": mesh.uv.name, "interpolation": mesh.uv.interpolation, "source": mesh.uv.source}
                if usable
                else None,
                "uv_label": uv_label(mesh, verdict),
                "uv_unused": verdict["uv_unused"] if verdict else [],
                "new_uv": verdict["new_uv"] if verdict else None,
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
        "skipped_summary": skipped_summary(scan),
        "invalid": [{"prim": p, "error": e} for p, e in scan.invalid],
        "warnings": list(scan.warnings),
        "up_axis": scan.up_axis,
        "meters_per_unit": scan.meters_per_unit,
    }


#: How many prims a summary row of skipped prims names (the rest: --verbose or --json).
NAMED_PER_ROW = 3


def skipped_summary(scan) -> list[dict[str, Any]]:
    """The skipped prims, one entry per reason with a count and the first few prims: one scene of a
    hundred thousand instances of one prop says so in one entry. The instance proxies of one
    prototype, skipped because the prototype is textured once, are one entry whatever mesh of it
    they show: ``{"label": "412 instance proxies of </World/Teapot_0>", "reason": "textured once
    through </World/Teapot_0/Body>", "count": 412, "prims": [...], "prototype": ...,
    "textured_through": [...]}``."""
    through = {  # the reason the scan gives the proxies of each instanced mesh (scene.extract)
        f"instance proxy: textured through its prototype via <{mesh.prim_path}>": mesh
        for mesh in scan.objects
        if mesh.instanced
    }
    groups: dict[tuple[str, str], dict[str, Any]] = {}
    for path, reason in scan.skipped:
        mesh = through.get(reason)
        if mesh is not None:
            first = mesh.instance_roots[0] if mesh.instance_roots else mesh.prim_path
            group = groups.setdefault(
                ("prototype", first),
                {"reason": "", "count": 0, "prims": [], "prototype": first, "textured_through": []},
            )
            if mesh.prim_path not in group["textured_through"]:
                group["textured_through"].append(mesh.prim_path)
        else:
            group = groups.setdefault(("reason", reason), {"reason": reason, "count": 0, "prims": []})
        group["count"] += 1
        if len(group["prims"]) < NAMED_PER_ROW:
            group["prims"].append(path)
    summary = []
    for group in groups.values():
        count = group["count"]
        if "prototype" in group:
            meshes = group["textured_through"]
            what = "instance proxy" if count == 1 else "instance proxies"
            group["label"] = f"{count:,} {what} of <{group['prototype']}>"
            group["reason"] = (
                f"textured once through <{meshes[0]}>"
                if len(meshes) == 1
                else f"textured once through its {len(meshes)} meshes: "
                + ", ".join(f"<{m}>" for m in meshes[:NAMED_PER_ROW])
                + (", ..." if len(meshes) > NAMED_PER_ROW else "")
            )
        elif count == 1:
            group["label"] = group["prims"][0]
        else:
            named = ", ".join(group["prims"]) + (", ..." if count > len(group["prims"]) else "")
            group["label"] = f"{count:,} prims: {named}"
        summary.append({"label": group.pop("label"), **group})
    return summary


def uv_cell(row: dict[str, Any]) -> str:
    """The table's UV column: the set used (or the new one), then each set left unused and why."""
    from ..run.forecast import forecast_label

    lines = [row["uv_label"]] + [line for line in [forecast_label(row.get("uv_plan"))] if line]
    for unused in row.get("uv_unused", []):
        lines.append(f"not used: {unused['name']} ({unused['interpolation']}): {unused['reason']}")
    return "\n".join(lines)


def print_report(out, report: dict[str, Any], *, verbose: bool = False) -> None:
    from rich.table import Table
    from rich.text import Text

    from .tables import print_table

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
        if row.get("point_instancers"):
            from ..scene.point_instancers import label

            instancing = label(row["point_instancers"]) + ("" if instancing == "-" else f"\n{instancing}")
        binds = [s for s in row["subsets"] if s["family"] == "materialBind"]
        subsets = "\n".join(s["path"].rsplit("/", 1)[-1] for s in binds) or "-"
        prompt = row["prompt"] if row.get("style_error") is None else f"{row['prompt']} (no style image)"
        table.add_row(
            Text(row["prim"]),
            str(row["triangles"]),
            Text(uv_cell(row)),
            Text(instancing),
            Text(subsets),
            Text(row["bound_material"] or "-"),
            Text("\n".join([look_label(row.get("look"))] + [look_label(s.get("look")) for s in binds])),
            Text(prompt),
        )
    print_table(out.console, table)

    if report["skipped"]:
        count = len(report["skipped"])
        rows = [(r["prim"], r["reason"]) for r in report["skipped"]]
        title = f"{count:,} skipped"
        if not verbose:
            rows = [(g["label"], g["reason"]) for g in report["skipped_summary"]]
            if len(rows) < count:
                title += f" (one row per reason; --verbose lists all {count:,})"
        skipped = Table(title=title, title_justify="left")
        skipped.add_column("prim", overflow="fold")
        skipped.add_column("reason", overflow="fold")
        for prim, reason in rows:
            skipped.add_row(Text(prim), Text(reason))
        print_table(out.console, skipped)
    if report["invalid"]:
        invalid = Table(title=f"{len(report['invalid'])} invalid (would fail)", title_justify="left")
        invalid.add_column("prim", overflow="fold")
        invalid.add_column("error", overflow="fold")
        for row in report["invalid"]:
            invalid.add_row(Text(row["prim"]), Text(row["error"]))
        print_table(out.console, invalid)
    errors = sorted({row["style_error"] for row in objects if row.get("style_error")})
    for message in errors[:1]:
        out.warn(message)
    for warning in report["warnings"]:
        out.warn(warning)


def register(app: typer.Typer) -> None:
    app.command("inspect")(inspect_command)
