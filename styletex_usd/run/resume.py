"""Whether an object is computed, and why: the earlier result in the output folder when it still
stands (resume), else a finished result in the shared cache (``--cache``), else a computation with
its reason.

Each result records the digest of every part of its key (``object_key.key_inputs``: mesh, UVs,
style, preset, guidance, seed, version and the scene-wide settings a painting depends on), so a
rerun names what changed instead of only seeing that the key did. Reasons, as ``--json`` spells
them: ``reused`` and ``cache`` (nothing is computed), ``new``, ``forced``, ``failed`` (it failed last
time), ``missing`` (its files are gone), or the first changed part of the key (``mesh``, ``uvs``,
``style``, ``preset``, ``guidance``, ``scale``, ``texels``, ``look``, ``seed``, ``version``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__
from ..datatypes import MeshData
from ..errors import OutputError
from ..results import ObjectResult
from .prepared import PreparedRun

if TYPE_CHECKING:
    from ..io.cache import CacheEntry

#: Reasons for which nothing is computed.
NOT_COMPUTED = ("reused", "cache")

#: How the progress line says each reason; a key part not listed is said by its name.
REASON_WORDS = {
    "reused": "up to date (reused the earlier result)",
    "cache": "taken from the cache",
    "new": "new",
    "forced": "--force",
    "failed": "it failed last time",
    "missing": "its files were missing",
    "version": "another styletex-usd version",
    "seed": "--seed changed",
    "prim": "the prim changed",
    "mesh": "its mesh changed",
    "uvs": "its UVs changed",
    "style": "its style image changed",
    "prompts": "its prompt changed",
    "preset": "the preset changed",
    "guidance": "the guidance changed",
    "scale": "the style scale changed",
    "texels": "the texel density changed",
    "look": "its old look changed",
    "cut_out": "its old look's cut-out changed",
    "scene_look": "the scene's old look changed (the albedo guide maps it scene-wide)",
}


def reason_words(reason: str, changed: list[str] | None = None) -> str:
    """The reason in words, with every changed part when more than one did."""
    words = REASON_WORDS.get(reason, f"its {reason} changed")
    others = [c for c in (changed or []) if c != reason]
    return f"{words} (and {', '.join(others)})" if others and reason not in NOT_COMPUTED else words


@dataclass
class Decision:
    """What a run does with one object."""

    key: str
    inputs: dict[str, str]  # the digest of every part of the key
    reason: str
    changed: list[str] = field(default_factory=list)  # the key parts that differ from the earlier result
    earlier: ObjectResult | None = None  # the result that stands (reason "reused")
    entry: CacheEntry | None = None  # the cache entry to copy (reason "cache")

    @property
    def computes(self) -> bool:
        return self.reason not in NOT_COMPUTED


def key_inputs_of(run: PreparedRun, mesh: MeshData) -> dict[str, str]:
    """The digest of every part of one object's key in this run (``object_key.key_inputs``)."""
    from ..object_key import key_inputs, run_key_inputs

    setting = run.settings[mesh.prim_path]
    style = run.styles[(setting.style_path, setting.content_prompt)]
    guidance = run.load_guidance()
    # Every texture is sized to the scene's texel density, and a new UV set gets the run's name for it.
    scene = {"texels": {"density": run.texel_density.value, "uv_names": run.uv_names.get(mesh.prim_path)}}
    if guidance.paints_texture:
        # A painting depends on the scene-wide scale and, with an albedo guide, on the prim's old look
        # and on what the whole scene looked like (the scene-wide look map).
        base = base_color_of(run, mesh)
        scene_look = run.scene_look.identity if run.scene_look is not None else None
        scene |= {"scale": run.style_scale, "look": base and base.identity, "scene_look": scene_look}
    cut_out = cut_out_of(run, mesh)
    if cut_out is not None and scene.get("look") != cut_out.identity:  # its alpha is in the texture
        scene["cut_out"] = cut_out.identity
    if run.local.shared_key_inputs is None:  # the same for every object of the run: once per process
        run.local.shared_key_inputs = run_key_inputs(
            run.config, guidance.identity(), seed=run.options.seed, version=__version__
        )
    return key_inputs(
        mesh,
        style,
        setting.prompts,
        run.config,
        guidance.identity(),
        seed=run.options.seed,
        version=__version__,
        scene=scene,
        shared=run.local.shared_key_inputs,
    )


def base_color_of(run: PreparedRun, mesh: MeshData):
    """What the prim showed before (``scene.base_color``), when the guidance paints with it."""
    if not run.load_guidance().needs_base_color():
        return None
    return old_look_of(run, mesh)


def old_look_of(run: PreparedRun, mesh: MeshData):
    """What the prim showed before (``scene.base_color``), whatever the guidance: a painting guides by
    it, and every run carries its cut-out's alpha and says which of its inputs could not be read.
    Read once per process and object; where the guidance does not paint with it, only a cut-out's
    arrays are kept (the rest is memory no one reads). Its colours are per triangle of ``mesh``: a
    cleaned mesh (fewer triangles, ``clean_mesh``) gets them read for its own triangles."""
    cache = run.local.base_colors
    key = (mesh.prim_path, mesh.triangle_count)
    if key not in cache:
        from ..datatypes import BaseColor
        from ..scene.base_color import read_base_color

        look = read_base_color(run.stage(), mesh, run.options.time)
        if look.alpha is None and not run.load_guidance().needs_base_color():
            look = BaseColor(source=look.source, identity=look.identity, unreadable=look.unreadable)
        cache[key] = look
    return cache[key]


def cut_out_of(run: PreparedRun, mesh: MeshData):
    """The prim's old look when it is a cut-out (its texture's alpha is the opacity), else None: the
    new texture carries that alpha, whatever the guidance."""
    look = old_look_of(run, mesh)
    return look if look.alpha is not None else None


def decide(run: PreparedRun, mesh: MeshData, *, cache: str = "use") -> Decision:
    """Reuse, take from the cache, or compute ``mesh`` in this run, and why. Reads only: nothing is
    written (``--check`` calls it). ``cache``: "use" (an entry found is marked used), "peek" (looked
    at, not marked: ``--check``) or "skip" (not looked at: its entry could not be restored)."""
    from ..object_key import changed_parts, key_of

    inputs = key_inputs_of(run, mesh)
    key = key_of(inputs)
    if run.options.force:
        return Decision(key, inputs, "forced")
    folder = run.object_folder(mesh.prim_path)
    earlier = ObjectResult.load(folder)
    if earlier is not None and earlier.key == key and earlier.status == "ok" and files_present(earlier, folder):
        return Decision(key, inputs, "reused", earlier=earlier)
    store = run.result_cache() if cache != "skip" else None
    if store is not None:
        if cache == "peek":
            if store.contains(key):
                return Decision(key, inputs, "cache")
        else:
            entry = store.lookup(key)
            if entry is not None:
                return Decision(key, inputs, "cache", entry=entry)
    if earlier is None:
        return Decision(key, inputs, "new")
    if earlier.key == key:
        return Decision(key, inputs, "failed" if earlier.status != "ok" else "missing")
    changed = changed_parts(earlier.key_inputs or None, inputs)
    return Decision(key, inputs, changed[0] if changed else "version", changed)


def files_present(result: ObjectResult, folder: Path) -> bool:
    return all(Path(t).is_file() for t in result.texture) and (
        result.uv_values is None or (folder / result.uv_values).is_file()
    )


def result_files(result: ObjectResult, folder: Path) -> list[Path]:
    """Every file of an object's result: its textures and its UV values."""
    files = [Path(t) for t in result.texture]
    if result.uv_values is not None:
        files.append(folder / result.uv_values)
    return files


def reuse(run: PreparedRun, mesh: MeshData, decision: Decision) -> ObjectResult | None:
    """The object's result without computing it (reason ``reused`` or ``cache``): the earlier one,
    or the cache entry copied into the object's folder and saved there. None when the entry could
    not be restored (it went away or was damaged): the object is then computed."""
    if decision.reason == "reused":
        result = decision.earlier
    elif decision.reason == "cache" and decision.entry is not None:
        result = restore_from_cache(run, mesh, decision)
        if result is None:
            return None
    else:
        return None
    result.cached = True
    result.reason = decision.reason
    result.changed = []
    result.material = run.materials[mesh.prim_path]  # where this version's layer puts it
    if decision.reason == "cache":
        result.save(run.object_folder(mesh.prim_path))
    return result


def restore_from_cache(run: PreparedRun, mesh: MeshData, decision: Decision) -> ObjectResult | None:
    cache = run.result_cache()
    folder = run.object_folder(mesh.prim_path)
    if cache is None or not cache.restore(decision.entry, folder):
        return None
    result = ObjectResult.from_json(decision.entry.record)
    result.texture = [str((folder / Path(t).name).resolve()) for t in result.texture]
    result.style = str(run.settings[mesh.prim_path].style_path)
    result.key_inputs = dict(decision.inputs)
    return result


def publish(run: PreparedRun, mesh: MeshData, result: ObjectResult, reporter) -> None:
    """Add a computed, successful result to the shared cache (when the run has one). The cache only
    saves work: a cache that cannot take it is said, and the run goes on."""
    cache = run.result_cache()
    if cache is None or result.status != "ok":
        return
    folder = run.object_folder(mesh.prim_path)
    record = result.to_json()
    record["texture"] = [Path(t).name for t in result.texture]
    for local in ("material", "style", "cached", "reason", "changed", "key_inputs"):
        record.pop(local, None)
    try:
        cache.publish(result.key, result_files(result, folder), record)
    except (OSError, OutputError) as exc:
        reporter.warn(f"<{mesh.prim_path}>: not added to --cache @{cache.root}@: {exc}")
