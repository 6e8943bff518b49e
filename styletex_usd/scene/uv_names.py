"""The primvar names of the UV sets the tool makes: never the name of one the input authored.

Its own module, beside the output layer that writes them, so that ``inspect`` can name them for
every mesh without importing what writing a layer needs.
"""

from __future__ import annotations

NEW_UV_NAME = "st_styletex"  # a UV set the tool makes, beside the authored ones


def new_uv_names(stage, prim_path: str) -> tuple[str, str]:
    """(name for xatlas UVs, name for any other new UV set) of the mesh at ``prim_path``: a new set
    never takes the name of a primvar the input has on the mesh. xatlas UVs of a mesh with no
    ``primvars:st`` are ``st`` (what a mesh without UVs is read through by convention); repacked and
    tiled sets, and xatlas UVs replacing an unusable ``st``, are ``st_styletex`` (``st_styletex1``, ...
    if that is taken)."""
    from pxr import UsdGeom

    prim = stage.GetPrimAtPath(prim_path)
    primvars = UsdGeom.PrimvarsAPI(prim) if prim else None

    def taken(name: str) -> bool:  # asked per name: listing every primvar costs 0.1 ms a mesh
        return primvars is not None and primvars.HasPrimvar(name)

    own = NEW_UV_NAME
    suffix = 0
    while taken(own):
        suffix += 1
        own = f"{NEW_UV_NAME}{suffix}"
    return ("st" if not taken("st") else own), own
