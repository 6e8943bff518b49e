"""Materials in ``.mtlx`` files that a USD build without the MaterialX file format plug-in (PyPI's
usd-core) cannot compose, read with the MaterialX package instead.

Such a reference leaves the bound material a missing prim. The prim holding the reference (the bound
path itself or an ancestor: ``/King/Materials`` for ``/King/Materials/M_King_B``) names the file in
its composed prim stack, so a reference authored under a variant counts only when that variant is
selected; the binding that wins decides which material is asked for. In the document, the material is
the ``surfacematerial`` named as the bound prim's last path element, as USD's own MaterialX plug-in
lays a document out (``/MaterialX/Materials/<name>``).

File names resolve as MaterialX resolves them (the active ``fileprefix``), then relative to the
``.mtlx`` file; the colour space of an image's file is its active ``colorspace`` (inherited from the
document). numpy-free (``inspect`` uses it); the MaterialX package is imported on first use.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from .mtlx_graph import MtlxLook, surface_look

MTLX_SUFFIX = ".mtlx"


@dataclass(frozen=True)
class MtlxMaterial:
    """A bound material that lives in a ``.mtlx`` file."""

    file: str  # absolute path of the .mtlx
    name: str  # the material's name in it

    @property
    def label(self) -> str:
        return f"{Path(self.file).name}: {self.name}"


@dataclass(frozen=True)
class _Document:
    doc: object  # MaterialX.Document, or None when unreadable
    sha256: str
    problem: str


_documents: dict[tuple[str, int, int], _Document] = {}


def mtlx_material_for(stage, target) -> MtlxMaterial | None:
    """The ``.mtlx`` material a binding to ``target`` (an Sdf.Path) means, when a reference to a
    ``.mtlx`` file on the target or an ancestor brings it; None otherwise."""
    path = target
    while not path.IsAbsoluteRootPath() and path.pathElementCount > 0:
        prim = stage.GetPrimAtPath(path)
        if prim:
            found = _mtlx_reference(prim)
            if found is not None:
                file, prim_path = found
                relative = target.MakeRelativePath(path)
                inside = prim_path.AppendPath(relative) if not prim_path.isEmpty else target
                name = inside.name if inside.name and inside.name != "." else target.name
                return MtlxMaterial(file=file, name=name)
        path = path.GetParentPath()
    return None


def _mtlx_reference(prim):
    """(absolute .mtlx path, the prim path it targets) of the first .mtlx reference or payload."""
    for spec in prim.GetPrimStack():
        items = list(spec.referenceList.GetAddedOrExplicitItems()) + list(spec.payloadList.GetAddedOrExplicitItems())
        for item in items:
            asset = item.assetPath
            if asset and asset.lower().endswith(MTLX_SUFFIX):
                return spec.layer.ComputeAbsolutePath(asset), item.primPath
    return None


def file_look(material: MtlxMaterial) -> tuple[MtlxLook | str, str]:
    """(the material's look, or why it cannot be read; the .mtlx file's sha256, "" if unreadable)."""
    shader, sha256 = surface_node(material)
    if isinstance(shader, str):
        return shader, sha256
    return surface_look(shader), sha256


def surface_node(material: MtlxMaterial) -> tuple[MxNode | str, str]:
    """(the material's surface shader node, or why it cannot be read; the file's sha256)."""
    document = _document(material.file)
    if document.doc is None:
        return f"@{material.file}@ {document.problem}", document.sha256
    node = document.doc.getChild(material.name)
    if node is None or node.getCategory() != "surfacematerial":
        return f"@{material.file}@ has no surfacematerial '{material.name}'", document.sha256
    shader_input = node.getInput("surfaceshader")
    shader = shader_input.getConnectedNode() if shader_input is not None else None
    if shader is None:
        return f"'{material.name}' in @{material.file}@ has no surface shader", document.sha256
    return MxNode(shader, material.file), document.sha256


def _document(file: str) -> _Document:
    """The parsed document, once per file version (path, size, mtime)."""
    try:
        stat = os.stat(file)
    except OSError:
        return _Document(None, "", "not found")
    key = (file, stat.st_size, stat.st_mtime_ns)
    if key not in _documents:
        _documents[key] = _read(file)
    return _documents[key]


def _read(file: str) -> _Document:
    import MaterialX as mx

    try:
        data = Path(file).read_bytes()
    except OSError as exc:
        return _Document(None, "", f"unreadable ({exc.strerror or exc})")
    doc = mx.createDocument()
    try:
        mx.readFromXmlFile(doc, file, mx.FileSearchPath(str(Path(file).parent)))
    except Exception as exc:  # noqa: BLE001 - MaterialX raises its own kinds for a bad file
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return _Document(None, hashlib.sha256(data).hexdigest(), f"cannot be read by MaterialX ({first})")
    return _Document(doc, hashlib.sha256(data).hexdigest(), "")


class MxNode:
    """A MaterialX ``Node`` as ``mtlx_graph.Node``."""

    def __init__(self, node, file: str) -> None:
        self.node = node
        self.file_path = file
        self.category = node.getCategory()
        self.path = f"{Path(file).name}: {node.getNamePath()}"

    def _input(self, name: str):
        """The input, through a node graph's interface input (``interfacename``) when it names one."""
        found = self.node.getInput(name)
        for _ in range(8):
            if found is None or not found.getInterfaceName():
                return found
            iface = found.getInterfaceInput()
            if iface is None:
                return None
            found = iface
        return found

    def value(self, name: str):
        found = self._input(name)
        if found is None or found.getConnectedNode() is not None or not found.getValueString():
            return None
        value = found.getValue()
        if hasattr(value, "asTuple"):
            return tuple(float(x) for x in value.asTuple())
        return value

    def upstream(self, name: str):
        found = self._input(name)
        node = found.getConnectedNode() if found is not None else None
        return MxNode(node, self.file_path) if node is not None else None

    def file(self, name: str):
        found = self._input(name)
        if found is None or not found.getValueString():
            return None
        authored = found.getValueString()
        resolved = found.getResolvedValueString() or authored  # with the active fileprefix
        path = Path(resolved)
        if not path.is_absolute():
            path = Path(self.file_path).parent / path
        return authored, str(path) if path.is_file() else "", found.getActiveColorSpace() or ""
