"""The optimisation loop: render a few views, ask the guidance for a loss, take an Adam step.

It never touches files. A non-finite loss or gradient skips that update (the field and Adam's state
are unchanged) and is counted in ``nonfinite_steps``, which the run reports: nothing is hidden.
Views are drawn from a seeded generator, so a run is reproducible for a seed; on the CPU the whole
loop is bit-identical between runs (a test checks it).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

from .config import PipelineConfig
from .datatypes import MeshData
from .fields.base import TextureField
from .geometry.gbuffer import GBuffer
from .guidance.base import Guidance
from .render import ViewBank, render_views

StepCallback = Callable[[int, int, dict[str, float]], None]


@dataclass
class OptimizeStats:
    steps: int
    nonfinite_steps: int
    final_loss: float  # the last finite loss (nan when no step was finite)
    seconds: float


class ViewSchedule:
    """Seeded epochs of shuffled views: every view is used equally often, in a random order."""

    def __init__(self, count: int, batch: int, gen: torch.Generator):
        self.count, self.batch, self.gen = count, min(batch, count), gen
        self.queue: list[int] = []

    def next(self) -> list[int]:
        while len(self.queue) < self.batch:
            self.queue += torch.randperm(self.count, generator=self.gen).tolist()
        picked, self.queue = self.queue[: self.batch], self.queue[self.batch :]
        return picked


def optimize(
    field: TextureField,
    guidance: Guidance,
    gbuffers: Sequence[GBuffer],
    mesh: MeshData,
    config: PipelineConfig,
    *,
    seed: int,
    on_step: StepCallback | None = None,
) -> OptimizeStats:
    started = time.perf_counter()
    device = guidance.device
    field.to(device)
    base = guidance.base_color()  # the style's dominant color, for surfaces no view sees
    if base is not None:
        field.set_base_color(base)
    bank = ViewBank.from_gbuffers(gbuffers, mesh).to(device)
    total = int(config.optimize.iterations)
    params = [p for p in field.parameters() if p.requires_grad]
    # Per-part learning rates where the field asks for them (the UV pyramid damps its fine levels).
    opt = torch.optim.Adam(
        field.param_groups(config.optimize.lr),
        lr=config.optimize.lr,
        betas=tuple(config.optimize.betas),
        eps=config.optimize.eps,
    )
    schedule = ViewSchedule(bank.count, config.render.batch, torch.Generator().manual_seed(int(seed)))
    field.train()
    # Saturated colors (sigmoid of a very negative logit) drag denormal floats through the loss and
    # its backward pass, which made one example object's steps 10x slower on a CPU. Flushing them
    # to zero changes nothing visible; the default (off) is restored afterwards.
    flushing = torch.set_flush_denormal(True)
    try:
        nonfinite, final_loss = _run_steps(field, guidance, bank, schedule, opt, params, config, total, on_step)
    finally:
        if flushing:
            torch.set_flush_denormal(False)
    field.eval()
    if device.type != "cpu" and field.runs_on_cpu:
        field.to("cpu")  # the baker samples on the CPU
    return OptimizeStats(
        steps=total, nonfinite_steps=nonfinite, final_loss=final_loss, seconds=time.perf_counter() - started
    )


def _run_steps(field, guidance, bank, schedule, opt, params, config, total, on_step) -> tuple[int, float]:
    nonfinite, final_loss = 0, math.nan
    for step in range(total):
        views = render_views(field, bank, schedule.next(), config.render.background)
        result = guidance.step(views, step, total)
        loss = result.loss
        opt.zero_grad(set_to_none=True)
        finite = bool(torch.isfinite(loss.detach()).all())
        if finite:
            loss.backward()
            finite = all(bool(torch.isfinite(p.grad).all()) for p in params if p.grad is not None)
        if finite:
            opt.step()
            final_loss = float(loss.detach())
        else:
            nonfinite += 1
            opt.zero_grad(set_to_none=True)  # the bad gradient never reaches the field
        if on_step is not None:
            stats = {"loss": float(loss.detach()) if finite else math.nan, "nonfinite": float(nonfinite)}
            stats.update(result.stats)
            on_step(step + 1, total, stats)
    return nonfinite, final_loss
