"""Benchmark the StyleTex ISM iteration with full-size SD1.5 / ControlNet / IP-Adapter architectures
carrying random weights (no weights can be downloaded here; the FLOPs and memory are the real ones).

One iteration = render (a learnable 512^2 image composited over an analytic sphere's mask) -> VAE
encode with grad -> DDIM inversion to x_s (<= 5 jumps) and one step to x_t (UNet, no ControlNet) ->
ONE batched UNet + 2 ControlNet call for the four conditions -> ISM loss -> backward through the VAE
encoder -> Adam step. Prints a table: seconds/iteration, UNet+ControlNet FLOPs per iteration (torch's
FlopCounterMode over one iteration), peak memory, device.

    python benchmarks/bench_styletex.py --device cpu --iterations 1      # slow: minutes on a CPU
    python benchmarks/bench_styletex.py --device cuda --iterations 20 --dtype bf16

By default only what an ISM step runs is built (UNet, 2 ControlNets, VAE, SD text encoder, the
IP-Adapter projection); ``--all-components`` builds the CLIP ViT-H towers too
(``random_init.build_random_components("full")``; ~8 GB more in fp32). Not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from styletex_usd.guidance.base import ObjectPrompts, RenderedViews
from styletex_usd.guidance.styletex.guidance import StyleTexConfig, StyleTexGuidance
from styletex_usd.guidance.styletex.spec import ModelSpec


def lean_components(device: torch.device, dtype: torch.dtype, size: str = "full", seed: int = 0):
    """Random UNet / ControlNets / VAE / text encoder + IP-Adapter projection only (size "full": the
    published architectures; "tiny": the test models, for a smoke run of this script)."""
    from diffusers import AutoencoderKL, ControlNetModel, DDIMScheduler, UNet2DConditionModel
    from transformers import CLIPTextConfig, CLIPTextModel

    from styletex_usd.guidance.styletex.ip_adapter import N_TOKENS, StyleInjector
    from styletex_usd.guidance.styletex.models import StyleTexComponents
    from styletex_usd.guidance.styletex.random_init import DIMS, SD15_SCHEDULER, build_tokenizer

    dims = DIMS[size]
    tokenizer = build_tokenizer()
    ids = dict(
        bos_token_id=tokenizer.bos_token_id, eos_token_id=tokenizer.eos_token_id, pad_token_id=tokenizer.pad_token_id
    )
    devices = [device.index or 0] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices), torch.device(device):
        torch.manual_seed(seed)
        unet = UNet2DConditionModel(**dims.unet)
        controlnets = [ControlNetModel(**dims.controlnet) for _ in range(2)]
        vae = AutoencoderKL(**dims.vae)
        text_cfg = {**dims.sd_text, "vocab_size": dims.sd_text.get("vocab_size", len(tokenizer))}
        text_encoder = CLIPTextModel(CLIPTextConfig(**text_cfg, **ids))
    unet.to(dtype=dtype)
    style = StyleInjector.attach(
        unet,
        StyleInjector.random_weights(unet, dims.projection_dim, n_tokens=N_TOKENS, seed=seed + 1),
        source=f"random {size} IP-Adapter",
    )
    scheduler = DDIMScheduler(**{k: v for k, v in SD15_SCHEDULER.items() if k != "skip_prk_steps"})
    comps = StyleTexComponents(
        unet=unet,
        vae=vae.to(dtype=dtype),
        text_encoder=text_encoder.to(dtype=dtype),
        tokenizer=tokenizer,
        scheduler=scheduler,
        controlnets=[n.to(dtype=dtype) for n in controlnets],
        image_encoder=None,
        image_processor=None,
        odcr_text_encoder=None,
        odcr_tokenizer=tokenizer,
        style=style,
        device=device,
        dtype=dtype,
        identity={"models": f"random-{size}-lean", "seed": str(seed)},
    )
    for module in (unet, vae, text_encoder, *controlnets, style.image_proj):
        module.eval()
        module.requires_grad_(False)
    return comps


def sphere_views(resolution: int, device: torch.device):
    """Analytic unit sphere seen from +Z at distance 3: mask, camera-space normals and depth."""
    fov = math.radians(40.0)
    coords = (torch.arange(resolution, dtype=torch.float64) + 0.5) / resolution * 2 - 1
    y, x = -coords[:, None] * math.tan(fov / 2), coords[None, :] * math.tan(fov / 2)
    d = torch.stack(torch.broadcast_tensors(x, y, -torch.ones_like(x * y)), -1)
    d = d / d.norm(dim=-1, keepdim=True)
    eye = torch.tensor([0.0, 0.0, 3.0], dtype=torch.float64)
    b = (d * eye).sum(-1)
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0
    dist = torch.where(hit, -b - torch.sqrt(disc.clamp_min(0)), torch.zeros_like(b))
    p = eye + d * dist[..., None]
    normal = torch.where(hit[..., None], p, torch.zeros_like(p))
    depth = torch.where(hit, 3.0 - p[..., 2], torch.zeros_like(b))
    mask = hit.float()[None, None]
    return (mask.to(device), depth.float()[None, None].to(device), normal.float().permute(2, 0, 1)[None].to(device))


def count_flops(fn) -> dict[str, float]:
    """Run ``fn`` under FlopCounterMode; FLOPs (forward + backward) by top-level model class."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        fn()
    per_module = {}
    for name, ops in counter.get_flop_counts().items():
        if name.count(".") == 0 and name != "Global":
            per_module[name] = float(sum(ops.values()))
    per_module["total"] = float(counter.get_total_flops())
    return per_module


def tflop(value: float) -> str:
    return f"{value / 1e12:.3f} TFLOP" if value >= 1e10 else f"{value / 1e9:.3f} GFLOP"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="auto", help="auto, cpu or cuda")
    parser.add_argument("--dtype", default="auto", help="auto (fp32 on CPU, bf16/fp16 on CUDA), fp32, fp16, bf16")
    parser.add_argument("--iterations", type=int, default=3, help="timed ISM iterations")
    parser.add_argument("--warmup", type=int, default=None, help="untimed iterations first [1 on CUDA, 0 on CPU]")
    parser.add_argument("--resolution", type=int, default=512)
    parser.add_argument("--step", type=int, default=0, help="optimisation step index (sets the ISM schedule)")
    parser.add_argument("--no-flops", action="store_true", help="skip the FLOP-counting iteration")
    parser.add_argument(
        "--all-components",
        action="store_true",
        help="build every component (CLIP ViT-H towers too) via build_random_components",
    )
    parser.add_argument(
        "--size",
        default="full",
        choices=("full", "tiny"),
        help="full: the real architectures; tiny: the test models (a smoke run of this script)",
    )
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads [torch's default]")
    parser.add_argument("--compile", action="store_true", help="torch.compile the UNet and ControlNets (CUDA)")
    args = parser.parse_args()

    from styletex_usd.devices import resolve_device
    from styletex_usd.guidance.styletex.models import resolve_dtype

    if args.threads:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    dtype = resolve_dtype(args.dtype, device)
    warmup = args.warmup if args.warmup is not None else (1 if device.type == "cuda" else 0)
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True
        torch.backends.cudnn.benchmark = True

    t0 = time.perf_counter()
    if args.all_components:
        from styletex_usd.guidance.styletex.random_init import build_random_components

        comps = build_random_components(
            args.size,
            device=str(device),
            dtype=str(dtype)
            .replace("torch.", "")
            .replace("float32", "fp32")
            .replace("bfloat16", "bf16")
            .replace("float16", "fp16"),
            seed=0,
        )
    else:
        comps = lean_components(device, dtype, args.size)
    build_s = time.perf_counter() - t0
    if args.compile and device.type == "cuda":
        comps.unet = torch.compile(comps.unet)
        comps.controlnets = [torch.compile(n) for n in comps.controlnets]

    cfg = StyleTexConfig(render_resolution=args.resolution)
    guidance = StyleTexGuidance(comps, ModelSpec(), cfg)
    feature = torch.randn(1, comps.style.image_embed_dim, generator=torch.Generator().manual_seed(0))
    guidance.start_object(ObjectPrompts("sphere", "a sphere, ink wash painting", "a woman"), feature, seed=0)

    mask, depth, normal = sphere_views(args.resolution, device)
    logits = torch.zeros(1, 3, args.resolution, args.resolution, device=device, requires_grad=True)
    opt = torch.optim.Adam([logits], lr=0.005, betas=(0.9, 0.99), eps=1e-15)
    last_stats: dict[str, float] = {}

    def iteration(step: int) -> None:
        rgb = torch.sigmoid(logits) * mask + (1 - mask)  # white background, as the release
        views = RenderedViews(rgb=rgb, mask=mask, depth=depth, normal_view=normal)
        out = guidance.step(views, step, 2500)
        opt.zero_grad(set_to_none=True)
        if torch.isfinite(out.loss):
            out.loss.backward()
            opt.step()
        last_stats.clear()
        last_stats.update(out.stats)

    def sync() -> None:
        if device.type == "cuda":
            torch.cuda.synchronize(device)

    flops: dict[str, float] = {}
    flop_stats: dict[str, float] = {}
    times = []
    # On a CPU without warm-up, the FLOP-counting iteration is also the first timed one (the counter's
    # overhead is small next to the convolutions, and one full-size iteration takes minutes there).
    reuse = device.type == "cpu" and warmup == 0 and args.iterations > 0
    if not args.no_flops:
        start = time.perf_counter()
        flops = count_flops(lambda: iteration(args.step))
        if reuse:
            times.append(time.perf_counter() - start)
        flop_stats = dict(last_stats)
    else:
        reuse = False
    for _ in range(warmup):
        iteration(args.step)
    sync()
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    for i in range(int(reuse), args.iterations):
        sync()
        start = time.perf_counter()
        iteration(args.step + i)
        sync()
        times.append(time.perf_counter() - start)

    if device.type == "cuda":
        peak = f"{torch.cuda.max_memory_allocated(device) / 2**30:.2f} GiB (CUDA allocated)"
        name = torch.cuda.get_device_name(device)
    else:
        peak = f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB (process max RSS)"
        name = f"CPU, {torch.get_num_threads()} threads"
    rows = [
        ("device", f"{device} ({name})"),
        ("dtype", str(dtype).replace("torch.", "")),
        ("resolution", f"{args.resolution}^2 render -> {args.resolution // 8}^2 latents"),
        ("build components", f"{build_s:.1f} s"),
    ]
    if times:
        arr = np.array(times)
        rows += [
            ("timed iterations", str(len(times))),
            (
                "s / iteration" + (" (1st with FLOP counter)" if reuse else ""),
                f"{np.median(arr):.3f} median, {arr.min():.3f} min, {arr.max():.3f} max",
            ),
            ("2500 iterations", f"{np.median(arr) * 2500 / 60:.1f} min per object (paper preset)"),
        ]
    if flops:
        unet_cn = sum(v for k, v in flops.items() if k.startswith(("UNet2DConditionModel", "ControlNetModel")))
        rows += [
            (
                "FLOP iteration t, s",
                f"t={flop_stats.get('t', float('nan')):.0f}, s={flop_stats.get('s', float('nan')):.0f} "
                f"({math.ceil(flop_stats.get('s', 0) / 200) + 1} inversion UNet calls)",
            ),
            ("UNet+ControlNet FLOPs", f"{tflop(unet_cn)} / iteration"),
        ]
        calls = math.ceil(flop_stats.get("s", 0) / 200) + 1
        unet_only = flops.get("UNet2DConditionModel", 0.0)
        rows.append(("UNet per sample-eval", f"{tflop(unet_only / (calls + 4))} (inversion calls + 4 conditions)"))
        rows.append(
            ("ControlNet per sample", f"{tflop(flops.get('ControlNetModel', 0.0) / 8)} (2 nets x 4 conditions)")
        )
        for k, v in sorted(flops.items()):
            if k != "total":
                rows.append((f"  {k}", tflop(v)))
        rows.append(("all FLOPs (fwd+bwd)", f"{tflop(flops['total'])} / iteration"))
    rows.append(("peak memory", peak))
    width = max(len(k) for k, _ in rows)
    print(f"StyleTex ISM benchmark ({args.size}-size architectures, random weights)")
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


if __name__ == "__main__":
    main()
