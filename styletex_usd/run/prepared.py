"""Steps 2-4 of a run, shared by every front end: the scan, the per-object settings, the style
images, the guidance and the output folder, settled once into a ``PreparedRun``."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import PipelineConfig
from ..datatypes import MeshData, StyleReference
from ..errors import InputError
from ..geometry.texel_density import TexelDensity
from ..naming import prim_slug
from ..parallel import one_thread
from .options import StylizeOptions, check_options, output_layer_path
from .reporting import Reporter, SilentReporter

if TYPE_CHECKING:
    from ..guidance.base import Guidance
    from ..io.cache import ResultCache
    from ..scene.prompts import ObjectSettings

#: A distinct style: the image and the content prompt ODCR removes from it.
StyleKey = tuple[Path, str]

OBJECTS_DIR = "objects"


class _ProcessState:
    """What a prepared run holds that belongs to one process: the open stage, the built guidance and
    the encoded styles. Shared by a run and the task runs cut from it; never pickled."""

    def __init__(self, stage: Any = None) -> None:
        self.stage = stage
        self.guidance: Guidance | None = None
        self.features: dict[StyleKey, Any] = {}
        self.base_colors: dict[tuple[str, int], Any] = {}  # per (prim, triangles), for painting guidances
        self.shared_key_inputs: dict[str, str] | None = None  # the key parts every object shares


@dataclass
class PreparedRun:
    """Everything a run settles before its first object. All of it is plain data, so a worker
    process can take a prepared run and texture objects with ``stylize_object``; the stage, the
    guidance and the style features stay in the process that made them (a worker builds its own)."""

    options: StylizeOptions
    config: PipelineConfig
    layer_path: Path
    objects: list[MeshData]  # what this run textures, in scan order
    invalid: list[tuple[str, str]]  # meshes the scan could not read: (prim, one-line error)
    skipped: list[tuple[str, str]]  # prims not textured: (prim, reason)
    settings: dict[str, ObjectSettings]  # per prim: style image, content prompt, prompts
    styles: dict[StyleKey, StyleReference]  # each distinct style, loaded once
    materials: dict[str, str]  # per prim: the Material path the output layer binds
    # The style image's world-space width on every object, and where it came from.
    style_scale: float = 1.0
    style_scale_source: str = ""
    # The texel density of every texture (texels per scene unit), settled over the whole scan.
    texel_density: TexelDensity = field(default_factory=lambda: TexelDensity(1.0, ""))
    # Per prim: the primvar names of new UV sets (xatlas, other), never one the input authored.
    uv_names: dict[str, tuple[str, str]] = field(default_factory=dict)
    # What the whole scene showed before (``painting.looks.SceneLook``), when the guidance paints
    # with it: settled over the whole scan like the style scale.
    scene_look: Any = None
    local: _ProcessState = field(default_factory=_ProcessState, repr=False, compare=False)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["local"] = _ProcessState()
        return state

    @property
    def output_dir(self) -> Path:
        return self.options.output_dir

    def object_folder(self, prim_path: str) -> Path:
        return self.output_dir / OBJECTS_DIR / prim_slug(prim_path)

    def load_guidance(self) -> Guidance:
        """The guidance of this run, built (models located and loaded) on the first call here."""
        if self.local.guidance is None:
            from ..guidance.registry import build_guidance

            self.local.guidance = build_guidance(
                self.config,
                models_dir=self.options.models_dir,
                device=self.options.device,
                cache_dir=self.output_dir / ".styletex" / "cache",
            )
        return self.local.guidance

    def style_feature(self, key: StyleKey) -> Any:
        """The guidance's feature of one style, encoded once per process."""
        if key not in self.local.features:
            guidance = self.load_guidance()
            with one_thread():  # the same feature on any machine (see parallel.py)
                self.local.features[key] = guidance.encode_style(self.styles[key])
        return self.local.features[key]

    def result_cache(self) -> ResultCache | None:
        """The shared store of finished results (``--cache``), or None."""
        if self.options.cache_dir is None:
            return None
        from ..io.cache import ResultCache

        return ResultCache(self.options.cache_dir)

    def stage(self):
        """The input stage, opened read-only (once per process)."""
        if self.local.stage is None:
            from ..scene.stage_io import open_stage

            self.local.stage = open_stage(self.options.scene, self.options.variants)
        return self.local.stage

    def for_task(self, prims: list[str], layer_path: Path) -> PreparedRun:
        """The part of this run that one farm task textures, writing its own ``layer_path``.
        It shares this run's process state, so tasks run here share one guidance."""
        wanted = set(prims)
        objects = [m for m in self.objects if m.prim_path in wanted]
        settings = {m.prim_path: self.settings[m.prim_path] for m in objects}
        used = {(s.style_path, s.content_prompt) for s in settings.values()}
        return replace(
            self,
            options=replace(self.options, only_prims=list(prims), layer_path=layer_path, preview=False),
            layer_path=layer_path,
            objects=objects,
            invalid=[(p, e) for p, e in self.invalid if p in wanted],
            settings=settings,
            styles={k: v for k, v in self.styles.items() if k in used},
            materials={p: m for p, m in self.materials.items() if p in wanted},
            uv_names={p: n for p, n in self.uv_names.items() if p in wanted},
        )

    @property
    def tile_world(self) -> float:
        """The scene units one repeat of a huge surface's tileable painting covers."""
        return self.config.bake.tile_styles * self.style_scale


def choose_style_scale(objects: list[MeshData], given: float | None) -> tuple[float, str]:
    """(scale, where it came from): ``--style-scale``, else the median size (largest bounding-box
    side) of the objects to texture, so the style image covers about one typical object and a
    counter shows the same marks as the apple on it, only more of them."""
    import numpy as np

    if given is not None:
        return float(given), "--style-scale"
    sizes = []
    measured: dict[int, float | None] = {}  # one mesh listed for many copies (a forecast) is measured once
    for mesh in objects:
        if id(mesh) not in measured:
            used = mesh.points[np.unique(mesh.triangles)] if mesh.triangles.size else mesh.points
            measured[id(mesh)] = float(np.ptp(used, axis=0).max()) if len(used) else None
        if measured[id(mesh)] is not None:
            sizes.append(measured[id(mesh)])
    sizes = [s for s in sizes if s > 0 and np.isfinite(s)]
    if not sizes:
        return 1.0, "no object has a size: one scene unit"
    return float(np.median(sizes)), f"median size of the {len(sizes)} objects"


def texel_density_of(objects: list[MeshData], config: PipelineConfig, given: float | None, style_scale: float):
    """The run's ``TexelDensity``: ``--texel-density``, else the one that keeps the preset's texel
    budget (``geometry.texel_density.choose_texel_density``). Surfaces too large for one texture
    repeat a tileable painting only with a guidance that paints."""
    from ..geometry.texel_density import choose_texel_density
    from ..guidance.registry import GUIDANCES

    bake = config.bake
    return choose_texel_density(
        objects,
        given=given,
        resolution=bake.resolution,
        min_resolution=bake.min_resolution,
        max_resolution=bake.max_resolution,
        repack=bake.uv_repack,
        repack_below=bake.repack_below,
        tileable=bool(GUIDANCES.find(config.guidance).paints_texture),
        tile_world=bake.tile_styles * style_scale,
    )


def settle_scene_look(config: PipelineConfig, stage, objects: list[MeshData], time, base_colors: dict):
    """What every object of the scan showed before (``painting.looks.scene_look``), when the
    preset's guidance paints with it (else None). ``base_colors`` gets each prim's old albedo, read
    once here, keyed as ``run.objects.base_color_of`` keys it."""
    from ..guidance.registry import GUIDANCES

    if not GUIDANCES.find(config.guidance).wants_scene_look(config):
        return None
    from ..painting.looks import scene_look
    from ..scene.base_color import read_base_color

    for mesh in objects:
        base_colors[(mesh.prim_path, mesh.triangle_count)] = read_base_color(stage, mesh, time)
    return scene_look([(mesh, base_colors[(mesh.prim_path, mesh.triangle_count)]) for mesh in objects])


def prepare_run(
    options: StylizeOptions, reporter: Reporter | None = None, *, load_guidance: bool = True, check: bool = False
) -> PreparedRun:
    """Steps 1-4 of a run, shared by ``stylize``, ``plan``, a farm task and the executors: options ->
    preset -> scan -> per-object settings -> styles -> (guidance) -> output folder.

    ``load_guidance=False`` (a planner, an executor's driver) checks everything but the models: the
    guidance is then built where the objects are textured. Nothing is written before every input and
    the models are known good. ``check=True`` (``stylize --check``) writes nothing at all: the output
    folder is only checked, and no style is encoded (the guidance is built for its identity).
    """
    from ..io.images import load_style_image
    from ..io.outdir import check_output_dir, prepare_output_dir
    from ..scene.extract import scan_stage
    from ..scene.prompts import resolve_object_settings
    from ..scene.stage_io import open_stage
    from ..scene.write_layer import material_path_for, new_uv_names

    reporter = reporter or SilentReporter()

    # 1. Preset and options.
    config = check_options(options)

    # 2. Stage and objects. The input is opened read-only and never saved.
    stage = open_stage(options.scene, options.variants)
    scan = scan_stage(
        stage, include=options.include, exclude=options.exclude, uv_name=options.uv_name, time=options.time
    )
    for warning in scan.warnings:
        reporter.warn(warning)
    if options.variants:
        from ..scene.variants import stage_selections

        chosen = ", ".join(f"<{s.prim}> {s.set}={s.name}" for s in stage_selections(stage))
        reporter.info(f"variants: {chosen}")
    objects, invalid = scan.objects, scan.invalid
    # Settled over every object of the scan, before a farm task keeps its own: every task of a plan
    # then paints at the scale a one-machine run would.
    style_scale, style_scale_source = choose_style_scale(objects, options.style_scale)
    texel_density = texel_density_of(objects, config, options.texel_density, style_scale)
    base_colors: dict[tuple[str, int], Any] = {}
    scene_look = settle_scene_look(config, stage, objects, options.time, base_colors)
    if options.only_prims is not None:
        wanted = set(options.only_prims)
        objects = [m for m in objects if m.prim_path in wanted]
        invalid = [(p, e) for p, e in invalid if p in wanted]
    if not objects and not scan.invalid:
        reasons = sorted({reason.split(":")[0] for _, reason in scan.skipped})
        raise InputError(
            f"@{options.scene}@: no mesh to texture"
            + (f" ({len(scan.skipped)} prims skipped: {', '.join(reasons)})" if scan.skipped else "")
            + "; check --prim/--exclude, or run `styletex-usd inspect` on the scene."
        )

    # 3. Styles and prompts, per object. Each distinct image is loaded once.
    settings = resolve_object_settings(
        stage,
        objects,
        default_style=options.style,
        style_overrides=options.style_overrides,
        default_content=options.style_content,
        prompt_template=options.prompt_template,
        style_prompt=options.style_prompt,
    )
    style_keys = sorted({(s.style_path, s.content_prompt) for s in settings.values()})
    run = PreparedRun(
        options=options,
        config=config,
        layer_path=output_layer_path(options),
        objects=objects,
        invalid=invalid,
        skipped=scan.skipped,
        settings=settings,
        styles={key: load_style_image(key[0], key[1]) for key in style_keys},
        materials={m.prim_path: material_path_for(stage, m.prim_path) for m in objects},
        style_scale=style_scale,
        style_scale_source=style_scale_source,
        texel_density=texel_density,
        uv_names={m.prim_path: new_uv_names(stage, m.prim_path) for m in objects},
        scene_look=scene_look,
        local=_ProcessState(stage),
    )
    run.local.base_colors.update(base_colors)
    reporter.info(f"style scale: {style_scale:.4g} scene units per style image width ({style_scale_source})")
    reporter.info(texel_density.describe())
    if scene_look is not None:
        reporter.info(f"scene look: {scene_look.describe()}")

    # 4. The guidance (its models are checked before anything is written), the output folder, and
    # one style feature per distinct style.
    if load_guidance:
        reporter.info(f"guidance: {run.load_guidance().describe()}")
    if check:
        check_output_dir(options.output_dir, options.scene, run.layer_path, force=options.force)
        return run
    prepare_output_dir(options.output_dir, options.scene, run.layer_path, force=options.force)
    cache = run.result_cache()
    if cache is not None:
        cache.check_writable()
    if load_guidance:
        for key in run.styles:
            run.style_feature(key)
    return run
