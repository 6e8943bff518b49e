"""ODCR (Eq. 9) against a float64 numpy reference, on the tiny encoders, and through the on-disk cache."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import torch

from styletex_usd.guidance.base import StyleReference
from styletex_usd.guidance.styletex import odcr as odcr_mod
from styletex_usd.guidance.styletex.odcr import odcr


def numpy_odcr(f_g: np.ndarray, f_c: np.ndarray) -> np.ndarray:
    f_g, f_c = f_g.astype(np.float64), f_c.astype(np.float64)
    out = np.empty_like(f_g)
    for i in range(f_g.shape[0]):
        c = f_c[i if f_c.shape[0] > 1 else 0]
        out[i] = f_g[i] - (f_g[i] @ c) / (c @ c) * c
    return out


def test_odcr_algebra_matches_numpy_reference():
    rng = np.random.default_rng(0)
    f_g = rng.normal(size=(5, 64)).astype(np.float32)
    f_c = rng.normal(size=(5, 64)).astype(np.float32)
    f_s = odcr(torch.from_numpy(f_g), torch.from_numpy(f_c)).numpy()
    ref = numpy_odcr(f_g, f_c)
    np.testing.assert_allclose(f_s, ref, rtol=1e-5, atol=1e-5)
    # f_s . f_c = 0 and f_s + proj = f_g.
    dots = np.einsum("bd,bd->b", f_s.astype(np.float64), f_c.astype(np.float64))
    assert np.all(np.abs(dots) < 1e-4 * np.linalg.norm(f_c, axis=1) * np.linalg.norm(f_g, axis=1))
    proj = np.einsum("bd,bd->b", f_g, f_c)[:, None] / np.einsum("bd,bd->b", f_c, f_c)[:, None] * f_c
    np.testing.assert_allclose(f_s + proj, f_g, rtol=1e-5, atol=1e-5)


def test_odcr_removes_everything_parallel_and_broadcasts_one_content():
    rng = np.random.default_rng(1)
    c = rng.normal(size=(1, 32)).astype(np.float32)
    f_g = np.concatenate([2.5 * c, -0.3 * c, rng.normal(size=(1, 32)).astype(np.float32)])
    f_s = odcr(torch.from_numpy(f_g), torch.from_numpy(c)).numpy()
    assert np.abs(f_s[:2]).max() < 1e-5
    np.testing.assert_allclose(f_s[2], numpy_odcr(f_g[2:], c)[0], rtol=1e-5, atol=1e-5)
    # A zero content direction removes nothing (no division by zero).
    assert torch.equal(odcr(torch.from_numpy(f_g), torch.zeros(1, 32)), torch.from_numpy(f_g))


def _style(image: np.ndarray, content: str, path: str = "ink.png") -> StyleReference:
    digest = hashlib.sha256(image.tobytes()).hexdigest()
    return StyleReference(path=path, sha256=digest, image=image, content_prompt=content)


def _image(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).random((48, 40, 3)).astype(np.float32)


def test_style_feature_on_tiny_encoders_is_orthogonal_to_the_content(tiny_components):
    c = tiny_components
    f_g = odcr_mod.image_embedding(c, _image())
    f_c = odcr_mod.content_embedding(c, "a woman with an umbrella")
    assert f_g.shape == f_c.shape == (1, c.style.image_embed_dim)  # the same joint space
    f_s = odcr_mod.style_feature(c, _image(), "a woman with an umbrella")
    np.testing.assert_allclose(f_s.numpy(), numpy_odcr(f_g.numpy(), f_c.numpy()), rtol=1e-5, atol=1e-6)
    assert abs(float((f_s.double() * f_c.double()).sum())) < 1e-5 * float(f_g.norm() * f_c.norm())
    # The image encoder sees the picture: another image gives another f_g.
    assert not torch.allclose(f_g, odcr_mod.image_embedding(c, _image(1)))
    # No content prompt: nothing to remove.
    assert torch.equal(odcr_mod.style_feature(c, _image(), ""), f_g)


def test_cache_returns_identical_tensor_without_recomputing(tiny_components, tmp_path, monkeypatch):
    style = _style(_image(), "a woman")
    first = odcr_mod.style_feature_cached(tiny_components, style, tmp_path)
    files = list(tmp_path.rglob("*.safetensors"))
    assert len(files) == 1

    def boom(*args, **kwargs):
        raise AssertionError("recomputed although cached")

    monkeypatch.setattr(odcr_mod, "style_feature", boom)
    second = odcr_mod.style_feature_cached(tiny_components, style, tmp_path)
    assert torch.equal(first, second) and second.dtype == torch.float32
    # Another content prompt is another entry.
    monkeypatch.undo()
    odcr_mod.style_feature_cached(tiny_components, _style(_image(), "a cat"), tmp_path)
    assert len(list(tmp_path.rglob("*.safetensors"))) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated", "wrong_shape", "wrong_key", "nan"])
def test_cache_rejects_a_damaged_file(tiny_components, tmp_path, damage):
    from safetensors.torch import save_file

    style = _style(_image(2), "a house")
    fresh = odcr_mod.style_feature(tiny_components, style.image, style.content_prompt)
    key = odcr_mod.cache_key(tiny_components, style)
    path = odcr_mod.cache_path(tmp_path, key)
    path.parent.mkdir(parents=True)
    meta = {"key": key, "version": odcr_mod.CACHE_VERSION}
    if damage == "garbage":
        path.write_bytes(b"\x00not a safetensors file at all")
    elif damage == "truncated":
        save_file({"f_s": fresh + 1.0}, str(path), metadata=meta)
        path.write_bytes(path.read_bytes()[:-8])
    elif damage == "wrong_shape":
        save_file({"f_s": torch.zeros(1, fresh.shape[1] + 1)}, str(path), metadata=meta)
    elif damage == "wrong_key":
        save_file({"f_s": fresh + 1.0}, str(path), metadata={**meta, "key": "0" * 64})
    elif damage == "nan":
        save_file({"f_s": torch.full_like(fresh, float("nan"))}, str(path), metadata=meta)
    got = odcr_mod.style_feature_cached(tiny_components, style, tmp_path)
    assert torch.equal(got, fresh)
    # The bad entry was replaced by a valid one.
    assert torch.equal(odcr_mod.read_cached_feature(path, key, fresh.shape[1]), fresh)


def test_image_encoder_input_is_clip_normalised_rgb_chw(tiny_components):
    """At the encoder's own size no resampling happens, so the pixels must be exactly
    (u8 / 255 - CLIP mean) / CLIP std, channels first, row 0 = the image's top."""
    c = tiny_components
    size = c.image_encoder.config.image_size
    u8 = np.random.default_rng(4).integers(0, 256, size=(size, size, 3), dtype=np.uint8)
    image = u8.astype(np.float32) / 255.0
    mean = np.array([0.48145466, 0.4578275, 0.40821073], dtype=np.float32)  # OpenAI CLIP's
    std = np.array([0.26862954, 0.26130258, 0.27577711], dtype=np.float32)
    expected = torch.from_numpy(((image - mean) / std).transpose(2, 0, 1)[None].copy())
    with torch.no_grad():
        reference = c.image_encoder(pixel_values=expected).image_embeds
    torch.testing.assert_close(odcr_mod.image_embedding(c, image), reference, rtol=1e-4, atol=1e-5)
