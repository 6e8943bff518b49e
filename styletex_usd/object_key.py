"""The content key of one object's result: a sha256 of everything that determines it.

A rerun reuses an object's finished result only when its key matches, so the key must change
whenever anything that changes the texture (or the result record: bindings, subsets) changes, and
must not change otherwise: not with the process, the machine, the order of objects or the sharding.
That rules out Python's ``hash()`` and ``pickle``; every value is written into the digest through one
explicit, tagged, length-prefixed encoding, so two different inputs can never encode to the same
bytes (no ambiguity between "ab"+"c" and "a"+"bc").
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
from pathlib import PurePath
from typing import Any

import numpy as np

from .config import PipelineConfig
from .datatypes import MeshData, ObjectPrompts, StyleReference

#: Bump when the encoding below changes, so old results are recomputed rather than misread.
KEY_FORMAT = 2


class _Digest:
    """A sha256 fed with tagged, length-prefixed fields."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def _field(self, tag: str, payload: bytes) -> None:
        tag_bytes = tag.encode("utf-8")
        self._h.update(struct.pack("<I", len(tag_bytes)) + tag_bytes)
        self._h.update(struct.pack("<Q", len(payload)) + payload)

    def text(self, tag: str, value: str | None) -> None:
        # None and "" differ: None is encoded with its own marker byte.
        self._field(tag, b"\x00" if value is None else b"\x01" + value.encode("utf-8"))

    def integer(self, tag: str, value: int) -> None:
        self._field(tag, str(int(value)).encode("ascii"))

    def array(self, tag: str, value: np.ndarray | None) -> None:
        if value is None:
            self._field(tag, b"none")
            return
        # dtype (with byte order) and shape are part of the identity; bytes in C order.
        arr = np.ascontiguousarray(value)
        header = f"{arr.dtype.str}|{','.join(str(n) for n in arr.shape)}|".encode("ascii")
        self._field(tag, header + arr.tobytes(order="C"))

    def document(self, tag: str, value: Any) -> None:
        self._field(tag, canonical_json(value).encode("utf-8"))

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def canonical_json(value: Any) -> str:
    """One spelling per value: sorted keys, no whitespace, tuples as lists, numpy as Python.

    Floats keep ``repr`` precision (json does that); NaN/Inf get explicit strings so that the
    encoding is valid and stable.
    """
    return json.dumps(_plain(value), sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        digest = hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
        return {"ndarray": [value.dtype.str, list(value.shape), digest]}
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return {"float": repr(value)}
        return value
    if isinstance(value, PurePath):
        return str(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise TypeError(f"object_key: cannot encode a {type(value).__name__} value canonically")


#: The parts of an object's key, in the order a reason names them: when several differ from the
#: earlier result's, the first one listed here is said to be why the object is redone. Scene-wide
#: settings a painting depends on (the style scale, ...) follow under their own names.
KEY_PARTS = ("version", "seed", "prim", "mesh", "uvs", "style", "prompts", "preset", "guidance")


def _part(parts: dict[str, _Digest], name: str) -> _Digest:
    parts[name] = _Digest()
    parts[name].integer("key_format", KEY_FORMAT)
    return parts[name]


def run_key_inputs(
    config: PipelineConfig, guidance_identity: dict[str, Any], *, seed: int, version: str
) -> dict[str, str]:
    """The parts of the key every object of a run shares (version, seed, preset, guidance): computed
    once per run and handed to ``key_inputs`` as ``shared``."""
    parts: dict[str, _Digest] = {}
    _part(parts, "version").text("version", version)
    _part(parts, "seed").integer("seed", seed)
    config_dict = config.to_dict()
    config_dict.pop("source", None)  # where the preset file lives does not change the result
    guidance_config = {name: config_dict.pop(name) for name in ("guidance", "guidance_options")}
    _part(parts, "preset").document("config", config_dict)
    d = _part(parts, "guidance")
    d.document("config", guidance_config)
    d.document("identity", guidance_identity)
    return {name: digest.hexdigest() for name, digest in parts.items()}


def key_inputs(
    mesh: MeshData,
    style: StyleReference,
    prompts: ObjectPrompts,
    config: PipelineConfig,
    guidance_identity: dict[str, Any],
    *,
    seed: int,
    version: str,
    scene: dict[str, Any] | None = None,
    shared: dict[str, str] | None = None,
) -> dict[str, str]:
    """One sha256 (hex) per part of everything that determines ``mesh``'s texture and result record
    (``KEY_PARTS``, then each of ``scene``'s settings under its own name). Recorded with every result,
    so a rerun can say which part changed. ``shared``: what ``run_key_inputs`` gave for these
    config, identity, seed and version (else it is computed here)."""
    shared = shared or run_key_inputs(config, guidance_identity, seed=seed, version=version)
    parts: dict[str, _Digest] = {}

    def part(name: str) -> _Digest:
        return _part(parts, name)

    d = part("prim")  # the per-object seed is derived from the prim path (run.object_seed)
    d.text("prim_path", mesh.prim_path)
    d.text("name", mesh.name)

    d = part("mesh")  # geometry, and what the result record binds (subsets, instances)
    d.array("points", mesh.points)
    d.array("triangles", mesh.triangles)
    d.array("corner_face_vertex", mesh.corner_face_vertex)
    d.array("triangle_face", mesh.triangle_face)
    d.integer("face_vertex_count", mesh.face_vertex_count)
    d.integer("subsets", len(mesh.subsets))
    for subset in mesh.subsets:
        d.text("subset.path", subset.path)
        d.text("subset.family", subset.family)
        d.array("subset.triangles", subset.triangles)
    d.text("up_axis", mesh.up_axis)  # cameras orbit around the stage up axis
    d.document("meters_per_unit", float(mesh.meters_per_unit))
    d.document("instancing", [bool(mesh.instanced), list(mesh.instance_roots), mesh.prototype_key])
    d.document("double_sided", bool(mesh.double_sided))

    d = part("uvs")
    if mesh.uv is None:
        d.text("uv", None)  # xatlas will unwrap; its output is a function of the mesh above
    else:
        d.text("uv.name", mesh.uv.name)
        d.text("uv.interpolation", mesh.uv.interpolation)
        d.text("uv.source", mesh.uv.source)
        d.array("uv.corners", mesh.uv.corners)

    # The style is identified by its bytes, not its path: moving the file does not invalidate.
    d = part("style")
    d.text("style.sha256", style.sha256)
    d.text("style.content_prompt", style.content_prompt)

    d = part("prompts")
    d.text("prompts.name", prompts.name)
    d.text("prompts.prompt", prompts.prompt)
    d.text("prompts.content_prompt", prompts.content_prompt)

    for name, value in sorted((scene or {}).items()):
        if name in parts or name in shared:
            raise ValueError(f"scene setting {name!r} would shadow the key part of that name")
        part(name).document(name, value)
    return {**shared, **{name: digest.hexdigest() for name, digest in parts.items()}}


def key_of(inputs: dict[str, str]) -> str:
    """The object key: one sha256 over every part's digest (``key_inputs``)."""
    return hashlib.sha256(canonical_json(inputs).encode("utf-8")).hexdigest()


def object_key(
    mesh: MeshData,
    style: StyleReference,
    prompts: ObjectPrompts,
    config: PipelineConfig,
    guidance_identity: dict[str, Any],
    *,
    seed: int,
    version: str,
    scene: dict[str, Any] | None = None,
) -> str:
    """The sha256 (hex) of everything that determines ``mesh``'s texture and result record."""
    inputs = key_inputs(mesh, style, prompts, config, guidance_identity, seed=seed, version=version, scene=scene)
    return key_of(inputs)


def changed_parts(before: dict[str, str] | None, after: dict[str, str]) -> list[str]:
    """The parts of ``after`` whose digest differs from ``before``'s (or that ``before`` lacks), in
    ``KEY_PARTS`` order then by name; every part when nothing was recorded before."""
    order = {name: i for i, name in enumerate(KEY_PARTS)}
    names = set(after) | set(before or {})
    changed = [n for n in names if before is None or before.get(n) != after.get(n)]
    return sorted(changed, key=lambda n: (order.get(n, len(order)), n))
