"""Style images in every awkward form, and PNG/EXR texture writing (round trip, atomic, errors)."""

from __future__ import annotations

import errno
import hashlib

import numpy as np
import OpenImageIO as oiio
import pytest

from styletex_usd.errors import InputError, OutputError
from styletex_usd.io import images
from styletex_usd.io.images import linear_to_srgb, load_style_image, srgb_to_linear, write_texture


def write_fixture(path, pixels, pixel_type, **attrs):
    pixels = np.ascontiguousarray(pixels if pixels.ndim == 3 else pixels[..., None])
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, pixel_type)
    for key, value in attrs.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(pixels), out.geterror()
    out.close()
    return path


def test_rgb_png_loads_exactly_with_sha256(tmp_path):
    rng = np.random.default_rng(0)
    px = rng.integers(0, 256, size=(20, 30, 3), dtype=np.uint8)
    path = write_fixture(tmp_path / "style.png", px, "uint8")
    ref = load_style_image(path, "a cat")
    assert ref.image.shape == (20, 30, 3) and ref.image.dtype == np.float32
    np.testing.assert_allclose(ref.image, px / 255.0, atol=1e-6)
    assert ref.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert ref.content_prompt == "a cat" and ref.path == str(path)


def test_grayscale_becomes_rgb(tmp_path):
    px = np.arange(16 * 16, dtype=np.uint8).reshape(16, 16)
    ref = load_style_image(write_fixture(tmp_path / "g.png", px, "uint8"), "")
    assert ref.image.shape == (16, 16, 3)
    np.testing.assert_allclose(ref.image[..., 0], px / 255.0, atol=1e-6)
    assert (ref.image[..., 0] == ref.image[..., 2]).all()


def test_sixteen_bit_scales_to_unit_range(tmp_path):
    px = np.linspace(0, 65535, 12 * 12 * 3).astype(np.uint16).reshape(12, 12, 3)
    ref = load_style_image(write_fixture(tmp_path / "deep.png", px, "uint16"), "")
    np.testing.assert_allclose(ref.image, px / 65535.0, atol=1e-6)


@pytest.mark.parametrize("suffix", ["png", "tif"])
def test_alpha_is_composited_over_white(tmp_path, suffix):
    px = np.zeros((10, 10, 4), dtype=np.uint8)
    px[..., 0] = 200  # red-ish color...
    px[:, :5, 3] = 255  # ...opaque on the left
    px[:, 5:, 3] = 0  # transparent on the right -> white
    px[0, 9, 3] = 128  # half: 200/255 * a + (1 - a)
    # Straight (unassociated) alpha in the file, as painting tools write PNGs.
    path = write_fixture(tmp_path / f"a.{suffix}", px, "uint8", **{"oiio:UnassociatedAlpha": 1})
    ref = load_style_image(path, "")
    np.testing.assert_allclose(ref.image[:, :5], np.broadcast_to([200 / 255, 0, 0], (10, 5, 3)), atol=1e-6)
    np.testing.assert_allclose(ref.image[1:, 5:], 1.0, atol=1e-6)
    a = 128 / 255
    np.testing.assert_allclose(ref.image[0, 9], [200 / 255 * a + 1 - a, 1 - a, 1 - a], atol=2e-3)


def test_premultiplied_exr_alpha_is_composited_over_white(tmp_path):
    px = np.zeros((8, 8, 4), dtype=np.float32)
    px[..., 0] = 0.25 * 0.5  # premultiplied linear red 0.25 at alpha 0.5
    px[..., 3] = 0.5
    ref = load_style_image(write_fixture(tmp_path / "a.exr", px, "float"), "")
    expected = linear_to_srgb(np.array([0.125 + 0.5, 0.5, 0.5]))  # composited in linear, then encoded
    np.testing.assert_allclose(ref.image[3, 3], expected, atol=1e-5)


def test_linear_exr_is_encoded_to_srgb(tmp_path):
    lin = np.random.default_rng(1).random((9, 9, 3)).astype(np.float32)
    ref = load_style_image(write_fixture(tmp_path / "lin.exr", lin, "float"), "")
    np.testing.assert_allclose(ref.image, linear_to_srgb(lin), atol=1e-5)


def test_one_pixel_image_is_a_flat_color(tmp_path):
    ref = load_style_image(write_fixture(tmp_path / "one.png", np.array([[[10, 20, 30]]], np.uint8), "uint8"), "")
    assert min(ref.image.shape[:2]) >= images.MIN_STYLE_SIDE
    np.testing.assert_allclose(ref.image, np.broadcast_to([10 / 255, 20 / 255, 30 / 255], ref.image.shape), atol=1e-6)


def test_large_image_is_area_downsampled_keeping_aspect(tmp_path):
    # 400 x 200 checkerboard of 1-px cells, max side 100: each output pixel averages 4x4 -> grey 0.5,
    # and a 4x4 block pattern survives exactly as its block means.
    h, w = 200, 400
    yy, xx = np.mgrid[0:h, 0:w]
    px = (((yy + xx) % 2) * 255).astype(np.uint8)
    px[:40, :40] = 255  # a white block -> 10x10 white output pixels
    ref = load_style_image(write_fixture(tmp_path / "big.png", px, "uint8"), "", max_side=100)
    assert ref.image.shape == (50, 100, 3)
    np.testing.assert_allclose(ref.image[15:, 15:], 0.5, atol=0.02)
    np.testing.assert_allclose(ref.image[:9, :9], 1.0, atol=0.02)


@pytest.mark.slow
def test_4000_square_image_comes_down_to_1024(tmp_path):
    px = np.full((4000, 4000, 3), 77, dtype=np.uint8)
    ref = load_style_image(write_fixture(tmp_path / "huge.png", px, "uint8"), "")
    assert ref.image.shape == (1024, 1024, 3)
    np.testing.assert_allclose(ref.image, 77 / 255, atol=1e-3)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"@.*nope\.png@: style image not found"):
        load_style_image(tmp_path / "nope.png", "")


def test_text_file_named_png(tmp_path):
    path = tmp_path / "fake.png"
    path.write_text("this is not a picture\n")
    with pytest.raises(InputError) as info:
        load_style_image(path, "")
    assert f"@{path}@" in str(info.value) and "\n" not in str(info.value)


def test_truncated_png(tmp_path):
    px = np.random.default_rng(2).integers(0, 256, size=(64, 64, 3), dtype=np.uint8)
    path = write_fixture(tmp_path / "cut.png", px, "uint8")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"truncated or corrupt|not a readable image"):
        load_style_image(path, "")


def test_folder_is_not_an_image(tmp_path):
    with pytest.raises(InputError, match="is a folder"):
        load_style_image(tmp_path, "")


def test_png_round_trip_rounds(tmp_path):
    rgb = np.random.default_rng(3).random((16, 16, 3)).astype(np.float32)
    rgb[0, 0] = [0.5 / 255 + 1e-4, 254.6 / 255, 0.0]  # rounding, not truncation
    path = tmp_path / "t" / "basecolor.png"
    write_texture(path, rgb, "png")
    inp = oiio.ImageInput.open(str(path))
    back = inp.read_image(0, 0, 0, 3, oiio.UINT8)
    assert inp.spec().getattribute("oiio:ColorSpace") == "srgb_rec709_scene"
    inp.close()
    np.testing.assert_array_equal(back, np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8))
    assert back[0, 0].tolist() == [1, 255, 0]
    assert [p.name for p in path.parent.iterdir()] == ["basecolor.png"]  # no temporaries left


def test_exr_is_linear_half_with_the_exact_eotf(tmp_path):
    rgb = np.random.default_rng(4).random((8, 8, 3)).astype(np.float32)
    rgb[0, 0] = [0.0, 0.04045, 1.0]
    path = tmp_path / "basecolor.exr"
    write_texture(path, rgb, "exr")
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    back = inp.read_image(0, 0, 0, 3, oiio.FLOAT)
    inp.close()
    assert spec.format == oiio.TypeDesc(oiio.HALF)
    assert spec.getattribute("oiio:ColorSpace") in ("lin_rec709_scene", "lin_rec709")
    expected = srgb_to_linear(rgb)
    np.testing.assert_allclose(back, expected, rtol=1e-3, atol=1e-4)  # half precision
    # The EOTF is the piecewise one (linear toe), not a pure 2.2 gamma.
    assert back[0, 0, 1] == pytest.approx(0.04045 / 12.92, rel=1e-3)
    np.testing.assert_allclose(linear_to_srgb(srgb_to_linear(rgb)), rgb, atol=1e-6)


def test_disk_full_raises_output_error_and_leaves_no_partial_file(tmp_path, monkeypatch):
    def full_disk(tmp, *args, **kwargs):
        tmp.write_bytes(b"\x89PNG partial")  # something half-written...
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(images, "_write_oiio", full_disk)
    target = tmp_path / "out" / "basecolor.png"
    with pytest.raises(OutputError) as info:
        write_texture(target, np.zeros((4, 4, 3), np.float32), "png")
    assert f"@{target}@" in str(info.value) and "No space left" in str(info.value)
    assert list(target.parent.iterdir()) == []  # ...is removed; the target never appears


def test_oiio_write_failure_is_an_output_error(tmp_path, monkeypatch):
    class FailingOutput:
        def open(self, *a):
            return True

        def write_image(self, *a):
            return False

        def geterror(self):
            return "simulated write error"

        def close(self):
            return True

    monkeypatch.setattr(oiio.ImageOutput, "create", staticmethod(lambda name: FailingOutput()))
    target = tmp_path / "basecolor.exr"
    with pytest.raises(OutputError, match="simulated write error"):
        write_texture(target, np.zeros((4, 4, 3), np.float32), "exr")
    assert list(tmp_path.iterdir()) == []


def test_unwritable_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        if (folder / "x").exists() or _can_write(folder):
            pytest.skip("running as root: permissions are not enforced")
        with pytest.raises(OutputError, match=r"basecolor\.png"):
            write_texture(folder / "basecolor.png", np.zeros((2, 2, 3), np.float32), "png")
    finally:
        folder.chmod(0o700)


def _can_write(folder):
    try:
        (folder / ".probe").write_bytes(b"")
    except OSError:
        return False
    (folder / ".probe").unlink()
    return True


def test_area_weights_are_an_exact_box_filter():
    w = images.area_weights(10, 4)  # each output pixel covers 2.5 input pixels
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w[0], [0.4, 0.4, 0.2, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(w[1], [0, 0, 0.2, 0.4, 0.4, 0, 0, 0, 0, 0])
    for size, new in [(8192, 1024), (4000, 1024), (1023, 1000), (7, 1), (3001, 17)]:
        m = images.area_weights(size, new)
        np.testing.assert_allclose(m.sum(axis=1), 1.0, atol=1e-6)  # averages
        np.testing.assert_allclose(m.sum(axis=0), new / size, atol=1e-5)  # every input counts equally


def test_downsampling_reads_in_strips_and_matches_a_whole_image_reference(tmp_path, monkeypatch):
    monkeypatch.setattr(images, "STRIP_ROWS", 7)  # many strips, uneven last one
    px = np.random.default_rng(5).integers(0, 256, size=(45, 30, 4), dtype=np.uint8)
    path = write_fixture(tmp_path / "s.png", px, "uint8", **{"oiio:UnassociatedAlpha": 1})
    ref = load_style_image(path, "", max_side=20)
    assert ref.image.shape == (20, 13, 3)
    a = px[..., 3:4] / 255.0
    over_white = px[..., :3] / 255.0 * a + (1 - a)
    expected = np.einsum(
        "hwc,nw->hnc", np.tensordot(images.area_weights(45, 20), over_white, axes=(1, 0)), images.area_weights(30, 13)
    )
    np.testing.assert_allclose(ref.image, expected, atol=1e-5)
    full = load_style_image(path, "", max_side=1000)  # no shrinking: strips concatenated exactly
    np.testing.assert_allclose(full.image, over_white, atol=1e-6)
