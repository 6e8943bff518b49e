"""Step 6 of a run: the output layer over the untouched input, the summary, and the previews."""

from __future__ import annotations

from pathlib import Path

from ..parallel import one_thread
from ..results import ObjectResult, RunSummary, SkipRecord
from .prepared import PreparedRun


def finish_run(run: PreparedRun, results: list[ObjectResult]) -> RunSummary:
    """Step 6: the output layer over the untouched input, the summary, and the previews if asked."""
    from ..scene.variants import stage_selections
    from ..scene.write_layer import LayerInfo, not_carried, write_output_layer

    guidance = run.load_guidance()
    write_output_layer(
        run.stage(),
        run.options.scene,
        run.layer_path,
        results,
        info=LayerInfo(guidance=guidance.name, preset=run.config.name),
    )
    summary = RunSummary(
        output_layer=str(run.layer_path.resolve()),
        guidance=guidance.name,
        guidance_description=guidance.describe(),
        preset=run.config.name,
        objects=results,
        skipped=[SkipRecord(p, r) for p, r in run.skipped],
        style_scale=run.style_scale,
        style_scale_source=run.style_scale_source,
        scene_look=run.scene_look.summary() if run.scene_look is not None else None,
        texel_density=run.texel_density.to_json(),
        not_carried=not_carried(run.stage(), results),
        variants=[s.to_json() for s in stage_selections(run.stage())],
    )
    if run.options.preview:
        summary.preview = write_run_previews(run, Path(summary.output_layer), results)
    return summary


def write_run_previews(run: PreparedRun, layer_path: Path, results: list[ObjectResult]) -> list[str]:
    from ..preview import write_previews

    styles = {}
    for prim, setting in run.settings.items():
        styles[prim] = run.styles[(setting.style_path, setting.content_prompt)].image
    with one_thread():  # previews are outputs too: the same bytes on any machine
        return write_previews(layer_path, run.objects, results, run.output_dir / "preview", styles=styles)
