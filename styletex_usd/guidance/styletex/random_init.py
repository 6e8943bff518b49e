"""Random-weight StyleTex components, tiny or full-size, saved in the hub repos' own file layouts.

No weights can be downloaded here, so the loading code, the layer routing and the speed are proved on
components with random weights:

- ``tiny``: SD1.5's block structure (4 down blocks: 3 cross-attention + 1 plain, 2 attentions each;
  a mid block with 1; 4 up blocks: 1 plain + 3 cross-attention with 3 each) at toy widths, so a whole
  set saves in about a second and a UNet + 2 ControlNets forward at 8x8 latents takes milliseconds.
  The VAE and the ControlNets' conditioning embedding keep SD1.5's 8x downsampling.
- ``full``: the published architectures (configs written from the repos' config.json files: SD1.5
  UNet/VAE/CLIP-L text encoder, ControlNet v1.1, OpenCLIP ViT-H/14 towers) with random weights: the
  same FLOPs and memory as the real models, for the benchmark.

The ODCR text tower and the IP-Adapter image encoder are made from ONE random CLIP model (its text and
vision towers), so their projections share a joint space as the real ViT-H/14 towers do. Tokenizers are
written locally (a byte-level CLIP BPE vocabulary with a few merges); nothing reaches a hub.
Random init happens under ``torch.random.fork_rng`` with the given seed, so the global RNG is untouched
and the same seed gives the same weights.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch

from ...io.atomic import atomic_path, write_text_atomic
from .ip_adapter import N_TOKENS, StyleInjector
from .spec import ModelSpec

Size = Literal["tiny", "full"]

SD15_SCHEDULER = dict(  # SD1.5's scheduler_config.json (a PNDMScheduler config; DDIM loads it as is)
    beta_start=0.00085,
    beta_end=0.012,
    beta_schedule="scaled_linear",
    num_train_timesteps=1000,
    set_alpha_to_one=False,
    skip_prk_steps=True,
    steps_offset=1,
    clip_sample=False,
)

_SPECIALS = ("<|startoftext|>", "<|endoftext|>")
_MERGES = ("a r", "e r", "i n", "o n", "t h", "s t", "a n", "e l</w>", "in k</w>", "th e</w>")


@dataclass(frozen=True)
class _Dims:
    unet: dict[str, Any]
    controlnet: dict[str, Any]
    vae: dict[str, Any]
    sd_text: dict[str, Any]
    clip_text: dict[str, Any]
    clip_vision: dict[str, Any]
    projection_dim: int
    image_size: int  # of the image encoder


_SD15_BLOCKS = dict(
    down_block_types=("CrossAttnDownBlock2D",) * 3 + ("DownBlock2D",),
    up_block_types=("UpBlock2D",) + ("CrossAttnUpBlock2D",) * 3,
    layers_per_block=2,
)

TINY = _Dims(
    unet=dict(
        sample_size=8,
        in_channels=4,
        out_channels=4,
        block_out_channels=(16, 32, 32, 32),
        norm_num_groups=8,
        cross_attention_dim=32,
        attention_head_dim=2,
        **_SD15_BLOCKS,
    ),
    controlnet=dict(
        in_channels=4,
        block_out_channels=(16, 32, 32, 32),
        norm_num_groups=8,
        cross_attention_dim=32,
        attention_head_dim=2,
        layers_per_block=2,
        down_block_types=_SD15_BLOCKS["down_block_types"],
        conditioning_embedding_out_channels=(4, 8, 8, 16),
    ),
    vae=dict(
        in_channels=3,
        out_channels=3,
        down_block_types=("DownEncoderBlock2D",) * 4,
        up_block_types=("UpDecoderBlock2D",) * 4,
        block_out_channels=(8, 8, 16, 16),
        layers_per_block=1,
        norm_num_groups=4,
        latent_channels=4,
        sample_size=64,
        scaling_factor=0.18215,
    ),
    sd_text=dict(
        hidden_size=32,
        intermediate_size=37,
        num_hidden_layers=2,
        num_attention_heads=4,
        max_position_embeddings=77,
        hidden_act="quick_gelu",
        projection_dim=32,
    ),
    clip_text=dict(
        hidden_size=24,
        intermediate_size=40,
        num_hidden_layers=2,
        num_attention_heads=4,
        max_position_embeddings=77,
        hidden_act="gelu",
        projection_dim=16,
    ),
    clip_vision=dict(
        hidden_size=24,
        intermediate_size=40,
        num_hidden_layers=2,
        num_attention_heads=4,
        image_size=32,
        patch_size=8,
        hidden_act="gelu",
        projection_dim=16,
    ),
    projection_dim=16,
    image_size=32,
)

# From the published config.json files of SD1.5 (unet/vae/text_encoder), ControlNet v1.1, and
# laion/CLIP-ViT-H-14-laion2B-s32B-b79K (= h94/IP-Adapter models/image_encoder's vision tower).
FULL = _Dims(
    unet=dict(
        sample_size=64,
        in_channels=4,
        out_channels=4,
        block_out_channels=(320, 640, 1280, 1280),
        norm_num_groups=32,
        cross_attention_dim=768,
        attention_head_dim=8,
        **_SD15_BLOCKS,
    ),
    controlnet=dict(
        in_channels=4,
        block_out_channels=(320, 640, 1280, 1280),
        norm_num_groups=32,
        cross_attention_dim=768,
        attention_head_dim=8,
        layers_per_block=2,
        down_block_types=_SD15_BLOCKS["down_block_types"],
        conditioning_embedding_out_channels=(16, 32, 96, 256),
    ),
    vae=dict(
        in_channels=3,
        out_channels=3,
        down_block_types=("DownEncoderBlock2D",) * 4,
        up_block_types=("UpDecoderBlock2D",) * 4,
        block_out_channels=(128, 256, 512, 512),
        layers_per_block=2,
        norm_num_groups=32,
        latent_channels=4,
        sample_size=512,
        scaling_factor=0.18215,
    ),
    sd_text=dict(
        hidden_size=768,
        intermediate_size=3072,
        num_hidden_layers=12,
        num_attention_heads=12,
        max_position_embeddings=77,
        hidden_act="quick_gelu",
        projection_dim=768,
        vocab_size=49408,
    ),
    clip_text=dict(
        hidden_size=1024,
        intermediate_size=4096,
        num_hidden_layers=24,
        num_attention_heads=16,
        max_position_embeddings=77,
        hidden_act="gelu",
        projection_dim=1024,
        vocab_size=49408,
    ),
    clip_vision=dict(
        hidden_size=1280,
        intermediate_size=5120,
        num_hidden_layers=32,
        num_attention_heads=16,
        image_size=224,
        patch_size=14,
        hidden_act="gelu",
        projection_dim=1024,
    ),
    projection_dim=1024,
    image_size=224,
)

DIMS: dict[str, _Dims] = {"tiny": TINY, "full": FULL}


def tokenizer_vocab() -> tuple[dict[str, int], list[str]]:
    """A CLIP-style byte-level BPE vocabulary: every byte's character (alone and word-final), a few
    merges, and the two specials last (CLIP's eos has the highest id, which its pooling relies on)."""
    chars = _bytes_to_unicode()
    vocab: dict[str, int] = {}
    for c in chars:
        vocab[c] = len(vocab)
    for c in chars:
        vocab[c + "</w>"] = len(vocab)
    for merge in _MERGES:
        vocab.setdefault(merge.replace(" ", ""), len(vocab))
    for special in _SPECIALS:
        vocab[special] = len(vocab)
    return vocab, list(_MERGES)


def write_tokenizer(folder: Path) -> None:
    """The files of a hub CLIP tokenizer folder (vocab.json, merges.txt, tokenizer_config.json,
    special_tokens_map.json), as SD1.5's ``tokenizer/`` holds them."""
    vocab, merges = tokenizer_vocab()
    write_text_atomic(folder / "vocab.json", json.dumps(vocab, ensure_ascii=False))
    write_text_atomic(folder / "merges.txt", "#version: 0.2\n" + "\n".join(merges) + "\n")
    specials = {
        "bos_token": _SPECIALS[0],
        "eos_token": _SPECIALS[1],
        "pad_token": _SPECIALS[1],
        "unk_token": _SPECIALS[1],
    }
    write_text_atomic(folder / "special_tokens_map.json", json.dumps(specials, indent=2))
    write_text_atomic(
        folder / "tokenizer_config.json",
        json.dumps(
            {"tokenizer_class": "CLIPTokenizer", "model_max_length": 77, "do_lower_case": True, **specials}, indent=2
        ),
    )


def build_tokenizer():
    """The same tokenizer, in memory: written to a scratch folder and read back the way real ones are
    (CLIPTokenizer's in-memory constructor differs between transformers 4 and 5)."""
    import tempfile

    from transformers import CLIPTokenizer

    with tempfile.TemporaryDirectory(prefix="styletex-tokenizer-") as folder:
        write_tokenizer(Path(folder))
        return CLIPTokenizer.from_pretrained(folder, local_files_only=True)


class RandomModules:
    """Every random module of one size, built in memory (seeded)."""

    def __init__(self, size: Size, *, seed: int = 0, device: str | torch.device = "cpu") -> None:
        from diffusers import AutoencoderKL, ControlNetModel, DDIMScheduler, UNet2DConditionModel
        from transformers import (
            CLIPConfig,
            CLIPModel,
            CLIPTextConfig,
            CLIPTextModel,
            CLIPTextModelWithProjection,
            CLIPVisionModelWithProjection,
        )

        if size not in DIMS:
            raise ValueError(f"size must be 'tiny' or 'full', not {size!r}")
        dims = DIMS[size]
        self.size = size
        device = torch.device(device)
        vocab, _ = tokenizer_vocab()
        token_ids = dict(
            bos_token_id=vocab[_SPECIALS[0]], eos_token_id=vocab[_SPECIALS[1]], pad_token_id=vocab[_SPECIALS[1]]
        )
        devices = [device.index or 0] if device.type == "cuda" else []
        with torch.random.fork_rng(devices=devices), torch.device(device):
            torch.manual_seed(seed)
            if device.type == "cuda":
                torch.cuda.manual_seed(seed)
            self.unet = UNet2DConditionModel(**dims.unet)
            self.controlnets = []
            for _ in range(2):  # normal, depth
                net = ControlNetModel(**dims.controlnet)
                _unzero(net)
                self.controlnets.append(net)
            self.vae = AutoencoderKL(**dims.vae)
            text_vocab = dims.sd_text.get("vocab_size", len(vocab))
            self.text_encoder = CLIPTextModel(
                CLIPTextConfig(**{**dims.sd_text, "vocab_size": text_vocab}, **token_ids)
            )
            # One CLIP model gives both ODCR towers, so they share a joint space as ViT-H/14's do.
            clip_text = {**dims.clip_text, "vocab_size": dims.clip_text.get("vocab_size", len(vocab)), **token_ids}
            self.clip = CLIPModel(
                CLIPConfig(text_config=clip_text, vision_config=dims.clip_vision, projection_dim=dims.projection_dim)
            )
            # The towers SHARE the CLIP model's modules (built empty on "meta", then given them): no
            # second copy of ~1B parameters at full size.
            with torch.device("meta"):
                self.odcr_text_encoder = CLIPTextModelWithProjection(self.clip.config.text_config)
                self.image_encoder = CLIPVisionModelWithProjection(self.clip.config.vision_config)
            self.odcr_text_encoder.text_model = self.clip.text_model
            self.odcr_text_encoder.text_projection = self.clip.text_projection
            self.image_encoder.vision_model = self.clip.vision_model
            self.image_encoder.visual_projection = self.clip.visual_projection
        self.scheduler = DDIMScheduler(**{k: v for k, v in SD15_SCHEDULER.items() if k != "skip_prk_steps"})
        self.ip_weights = StyleInjector.random_weights(
            self.unet, dims.projection_dim, n_tokens=N_TOKENS, seed=seed + 1
        )
        self.image_size = dims.image_size


def save_random_components(root: Path, size: Size = "tiny", spec: ModelSpec | None = None, seed: int = 0) -> None:
    """Write every component under ``root/<org>/<repo>/...`` in the hub repos' own layouts."""
    from .models import quiet_hf_libraries

    with quiet_hf_libraries():
        _save(Path(root), size, spec or ModelSpec(), seed)


def _save(root: Path, size: Size, spec: ModelSpec, seed: int) -> None:
    from safetensors.torch import save_file

    mods = RandomModules(size, seed=seed)
    sd = root / spec.sd15
    mods.unet.save_pretrained(sd / "unet", safe_serialization=True)
    mods.vae.save_pretrained(sd / "vae", safe_serialization=True)
    mods.text_encoder.save_pretrained(sd / "text_encoder", safe_serialization=True)
    write_tokenizer(sd / "tokenizer")
    write_text_atomic(
        sd / "scheduler" / "scheduler_config.json",
        json.dumps(
            {"_class_name": "PNDMScheduler", "_diffusers_version": "0.6.0", "trained_betas": None, **SD15_SCHEDULER},
            indent=2,
        ),
    )
    write_text_atomic(
        sd / "model_index.json",
        json.dumps(
            {
                "_class_name": "StableDiffusionPipeline",
                "_diffusers_version": "0.6.0",
                "scheduler": ["diffusers", "PNDMScheduler"],
                "text_encoder": ["transformers", "CLIPTextModel"],
                "tokenizer": ["transformers", "CLIPTokenizer"],
                "unet": ["diffusers", "UNet2DConditionModel"],
                "vae": ["diffusers", "AutoencoderKL"],
            },
            indent=2,
        ),
    )
    for repo, net in ((spec.controlnet_normal, mods.controlnets[0]), (spec.controlnet_depth, mods.controlnets[1])):
        net.save_pretrained(root / repo, safe_serialization=True)
    ip_root = root / spec.ip_adapter
    mods.image_encoder.save_pretrained(ip_root / spec.image_encoder_subfolder, safe_serialization=True)
    with atomic_path(ip_root / spec.ip_adapter_weight) as tmp:
        save_file({k: v.contiguous() for k, v in mods.ip_weights.items()}, str(tmp))
    # The laion repo is a whole CLIPModel (both towers + projections) with its tokenizer at the root.
    odcr = root / spec.odcr_text
    mods.clip.save_pretrained(odcr, safe_serialization=True)
    write_tokenizer(odcr)


def build_random_components(size: Size = "full", device: str = "auto", dtype: str = "auto", *, seed: int = 0):
    """Random components of ``size`` built in memory (no files): the benchmark's full-size models."""
    from ...devices import resolve_device
    from .models import StyleTexComponents, default_image_processor, resolve_dtype

    dev = resolve_device(device)
    dt = resolve_dtype(dtype, dev)
    mods = RandomModules(size, seed=seed, device=dev)

    def cast(module):
        return module if dt == torch.float32 else module.to(dtype=dt)

    unet = cast(mods.unet)
    style = StyleInjector.attach(unet, mods.ip_weights, source=f"random {size} IP-Adapter")
    tokenizer = build_tokenizer()
    comps = StyleTexComponents(
        unet=unet,
        vae=cast(mods.vae),
        text_encoder=cast(mods.text_encoder),
        tokenizer=tokenizer,
        scheduler=mods.scheduler,
        controlnets=[cast(net) for net in mods.controlnets],
        image_encoder=cast(mods.image_encoder),
        image_processor=default_image_processor(mods.image_size),
        odcr_text_encoder=cast(mods.odcr_text_encoder),
        odcr_tokenizer=tokenizer,
        style=style,
        device=dev,
        dtype=dt,
        identity={"models": f"random-{size}", "seed": str(seed), "dtype": str(dt).replace("torch.", "")},
    )
    comps.eval_()
    return comps


def _unzero(net: torch.nn.Module, std: float = 0.02) -> None:
    """ControlNet's output convolutions start at zero (so training starts from the plain UNet); random
    components would then have no control effect at all, so give those weights small random values."""
    with torch.no_grad():
        for name, p in net.named_parameters():
            if name.endswith("weight") and p.ndim > 1 and not p.is_meta and not torch.any(p):
                p.normal_(0.0, std)


def _bytes_to_unicode() -> list[str]:
    """GPT-2/CLIP's reversible map from the 256 byte values to printable characters."""
    printable = (
        list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    )
    codes = printable[:]
    extra = 0
    for b in range(256):
        if b not in printable:
            codes.append(256 + extra)
            extra += 1
    return [chr(c) for c in codes]
