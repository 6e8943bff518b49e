"""Locating and loading the StyleTex components: --models roots, STYLETEX_MODELS, the Hugging Face
cache layout offline, fp16 variants, one-line errors before any load, and pickle refusal."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch

pytest.importorskip("diffusers")

from styletex_usd.errors import EXIT_USAGE, ModelError, UsageError
from styletex_usd.guidance.styletex import models as models_mod
from styletex_usd.guidance.styletex.models import check_components, load_components
from styletex_usd.guidance.styletex.spec import SD15_WITHDRAWN_ID, ModelSpec

SPEC = ModelSpec()


@pytest.fixture(autouse=True)
def _no_ambient_models(monkeypatch, tmp_path):
    """No test may see a real cache or models folder, nor reach the network."""
    monkeypatch.delenv("STYLETEX_MODELS", raising=False)
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "empty-hub-cache"))


def copy_root(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_tiny_components_load_from_models_root(tiny_models_root):
    checks = check_components(SPEC, models_dir=tiny_models_root)
    assert [c.found for c in checks] == [True] * len(checks)
    assert {c.name for c in checks} >= {
        "sd15/unet",
        "sd15/vae",
        "sd15/text_encoder",
        "sd15/tokenizer",
        "sd15/scheduler",
        "controlnet_normal",
        "controlnet_depth",
        "ip_adapter",
        "image_encoder",
        "odcr_text",
        "odcr_tokenizer",
    }
    comps = load_components(SPEC, models_dir=tiny_models_root, device="cpu")
    from diffusers import DDIMScheduler

    assert isinstance(comps.scheduler, DDIMScheduler)  # from SD1.5's PNDM scheduler_config.json
    assert comps.scheduler.config.beta_schedule == "scaled_linear"
    assert comps.dtype == torch.float32 and comps.device.type == "cpu"
    assert len(comps.controlnets) == 2
    assert comps.controlnets[0].config._name_or_path != comps.controlnets[1].config._name_or_path
    assert not any(p.requires_grad for p in comps.unet.parameters())
    # Text encoder hidden size matches the UNet's cross-attention width, as in SD1.5.
    assert comps.text_encoder.config.hidden_size == comps.unet.config.cross_attention_dim


def test_missing_component_names_repo_and_place_before_loading(tiny_models_root, tmp_path, monkeypatch):
    root = copy_root(tiny_models_root, tmp_path / "models")
    shutil.rmtree(root / SPEC.controlnet_depth)

    from diffusers import UNet2DConditionModel

    def no_load(*args, **kwargs):
        raise AssertionError("a model was loaded before every component was checked")

    monkeypatch.setattr(UNet2DConditionModel, "from_pretrained", no_load)
    with pytest.raises(ModelError) as info:
        load_components(SPEC, models_dir=root, device="cpu")
    message = str(info.value)
    assert SPEC.controlnet_depth in message
    assert str(root / SPEC.controlnet_depth) in message
    assert "styletex-usd models fetch" in message and "--models" in message
    assert "\n" not in message and info.value.exit_code == EXIT_USAGE


def test_missing_weight_file_inside_a_repo(tiny_models_root, tmp_path):
    root = copy_root(tiny_models_root, tmp_path / "models")
    (root / SPEC.ip_adapter / SPEC.ip_adapter_weight).unlink()
    with pytest.raises(ModelError, match=r"ip_adapter \(h94/IP-Adapter\).*ip-adapter_sd15.safetensors"):
        load_components(SPEC, models_dir=root, device="cpu")


def test_pickle_only_folder_is_refused_and_never_unpickled(tiny_models_root, tmp_path, monkeypatch):
    root = copy_root(tiny_models_root, tmp_path / "models")
    folder = root / SPEC.controlnet_normal
    (folder / "diffusion_pytorch_model.safetensors").unlink()
    (folder / "diffusion_pytorch_model.bin").write_bytes(b"\x80\x04 pretend pickle")

    def no_unpickle(*args, **kwargs):
        raise AssertionError("torch.load was called")

    monkeypatch.setattr(torch, "load", no_unpickle)
    with pytest.raises(ModelError) as info:
        load_components(SPEC, models_dir=root, device="cpu")
    message = str(info.value)
    assert "refusing to load pickle checkpoint" in message
    assert "diffusion_pytorch_model.bin" in message and "convert it to safetensors" in message


def test_pickle_ip_adapter_without_safetensors_twin_is_refused(tiny_models_root, tmp_path):
    root = copy_root(tiny_models_root, tmp_path / "models")
    weight = root / SPEC.ip_adapter / SPEC.ip_adapter_weight
    weight.unlink()
    weight.with_suffix(".bin").write_bytes(b"pickle")
    with pytest.raises(ModelError, match=r"refusing to load pickle checkpoint @.*ip-adapter_sd15\.bin@"):
        load_components(SPEC, models_dir=root, device="cpu")


def test_fp16_variant_files_are_accepted(tiny_models_root, tiny_components, tmp_path):
    root = copy_root(tiny_models_root, tmp_path / "models")
    unet_dir = root / SPEC.sd15 / "unet"
    (unet_dir / "diffusion_pytorch_model.safetensors").rename(unet_dir / "diffusion_pytorch_model.fp16.safetensors")
    enc_dir = root / SPEC.ip_adapter / SPEC.image_encoder_subfolder
    (enc_dir / "model.safetensors").rename(enc_dir / "model.fp16.safetensors")
    checks = {c.name: c for c in check_components(SPEC, models_dir=root)}
    assert checks["sd15/unet"].variant == "fp16" and checks["image_encoder"].variant == "fp16"
    comps = load_components(SPEC, models_dir=root, device="cpu")
    for a, b in zip(comps.unet.parameters(), tiny_components.unet.parameters(), strict=True):
        assert torch.equal(a, b)


def test_env_models_root_and_withdrawn_sd15_id(tiny_models_root, tmp_path, monkeypatch):
    root = copy_root(tiny_models_root, tmp_path / "models")
    # Only the old runwayml id is present: the default (new) id finds it through the alias.
    (root / SD15_WITHDRAWN_ID).parent.mkdir(parents=True)
    (root / SPEC.sd15).rename(root / SD15_WITHDRAWN_ID)
    monkeypatch.setenv("STYLETEX_MODELS", str(root))
    checks = {c.name: c for c in check_components(SPEC, models_dir=None)}
    assert checks["sd15/unet"].found
    assert checks["sd15/unet"].path == root / SD15_WITHDRAWN_ID / "unet"


def test_local_folder_values_in_the_spec(tiny_models_root):
    spec = ModelSpec(
        controlnet_depth=str(tiny_models_root / SPEC.controlnet_depth),
        controlnet_normal=str(tiny_models_root / "nowhere" / "normal"),
    )
    checks = {c.name: c for c in check_components(spec, models_dir=tiny_models_root)}
    assert checks["controlnet_depth"].found
    assert not checks["controlnet_normal"].found
    assert checks["controlnet_normal"].path == tiny_models_root / "nowhere" / "normal"


def _make_hf_cache(models_root: Path, cache: Path) -> None:
    """huggingface_hub's cache layout: models--org--repo/{refs/main, snapshots/<rev>/...}."""
    for repo in SPEC.repo_ids():
        base = cache / f"models--{repo.replace('/', '--')}"
        revision = "0123456789abcdef0123456789abcdef01234567"
        shutil.copytree(models_root / repo, base / "snapshots" / revision)
        (base / "refs").mkdir(parents=True)
        (base / "refs" / "main").write_text(revision)


def test_hugging_face_cache_layout_offline(tiny_models_root, tmp_path, monkeypatch):
    cache = tmp_path / "hf" / "hub"
    _make_hf_cache(tiny_models_root, cache)
    monkeypatch.setenv("HF_HUB_CACHE", str(cache))
    checks = check_components(SPEC, models_dir=None)
    assert all(c.found for c in checks), [c.error for c in checks if not c.found]
    assert all("snapshots" in str(c.path) for c in checks)
    comps = load_components(SPEC, models_dir=None, device="cpu")
    assert comps.style.image_embed_dim == comps.image_encoder.config.projection_dim
    # An empty cache: the error names the cache folder it looked in.
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "other"))
    with pytest.raises(ModelError, match=r"models--stable-diffusion-v1-5--stable-diffusion-v1-5"):
        load_components(SPEC, models_dir=None, device="cpu")


def test_spec_from_preset_table():
    assert ModelSpec.from_dict({}) == ModelSpec()
    assert ModelSpec.from_dict({"sd15": SD15_WITHDRAWN_ID}).sd15 == SD15_WITHDRAWN_ID
    with pytest.raises(UsageError, match=r"guidance\.styletex\.models\.sdxl"):
        ModelSpec.from_dict({"sdxl": "x/y"})
    with pytest.raises(UsageError, match=r"guidance\.styletex\.models\.sd15"):
        ModelSpec.from_dict({"sd15": ""})


def test_device_and_dtype_resolution():
    assert models_mod.resolve_device("cpu").type == "cpu"
    assert models_mod.resolve_dtype("auto", torch.device("cpu")) == torch.float32
    assert models_mod.resolve_dtype("bf16", torch.device("cpu")) == torch.bfloat16
    with pytest.raises(UsageError, match="--device tpu"):
        models_mod.resolve_device("tpu")
    if not torch.cuda.is_available():
        assert models_mod.resolve_device("auto").type == "cpu"
        with pytest.raises(UsageError, match="no CUDA GPU"):
            models_mod.resolve_device("cuda")
    else:
        assert models_mod.resolve_dtype("auto", torch.device("cuda")) in (torch.bfloat16, torch.float16)


def test_tiny_save_is_deterministic_and_in_hub_layout(tmp_path):
    from styletex_usd.guidance.styletex.random_init import save_random_components

    a, b = tmp_path / "a", tmp_path / "b"
    save_random_components(a, "tiny", seed=3)
    save_random_components(b, "tiny", seed=3)
    files = sorted(p.relative_to(a).as_posix() for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b).as_posix() for p in b.rglob("*") if p.is_file())
    for expected in (
        "stable-diffusion-v1-5/stable-diffusion-v1-5/unet/diffusion_pytorch_model.safetensors",
        "stable-diffusion-v1-5/stable-diffusion-v1-5/scheduler/scheduler_config.json",
        "stable-diffusion-v1-5/stable-diffusion-v1-5/tokenizer/vocab.json",
        "stable-diffusion-v1-5/stable-diffusion-v1-5/model_index.json",
        "h94/IP-Adapter/models/ip-adapter_sd15.safetensors",
        "h94/IP-Adapter/models/image_encoder/model.safetensors",
        "laion/CLIP-ViT-H-14-laion2B-s32B-b79K/model.safetensors",
        "laion/CLIP-ViT-H-14-laion2B-s32B-b79K/merges.txt",
        "lllyasviel/control_v11f1p_sd15_depth/diffusion_pytorch_model.safetensors",
    ):
        assert expected in files
    assert not any(f.endswith((".bin", ".pt", ".ckpt", ".pth")) for f in files)
    for rel in files:
        if rel.endswith(".safetensors"):
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


@pytest.mark.slow
def test_full_size_architectures_match_the_published_models():
    """Parameter counts of the published checkpoints (SD1.5 UNet 859.52M, VAE 83.65M, CLIP-L text
    123.06M, ViT-H/14 towers), built on the meta device so no memory is spent."""
    from styletex_usd.guidance.styletex.random_init import RandomModules

    mods = RandomModules("full", device="meta")

    def count(module):
        return sum(p.numel() for p in module.parameters())

    assert count(mods.unet) == 859_520_964
    assert count(mods.vae) == 83_653_863
    assert count(mods.text_encoder) == 123_060_480
    assert count(mods.controlnets[0]) == count(mods.controlnets[1]) > 3.6e8
    assert mods.image_encoder.config.projection_dim == mods.odcr_text_encoder.config.projection_dim == 1024
    assert mods.ip_weights["image_proj.proj.weight"].shape == (4 * 768, 1024)
    assert len([k for k in mods.ip_weights if k.startswith("ip_adapter.")]) == 2 * 16


def test_build_random_components_in_memory_work_end_to_end():
    from styletex_usd.guidance.styletex import odcr
    from styletex_usd.guidance.styletex.random_init import build_random_components

    comps = build_random_components("tiny", device="cpu", dtype="auto", seed=5)
    assert comps.dtype == torch.float32 and len(comps.style.styled_layers()) == 13
    image = torch.rand(20, 30, 3, generator=torch.Generator().manual_seed(0)).numpy()
    f_s = odcr.style_feature(comps, image, "a cat")
    tokens = comps.style.tokens(f_s)
    assert tokens.shape == (1, 4, comps.unet.config.cross_attention_dim)
    ids = comps.tokenizer("a barrel", padding="max_length", max_length=77, return_tensors="pt").input_ids
    with torch.no_grad():
        text = comps.text_encoder(ids)[0]
        out = comps.unet(
            torch.zeros(1, 4, 8, 8),
            10,
            encoder_hidden_states=text,
            cross_attention_kwargs={"style_tokens": tokens, "style_mask": torch.ones(1)},
        ).sample
    assert out.shape == (1, 4, 8, 8) and torch.isfinite(out).all()


def test_ip_adapter_weights_that_do_not_fit_the_unet_are_refused(tiny_models_root, tmp_path):
    from safetensors.torch import load_file, save_file

    root = copy_root(tiny_models_root, tmp_path / "models")
    path = root / SPEC.ip_adapter / SPEC.ip_adapter_weight
    weights = load_file(str(path))
    weights["ip_adapter.5.to_k_ip.weight"] = torch.zeros(7, 7)
    save_file(weights, str(path))
    with pytest.raises(ModelError, match=r"ip-adapter_sd15\.safetensors@.*to_k_ip\.weight has shape \(7, 7\)"):
        load_components(SPEC, models_dir=root, device="cpu")
    del weights["ip_adapter.5.to_k_ip.weight"]
    save_file(weights, str(path))
    with pytest.raises(ModelError, match=r"no tensor 'ip_adapter\.5\.to_k_ip\.weight'"):
        load_components(SPEC, models_dir=root, device="cpu")


def test_odcr_cache_identity_follows_the_weight_files(tiny_models_root, tiny_components, tmp_path):
    import os

    root = copy_root(tiny_models_root, tmp_path / "models")

    def fingerprints():
        return {
            c.name: models_mod._fingerprint(c)
            for c in check_components(SPEC, models_dir=root)
            if c.name in ("image_encoder", "odcr_text")
        }

    before = fingerprints()
    enc = root / SPEC.ip_adapter / SPEC.image_encoder_subfolder / "model.safetensors"
    enc.write_bytes(enc.read_bytes())  # the same id, a rewritten file
    os.utime(enc, ns=(enc.stat().st_atime_ns, enc.stat().st_mtime_ns + 10**9))
    after = fingerprints()
    assert before["image_encoder"] != after["image_encoder"]
    assert before["odcr_text"] == after["odcr_text"]
    # Loaded components carry these fingerprints in the identity the ODCR cache keys on.
    assert {"files:image_encoder", "files:odcr_text", "files:ip_adapter", "sd15", "dtype"} <= set(
        tiny_components.identity
    )
