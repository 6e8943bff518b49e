"""Prim names that make poor file names (very long, unicode, NFC/NFD twins, Windows device names,
case-only twins) map to safe, unique, stable file names inside OUTDIR; nothing is written elsewhere."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, tree_digest, write_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from styletex_usd.naming import prim_slug

WINDOWS_DEVICES = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}
SAFE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

NAMES = [
    "L" + "ong" * 90,  # 271 characters
    "Café_日本語",
    unicodedata.normalize("NFC", "Crème"),
    unicodedata.normalize("NFD", "Crème"),  # the same word, other bytes: another prim in USD
    "CON",
    "nul",
    "Crate",
    "crate",  # a case-only twin: one folder on case-insensitive file systems unless names differ
    "日本語",  # nothing readable in ASCII
    "_",
]


def assert_safe_file_name(slug: str) -> None:
    assert SAFE.match(slug), slug
    assert slug.split(".")[0].upper() not in WINDOWS_DEVICES
    assert not slug.endswith((".", " "))


@pytest.mark.slow
def test_unusual_prim_names_get_safe_unique_folders_and_nothing_leaves_outdir(tmp_path):
    scene = write_scene(tmp_path / "scene" / "shot.usda", NAMES, uvs_every=100)
    out = tmp_path / "out"
    around = tree_digest(tmp_path)
    parent_listing = sorted(p.name for p in tmp_path.parent.iterdir())
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert len(summary["objects"]) == len(NAMES) and not summary["failed"]

    folders = sorted(p.name for p in (out / "objects").iterdir())
    assert len(folders) == len(NAMES)
    assert len({f.casefold() for f in folders}) == len(NAMES)  # unique even where case does not count
    for name in folders:
        assert_safe_file_name(name)
    for record in summary["objects"]:
        for texture in record["texture"]:
            path = Path(texture)
            assert path.resolve().is_relative_to(out.resolve())
            assert path.parent.name == prim_slug(record["prim"])

    # Nothing was written or changed outside OUTDIR (the scene's folder included).
    assert {k: v for k, v in tree_digest(tmp_path).items() if not k.startswith("out/")} == around
    assert sorted(p.name for p in tmp_path.parent.iterdir()) == parent_listing

    # The layer binds every object to its own material (material names are valid, unique identifiers).
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(summary["output_layer"])
    materials = set()
    for record in summary["objects"]:
        bound, _ = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath(record["prim"])).ComputeBoundMaterial()
        assert bound and str(bound.GetPath()) == record["material"]
        materials.add(record["material"])
    assert len(materials) == len(NAMES)


def test_slugs_are_stable_across_processes():
    paths = [f"/World/{n}" for n in NAMES]
    code = (
        "import json, sys; from styletex_usd.naming import prim_slug; "
        "print(json.dumps([prim_slug(p) for p in json.loads(sys.argv[1])]))"
    )
    other = subprocess.run(
        [sys.executable, "-c", code, json.dumps(paths)],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONHASHSEED": "7", "PATH": ""},
    )
    assert json.loads(other.stdout) == [prim_slug(p) for p in paths]


prim_names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=80)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(prim_names, min_size=1, max_size=4), min_size=2, max_size=6, unique_by=tuple))
def test_any_prim_paths_give_safe_distinct_slugs(paths):
    """Whatever the characters (slashes, dots, NUL, emoji, shell and Windows specials), slugs are safe
    file names, and distinct paths never share one, even case-folded."""
    full = ["/" + "/".join(parts) for parts in paths]
    if len(set(full)) < len(full):
        return
    slugs = [prim_slug(p) for p in full]
    for slug in slugs:
        assert_safe_file_name(slug)
    assert len({s.casefold() for s in slugs}) == len(full)


@pytest.mark.slow
def test_a_style_path_from_a_usd_attribute_is_read_where_it_resolves_and_nothing_is_written_there(tmp_path):
    """An asset layer in another folder points its style at ``@../styles/moss.png@``: the image is
    read from beside that layer's folder, and the run writes only inside OUTDIR."""
    import shutil

    (tmp_path / "styles").mkdir()
    moss = tmp_path / "styles" / "moss.png"
    shutil.copy(STYLE_IMAGE, moss)
    (tmp_path / "assets").mkdir()
    (tmp_path / "assets" / "rock.usda").write_text(
        '#usda 1.0\n(\n    defaultPrim = "Rock"\n)\n'
        'def Mesh "Rock" (\n    prepend apiSchemas = ["StyleTexAPI"]\n)\n{\n'
        "    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 1)]\n"
        "    int[] faceVertexCounts = [3, 3, 3, 3]\n"
        "    int[] faceVertexIndices = [0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2]\n"
        "    asset styletex:style = @../styles/moss.png@\n}\n"
    )
    (tmp_path / "shots").mkdir()
    scene = tmp_path / "shots" / "shot.usda"
    scene.write_text(
        '#usda 1.0\n(\n    defaultPrim = "World"\n)\n'
        'def Xform "World" {\n    def "Rock" (references = @../assets/rock.usda@) {}\n}\n'
    )
    around = tree_digest(tmp_path)
    out = tmp_path / "shots" / "out"
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, *FAST, "-o", out, "--json"])
    assert result.exit_code == 0, result.output
    (record,) = json.loads(result.stdout)["objects"]
    assert Path(record["style"]).resolve() == moss.resolve()
    assert {k: v for k, v in tree_digest(tmp_path).items() if not k.startswith("shots/out/")} == around


LONG_PATHS = [
    "/Root/Scene/Objects/Object__Elefant_Monochord_Play/Body/ElefantWithMonochord",
    "/Root/Scene/Objects/Object__Elefant_Monochord_Play/Body/ElefantWithMonochord_Strings",
    "/Root/Scene/Objects/Object__Elefant_Monochord_Play/Body/AntWithMonochord",
]


def test_short_slugs_and_material_names_are_what_they_always_were():
    """Folders and materials of prims whose path fits keep their names: a rerun reuses them."""
    import hashlib

    from styletex_usd.scene.write_layer import material_name

    digest = hashlib.sha1(b"/World/Props/Barrel_01").hexdigest()[:10]
    assert prim_slug("/World/Props/Barrel_01") == f"World__Props__Barrel_01-{digest}"
    assert material_name("/World/Props/Barrel_01") == f"StyleTex_World__Props__Barrel_01_{digest}"


def test_a_long_path_keeps_its_front_and_the_prims_own_name_and_loses_its_middle():
    from pxr import Sdf

    from styletex_usd.scene.write_layer import material_name

    slugs = [prim_slug(p) for p in LONG_PATHS]
    names = [material_name(p) for p in LONG_PATHS]
    for path, slug, name in zip(LONG_PATHS, slugs, names, strict=True):
        leaf = path.rsplit("/", 1)[1]
        readable = slug.rsplit("-", 1)[0]
        assert readable.startswith("Root--") and readable.endswith(f"__{leaf}"), slug  # the middle went
        assert name.startswith("StyleTex_Root___") and f"_{leaf}_" in name, name
        assert len(slug) <= 59 and len(name) <= 63 and Sdf.Path.IsValidIdentifier(name)
        assert_safe_file_name(slug)
    # Names that differ only in the leaf differ in what a person reads, not only in the hash.
    assert len({s.rsplit("-", 1)[0] for s in slugs}) == len(slugs)
    assert len({n.rsplit("_", 1)[0] for n in names}) == len(names)
    # A leaf too long to fit whole keeps its start and its end.
    leaf = "Elefant_Monochord_Play_" + "x" * 60 + "_LeftEar"
    slug = prim_slug(f"/World/{leaf}")
    assert slug.startswith("Elefant_Monochord_Play") and "--" in slug and slug.rsplit("-", 1)[0].endswith("_LeftEar")
    assert 50 <= len(slug) <= 59


@settings(max_examples=200, deadline=None)
@given(st.lists(st.text(alphabet="abcXYZ_-09.", min_size=1, max_size=30), min_size=1, max_size=12))
def test_readable_names_fit_keep_the_leaf_and_are_stable(parts):
    from styletex_usd.naming import readable_path
    from styletex_usd.scene.write_layer import material_name

    path = "/" + "/".join(parts)
    slug = prim_slug(path)
    assert_safe_file_name(slug) and len(slug) <= 59
    assert prim_slug(path) == slug and material_name(path) == material_name(path)
    name = material_name(path)
    assert len(name) <= 63 and re.fullmatch(r"StyleTex_[A-Za-z0-9_]+", name)
    leaf = re.sub(r"[^A-Za-z0-9_-]+", "_", parts[-1]).strip("_-")
    if leaf and len(leaf) <= 48:
        assert readable_path(path, 48).endswith(leaf)
