"""``styletex-usd models check|fetch`` through the real CLI app (CliRunner); nothing reaches a network."""

from __future__ import annotations

import json
import shutil

import pytest
from typer.testing import CliRunner

from styletex_usd.cli.main import app
from styletex_usd.guidance.styletex import models as models_mod
from styletex_usd.guidance.styletex.spec import ModelSpec

SPEC = ModelSpec()


@pytest.fixture(autouse=True)
def _isolated(monkeypatch, tmp_path):
    monkeypatch.delenv("STYLETEX_MODELS", raising=False)
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "empty-hub-cache"))
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")


def run(*args):
    return CliRunner().invoke(app, ["models", *args])


def test_check_all_found_exits_0(tiny_models_root):
    result = run("check", "--models", str(tiny_models_root), "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["ok"] is True
    rows = {r["component"]: r for r in report["components"]}
    assert len(rows) == 11 and all(r["found"] for r in rows.values())
    assert rows["controlnet_depth"]["path"] == str(tiny_models_root / SPEC.controlnet_depth)


def test_check_lists_missing_rows_with_paths_and_exits_2(tiny_models_root, tmp_path):
    root = tmp_path / "models"
    shutil.copytree(tiny_models_root, root)
    shutil.rmtree(root / SPEC.ip_adapter)
    result = run("check", "--models", str(root))
    assert result.exit_code == 2
    text = result.output
    assert "MISSING ip_adapter" in text and "MISSING image_encoder" in text
    assert str(root / SPEC.ip_adapter / SPEC.ip_adapter_weight) in text
    assert "found   sd15/unet" in text
    assert "2 of 11 components missing" in text


def test_check_reads_the_preset_table(tiny_models_root, tmp_path):
    preset = tmp_path / "custom.toml"
    preset.write_text(
        'name = "custom"\n[guidance]\nname = "styletex"\n[guidance.styletex.models]\n'
        'controlnet_depth = "someone/other-depth"\n'
    )
    result = run("check", "--models", str(tiny_models_root), "--preset", str(preset), "--json")
    assert result.exit_code == 2
    rows = {r["component"]: r for r in json.loads(result.stdout)["components"]}
    assert not rows["controlnet_depth"]["found"] and rows["controlnet_depth"]["repo"] == "someone/other-depth"
    assert rows["controlnet_normal"]["found"]


def test_check_bad_preset_field_is_one_line(tmp_path):
    preset = tmp_path / "bad.toml"
    preset.write_text('name = "bad"\n[guidance]\nname = "styletex"\n[guidance.styletex.models]\nsdxl = "a/b"\n')
    result = run("check", "--preset", str(preset))
    assert result.exit_code == 2
    assert "guidance.styletex.models.sdxl" in result.output
    assert len([line for line in result.output.splitlines() if line.startswith("error:")]) == 1


def test_fetch_offline_fails_cleanly(tmp_path, monkeypatch):
    def no_network(*args, **kwargs):
        raise AssertionError("tried to download")

    import huggingface_hub

    monkeypatch.setattr(huggingface_hub, "snapshot_download", no_network)
    result = run("fetch", "--models", str(tmp_path / "m"))
    assert result.exit_code == 2
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "HF_HUB_OFFLINE" in errors[0]


def test_fetch_downloads_only_the_loaders_files_into_models_root(tiny_models_root, tmp_path, monkeypatch):
    """A fake snapshot_download (copying from the tiny root) records what would be asked of the hub."""
    import fnmatch

    import huggingface_hub

    monkeypatch.delenv("HF_HUB_OFFLINE")
    calls = []

    def fake_download(repo_id, *, allow_patterns, local_dir=None, cache_dir=None):
        calls.append((repo_id, list(allow_patterns), local_dir))
        src = tiny_models_root / repo_id
        for path in src.rglob("*"):
            rel = path.relative_to(src).as_posix()
            if path.is_file() and any(fnmatch.fnmatch(rel, p) for p in allow_patterns):
                target = tmp_path / "m" / repo_id / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(path, target)
        return local_dir

    monkeypatch.setattr(huggingface_hub, "snapshot_download", fake_download)
    result = run("fetch", "--models", str(tmp_path / "m"))
    assert result.exit_code == 0, result.output
    assert sorted(c[0] for c in calls) == sorted(SPEC.repo_ids())
    for repo, patterns, local_dir in calls:
        assert local_dir == str(tmp_path / "m" / repo)
        assert not any(p.endswith((".bin", ".ckpt", ".pt", ".pth")) for p in patterns)
    assert all(c.found for c in models_mod.check_components(SPEC, models_dir=tmp_path / "m"))


def test_fetch_network_error_is_one_line(tmp_path, monkeypatch):
    import huggingface_hub

    monkeypatch.delenv("HF_HUB_OFFLINE")

    def unreachable(*args, **kwargs):
        raise OSError("Failed to resolve 'huggingface.co'\nlong traceback text")

    monkeypatch.setattr(huggingface_hub, "snapshot_download", unreachable)
    result = run("fetch", "--models", str(tmp_path / "m"))
    assert result.exit_code == 2
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "cannot download stable-diffusion-v1-5/stable-diffusion-v1-5" in errors[0]


def test_fp16_fetch_patterns_fall_back_where_no_variant_exists():
    fp16 = models_mod.fetch_patterns(SPEC, variant="fp16")
    assert "unet/diffusion_pytorch_model.fp16.safetensors" in fp16[SPEC.sd15]
    assert "unet/diffusion_pytorch_model.safetensors" not in fp16[SPEC.sd15]
    plain = models_mod.fetch_patterns(SPEC, only={"odcr_text"})
    assert plain == {SPEC.odcr_text: ["config.json", "model.safetensors", "model.safetensors.index.json"]}


def test_random_writes_a_root_that_check_accepts_and_never_overwrites(tmp_path):
    root = tmp_path / "random"
    result = run("random", "--models", str(root), "--size", "tiny", "--seed", "1")
    assert result.exit_code == 0, result.output
    assert "RANDOM" in result.output
    assert all(c.found for c in models_mod.check_components(SPEC, models_dir=root))
    again = run("random", "--models", str(root))
    assert again.exit_code == 2 and "already exists" in again.output
