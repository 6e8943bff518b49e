"""The package's structure: layers that import one way, plug-ins the preset schema knows, one
device resolver.

The layer order is defined here, lowest first. A module may import its own unit (a top-level
module or subpackage of ``styletex_usd``) and the units of lower layers; units of one layer are
peers and import none of each other. Every import counts, the ones inside functions included.
``docs/design.md`` describes the same order.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "styletex_usd"

LAYERS: list[set[str]] = [
    # shared data, names and colour conversions: nothing of ours below them ("__init__" holds __version__)
    {"__init__", "errors", "naming", "paths", "datatypes", "colour"},
    # files in and out, presets, the plug-in and device machinery, the console
    {"io", "config", "plugins", "devices", "uv_raster", "console", "parallel"},
    # the UV overlap check's counts, by the rasteriser's own criterion
    {"uv_coverage"},
    # records built from those
    {"results", "object_key"},
    # the method's independent parts
    {"scene", "geometry", "fields", "guidance"},
    {"bake"},
    # views, contact sheets, and textures painted straight from the style image (the quilting
    # guidance: it reads texels through the baker's raster)
    {"render", "preview", "painting"},
    {"optimize"},
    # one scene, top to bottom
    {"run"},
    {"farm"},
    # the command line, and ``python -m styletex_usd`` (a farm task's argv) in front of it
    {"cli"},
    {"__main__"},
]

# What lives beside the package and is not installed with it: the benchmarks and their measures and
# test scenes (the ``benchmarks`` package), the tests and their helpers. The package imports none of them.
OUTSIDE = Path(__file__).resolve().parents[1]
NOT_INSTALLED = {"benchmarks", "tests", "conftest"} | {
    p.stem for folder in ("benchmarks", "tests") for p in (OUTSIDE / folder).glob("*.py")
}

# Modules that must not need USD: they work on MeshData and tensors only.
NO_USD = {"datatypes", "geometry", "fields", "guidance", "painting", "bake", "render", "optimize"}


def unit_of(path: Path) -> str:
    return path.relative_to(PACKAGE).with_suffix("").parts[0]


def imported_units(path: Path, source: str | None = None) -> set[tuple[str, int]]:
    """(unit, line) of every import of our package in the module at ``path`` (read unless its
    ``source`` is given); ``from .. import __version__`` is the package's ``__init__``."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    package = list(parts[:-1])  # the package the module is in (an __init__ is in its own package)
    found = set()
    source = path.read_text(encoding="utf-8") if source is None else source
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "styletex_usd":
                target = node.module.split(".")[1:]
            else:
                continue
            if target:
                found.add((target[0], node.lineno))
            else:  # from .. import name: a module of the package, or a name of its __init__
                for alias in node.names:
                    is_module = (PACKAGE / f"{alias.name}.py").is_file() or (PACKAGE / alias.name).is_dir()
                    found.add((alias.name if is_module else "__init__", node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                names = alias.name.split(".")
                if names[0] == "styletex_usd" and len(names) > 1:
                    found.add((names[1], node.lineno))
    return found


def absolute_imports(source: str) -> list[tuple[int, str]]:
    """(line, module) of every absolute import, at the top level or inside a function."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and not node.level:
            found += [(node.lineno, node.module or "")]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
    return sorted(found)


def imports_not_installed(source: str) -> list[str]:
    """``line: module`` of every import of what is not installed."""
    return [f"{line}: {module}" for line, module in absolute_imports(source) if module.split(".")[0] in NOT_INSTALLED]


def test_the_package_imports_no_benchmark_nor_test_code():
    wrong = [
        f"{path.relative_to(PACKAGE.parent)}:{line}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for line in imports_not_installed(path.read_text(encoding="utf-8"))
    ]
    assert not wrong, (
        "the installed package cannot import these (benchmarks/ and tests/ are not installed): " + ", ".join(wrong)
    )


def test_an_import_of_the_benchmarks_or_a_test_helper_is_seen():
    source = (
        "from benchmarks.evaluate import measures\n"
        "def f():\n"
        "    import _paths\n"
        "    from bench_quality import main\n"
        "    from .evaluate import x\n"
        "    import numpy\n"
    )
    assert imports_not_installed(source) == ["1: benchmarks.evaluate", "3: _paths", "4: bench_quality"]


def imports_pxr(path: Path) -> list[int]:
    return [
        line for line, module in absolute_imports(path.read_text(encoding="utf-8")) if module.split(".")[0] == "pxr"
    ]


def layer_index() -> dict[str, int]:
    return {unit: i for i, layer in enumerate(LAYERS) for unit in layer}


def test_every_unit_of_the_package_has_a_layer():
    units = {unit_of(p) for p in PACKAGE.rglob("*.py")}
    missing = sorted(units - set(layer_index()))
    assert not missing, f"give these a layer in LAYERS (and docs/design.md): {missing}"
    assert not set(layer_index()) - units - {"__init__"}, "LAYERS names a unit that does not exist"


def violations(path: Path, source: str | None = None) -> list[str]:
    index = layer_index()
    unit = unit_of(path)
    wrong = []
    for target, line in sorted(imported_units(path, source)):
        if target != unit and index[target] >= index[unit]:
            where = "a peer" if index[target] == index[unit] else "a higher layer"
            wrong.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target} ({where})")
    return wrong


def test_layers_import_only_downwards():
    wrong = [line for path in sorted(PACKAGE.rglob("*.py")) for line in violations(path)]
    assert not wrong, "\n".join(wrong)


def test_an_upward_or_sideways_import_is_a_violation():
    assert violations(PACKAGE / "io" / "images.py", "from ..guidance.base import StyleReference\n") == [
        "styletex_usd/io/images.py:1 imports guidance (a higher layer)"
    ]
    assert violations(PACKAGE / "geometry" / "clean.py", "def f():\n    from ..scene import extract\n") == [
        "styletex_usd/geometry/clean.py:2 imports scene (a peer)"
    ]
    assert (
        violations(PACKAGE / "run" / "prepared.py", "from ..scene.extract import scan_stage\nfrom .. import errors\n")
        == []
    )


def test_the_walk_sees_every_form_of_import():
    module = PACKAGE / "scene" / "example.py"
    source = (
        "from .. import __version__\n"
        "from ..io import atomic\n"
        "import styletex_usd.naming\n"
        "def f():\n"
        "    from ..guidance.base import Guidance\n"
        "    from .prompts import x\n"
    )
    assert imported_units(module, source) == {
        ("__init__", 1),
        ("io", 2),
        ("naming", 3),
        ("guidance", 5),
        ("scene", 6),
    }
    # In a package's __init__, "." is that package.
    assert imported_units(PACKAGE / "farm" / "__init__.py", "from .manifest import plan\n") == {("farm", 1)}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, source: str | None = None) -> set[str]:
    """The package's modules that the module at ``path`` imports (inside functions too)."""
    modules = {module_name(p) for p in PACKAGE.rglob("*.py")}
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    source = path.read_text(encoding="utf-8") if source is None else source
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - (node.level - 1)] if node.level else []
            target = ".".join(base + (node.module.split(".") if node.module else []))
            found |= {m for m in [target, *(f"{target}.{a.name}" for a in node.names)] if m in modules}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in modules}
    return found - {name}


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The groups of modules that import each other round a circle (strongly connected, > 1)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = stack[stack.index(v) :]
            del stack[stack.index(v) :]
            if len(group) > 1:
                circles.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


def test_no_modules_import_each_other_round_a_circle():
    graph = {module_name(p): imported_modules(p) for p in sorted(PACKAGE.rglob("*.py"))}
    circles = import_circles(graph)
    assert not circles, f"these modules import each other (inside functions too): {circles}"


def test_a_circle_through_an_import_inside_a_function_is_seen():
    painter, tileable = PACKAGE / "painting" / "painter.py", PACKAGE / "painting" / "tileable.py"
    graph = {
        module_name(painter): imported_modules(painter, "from .tileable import paint_tileable\n"),
        module_name(tileable): imported_modules(tileable, "def f():\n    from .painter import Painting\n"),
    }
    assert import_circles(graph) == [["styletex_usd.painting.painter", "styletex_usd.painting.tileable"]]
    # "from .. import colour" imports the package and its module colour.
    result = PACKAGE / "painting" / "result.py"
    found = imported_modules(result, "from .. import colour\nfrom ..io.images import x\n")
    assert found == {"styletex_usd", "styletex_usd.colour", "styletex_usd.io.images"}


def test_the_mesh_and_tensor_layers_do_not_import_usd():
    wrong = [
        f"{path.relative_to(PACKAGE.parent)}:{line}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if unit_of(path) in NO_USD
        for line in imports_pxr(path)
    ]
    assert not wrong, "these import pxr: " + ", ".join(wrong)


def _schema_enum(*keys: str) -> list[str]:
    from styletex_usd.paths import SCHEMAS_DIR

    node = json.loads((SCHEMAS_DIR / "preset.schema.json").read_text(encoding="utf-8"))
    for key in keys:
        node = node[key]
    return node["enum"]


@pytest.mark.parametrize(
    "registry, keys",
    [
        ("styletex_usd.guidance.registry:GUIDANCES", ("properties", "guidance", "properties", "name")),
        ("styletex_usd.fields.registry:FIELDS", ("properties", "field", "properties", "type")),
    ],
)
def test_the_preset_schema_offers_exactly_the_registered_plugins(registry, keys):
    import importlib

    module, name = registry.split(":")
    names = getattr(importlib.import_module(module), name).names()
    assert _schema_enum(*keys) == names, (
        f"schemas/preset.schema.json {'/'.join(keys)} must list {names}, in that order (the registry's)"
    )


def test_plugins_register_themselves_by_name():
    from styletex_usd.errors import UsageError
    from styletex_usd.fields.hash_grid import HashGridField
    from styletex_usd.fields.registry import FIELDS
    from styletex_usd.guidance.embedded import EmbeddedGuidance
    from styletex_usd.guidance.registry import GUIDANCES
    from styletex_usd.plugins import Registry

    assert FIELDS.find("hash_grid") is HashGridField and HashGridField.name == "hash_grid"
    assert GUIDANCES.find("embedded") is EmbeddedGuidance and EmbeddedGuidance.name == "embedded"

    # A registry of its own: registering is all a new plug-in does to be found.
    local = Registry("widget", option="--widget {name}", modules=())

    @local.register("round")
    class Round:
        pass

    assert local.find("round") is Round and Round.name == "round" and local.names() == ["round"]
    with pytest.raises(UsageError, match=r"^--widget square: unknown widget; choose one of round\.$"):
        local.find("square")
    with pytest.raises(RuntimeError, match="two widgets"):

        @local.register("round")
        class Other:
            pass


def test_one_device_resolver_for_every_peer():
    import torch

    from styletex_usd.devices import check_device, resolve_device
    from styletex_usd.errors import UsageError
    from styletex_usd.guidance.embedded import EmbeddedGuidance
    from styletex_usd.guidance.styletex import models

    assert check_device("CUDA:1") == "cuda:1" and check_device("auto") == "auto"
    with pytest.raises(UsageError, match=r"^--device tpu: unknown device; use auto, cpu or cuda\[:N\]\.$"):
        check_device("tpu")
    expected = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("auto") == expected == EmbeddedGuidance(device="auto").device
    assert models.resolve_device is resolve_device  # the diffusion loader resolves through it too
    with pytest.raises(UsageError, match="--device tpu"):
        EmbeddedGuidance(device="tpu")
    if not torch.cuda.is_available():
        with pytest.raises(UsageError, match="no CUDA GPU"):
            EmbeddedGuidance(device="cuda")


def test_registry_names_follow_the_modules_not_the_import_order(tmp_path, monkeypatch):
    # Two plug-in modules imported in the opposite order of the registry's list: names() still
    # lists them as the registry does, so the choices shown to users never depend on who imported what.
    import importlib
    import sys

    from styletex_usd.plugins import Registry

    monkeypatch.syspath_prepend(str(tmp_path))
    registry = Registry("widget", option="--widget {name}", modules=("widgets_first", "widgets_second"))
    sys.modules["widgets_registry"] = type(sys)("widgets_registry")
    sys.modules["widgets_registry"].REG = registry
    for module, name in (("widgets_first", "one"), ("widgets_second", "two")):
        (tmp_path / f"{module}.py").write_text(
            f"from widgets_registry import REG\n@REG.register({name!r})\nclass W:\n    pass\n", encoding="utf-8"
        )
    try:
        importlib.import_module("widgets_second")  # imported first, listed second
        assert registry.names() == ["one", "two"]
    finally:
        for module in ("widgets_registry", "widgets_first", "widgets_second"):
            sys.modules.pop(module, None)
