"""Style images, end to end: missing, not an image, truncated -> one line naming the file, exit 2,
nothing written; grayscale, 16-bit, with alpha, 1x1 and 8k x 8k (downsampled) images all work."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _farm_scene import FAST, STYLE_IMAGE, invoke, write_scene


def write_image(path: Path, pixels: np.ndarray, pixel_type: str) -> Path:
    import OpenImageIO as oiio

    h, w = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, channels, pixel_type))
    assert out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_scene(
        tmp_path_factory.mktemp("style") / "scene" / "shot.usda", ["Gray", "Deep", "Alpha", "Dot"], uvs_every=100
    )


def stripes(h: int, w: int) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w]
    return ((xx + yy) // max(1, w // 16) % 2).astype(np.float32)


def stripes_rgb8(h: int, w: int) -> np.ndarray:
    """``stripes`` as 8-bit RGB, the same pixels, made without the float and 64-bit index planes
    (an 8k image's took 6 s of the test's CPU)."""
    rows, columns = np.arange(h, dtype=np.int32)[:, None], np.arange(w, dtype=np.int32)[None, :]
    stripe = ((rows + columns) // max(1, w // 16) % 2 * 255).astype(np.uint8)
    return np.repeat(stripe[:, :, None], 3, axis=2)


@pytest.mark.parametrize("kind", ["missing", "not an image", "truncated", "a folder"])
def test_unreadable_style_image_is_one_line_and_exit_2(scene, tmp_path, kind):
    path = tmp_path / "style.png"
    if kind == "not an image":
        path.write_text("this is not a png")
    elif kind == "truncated":
        path.write_bytes(STYLE_IMAGE.read_bytes()[:200])
    elif kind == "a folder":
        path.mkdir()
    out = tmp_path / "out"
    result = invoke(["stylize", scene, "--style", path, *FAST, "-o", out])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and f"@{path}@" in errors[0], result.stderr
    assert "Traceback" not in result.output
    assert not out.exists()


def test_unusual_but_valid_style_images_all_work(scene, tmp_path):
    images = tmp_path / "images"
    images.mkdir()
    gray = write_image(images / "gray.png", (stripes(64, 64) * 255).astype(np.uint8), "uint8")
    deep = write_image(images / "deep.png", (np.dstack([stripes(64, 64)] * 3) * 65535).astype(np.uint16), "uint16")
    rgba = np.dstack([stripes(64, 64)] * 3 + [np.full((64, 64), 0.5, np.float32)])
    alpha = write_image(images / "alpha.png", (rgba * 255).astype(np.uint8), "uint8")
    dot = write_image(images / "dot.png", np.array([[[200, 30, 30]]], np.uint8), "uint8")
    out = tmp_path / "out"
    result = invoke(
        [
            "stylize",
            scene,
            "--style",
            gray,
            "--style",
            f"/World/Deep={deep}",
            "--style",
            f"/World/Alpha={alpha}",
            "--style",
            f"/World/Dot={dot}",
            *FAST,
            "-o",
            out,
            "--json",
        ]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    by_prim = {o["prim"]: o for o in summary["objects"]}
    assert {p: o["status"] for p, o in by_prim.items()} == {
        f"/World/{n}": "ok" for n in ("Gray", "Deep", "Alpha", "Dot")
    }
    assert {p: Path(o["style"]).name for p, o in by_prim.items()} == {
        "/World/Gray": "gray.png",
        "/World/Deep": "deep.png",
        "/World/Alpha": "alpha.png",
        "/World/Dot": "dot.png",
    }
    for record in by_prim.values():
        assert all(Path(t).is_file() for t in record["texture"])


@pytest.mark.slow
def test_an_8k_style_image_is_downsampled_and_works(scene, tmp_path):
    assert (stripes_rgb8(64, 48) == (np.dstack([stripes(64, 48)] * 3) * 255).astype(np.uint8)).all()
    huge = write_image(tmp_path / "huge.png", stripes_rgb8(8192, 8192), "uint8")
    result = invoke(
        ["stylize", scene, "--style", huge, "--prim", "/World/Gray", *FAST, "-o", tmp_path / "out", "--json"]
    )
    assert result.exit_code == 0, result.output
    (record,) = json.loads(result.stdout)["objects"]
    assert record["status"] == "ok" and Path(record["style"]).name == "huge.png"
