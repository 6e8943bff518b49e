"""Locate and load the StyleTex model components, safetensors only.

Where a component is looked for (first that applies):

1. the spec value is a local folder (absolute, or starting with ``.``/``~``): that folder, in the hub
   repo's own layout;
2. ``models_dir`` (``--models DIR``), else ``$STYLETEX_MODELS``: ``DIR/<org>/<repo>/...``;
3. the Hugging Face cache (``$HF_HUB_CACHE``, else ``$HF_HOME/hub``, else ``~/.cache/huggingface/hub``),
   read with ``local_files_only=True``: loading never reaches the network, ``HF_HUB_OFFLINE=1`` or not.

Every component is checked first (``check_components``) and only then loaded, so a missing or unsafe
component stops the run with one line before any work. Pickle checkpoints (.bin/.ckpt/.pt/.pth) are
never unpickled: unpickling runs arbitrary code, so a folder holding only those is refused.
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import torch

from ...devices import resolve_device
from ...errors import ModelError, UsageError
from .spec import REPO_ALIASES, ModelSpec

MODELS_ENV = "STYLETEX_MODELS"
PICKLE_SUFFIXES = (".bin", ".ckpt", ".pt", ".pth", ".pkl")

Kind = Literal["diffusers", "transformers", "tokenizer", "scheduler", "file"]

HOW_TO_GET = (
    "get it with `styletex-usd models fetch` (where a network exists), or pass --models DIR "
    "laid out as DIR/<org>/<repo>/ with that hub repo's files"
)


@dataclass
class StyleTexComponents:
    unet: Any
    vae: Any
    text_encoder: Any
    tokenizer: Any
    scheduler: Any  # DDIMScheduler
    controlnets: list  # [normal, depth]; the caller sums their residuals
    image_encoder: Any  # CLIPVisionModelWithProjection (the IP-Adapter's)
    image_processor: Any  # CLIPImageProcessor
    odcr_text_encoder: Any  # CLIPTextModelWithProjection (ViT-H/14 text tower)
    odcr_tokenizer: Any
    style: Any  # StyleInjector, attached to ``unet``
    device: torch.device
    dtype: torch.dtype
    # What identifies these weights for caches (model ids, or random-size + seed), plus the dtype.
    identity: dict[str, str] = field(default_factory=dict)

    def eval_(self) -> StyleTexComponents:
        """Inference mode for every module: no dropout, no parameter gradients."""
        modules = [
            self.unet,
            self.vae,
            self.text_encoder,
            self.image_encoder,
            self.odcr_text_encoder,
            *self.controlnets,
            self.style.image_proj,
        ]
        for module in modules:
            module.eval()
            module.requires_grad_(False)
        return self


@dataclass(frozen=True)
class ComponentSpec:
    name: str  # e.g. "sd15/unet"
    field: str  # the ModelSpec field giving its repo
    repo: str  # repo id or local folder
    inner: str  # subfolder (or file, for kind "file") inside the repo; "" = the repo root
    kind: Kind
    weights: str = ""  # weight file stem: diffusion_pytorch_model / model


@dataclass
class ComponentCheck:
    component: ComponentSpec
    path: Path  # the folder or file that was looked at
    found: bool
    detail: str  # "safetensors", "fp16 safetensors", "config", or what is wrong
    variant: str | None = None
    error: str | None = None  # the one-line ModelError message when not usable

    @property
    def name(self) -> str:
        return self.component.name

    @property
    def repo(self) -> str:
        return self.component.repo

    def to_dict(self) -> dict[str, Any]:
        return {
            "component": self.name,
            "repo": self.repo,
            "path": str(self.path),
            "found": self.found,
            "detail": self.detail,
            "error": self.error,
        }


def component_specs(spec: ModelSpec) -> list[ComponentSpec]:
    return [
        ComponentSpec("sd15/unet", "sd15", spec.sd15, "unet", "diffusers", "diffusion_pytorch_model"),
        ComponentSpec("sd15/vae", "sd15", spec.sd15, "vae", "diffusers", "diffusion_pytorch_model"),
        ComponentSpec("sd15/text_encoder", "sd15", spec.sd15, "text_encoder", "transformers", "model"),
        ComponentSpec("sd15/tokenizer", "sd15", spec.sd15, "tokenizer", "tokenizer"),
        ComponentSpec("sd15/scheduler", "sd15", spec.sd15, "scheduler", "scheduler"),
        ComponentSpec(
            "controlnet_normal",
            "controlnet_normal",
            spec.controlnet_normal,
            "",
            "diffusers",
            "diffusion_pytorch_model",
        ),
        ComponentSpec(
            "controlnet_depth", "controlnet_depth", spec.controlnet_depth, "", "diffusers", "diffusion_pytorch_model"
        ),
        ComponentSpec("ip_adapter", "ip_adapter", spec.ip_adapter, spec.ip_adapter_weight, "file"),
        ComponentSpec(
            "image_encoder", "ip_adapter", spec.ip_adapter, spec.image_encoder_subfolder, "transformers", "model"
        ),
        ComponentSpec("odcr_text", "odcr_text", spec.odcr_text, "", "transformers", "model"),
        ComponentSpec("odcr_tokenizer", "odcr_text", spec.odcr_text, "", "tokenizer"),
    ]


# -- where --------------------------------------------------------------------------------------------
def models_root(models_dir: Path | str | None) -> Path | None:
    """``--models DIR``, else ``$STYLETEX_MODELS``, else None (the Hugging Face cache)."""
    if models_dir is not None:
        return Path(models_dir).expanduser()
    env = os.environ.get(MODELS_ENV, "").strip()
    return Path(env).expanduser() if env else None


def hf_cache_dir() -> Path:
    """The hub cache folder, read from the environment at call time (huggingface_hub reads it once,
    at import)."""
    for var in ("HF_HUB_CACHE", "HUGGINGFACE_HUB_CACHE"):
        if os.environ.get(var):
            return Path(os.environ[var]).expanduser()
    home = os.environ.get("HF_HOME") or os.path.join(os.environ.get("XDG_CACHE_HOME", "~/.cache"), "huggingface")
    return Path(home).expanduser() / "hub"


def is_local_folder(value: str) -> bool:
    """A spec value names a local folder when it is absolute or starts with '.' or '~'; anything of the
    form 'org/repo' is a hub repo id."""
    return value.startswith((".", "~", "/")) or os.path.isabs(value) or not re.fullmatch(r"[^/\\]+/[^/\\]+", value)


def locate_repo(repo: str, root: Path | None) -> tuple[Path | None, Path]:
    """(the repo's folder if present, the place looked at)."""
    if is_local_folder(repo):
        path = Path(repo).expanduser()
        return (path if path.is_dir() else None), path
    candidates = (repo, *REPO_ALIASES.get(repo, ()))
    if root is not None:
        for candidate in candidates:
            if (root / candidate).is_dir():
                return root / candidate, root / candidate
        return None, root / repo
    cache = hf_cache_dir()
    for candidate in candidates:
        snapshot = _cached_snapshot(candidate, cache)
        if snapshot is not None:
            return snapshot, snapshot
    return None, cache / f"models--{repo.replace('/', '--')}"


def _cached_snapshot(repo: str, cache: Path) -> Path | None:
    from huggingface_hub import snapshot_download

    if not (cache / f"models--{repo.replace('/', '--')}").is_dir():
        return None
    try:
        return Path(snapshot_download(repo, cache_dir=str(cache), local_files_only=True))
    except (OSError, ValueError):  # LocalEntryNotFoundError is both; a broken cache entry too
        return None


# -- what -----------------------------------------------------------------------------------------
def check_components(spec: ModelSpec, *, models_dir: Path | str | None = None) -> list[ComponentCheck]:
    """Look for every component without loading anything."""
    root = models_root(models_dir)
    located: dict[str, tuple[Path | None, Path]] = {}
    checks = []
    for comp in component_specs(spec):
        if comp.repo not in located:
            located[comp.repo] = locate_repo(comp.repo, root)
        folder, looked = located[comp.repo]
        target = (folder or looked) / comp.inner if comp.inner else (folder or looked)
        if folder is None:
            checks.append(_missing(comp, target, "repo not found"))
            continue
        checks.append(_check_one(comp, target))
    return checks


def _check_one(comp: ComponentSpec, target: Path) -> ComponentCheck:
    if comp.kind == "file":
        if target.is_file() and target.suffix == ".safetensors":
            return ComponentCheck(comp, target, True, "safetensors")
        twins = [target.with_suffix(s) for s in PICKLE_SUFFIXES if target.with_suffix(s).is_file()]
        if twins:
            return _refused(comp, twins[0])
        if target.is_file():
            return (
                _refused(comp, target)
                if target.suffix in PICKLE_SUFFIXES
                else _missing(comp, target, "not a .safetensors file")
            )
        return _missing(comp, target, "file not found")
    if not target.is_dir():
        return _missing(comp, target, "folder not found")
    if comp.kind == "tokenizer":
        if (target / "tokenizer.json").is_file() or (
            (target / "vocab.json").is_file() and (target / "merges.txt").is_file()
        ):
            return ComponentCheck(comp, target, True, "tokenizer")
        return _missing(comp, target, "no vocab.json + merges.txt or tokenizer.json")
    if comp.kind == "scheduler":
        if (target / "scheduler_config.json").is_file():
            return ComponentCheck(comp, target, True, "config")
        return _missing(comp, target, "no scheduler_config.json")
    if not (target / "config.json").is_file():
        return _missing(comp, target, "no config.json")
    for variant in (None, "fp16"):
        for name in _safetensors_names(comp.weights, variant):
            if (target / name).is_file():
                return ComponentCheck(
                    comp, target, True, "safetensors" if variant is None else "fp16 safetensors", variant=variant
                )
    pickles = sorted(p for p in target.iterdir() if p.is_file() and p.suffix in PICKLE_SUFFIXES)
    if pickles:
        return _refused(comp, pickles[0])
    return _missing(comp, target, f"no {comp.weights}.safetensors")


def _safetensors_names(stem: str, variant: str | None) -> list[str]:
    if variant is None:
        return [f"{stem}.safetensors", f"{stem}.safetensors.index.json"]
    return [f"{stem}.{variant}.safetensors", f"{stem}.safetensors.index.{variant}.json"]


def _missing(comp: ComponentSpec, path: Path, why: str) -> ComponentCheck:
    msg = f"model component {comp.name} ({comp.repo}) is missing: looked for @{path}@ ({why}); {HOW_TO_GET}."
    return ComponentCheck(comp, path, False, why, error=msg)


def _refused(comp: ComponentSpec, pickle_file: Path) -> ComponentCheck:
    msg = (
        f"refusing to load pickle checkpoint @{pickle_file}@ for {comp.name} ({comp.repo}): unpickling "
        "can run arbitrary code; convert it to safetensors (or fetch the repo's .safetensors files "
        "with `styletex-usd models fetch`)."
    )
    return ComponentCheck(comp, pickle_file, False, "pickle only (refused)", error=msg)


def require_components(spec: ModelSpec, *, models_dir: Path | str | None = None) -> list[ComponentCheck]:
    """Every component's check; ModelError (one line) on the first unusable one."""
    checks = check_components(spec, models_dir=models_dir)
    bad = [c for c in checks if not c.found]
    if bad:
        more = f" ({len(bad) - 1} more: run `styletex-usd models check`)" if len(bad) > 1 else ""
        raise ModelError(bad[0].error.rstrip(".") + more + ".")
    return checks


# -- dtype ------------------------------------------------------------------------------------------------
_DTYPES = {
    "fp32": torch.float32,
    "float32": torch.float32,
    "fp16": torch.float16,
    "float16": torch.float16,
    "bf16": torch.bfloat16,
    "bfloat16": torch.bfloat16,
}


def resolve_dtype(dtype: str | torch.dtype = "auto", device: torch.device | None = None) -> torch.dtype:
    """fp32 on a CPU; on a GPU bf16 where supported (fp16's range overflows to NaN/Inf in the VAE and
    attention, which the release papered over with nan_to_num), else fp16."""
    if isinstance(dtype, torch.dtype):
        return dtype
    name = (dtype or "auto").strip().lower()
    if name == "auto":
        if device is None or device.type != "cuda":
            return torch.float32
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    if name not in _DTYPES:
        raise UsageError(f"dtype {dtype!r}: use auto, fp32, fp16 or bf16.")
    return _DTYPES[name]


def default_image_processor(image_size: int):
    """CLIP's preprocessing (resize shortest edge, centre crop, CLIP mean/std) at the encoder's size;
    the IP-Adapter's image_encoder folder ships no preprocessor_config.json of its own."""
    return image_processor_class()(
        size={"shortest_edge": image_size}, crop_size={"height": image_size, "width": image_size}
    )


def image_processor_class():
    """transformers' torchvision-backed CLIPImageProcessor when torchvision is installed, else its PIL
    twin (same numbers; the default class warns on every construction without torchvision)."""
    import importlib.util

    import transformers

    if importlib.util.find_spec("torchvision") is None and hasattr(transformers, "CLIPImageProcessorPil"):
        return transformers.CLIPImageProcessorPil
    return transformers.CLIPImageProcessor


# -- load -------------------------------------------------------------------------------------------
def load_components(
    spec: ModelSpec, *, models_dir: Path | str | None = None, device: str = "auto", dtype: str = "auto"
) -> StyleTexComponents:
    """Check every component, then load them all from safetensors onto ``device``."""
    checks = {c.name: c for c in require_components(spec, models_dir=models_dir)}
    dev = resolve_device(device)
    dt = resolve_dtype(dtype, dev)

    from diffusers import AutoencoderKL, ControlNetModel, DDIMScheduler, UNet2DConditionModel
    from safetensors.torch import load_file
    from transformers import CLIPTextModel, CLIPTextModelWithProjection, CLIPTokenizer, CLIPVisionModelWithProjection

    from .ip_adapter import StyleInjector

    dtype_kw = _transformers_dtype_keyword()

    def pretrained(cls, name, **options):
        c = checks[name]
        return _guarded(
            name,
            c.path,
            lambda: cls.from_pretrained(
                str(c.path), use_safetensors=True, local_files_only=True, variant=c.variant, **options
            ),
        )

    # diffusers' low_cpu_mem_usage=True needs `accelerate`, which is optional.
    diffusers = {"torch_dtype": dt, "low_cpu_mem_usage": False}
    transformers = {dtype_kw: dt}

    with quiet_hf_libraries():  # the ViT-H repo is a whole CLIPModel: its unused tower's warning is expected
        unet = pretrained(UNet2DConditionModel, "sd15/unet", **diffusers).to(dev)
        vae = pretrained(AutoencoderKL, "sd15/vae", **diffusers).to(dev)
        controlnets = [
            pretrained(ControlNetModel, n, **diffusers).to(dev) for n in ("controlnet_normal", "controlnet_depth")
        ]
        text_encoder = pretrained(CLIPTextModel, "sd15/text_encoder", **transformers).to(dev)
        image_encoder = pretrained(CLIPVisionModelWithProjection, "image_encoder", **transformers).to(dev)
        odcr_text = pretrained(CLIPTextModelWithProjection, "odcr_text", **transformers).to(dev)
        tokenizer = _guarded(
            "sd15/tokenizer",
            checks["sd15/tokenizer"].path,
            lambda: CLIPTokenizer.from_pretrained(str(checks["sd15/tokenizer"].path), local_files_only=True),
        )
        odcr_tokenizer = _guarded(
            "odcr_tokenizer",
            checks["odcr_tokenizer"].path,
            lambda: CLIPTokenizer.from_pretrained(str(checks["odcr_tokenizer"].path), local_files_only=True),
        )
    sched_path = checks["sd15/scheduler"].path
    scheduler = _guarded("sd15/scheduler", sched_path, lambda: DDIMScheduler.from_pretrained(str(sched_path)))
    enc_path = checks["image_encoder"].path
    if (enc_path / "preprocessor_config.json").is_file():
        image_processor = image_processor_class().from_pretrained(str(enc_path), local_files_only=True)
    else:
        image_processor = default_image_processor(image_encoder.config.image_size)
    ip_path = checks["ip_adapter"].path
    weights = _guarded("ip_adapter", ip_path, lambda: load_file(str(ip_path)))
    style = StyleInjector.attach(unet, weights, source=str(ip_path))
    if (
        style.image_embed_dim != image_encoder.config.projection_dim
        or odcr_text.config.projection_dim != image_encoder.config.projection_dim
    ):
        raise ModelError(
            f"@{ip_path}@ expects {style.image_embed_dim}-d image features, the image encoder gives "
            f"{image_encoder.config.projection_dim}-d and the ODCR text tower {odcr_text.config.projection_dim}-d; "
            "use the IP-Adapter, image encoder and text tower of one CLIP (ViT-H/14 for SD1.5)."
        )
    identity = {
        **spec.to_dict(),
        "dtype": str(dt).replace("torch.", ""),
        **{f"files:{name}": _fingerprint(checks[name]) for name in ("image_encoder", "odcr_text", "ip_adapter")},
    }
    comps = StyleTexComponents(
        unet=unet,
        vae=vae,
        text_encoder=text_encoder,
        tokenizer=tokenizer,
        scheduler=scheduler,
        controlnets=controlnets,
        image_encoder=image_encoder,
        image_processor=image_processor,
        odcr_text_encoder=odcr_text,
        odcr_tokenizer=odcr_tokenizer,
        style=style,
        device=dev,
        dtype=dt,
        identity=identity,
    )
    return comps.eval_()


@contextlib.contextmanager
def quiet_hf_libraries():
    """No per-file progress bars or info warnings from transformers/diffusers while we load or save:
    the CLI reports progress itself, and farm logs stay greppable. Restores their settings after."""
    from diffusers.utils import logging as dlog
    from transformers.utils import logging as tlog

    saved = (
        tlog.get_verbosity(),
        tlog.is_progress_bar_enabled(),
        dlog.get_verbosity(),
        dlog.is_progress_bar_enabled(),
    )
    tlog.set_verbosity_error()
    tlog.disable_progress_bar()
    dlog.set_verbosity_error()
    dlog.disable_progress_bar()
    try:
        yield
    finally:
        tlog.set_verbosity(saved[0])
        (tlog.enable_progress_bar if saved[1] else tlog.disable_progress_bar)()
        dlog.set_verbosity(saved[2])
        (dlog.enable_progress_bar if saved[3] else dlog.disable_progress_bar)()


def _transformers_dtype_keyword() -> str:
    """transformers 5 (and 4.56+) spells it ``dtype``; older releases only know ``torch_dtype``."""
    import transformers

    major, minor = (int(x) for x in transformers.__version__.split(".")[:2])
    return "dtype" if (major, minor) >= (4, 56) else "torch_dtype"


def _fingerprint(check: ComponentCheck) -> str:
    """Which weight files these are, for the ODCR cache: the hub revision when loaded from the cache
    (snapshots/<commit>), plus each safetensors file's size and modification time, so weights replaced
    in place under the same repo id never reuse a stale cached feature."""
    path = check.path
    files = [path] if path.is_file() else sorted(path.glob("*.safetensors"))
    parts = [p.name + ":" + f"{p.stat().st_size}:{p.stat().st_mtime_ns}" for p in files]
    revision = next((q.name for q in [path, *path.parents] if q.parent.name == "snapshots"), "")
    return ";".join(([f"rev:{revision}"] if revision else []) + parts)


def _guarded(name: str, path: Path, load):
    """Turn a library's failure to read a checked folder into one ModelError line naming it."""
    try:
        return load()
    except ModelError:
        raise
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(
            f"cannot load {name} from @{path}@: {first[:300]}; re-fetch it with `styletex-usd models fetch`."
        ) from exc


# -- fetch ------------------------------------------------------------------------------------------
TOKENIZER_FILES = ("vocab.json", "merges.txt", "tokenizer.json", "tokenizer_config.json", "special_tokens_map.json")


def fetch_patterns(
    spec: ModelSpec, *, variant: str | None = None, only: set[str] | None = None
) -> dict[str, list[str]]:
    """Per hub repo, the ``allow_patterns`` that fetch exactly the files the loader reads (configs,
    tokenizers, safetensors weights; never pickles). ``variant="fp16"`` asks for the half-size
    ``*.fp16.safetensors`` weights. ``only``: these component names. Local-folder values are skipped."""
    patterns: dict[str, list[str]] = {}
    for comp in component_specs(spec):
        if is_local_folder(comp.repo) or (only is not None and comp.name not in only):
            continue
        repo_files = patterns.setdefault(comp.repo, [])
        if comp.repo == spec.sd15 and "model_index.json" not in repo_files:
            repo_files.append("model_index.json")
        repo_files.extend(f for f in _component_patterns(comp, variant) if f not in repo_files)
    return patterns


def _component_patterns(comp: ComponentSpec, variant: str | None) -> list[str]:
    prefix = f"{comp.inner}/" if comp.inner and comp.kind != "file" else ""
    if comp.kind == "file":
        return [comp.inner]
    if comp.kind == "tokenizer":
        return [prefix + name for name in TOKENIZER_FILES]
    if comp.kind == "scheduler":
        return [prefix + "scheduler_config.json"]
    stem = comp.weights if variant is None else f"{comp.weights}.{variant}"
    return [prefix + "config.json", prefix + f"{stem}.safetensors", prefix + _index_name(comp.weights, variant)]


def _index_name(stem: str, variant: str | None) -> str:
    return f"{stem}.safetensors.index.json" if variant is None else f"{stem}.safetensors.index.{variant}.json"


def fetch_components(
    spec: ModelSpec, *, models_dir: Path | str | None = None, variant: str | None = None, on_repo=None
) -> list[Path]:
    """Download every repo's needed files with ``huggingface_hub.snapshot_download``: into
    ``models_dir/<org>/<repo>`` when given, else the Hugging Face cache. One ModelError line on failure."""
    offline = os.environ.get("HF_HUB_OFFLINE", "").strip().lower() in {"1", "true", "yes", "on"}
    if offline:
        raise ModelError(
            "models fetch: HF_HUB_OFFLINE is set, so nothing may be downloaded; unset it on a "
            "machine with network access, or copy the repos into --models DIR/<org>/<repo>/."
        )
    root = models_root(models_dir)
    done = _download(fetch_patterns(spec, variant=variant), root, on_repo)
    if variant is not None:
        # Not every repo publishes the variant (the CLIP towers do not): take the plain files there.
        lacking = {c.name for c in check_components(spec, models_dir=root) if not c.found}
        if lacking:
            done += _download(fetch_patterns(spec, only=lacking), root, on_repo)
    return done


def _download(patterns: dict[str, list[str]], root: Path | None, on_repo) -> list[Path]:
    from huggingface_hub import snapshot_download

    done = []
    for repo, allow in patterns.items():
        if on_repo is not None:
            on_repo(repo)
        kwargs: dict[str, Any] = {"allow_patterns": allow}
        if root is not None:
            kwargs["local_dir"] = str(root / repo)
        else:
            kwargs["cache_dir"] = str(hf_cache_dir())
        try:
            done.append(Path(snapshot_download(repo, **kwargs)))
        except Exception as exc:  # noqa: BLE001 - network / auth / disk errors become one line
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            where = f"@{root / repo}@" if root is not None else f"the Hugging Face cache @{hf_cache_dir()}@"
            raise ModelError(
                f"models fetch: cannot download {repo} into {where}: {first[:240]}; check the "
                "network (and `huggingface-cli login` for gated repos) or lay out --models DIR "
                "by hand."
            ) from None
    return done
