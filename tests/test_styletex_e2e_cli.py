"""End to end: ``styletex-usd stylize --guidance styletex`` on the example scene with tiny random
components saved in the hub layouts, through the real loading code, with no network at all."""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("diffusers")

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "examples" / "scenes" / "market" / "market.usda"
STYLE = REPO / "examples" / "styles" / "ink.png"
# One object that keeps its authored UVs (no xatlas unwrap): keeps the test short on a busy CPU.
PRIMS = ["/Market/Barrel/Barrel"]


@pytest.fixture(autouse=True)
def one_torch_thread():
    """One intra-op thread while this module runs: on the shared 2-core machine, 2-thread OpenMP
    under oversubscription made the tiny UNet ~30x slower (4.6 s vs 0.14 s per call, measured)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def offline(monkeypatch):
    """HF_HUB_OFFLINE and no sockets: any attempt to reach a network fails the run loudly."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("TRANSFORMERS_OFFLINE", "1")
    monkeypatch.delenv("STYLETEX_MODELS", raising=False)
    attempts = []

    def refuse(self, address, *args, **kwargs):
        attempts.append(address)
        raise OSError(f"network access attempted in an offline test: {address!r}")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    return attempts


@pytest.mark.slow
def test_stylize_with_styletex_guidance_on_tiny_models(tiny_models_root, tmp_path, offline):
    from typer.testing import CliRunner

    from styletex_usd.cli.main import app

    if not SCENE.is_file():
        pytest.skip(f"example scene {SCENE} not there yet")
    scene_dir = tmp_path / "scene"
    shutil.copytree(SCENE.parent, scene_dir)
    out = tmp_path / "out"
    args = [
        "stylize",
        str(scene_dir / SCENE.name),
        "--style",
        str(STYLE),
        "--guidance",
        "styletex",
        "--preset",
        "styletex-tiny",
        "--models",
        str(tiny_models_root),
        "--iterations",
        "3",
        "--resolution",
        "64",
        "--json",
        "-o",
        str(out),
        "--device",
        "cpu",
    ]
    for prim in PRIMS:
        args += ["--prim", prim]
    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["guidance"] == "styletex"
    assert "StyleTex ISM" in summary["guidance_description"]
    assert offline == []
    objects = summary["objects"]
    assert sorted(o["prim"] for o in objects) == sorted(PRIMS)
    for obj in objects:
        assert obj["status"] == "ok", obj
        assert obj["nonfinite_steps"] == 0
        for texture in obj["texture"]:
            import OpenImageIO as oiio

            image = oiio.ImageBuf(texture)
            assert not image.has_error, image.geterror()
            pixels = image.get_pixels(oiio.FLOAT)
            assert pixels.shape[:2] == (64, 64)
            assert np.isfinite(pixels).all() and pixels.min() >= 0 and pixels.max() <= 1
    # the ODCR feature, cached on disk once for the (image, content prompt)
    assert len(list((out / ".styletex" / "cache").rglob("*.safetensors"))) == 1

    from pxr import Usd

    stage = Usd.Stage.Open(summary["output_layer"])
    assert stage is not None
    for prim in PRIMS:
        assert stage.GetPrimAtPath(prim).IsValid()
