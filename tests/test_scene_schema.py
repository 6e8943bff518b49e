"""The StyleTexAPI schema and per-object settings: registration, inheritance, asset resolution
relative to the authoring layer, and the precedence of schema, --style overrides and defaults."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from pxr import Sdf, Usd, UsdGeom

from styletex_usd.errors import InputError, UsageError
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.prompts import object_name, readable_name, resolve_object_settings
from styletex_usd.scene.stage_io import open_stage


def test_schema_is_usable_from_the_schema_registry_once_registered() -> None:
    # In a fresh interpreter, so that no other test has built USD's schema registry first.
    code = (
        "from styletex_usd.scene.schema import register_schema\n"
        "assert register_schema()\n"
        "from pxr import Usd, Sdf\n"
        "stage = Usd.Stage.CreateInMemory()\n"
        "prim = stage.DefinePrim('/X', 'Xform')\n"
        "assert prim.ApplyAPI('StyleTexAPI') and prim.HasAPI('StyleTexAPI')\n"
        "definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition('StyleTexAPI')\n"
        "names = set(definition.GetPropertyNames())\n"
        "assert names == {'styletex:prompt', 'styletex:style', 'styletex:styleContent', 'styletex:skip'}, names\n"
        "assert prim.GetAttribute('styletex:style').GetTypeName() == Sdf.ValueTypeNames.Asset\n"
        "assert prim.GetAttribute('styletex:skip').Get() is False\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


@pytest.mark.parametrize(
    "name, words",
    [
        ("WoodenBarrel_01", "wooden barrel 01"),
        ("ink_wash", "ink wash"),
        ("HTTPServerRack", "http server rack"),
        ("4wdBody", "4wd body"),
        ("lamp-post.v2", "lamp post v2"),
        ("Chair", "chair"),
    ],
)
def test_readable_name(name: str, words: str) -> None:
    assert readable_name(name) == words


@pytest.mark.parametrize(
    "path, words",
    [
        ("/Room/WoodenBarrel_01", "wooden barrel 01"),
        ("/Asset/BackPlane/BackPlaneMesh/submesh", "back plane mesh"),
        ("/World/Pyramid_NoCreases/geo/shape", "pyramid no creases"),
        ("/Props/Chair/geo/Mesh_0", "chair"),
        ("/mesh", "mesh"),
    ],
)
def test_generic_prim_names_give_way_to_the_nearest_telling_ancestor(path: str, words: str) -> None:
    assert object_name(path) == words


def test_inspect_side_of_prompts_does_not_import_torch() -> None:
    code = (
        "import sys\nfrom styletex_usd.scene.prompts import resolve_object_texts\n"
        "import styletex_usd.scene.extract, styletex_usd.cli.inspect\n"
        "assert 'torch' not in sys.modules\nprint('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def two_meshes_stage() -> Usd.Stage:
    stage = Usd.Stage.CreateInMemory()
    for path in ("/Room/Shelf/WoodenBarrel_01", "/Room/Lamp"):
        mesh = UsdGeom.Mesh.Define(stage, path)
        mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
        mesh.CreateFaceVertexCountsAttr([3])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    return stage


def settings_for(stage: Usd.Stage, **kwargs):
    objects = scan_stage(stage).objects
    options = {
        "default_style": Path("styles/ink_wash.png"),
        "style_overrides": [],
        "default_content": "",
        "prompt_template": "{name}, {style}",
        "style_prompt": None,
    }
    options.update(kwargs)
    return resolve_object_settings(stage, objects, **options)


def test_template_defaults() -> None:
    settings = settings_for(two_meshes_stage(), default_content="a woman with an umbrella")
    barrel = settings["/Room/Shelf/WoodenBarrel_01"]
    assert barrel.prompts.prompt == "wooden barrel 01, ink wash style"
    assert barrel.prompts.name == "wooden barrel 01"
    assert barrel.style_path == Path("styles/ink_wash.png")
    assert barrel.content_prompt == barrel.prompts.content_prompt == "a woman with an umbrella"
    custom = settings_for(two_meshes_stage(), prompt_template="a {name} in {style}", style_prompt="sumi-e")
    assert custom["/Room/Lamp"].prompts.prompt == "a lamp in sumi-e"


def test_schema_attributes_win_and_are_inherited_nearest_first() -> None:
    stage = two_meshes_stage()
    room = stage.GetPrimAtPath("/Room")
    room.CreateAttribute("styletex:prompt", Sdf.ValueTypeNames.String).Set("old furniture")
    room.CreateAttribute("styletex:styleContent", Sdf.ValueTypeNames.String).Set("a harbour")
    shelf = stage.GetPrimAtPath("/Room/Shelf")
    shelf.CreateAttribute("styletex:prompt", Sdf.ValueTypeNames.String).Set("a dusty barrel")
    settings = settings_for(stage, default_content="ignored: the schema says what the image shows")
    assert settings["/Room/Shelf/WoodenBarrel_01"].prompts.prompt == "a dusty barrel"
    assert settings["/Room/Lamp"].prompts.prompt == "old furniture"
    assert {s.content_prompt for s in settings.values()} == {"a harbour"}


def test_api_applied_with_fallbacks_does_not_mask_an_ancestor(tmp_path: Path) -> None:
    stage = two_meshes_stage()
    stage.GetPrimAtPath("/Room").CreateAttribute("styletex:prompt", Sdf.ValueTypeNames.String).Set("from room")
    lamp = stage.GetPrimAtPath("/Room/Lamp")
    lamp.AddAppliedSchema("StyleTexAPI")  # applied, nothing authored
    assert settings_for(stage)["/Room/Lamp"].prompts.prompt == "from room"


def test_style_overrides_first_match_and_content_only_for_the_default(tmp_path: Path) -> None:
    settings = settings_for(
        two_meshes_stage(),
        default_content="a harbour",
        style_overrides=[("/Room/Shelf/*", Path("oil.png")), ("/Room/*", Path("pencil.png"))],
    )
    barrel, lamp = settings["/Room/Shelf/WoodenBarrel_01"], settings["/Room/Lamp"]
    assert barrel.style_path == Path("oil.png") and barrel.prompts.prompt == "wooden barrel 01, oil style"
    assert lamp.style_path == Path("pencil.png")
    assert barrel.content_prompt == "" and lamp.content_prompt == ""


def test_no_style_for_an_object_is_a_usage_error_naming_it() -> None:
    with pytest.raises(UsageError, match="</Room/Lamp>"):
        settings_for(two_meshes_stage(), default_style=None, style_overrides=[("/Room/Shelf/*", Path("oil.png"))])


@pytest.mark.parametrize("template", ["{name} {material}", "{0}", "{name", "{}"])
def test_bad_template_is_a_usage_error_naming_the_option(template: str) -> None:
    with pytest.raises(UsageError, match="--prompt"):
        settings_for(two_meshes_stage(), prompt_template=template)


def test_style_asset_resolves_relative_to_the_layer_that_authors_it(tmp_path: Path) -> None:
    # scene.usda references props/barrel.usda, which authors @./textures/wood.png@: it must resolve
    # to props/textures/wood.png, not to a path beside scene.usda.
    (tmp_path / "props" / "textures").mkdir(parents=True)
    image = tmp_path / "props" / "textures" / "wood.png"
    image.write_bytes(b"not read here")
    (tmp_path / "props" / "barrel.usda").write_text(
        '#usda 1.0\n(\n    defaultPrim = "Barrel"\n)\n'
        'def Mesh "Barrel" (\n    prepend apiSchemas = ["StyleTexAPI"]\n)\n{\n'
        "    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]\n"
        "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
        "    asset styletex:style = @./textures/wood.png@\n"
        '    string styletex:styleContent = "planks"\n}\n'
    )
    (tmp_path / "scene.usda").write_text(
        '#usda 1.0\ndef Xform "World" {\n    def "Barrel" (references = @./props/barrel.usda@) {}\n'
        '    def "Other" (references = @./props/barrel.usda@) {\n'
        "        asset styletex:style = @./missing.png@\n    }\n}\n"
    )
    stage = open_stage(tmp_path / "scene.usda")
    objects = [m for m in scan_stage(stage).objects if m.prim_path == "/World/Barrel"]
    settings = resolve_object_settings(stage, objects, default_style=Path("ignored.png"))
    barrel = settings["/World/Barrel"]
    assert barrel.style_path.resolve() == image.resolve()
    assert barrel.content_prompt == "planks"
    assert barrel.prompts.prompt == "barrel, wood style"

    others = [m for m in scan_stage(stage).objects if m.prim_path == "/World/Other"]
    with pytest.raises(InputError, match=r"</World/Other>.*missing\.png"):
        resolve_object_settings(stage, others, default_style=Path("ignored.png"))
