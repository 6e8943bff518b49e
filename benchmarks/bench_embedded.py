"""Micro-benchmark: seconds per optimisation step of the texture fields and the embedded loss.

Prints one table: for each (field, render resolution) the time of render + loss + backward + Adam on
an analytic sphere view, split into field (render+backward through the field only) and loss. Wall
time and process CPU time are both shown, because the machine may be shared (CPU time / wall time
shows how many cores the step really got).

    python benchmarks/bench_embedded.py [--steps 10] [--threads 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _analytic_views import sphere_views
from _procedural_styles import as_reference, ink_strokes

from styletex_usd.config import load_preset
from styletex_usd.fields.registry import build_field
from styletex_usd.guidance.base import ObjectPrompts
from styletex_usd.guidance.registry import build_guidance
from styletex_usd.render import ViewBank, render_views


def timed(fn, steps):
    fn()  # warm-up
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - w0) / steps, (time.process_time() - c0) / steps


def bench(preset: str, field_type: str, field_options: dict, steps: int):
    cfg = load_preset(preset)
    guidance = build_guidance(cfg, models_dir=None, device="cpu", cache_dir=None)
    mesh, gbs = sphere_views(count=4, resolution=guidance.render_resolution)
    feature = guidance.encode_style(as_reference(ink_strokes(512)))
    guidance.start_object(ObjectPrompts("sphere", "sphere", ""), feature, seed=0)
    field = build_field(field_type, field_options, seed=0)
    bank = ViewBank.from_gbuffers(gbs, mesh)
    opt = torch.optim.Adam(field.parameters(), lr=cfg.optimize.lr, eps=1e-15)
    batch = list(range(cfg.render.batch))

    def field_only():
        views = render_views(field, bank, batch, 1.0)
        opt.zero_grad()
        views.rgb.mean().backward()
        opt.step()

    fixed = render_views(field, bank, batch, 1.0)
    rgb = fixed.rgb.detach().requires_grad_(True)

    def loss_only():
        fixed.rgb = rgb
        guidance.step(fixed, 0, 1).loss.backward()

    def full():
        views = render_views(field, bank, batch, 1.0)
        opt.zero_grad()
        guidance.step(views, 0, 1).loss.backward()
        opt.step()

    return (
        guidance.render_resolution,
        int(bank.offsets[1]),
        timed(field_only, steps),
        timed(loss_only, steps),
        timed(full, steps),
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for preset in ("preview", "default"):
        cfg = load_preset(preset)
        cases = [(cfg.field_type, cfg.field_options)]
        if preset == "preview":
            cases.append(("hash_grid", {}))
        for ftype, fopts in cases:
            res, fg, field_s, loss_s, step_s = bench(preset, ftype, fopts, args.steps)
            rows.append((preset, ftype, res, fg, field_s, loss_s, step_s))
    print(f"threads={args.threads} steps={args.steps}  (wall s / cpu s per step)")
    print(f"{'preset':8} {'field':11} {'view':>5} {'fg px':>6} {'field':>13} {'loss':>13} {'step':>13}")
    for preset, ftype, res, fg, field_s, loss_s, step_s in rows:
        print(f"{preset:8} {ftype:11} {res:5d} {fg:6d} {_cell(field_s):>13} {_cell(loss_s):>13} {_cell(step_s):>13}")


def _cell(wall_cpu: tuple[float, float]) -> str:
    return f"{wall_cpu[0]:.3f}/{wall_cpu[1]:.3f}"


if __name__ == "__main__":
    main()
