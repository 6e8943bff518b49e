"""Compose finished farm tasks into the final output layer: the same bytes a single-machine run writes.

Every task leaves, besides its objects' folders, a completion record ``OUTDIR/tasks/<id>.json``
naming the plan it ran for (the manifest's digest) and the key of each object it finished. An object
counts as done only when its ``result.json`` exists, carries the recorded key and, when it
succeeded, its textures exist: a task killed half-way, or one run for another plan, is reported as
missing with the exact command that produces it.
"""

from __future__ import annotations

import json
import shlex
import time
from pathlib import Path
from typing import Any

from ..errors import EXIT_SOME_FAILED, InputError, StyleTexError
from ..naming import prim_slug
from ..results import ObjectResult, RunSummary, SkipRecord
from .manifest import load_manifest, manifest_digest, output_dir_of, output_layer_of, scene_of, task_record_path

#: How many missing tasks the error line names before it says "and N more".
_LISTED = 5


class IncompleteRunError(StyleTexError):
    """Some tasks of the plan have not finished; the run is not lost, it is not done yet."""

    exit_code = EXIT_SOME_FAILED


def read_task_record(output_dir: Path, tid: str) -> dict[str, Any] | None:
    try:
        data = json.loads(task_record_path(output_dir, tid).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def collect_results(manifest: dict[str, Any], output_dir: Path) -> tuple[list[ObjectResult], dict[str, Any]]:
    """Every object's result in the manifest's order, and the guidance facts the tasks recorded.

    ``output_dir`` is the plan's folder as this machine sees it (``manifest.output_dir_of``). Raises
    ``IncompleteRunError`` naming the unfinished tasks and objects, and how to run them.
    """
    digest = manifest_digest(manifest)
    by_prim: dict[str, ObjectResult] = {}
    missing_tasks: list[dict[str, Any]] = []
    missing_objects: list[str] = []
    facts: dict[str, Any] = {}
    for task in manifest["tasks"]:
        record = read_task_record(output_dir, task["id"])
        if record is None or record.get("manifest") != digest or not isinstance(record.get("objects"), dict):
            missing_tasks.append(task)
            missing_objects += task["objects"]
            continue
        task_missing = []
        unreadable = record.get("unreadable") if isinstance(record.get("unreadable"), dict) else {}
        for prim in task["objects"]:
            if prim in unreadable and record["objects"].get(prim) == "":
                result = ObjectResult.from_json(unreadable[prim])
            else:
                result = _load_result(output_dir, prim, record["objects"].get(prim))
            if result is None:
                task_missing.append(prim)
            else:
                by_prim[prim] = result
        if task_missing:
            missing_tasks.append(task)
            missing_objects += task_missing
            continue
        facts.setdefault("guidance", record.get("guidance", ""))
        facts.setdefault("guidance_description", record.get("guidance_description", ""))
        facts.setdefault("preset", record.get("preset", ""))
    if missing_tasks:
        ids = [t["id"] for t in missing_tasks]
        named = ", ".join(ids[:_LISTED]) + (f" and {len(ids) - _LISTED} more" if len(ids) > _LISTED else "")
        prims = ", ".join(f"<{p}>" for p in missing_objects[:_LISTED]) + (
            f" and {len(missing_objects) - _LISTED} more" if len(missing_objects) > _LISTED else ""
        )
        raise IncompleteRunError(
            f"{len(ids)} of {len(manifest['tasks'])} tasks are not finished ({named}; objects {prims}); "
            f"run each one's 'argv' from the manifest, e.g. {shlex.join(missing_tasks[0]['argv'])}"
        )
    return [by_prim[prim] for prim in manifest["objects"]], facts


def _load_result(output_dir: Path, prim: str, key: Any) -> ObjectResult | None:
    folder = output_dir / "objects" / prim_slug(prim)
    result = ObjectResult.load(folder)
    if result is None or not isinstance(key, str) or result.key != key or result.prim != prim:
        return None
    # Textures are found in this machine's OUTDIR: a farm node may have mounted it elsewhere.
    result.texture = [str((folder / Path(t).name).resolve()) for t in result.texture]
    if result.status == "ok" and not all(Path(t).is_file() for t in result.texture):
        return None
    if result.uv_values and not (folder / result.uv_values).is_file():  # xatlas st to author
        return None
    return result


def assemble(manifest_path: Path) -> RunSummary:
    """Write the final layer of a finished plan over the untouched input; return the run summary."""
    from ..io.outdir import prepare_output_dir
    from ..scene.stage_io import open_stage
    from ..scene.variants import stage_selections
    from ..scene.write_layer import LayerInfo, not_carried, write_output_layer

    started = time.perf_counter()
    manifest_path = Path(manifest_path)
    manifest = load_manifest(manifest_path)
    output_dir = output_dir_of(manifest_path)  # wherever the share is mounted here
    results, facts = collect_results(manifest, output_dir)
    scene = scene_of(manifest, manifest_path)
    layer_path = output_layer_of(manifest, manifest_path)
    if not scene.is_file():
        raise InputError(
            f"the manifest's scene @{scene}@ does not exist here; run assemble where "
            "the scene is at the same path, or plan again."
        )
    # Composed as the tasks composed it: the output layer authors the same variant selections.
    stage = open_stage(scene, manifest["options"].get("variant", []))
    # Every task is finished, so nothing else writes in OUTDIR now: sweep all temporaries.
    prepare_output_dir(output_dir, scene, layer_path, force=False)
    write_output_layer(
        stage,
        scene,
        layer_path,
        results,
        info=LayerInfo(guidance=facts.get("guidance", ""), preset=facts.get("preset", "")),
    )
    summary = RunSummary(
        output_layer=str(layer_path.resolve()),
        guidance=facts.get("guidance", ""),
        guidance_description=facts.get("guidance_description", ""),
        preset=facts.get("preset", ""),
        objects=results,
        skipped=[SkipRecord(s["prim"], s["reason"]) for s in manifest["skipped"]],
        style_scale=manifest.get("style_scale", {}).get("value"),
        style_scale_source=manifest.get("style_scale", {}).get("source", ""),
        scene_look=manifest.get("scene_look"),
        texel_density=manifest.get("texel_density"),
        variants=[s.to_json() for s in stage_selections(stage)],
        not_carried=not_carried(stage, results),
    )
    summary.seconds = time.perf_counter() - started
    return summary
