"""One self-contained ``.usdz`` of a styled scene, made with USD's own packaging, for reviews away
from the studio's file system (a USD viewer, Quick Look or Blender opens it alone).

``UsdUtils.CreateNewUsdzPackage`` collects the output layer and everything it depends on (the
input's layers, its references and payloads, every texture), rewrites the asset paths to point
inside the package and zips it, root layer first, as the usdz format requires. The package holds
PNG textures (what usdz viewers read): every material of the tool is in the output layer, so it
is packaged from a copy of that layer in which a material reading a ``.tx`` or an EXR reads the PNG
written beside it, and the EXR masters recorded on the materials (``styletex:basecolorExr``) are
left out. The copy is a temporary file beside the layer (relative paths resolve the same), named in
the package as the layer itself. The input scene's own files go in unchanged.

The package is written to a temporary name beside its target and renamed (``io.atomic``); the
output layer and the input are only read. Its bytes hold zip time stamps, so two packagings of the
same layer differ in those bytes only.

USD's package is then rewritten once (``usdz_repack``): every image gets a file name of its own (the
tool's ``basecolor.png`` of each object is ``<object folder>_basecolor.png`` inside the package, its
layers re-pointed), and a ``.mtlx`` document that no prim binds any more is left out.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import OutputError
from ..io.atomic import TMP_PREFIX, atomic_path

OBJECTS_DIR = "objects"  # where the tool's textures are in the output folder (run.OBJECTS_DIR)
TEXTURE_STEM = "basecolor"
EXR_ATTRIBUTE = "styletex:basecolorExr"  # write_layer.EXR_ATTRIBUTE
UDIM = "<UDIM>"  # a texture path that reads one file per UDIM tile


def default_usdz_path(layer_path: Path) -> Path:
    return Path(layer_path).with_suffix(".usdz")


def is_our_package(path: Path) -> bool:
    """Whether ``path`` is a .usdz this tool wrote (its root layer carries the tool's layer data)."""
    from pxr import Sdf, Tf

    from .stage_io import captured_usd_diagnostics

    if Path(path).suffix.lower() != ".usdz" or not Path(path).is_file():
        return False
    try:
        with captured_usd_diagnostics():
            layer = Sdf.Layer.OpenAsAnonymous(str(path))
    except Tf.ErrorException:  # not a package at all
        return False
    return layer is not None and "styletex" in dict(layer.customLayerData)


def write_usdz(layer_path: Path, usdz_path: Path) -> Path:
    """Package the output layer ``layer_path`` and all it depends on into ``usdz_path``."""
    from pxr import Sdf, Usd, UsdUtils

    from .stage_io import captured_usd_diagnostics, usd_error_summary
    from .usdz_repack import bound_mtlx_documents, repack

    layer_path = Path(layer_path).absolute()
    usdz_path = Path(usdz_path).absolute()
    if not layer_path.is_file():
        raise OutputError(f"@{layer_path}@ does not exist; give a layer that stylize or assemble wrote.")
    if usdz_path.suffix.lower() != ".usdz":
        raise OutputError(f"@{usdz_path}@: a package's name must end in .usdz.")
    copy = Sdf.Layer.OpenAsAnonymous(str(layer_path))
    if copy is None:
        raise OutputError(f"@{layer_path}@ cannot be read as USD; rerun the command that wrote it.")
    _png_textures_only(copy, layer_path.parent)

    fd, name = tempfile.mkstemp(
        prefix=f"{TMP_PREFIX}{layer_path.stem[:40]}-usdz-", suffix=layer_path.suffix, dir=layer_path.parent
    )
    os.close(fd)
    package_root = Path(name)
    try:
        with captured_usd_diagnostics() as captured:
            if not copy.Export(str(package_root)):
                raise OutputError(f"cannot write beside @{layer_path}@: check free space and permissions.")
            usdz_path.parent.mkdir(parents=True, exist_ok=True)
            keep = bound_mtlx_documents(Usd.Stage.Open(str(layer_path)))
            with atomic_path(usdz_path) as tmp:
                tmp.unlink()
                raw = tmp.with_name(f"{tmp.name}-usd.usdz")  # swept with the temporary if interrupted
                ok = UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(package_root)), str(raw), layer_path.name)
                if not ok or not raw.is_file():
                    reason = usd_error_summary(captured.text) or "USD could not write it"
                    raise OutputError(
                        f"cannot package @{layer_path}@ into @{usdz_path}@ ({reason}); "
                        "check that every file it uses exists."
                    )
                try:
                    repack(raw, tmp, keep)
                except OSError as exc:
                    raise OutputError(
                        f"cannot write @{usdz_path}@ ({exc.strerror or exc}); check free space and permissions."
                    ) from None
                finally:
                    raw.unlink(missing_ok=True)
    finally:
        with contextlib.suppress(FileNotFoundError):
            package_root.unlink()
    return usdz_path


def _png_textures_only(layer, folder: Path) -> None:
    """In ``layer`` (a copy of the output layer in ``folder``): every ``inputs:file`` naming one of
    the tool's .tx or EXR textures names the PNG beside it instead; the EXR masters go."""
    from pxr import Sdf

    objects = (folder / OBJECTS_DIR).resolve()
    edits: list[Sdf.Path] = []
    layer.Traverse(Sdf.Path.absoluteRootPath, lambda path: edits.append(path) if path.IsPropertyPath() else None)
    for path in edits:
        spec = layer.GetAttributeAtPath(path)
        if spec is None:
            continue
        if path.name == EXR_ATTRIBUTE:
            owner = layer.GetPrimAtPath(path.GetPrimPath())
            owner.RemoveProperty(spec)
            continue
        value = spec.default if path.name == "inputs:file" else None
        if not isinstance(value, Sdf.AssetPath) or not value.path:
            continue
        texture = (folder / value.path).resolve()
        stem = texture.stem.removesuffix(f".{UDIM}")  # basecolor.<UDIM>.tx: one file per UDIM tile
        if not texture.is_relative_to(objects) or stem != TEXTURE_STEM or texture.suffix == ".png":
            continue
        png = texture.with_suffix(".png")
        pngs = sorted(png.parent.glob(png.name.replace(UDIM, "1[01][0-9][0-9]"))) if UDIM in png.name else [png]
        if not pngs or not all(p.is_file() for p in pngs):
            raise OutputError(
                f"@{texture}@ is read by a material and has no PNG beside it, and a .usdz holds PNG textures; "
                "rerun stylize with --format png, both or tx."
            )
        spec.default = Sdf.AssetPath(value.path[: -len(texture.suffix)] + ".png")
        color_space = layer.GetAttributeAtPath(path.GetPrimPath().AppendProperty("inputs:sourceColorSpace"))
        if color_space is not None:
            color_space.default = "sRGB"
