"""Cut-out cards whose UVs use a small part of their square (``_card_scene``), as real game assets
are made, at every shipped preset and in every texture format the CLI writes: every card is done,
its new texture carries the old silhouette in a straight (unassociated) alpha, and the silhouette
seen through the UVs the new material reads is the old one (IoU >= 0.9).

Most of such a texture's gutter lies beyond the bake's padding, where the fill is push-pull: the
cut-out's one-channel alpha plane goes through it beside the colours."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from _card_scene import CARDS, THRESHOLD, card_st, old_mask, st_at_samples, texel_lookup, write_card_scene
from _farm_scene import STYLE_IMAGE, invoke
from pxr import Usd, UsdGeom, UsdShade

from styletex_usd.io.images import linear_to_srgb
from styletex_usd.scene.material_edit import base_color_texture

QUILTING_PRESETS = ("preview", "default")  # weights-free; the StyleTex presets run on tiny random models
FORMATS = {"both": ("png", "exr"), "tx": ("png", "tx")}  # every format the CLI writes: png, exr, tx


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    return write_card_scene(tmp_path_factory.mktemp("cards"))


def stylize(scene: Path, out: Path, *extra, prims=tuple(CARDS)) -> dict:
    result = invoke(["stylize", scene, "--style", STYLE_IMAGE, "-o", out, "--json", *extra])
    assert result.exit_code == 0, result.output
    assert "internal error" not in result.output
    summary = json.loads(result.stdout)
    assert summary["failed"] == [] and {o["prim"] for o in summary["objects"]} == set(prims)
    return summary


def read_unassociated(path: str) -> np.ndarray:
    """(H, W, 4) float32 as stored: alpha not multiplied into the colours on reading."""
    import OpenImageIO as oiio

    hints = oiio.ImageSpec()
    hints.attribute("oiio:UnassociatedAlpha", 1)
    image = oiio.ImageInput.open(path, hints)
    assert image is not None, path
    spec = image.spec()
    pixels = image.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    image.close()
    assert spec.nchannels == 4 and spec.alpha_channel == 3, (path, spec.nchannels, spec.alpha_channel)
    return np.asarray(pixels, np.float32).reshape(spec.height, spec.width, 4)


def new_st(output: Usd.Stage, prim: str) -> np.ndarray:
    """The quad's four st values in the UV set the restyled material reads."""
    material = UsdShade.MaterialBindingAPI(output.GetPrimAtPath(prim)).ComputeBoundMaterial()[0]
    texture = base_color_texture(material)
    reader = UsdShade.Shader(texture.GetInput("st").GetConnectedSources()[0][0].source.GetPrim())
    varname = reader.GetInput("varname").Get()
    primvar = UsdGeom.PrimvarsAPI(output.GetPrimAtPath(prim)).GetPrimvar(varname)
    return np.asarray(primvar.ComputeFlattened(), np.float64).reshape(4, 2)


def tile_of(path: str) -> int | None:
    match = re.search(r"\.(1\d\d\d)\.\w+$", path)
    return int(match.group(1)) if match else None


def check_silhouettes(summary: dict, formats: tuple[str, ...]) -> dict[str, float]:
    """Every card's texture in every format: straight RGBA whose alpha, read through the new UVs,
    is the old silhouette (IoU >= 0.9); the IoU per card."""
    output = Usd.Stage.Open(summary["output_layer"])
    ious = {}
    for obj in summary["objects"]:
        prim = obj["prim"]
        old = old_mask(st_at_samples(card_st(prim)))
        st = st_at_samples(new_st(output, prim))
        tiles = 1001 + np.floor(st[:, 0]).astype(int) + 10 * np.floor(st[:, 1]).astype(int)
        assert {Path(p).suffix[1:] for p in obj["texture"]} == set(formats), obj["texture"]
        by_format: dict[str, np.ndarray] = {}
        for path in obj["texture"]:
            pixels = read_unassociated(path)
            tile = tile_of(path)
            mine = np.ones(len(st), bool) if tile is None else tiles == tile
            new = np.zeros(len(st), bool)
            new[mine] = texel_lookup(pixels[..., 3], st[mine]) >= THRESHOLD
            iou = (new & old).sum() / max((new | old).sum(), 1)
            assert iou >= 0.9, (prim, path, iou)
            ious[prim] = min(ious.get(prim, 1.0), float(iou))
            fmt = Path(path).suffix[1:]
            colours = linear_to_srgb(pixels[..., :3]) if fmt == "exr" else pixels[..., :3]
            by_format.setdefault(fmt, []).append(colours)
        # Straight alpha: the colours under the cut-out are stored whole, not multiplied by an alpha
        # of 0 (where a premultiplied file holds black), and every format stores the same colours.
        png = np.concatenate([c.reshape(-1, 3) for c in by_format["png"]])
        alphas = np.concatenate(
            [read_unassociated(p)[..., 3].reshape(-1) for p in obj["texture"] if p.endswith(".png")]
        )
        assert png[alphas < 0.01].max() > 0.1, prim
        for fmt, images in by_format.items():
            stored = np.concatenate([c.reshape(-1, 3) for c in images])
            np.testing.assert_allclose(stored, png, atol=2.5 / 255, err_msg=f"{prim} {fmt}")
    return ious


@pytest.mark.parametrize("preset", QUILTING_PRESETS)
@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_sparse_cut_out_cards_keep_their_silhouettes(scene, tmp_path, preset, fmt):
    summary = stylize(scene, tmp_path / "out", "--preset", preset, "--resolution", "64", "--format", fmt)
    objects = {o["prim"]: o for o in summary["objects"]}
    assert objects["/World/Fern"]["uv"] == "existing:st"  # 16 % of its square: push-pull fills the most
    assert objects["/World/Pane"]["texels"]["layout"] == "udim"
    check_silhouettes(summary, FORMATS[fmt])


@pytest.mark.slow
@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_the_styletex_tiny_preset_carries_the_cut_outs_too(scene, tmp_path, tiny_models_root, fmt):
    """A guidance that optimises a field (and never paints from the old look) still carries the
    cut-out's alpha into its bake."""
    summary = stylize(
        scene, tmp_path / "out", "--preset", "styletex-tiny", "--models", tiny_models_root, "--device", "cpu",
        "--iterations", "2", "--format", fmt,
    )  # fmt: skip
    check_silhouettes(summary, FORMATS[fmt])


@pytest.mark.slow
def test_the_styletex_sd15_preset_carries_the_cut_outs_too(scene, tmp_path, tiny_models_root):
    """The release preset's bake (its padding, 128^2 and up) on tiny random models: 512^2 views make
    this the slowest run here (about 30 s per card on a CPU), so two cards and one run (png + exr)."""
    prims = ("/World/Fern", "/World/Pane")
    summary = stylize(
        scene, tmp_path / "out", "--preset", "styletex-sd15", "--models", tiny_models_root, "--device", "cpu",
        "--iterations", "2", "--resolution", "64", "--format", "both", *[a for p in prims for a in ("--prim", p)],
        prims=prims,
    )  # fmt: skip
    check_silhouettes(summary, FORMATS["both"])


def write_plane(path: Path, pixels: np.ndarray, pixel_type: str) -> None:
    """``pixels`` (H, W, C) in [0, 1] as a PNG of C channels (alpha last for 2 or 4), as exported."""
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, pixel_type)
    if c in (2, 4):
        spec.alpha_channel = c - 1
        spec.attribute("oiio:UnassociatedAlpha", 1)
    scale = 255.0 if pixel_type == "uint8" else 65535.0
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    assert out.write_image(np.ascontiguousarray(np.round(pixels * scale).astype(pixel_type)))
    out.close()


@pytest.mark.parametrize(
    ("channels", "pixel_type"),
    [(2, "uint8"), (2, "uint16"), (1, "uint8")],
    ids=["grey+alpha", "grey+alpha-16", "grey"],
)
def test_an_old_texture_of_one_or_two_channels_is_read_as_its_planes(scene, tmp_path, channels, pixel_type):
    """Grey with alpha (a common export of a leaf or a fence) keeps its cut-out; grey alone is a look
    without one: neither meets code written for three colours."""
    import shutil

    from _card_scene import texture_alpha

    folder = tmp_path / "scene"
    shutil.copytree(scene.parent, folder)
    alpha = texture_alpha()
    grey = 0.3 + 0.4 * alpha
    planes = np.stack([grey, alpha] if channels == 2 else [grey], axis=2)
    write_plane(folder / "textures" / "cards.png", planes, pixel_type)
    prims = ("/World/Fern", "/World/Pane")
    summary = stylize(
        folder / scene.name, tmp_path / "out", "--preset", "preview", "--resolution", "64",
        *[a for p in prims for a in ("--prim", p)], prims=prims,
    )  # fmt: skip
    if channels == 2:
        check_silhouettes(summary, ("png",))
        return
    import OpenImageIO as oiio

    for obj in summary["objects"]:
        (png,) = obj["texture"]
        assert oiio.ImageInput.open(png).spec().nchannels == 3  # no alpha to carry: opacity reads 1
