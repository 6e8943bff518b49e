"""ODCR, orthogonal decomposition for content removal (StyleTex Sec. 3.3, Eq. 9).

    f_g = E_img(I_ref)     the IP-Adapter image encoder's ``image_embeds`` (ViT-H/14 for SD1.5)
    f_c = E_txt(y_ref)     the same CLIP's text tower ``text_embeds`` of the content prompt
    f_s = f_g - (f_g . f_c) / ||f_c||^2 * f_c

Only f_s, the part of the image feature orthogonal to the content direction, reaches the diffusion
model. It is computed once per (style image, content prompt) and cached on disk as a .safetensors file
keyed by content hash (image bytes, content prompt, model identity); a cached file is validated
(header, tensor name, shape, dtype, finiteness, key) before it is used and recomputed otherwise.

An empty content prompt means "nothing to remove": f_s = f_g. (The embedding of the empty text is not
the content of the image, and projecting it out would remove an arbitrary direction.)
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from ...io.atomic import atomic_path

CACHE_VERSION = "odcr-v1"
TENSOR_NAME = "f_s"


def odcr(f_g: torch.Tensor, f_c: torch.Tensor) -> torch.Tensor:
    """Eq. 9 row-wise on (B, D) (f_c may be (1, D)); computed in float32 at least. A zero f_c
    removes nothing."""
    work = torch.promote_types(torch.promote_types(f_g.dtype, f_c.dtype), torch.float32)
    g, c = f_g.to(work), f_c.to(work)
    norm2 = (c * c).sum(dim=-1, keepdim=True)
    coeff = torch.where(
        norm2 > 0, (g * c).sum(dim=-1, keepdim=True) / norm2.clamp_min(torch.finfo(work).tiny), torch.zeros_like(norm2)
    )
    return g - coeff * c


@torch.no_grad()
def image_embedding(components, image: np.ndarray) -> torch.Tensor:
    """(1, D) float32 ``image_embeds`` of an (H, W, 3) sRGB float image in [0, 1] (row 0 = top)."""
    array = np.asarray(image, dtype=np.float32)
    if array.ndim != 3 or array.shape[2] != 3:
        raise ValueError(f"style image must be (H, W, 3), got {array.shape}")
    # 8-bit, the input every CLIPImageProcessor backend (PIL or torchvision) takes the same way; the
    # style images are 8-bit files, so this round trip is exact for them.
    pixels_u8 = np.round(np.clip(array, 0.0, 1.0) * 255.0).astype(np.uint8)
    pixels = components.image_processor(images=pixels_u8, return_tensors="pt").pixel_values
    encoder = components.image_encoder
    out = encoder(pixel_values=pixels.to(device=components.device, dtype=components.dtype))
    return out.image_embeds.float().cpu()


@torch.no_grad()
def content_embedding(components, text: str) -> torch.Tensor:
    """(1, D) float32 ``text_embeds`` of the content prompt, from the ODCR text tower."""
    tok = components.odcr_tokenizer
    ids = tok(
        [text], padding="max_length", max_length=tok.model_max_length, truncation=True, return_tensors="pt"
    ).input_ids
    out = components.odcr_text_encoder(input_ids=ids.to(components.device))
    return out.text_embeds.float().cpu()


def style_feature(components, image: np.ndarray, content_prompt: str) -> torch.Tensor:
    """f_s (1, D) float32 on the CPU."""
    f_g = image_embedding(components, image)
    if not content_prompt.strip():
        return f_g
    return odcr(f_g, content_embedding(components, content_prompt))


def cache_key(components, style) -> str:
    payload = {
        "version": CACHE_VERSION,
        "image_sha256": style.sha256,
        "content": style.content_prompt,
        "models": dict(sorted(components.identity.items())),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def cache_path(cache_dir: Path, key: str) -> Path:
    return Path(cache_dir) / "odcr" / f"{key[:32]}.safetensors"


def style_feature_cached(components, style, cache_dir: Path | None) -> torch.Tensor:
    """``style_feature`` through the on-disk cache (``cache_dir`` None: no cache)."""
    if cache_dir is None:
        return style_feature(components, style.image, style.content_prompt)
    key = cache_key(components, style)
    path = cache_path(cache_dir, key)
    dim = int(components.style.image_embed_dim)
    cached = read_cached_feature(path, key, dim)
    if cached is not None:
        return cached
    feature = style_feature(components, style.image, style.content_prompt)
    write_cached_feature(path, key, feature)
    return feature


def write_cached_feature(path: Path, key: str, feature: torch.Tensor) -> None:
    from safetensors.torch import save_file

    with atomic_path(path) as tmp:
        save_file(
            {TENSOR_NAME: feature.detach().float().cpu().contiguous()},
            str(tmp),
            metadata={"key": key, "version": CACHE_VERSION},
        )


def read_cached_feature(path: Path, key: str, dim: int) -> torch.Tensor | None:
    """The cached (1, dim) float32 feature, or None when absent, unreadable or not what is expected."""
    from safetensors import safe_open

    if not path.is_file():
        return None
    try:
        with safe_open(str(path), framework="pt") as handle:
            meta = handle.metadata() or {}
            if meta.get("key") != key or meta.get("version") != CACHE_VERSION:
                return None
            if list(handle.keys()) != [TENSOR_NAME]:
                return None
            tensor = handle.get_tensor(TENSOR_NAME)
    except Exception:  # noqa: BLE001 - a corrupt cache entry is simply recomputed
        return None
    if tensor.dtype != torch.float32 or tuple(tensor.shape) != (1, dim) or not torch.isfinite(tensor).all():
        return None
    return tensor
