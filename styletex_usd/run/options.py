"""The options of one run (``stylize`` and every front end that shares its set-up), and step 1:
the preset with the command line's overrides, checked before the scene is opened."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..config import PipelineConfig, load_preset
from ..devices import check_device
from ..errors import UsageError
from ..scene.variants import parse_variants


@dataclass
class StylizeOptions:
    scene: Path
    output_dir: Path
    style: Path | None = None  # the default style image
    style_overrides: list[tuple[str, Path]] = field(default_factory=list)  # (prim glob, image)
    style_content: str = ""  # y_ref of the default style image
    style_prompt: str | None = None  # the {style} words of the prompt template
    prompt_template: str = "{name}, {style}"
    preset: str = "default"
    resolution: int | None = None
    iterations: int | None = None
    formats: tuple[str, ...] | None = None
    guidance: str | None = None
    include: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    uv_name: str | None = None
    time: float | None = None
    # ``--variant`` values (SET=NAME, PRIM:SET=NAME) the stage is composed with (``scene.variants``).
    variants: list[str] = field(default_factory=list)
    seed: int = 0
    force: bool = False
    preview: bool = False
    models_dir: Path | None = None
    device: str = "auto"
    # Worker processes texturing objects side by side (None: the CPU cores); 1 computes every
    # object in this process. Results are the same bytes for any value.
    workers: int | None = None
    # The world-space width the style image covers on every object (stage units); None: the median
    # object size of the scene (``choose_style_scale``). Used by painting guidances.
    style_scale: float | None = None
    # What steers where a painted style's dark and light marks go ("none", "albedo", "shading");
    # None: the preset's.
    content_guide: str | None = None
    colors: str | None = None  # "objects" or "painting" (quilting): whose colours the objects wear
    # A shared store of finished object results (``io.cache``), looked in before computing and
    # added to after; None: none.
    cache_dir: Path | None = None
    # Texels per scene unit on every object; None: derived from the scene and the preset's texel
    # budget (``geometry.texel_density.choose_texel_density``).
    texel_density: float | None = None
    # Whether authored UVs are packed anew into a new UV set ("auto", "never", "always"); None: the preset's.
    uv_repack: str | None = None
    # Farm tasks: restrict the run to these prims and name the layer after the task.
    only_prims: list[str] | None = None
    layer_path: Path | None = None


def absolute_options(options: StylizeOptions) -> StylizeOptions:
    """Paths made absolute: a task, a worker process or a farm machine does not share the working
    directory of the process that planned the run."""
    return replace(
        options,
        scene=Path(options.scene).absolute(),
        output_dir=Path(options.output_dir).absolute(),
        style=Path(options.style).absolute() if options.style is not None else None,
        style_overrides=[(p, Path(i).absolute()) for p, i in options.style_overrides],
        models_dir=Path(options.models_dir).absolute() if options.models_dir else None,
        cache_dir=Path(options.cache_dir).absolute() if options.cache_dir else None,
    )


def output_layer_path(options: StylizeOptions) -> Path:
    if options.layer_path is not None:
        return options.layer_path
    return options.output_dir / f"{options.scene.stem}.styletex.usda"


def check_options(options: StylizeOptions) -> PipelineConfig:
    """Step 1: the preset with the command line's overrides, and the options checked, before the
    scene is even opened."""
    config = load_preset(options.preset).with_overrides(
        resolution=options.resolution,
        iterations=options.iterations,
        formats=options.formats,
        guidance=options.guidance,
        uv_repack=options.uv_repack,
    )
    check_device(options.device)
    parse_variants(options.variants)  # their spelling, before the scene is opened
    if options.workers is not None and options.workers < 1:
        raise UsageError(f"--workers {options.workers}: give 1 or more worker processes (1 computes in this process).")
    if options.style is None and not options.style_overrides:
        raise UsageError("--style is required: give the reference style image, e.g. --style ink.png.")
    if options.style_scale is not None and not (options.style_scale > 0 and options.style_scale < float("inf")):
        raise UsageError(
            f"--style-scale {options.style_scale}: give the style image's width in scene units, a positive "
            "number (e.g. --style-scale 0.5), or leave it out for the median object size."
        )
    if options.texel_density is not None and not (0 < options.texel_density < float("inf")):
        raise UsageError(
            f"--texel-density {options.texel_density}: give texels per scene unit, a positive number "
            "(e.g. --texel-density 8), or leave it out for the density that keeps the preset's texel budget."
        )
    if options.content_guide is not None:
        config = with_content_guide(config, options.content_guide)
    if options.colors is not None:
        config = with_colors(config, options.colors)
    return config


def with_colors(config: PipelineConfig, colors: str) -> PipelineConfig:
    """The preset with ``--colors`` applied: an option of the painting guidance only."""
    from ..painting.colours import MODES

    if colors not in MODES:
        raise UsageError(f"--colors {colors}: choose one of {', '.join(MODES)}.")
    if config.guidance != "quilting":
        raise UsageError(
            f"--colors {colors}: only the quilting guidance paints with the objects' or the painting's colours, "
            f"but this run uses --guidance {config.guidance}; add --guidance quilting or leave --colors out."
        )
    return with_quilting_option(config, "colors", colors)


def with_content_guide(config: PipelineConfig, guide: str) -> PipelineConfig:
    """The preset with ``--content-guide`` applied: an option of the painting guidance only."""
    from ..painting.config import CONTENT_GUIDES

    if guide not in CONTENT_GUIDES:
        raise UsageError(f"--content-guide {guide}: choose one of {', '.join(CONTENT_GUIDES)}.")
    if config.guidance != "quilting":
        if guide == "none":
            return config
        raise UsageError(
            f"--content-guide {guide}: only the quilting guidance paints with a content guide, but this run "
            f"uses --guidance {config.guidance}; add --guidance quilting or leave --content-guide out."
        )
    return with_quilting_option(config, "content_guide", guide)


def with_quilting_option(config: PipelineConfig, key: str, value) -> PipelineConfig:
    """The preset with one ``[guidance.quilting]`` option set (the preset itself is not changed)."""
    options = dict(config.guidance_options)
    options["quilting"] = {**options.get("quilting", {}), key: value}
    return replace(config, guidance_options=options)
