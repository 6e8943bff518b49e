"""open_stage: unreadable input is one-line InputError; unresolved assets are warnings; nothing of
USD's own diagnostics reaches the user; the input is never written."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest
from pxr import Usd, UsdGeom, UsdUtils

from styletex_usd.errors import InputError
from styletex_usd.scene.extract import scan_stage
from styletex_usd.scene.stage_io import open_stage


def write_cube_layer(path: Path) -> Path:
    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/Cube")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    stage.GetRootLayer().Save()
    return path


def assert_one_line_input_error(path: Path, *words: str) -> None:
    with pytest.raises(InputError) as info:
        open_stage(path)
    message = str(info.value)
    assert "\n" not in message and f"@{path}@" in message
    for word in words:
        assert word in message


def test_missing_file(tmp_path: Path) -> None:
    assert_one_line_input_error(tmp_path / "nope.usda", "does not exist")


def test_directory(tmp_path: Path) -> None:
    assert_one_line_input_error(tmp_path, "is a directory")


def test_not_a_usd_suffix(tmp_path: Path) -> None:
    path = tmp_path / "scene.obj"
    path.write_text("v 0 0 0\n")
    assert_one_line_input_error(path, "not a USD file")


def test_garbage_usda(tmp_path: Path, capfd) -> None:
    path = tmp_path / "garbage.usda"
    path.write_text("this is not a USD layer {\n")
    assert_one_line_input_error(path, "cannot be read as USD", "not a valid usda layer")
    captured = capfd.readouterr()
    assert "Error in" not in captured.err and "pxrInternal" not in captured.err


def test_truncated_usdc(tmp_path: Path) -> None:
    good = write_cube_layer(tmp_path / "good.usdc")
    data = good.read_bytes()
    bad = tmp_path / "truncated.usdc"
    bad.write_bytes(data[: len(data) // 2])
    assert_one_line_input_error(bad, "cannot be read as USD")
    corrupt = tmp_path / "corrupt.usd"
    corrupt.write_bytes(b"PXR-USDC" + os.urandom(200))
    assert_one_line_input_error(corrupt, "cannot be read as USD")


def test_usdz_opens_and_scans(tmp_path: Path) -> None:
    layer = write_cube_layer(tmp_path / "cube.usdc")
    package = tmp_path / "cube.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(layer), str(package))
    assert zipfile.is_zipfile(package)
    scan = scan_stage(open_stage(package))
    assert [m.prim_path for m in scan.objects] == ["/Cube"]


def test_unresolved_sublayer_and_reference_are_warnings(tmp_path: Path, capfd) -> None:
    write_cube_layer(tmp_path / "cube.usda")
    scene = tmp_path / "scene.usda"
    scene.write_text(
        "#usda 1.0\n(\n    subLayers = [@./missing_sublayer.usda@]\n)\n"
        'def Xform "Lost" (references = @./missing_ref.usda@) {}\n'
        'def "Found" (references = @./cube.usda@</Cube>) {}\n'
    )
    before = scene.read_bytes()
    stage = open_stage(scene)
    scan = scan_stage(stage)
    assert [m.prim_path for m in scan.objects] == ["/Found"]
    text = "\n".join(scan.warnings)
    assert "missing_sublayer.usda" in text and "missing_ref.usda" in text
    # One warning per problem (USD's printed form and its composition error are the same thing).
    assert sum("missing_ref.usda" in w for w in scan.warnings) == 1
    captured = capfd.readouterr()
    assert "Warning:" not in captured.err and "stage.cpp" not in captured.err
    assert scene.read_bytes() == before
    assert not stage.GetRootLayer().dirty


def test_stderr_works_after_capture(tmp_path: Path, capfd) -> None:
    # The fd-level redirection is undone: later writes to stderr still arrive.
    open_stage(write_cube_layer(tmp_path / "c.usda"))
    os.write(2, b"still-here\n")
    assert "still-here" in capfd.readouterr().err
