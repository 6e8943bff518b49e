"""The package as every client reads it: one name per file, and nothing that is not USD's to hold.

``UsdUtils.CreateNewUsdzPackage`` keeps each file's folder inside the package, so the tool's textures
are ``objects/<object>/basecolor.png``, one per object under one name. Blender's USD importer
unpacks a package's images into one folder by file name: every material then reads the first
``basecolor.png``. So an image whose file name (case aside) another image of the package also has
is renamed in the package, ``<its folder's name>_<name>`` (``objects/Crate-1a2b/Crate-1a2b_basecolor.png``,
a UDIM set ``..._basecolor.<UDIM>.png`` with its tiles), and every layer of the package that names it
is re-pointed. The output folder keeps its own layout: resume, the cache, ``assemble`` and the UDIM
pattern all rely on ``basecolor.<ext>`` in the object's folder, and the package is the only place
where names from many folders meet in one.

A ``.mtlx`` document is no file type a usdz may hold (UsdValidation says so), and usd-core cannot
compose it. A document that no prim binds a material of any more (the run gave each of those meshes
a new material) is left out, with the references to it; one that a prim still binds (a mesh the run
did not restyle) stays, with the images it reads at their paths beside it, so the old look it gives
stays whole where a client reads MaterialX.
"""

from __future__ import annotations

import hashlib
import posixpath
import re
import tempfile
import zipfile
from pathlib import Path

LAYER_SUFFIXES = (".usd", ".usda", ".usdc")
MTLX_SUFFIX = ".mtlx"
UDIM = "<UDIM>"
_TILE = "1[01][0-9][0-9]"


def bound_mtlx_documents(stage) -> dict[str, Path]:
    """sha256 -> path of every ``.mtlx`` document a mesh or subset of ``stage`` still binds a
    material of (``mtlx_files.mtlx_material_for``)."""
    from pxr import Usd, UsdGeom, UsdShade

    from .mtlx_files import mtlx_material_for

    found: dict[str, Path] = {}
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if not (prim.IsA(UsdGeom.Mesh) or prim.IsA(UsdGeom.Subset)):
            continue
        material, rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        targets = [material.GetPath()] if material else (rel.GetTargets() if rel else [])
        for target in targets:
            document = mtlx_material_for(stage, target)
            if document is not None and Path(document.file).is_file():
                data = Path(document.file).read_bytes()
                found[hashlib.sha256(data).hexdigest()] = Path(document.file)
    return found


def repack(raw: Path, target: Path, keep_mtlx: dict[str, Path]) -> None:
    """Write ``target`` from the package ``raw`` with unique image names and only the ``.mtlx``
    documents of ``keep_mtlx`` (sha256 -> source path), their images beside them."""
    from pxr import Sdf, UsdUtils

    with zipfile.ZipFile(raw) as archive, tempfile.TemporaryDirectory(prefix="styletex-usdz-") as folder:
        entries = archive.namelist()
        names = set(entries)
        archive.extractall(folder)
        root = Path(folder)
        layers = {e: Sdf.Layer.OpenAsAnonymous(str(root / e)) for e in entries if _is_layer(e)}
        mtlx = {e: hashlib.sha256((root / e).read_bytes()).hexdigest() for e in entries if _is_mtlx(e)}
        dropped = {e for e, digest in mtlx.items() if digest not in keep_mtlx}
        extra = _mtlx_images(mtlx, keep_mtlx, set(entries))

        referenced = set()
        for entry, layer in layers.items():
            UsdUtils.ModifyAssetPaths(layer, lambda path, e=entry: referenced.add(_entry(e, path, names)) or path)
        renamed = _unique_names(entries, referenced, fixed={e for e, _ in extra} | set(mtlx))

        def remap(entry: str, path: str) -> str:
            name = _entry(entry, path, names)
            if name in dropped:
                return ""
            if name in renamed:
                return path[: len(path) - len(posixpath.basename(path))] + posixpath.basename(renamed[name])
            return path

        for entry, layer in layers.items():
            before = layer.ExportToString()
            UsdUtils.ModifyAssetPaths(layer, lambda path, e=entry: remap(e, path))
            if layer.ExportToString() != before and not layer.Export(str(root / entry)):
                raise OSError(f"cannot write {entry} of the package")
        files = [(root / e, renamed.get(e, e)) for e in entries if e not in dropped] + extra
        writer = Sdf.ZipFileWriter.CreateNew(str(target))
        for source, name in files:  # the root layer first, as the usdz format requires
            writer.AddFile(str(source), name)
        writer.Save()


def _is_layer(entry: str) -> bool:
    return posixpath.splitext(entry)[1].lower() in LAYER_SUFFIXES


def _is_mtlx(entry: str) -> bool:
    return entry.lower().endswith(MTLX_SUFFIX)


def _entry(layer_entry: str, path: str, entries: set[str]) -> str:
    """The package entry (or UDIM pattern) an asset path of the layer ``layer_entry`` names: beside
    the layer, or for a path not anchored with ./ or ../, from the package's root where USD's
    packaging puts what lay outside the root layer's folder."""
    if "://" in path or path.startswith("/"):
        return path
    path = path.split("[", 1)[0]  # a path into a nested package names the package
    beside = posixpath.normpath(posixpath.join(posixpath.dirname(layer_entry), path))
    if path.startswith(("./", "../")) or _present(beside, entries):
        return beside
    from_root = posixpath.normpath(path)
    return from_root if _present(from_root, entries) else beside


def _present(name: str, entries: set[str]) -> bool:
    if UDIM not in name:
        return name in entries
    regex = re.compile(re.escape(name).replace(re.escape(UDIM), _TILE) + r"\Z")
    return any(regex.match(e) for e in entries)


def _unique_names(entries: list[str], referenced: set[str], fixed: set[str]) -> dict[str, str]:
    """New entry names (pattern -> new pattern, tile -> new tile) so that no two images share a
    file name; ``fixed`` names (documents, and the images documents read by name) stay."""
    images = [e for e in entries if not _is_layer(e) and not _is_mtlx(e)]
    units: dict[str, list[str]] = {}  # what a layer names (a file, or a UDIM pattern) -> its files
    for pattern in sorted(p for p in referenced if UDIM in p):
        regex = re.compile(re.escape(pattern).replace(re.escape(UDIM), _TILE) + r"\Z")
        units[pattern] = [e for e in images if regex.match(e)]
    tiled = {e for files in units.values() for e in files}
    for entry in images:
        if entry not in tiled:
            units[entry] = [entry]
    by_name: dict[str, list[str]] = {}
    for unit in units:
        by_name.setdefault(posixpath.basename(unit).lower(), []).append(unit)
    taken = {posixpath.basename(e).lower() for e in entries}
    renamed: dict[str, str] = {}
    for _name, group in sorted(by_name.items()):
        if len(group) < 2:
            continue
        for unit in sorted(u for u in group if u not in fixed):
            folder, base = posixpath.split(unit)
            stem = f"{posixpath.basename(folder) or 'package'}_{base}"
            new, n = stem, 1
            while not _names(new, units[unit], unit).isdisjoint(taken):
                n += 1
                new = f"{posixpath.basename(folder) or 'package'}_{n}_{base}"
            for old in units[unit]:
                renamed[old] = posixpath.join(folder, _tile_name(posixpath.basename(old), base, new))
            renamed[unit] = posixpath.join(folder, new)
            taken |= _names(new, units[unit], unit)
    return renamed


def _names(new_base: str, files: list[str], unit: str) -> set[str]:
    base = posixpath.basename(unit)
    return {_tile_name(posixpath.basename(f), base, new_base).lower() for f in files} | {new_base.lower()}


def _tile_name(file_name: str, base: str, new_base: str) -> str:
    """``basecolor.1001.png`` of the pattern ``basecolor.<UDIM>.png`` renamed as ``new_base``."""
    if UDIM not in base:
        return new_base
    head = base.split(UDIM, 1)[0]
    return new_base.split(UDIM, 1)[0] + file_name[len(head) :]


def _mtlx_images(mtlx: dict[str, str], keep: dict[str, Path], entries: set[str]) -> list[tuple[Path, str]]:
    """(source, entry) of every image a kept document reads by a path inside its own folder."""
    import MaterialX as mx

    out = []
    for entry, digest in sorted(mtlx.items()):
        source = keep.get(digest)
        if source is None:
            continue
        doc = mx.createDocument()
        mx.readFromXmlFile(doc, str(source), mx.FileSearchPath(str(source.parent)))
        for element in doc.traverseTree():
            if not isinstance(element, mx.Input) or element.getType() != "filename" or not element.getValueString():
                continue
            relative = element.getResolvedValueString() or element.getValueString()
            file = (source.parent / relative).resolve()
            if Path(relative).is_absolute() or not file.is_file() or not file.is_relative_to(source.parent.resolve()):
                continue
            name = posixpath.normpath(posixpath.join(posixpath.dirname(entry), Path(relative).as_posix()))
            if name not in entries and (file, name) not in out:
                out.append((file, name))
    return out
