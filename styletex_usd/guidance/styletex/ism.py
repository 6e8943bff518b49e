"""Interval Score Matching (LucidDreamer, Liang et al. 2024) with StyleTex's style and negative-content
terms (paper Sec. 3.1-3.2, Eq. 6-8): the schedule and the update as pure functions.

Nothing here knows about diffusers: every noise prediction goes through a ``predict(x, t, conds)``
callable, so tests drive the maths with a deterministic toy predictor and the guidance class binds it
to the UNet + ControlNets. ``conds`` names the conditions to evaluate in ONE call:

- ``"invert"``: the DDIM-inversion model (empty prompt, style off, no ControlNet);
- ``"uncond"``: empty prompt, style off (with ControlNet);
- ``"y"`` / ``"y_ref"``: the object prompt / the style image's content prompt, style off;
- ``"style"``: the object prompt with the ODCR style tokens injected.

``predict`` returns a tensor shaped ``(len(conds), *x.shape)``.

Timesteps are integers in [0, num_train_timesteps); ``alphas_cumprod`` is the scheduler's table
(DDIM, 1000 steps for SD1.5). Where each default comes from is said beside it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import torch

from ...errors import UsageError

Predict = Callable[[torch.Tensor, int, Sequence[str]], torch.Tensor]

CONDITIONS = ("uncond", "y", "y_ref", "style")
TARGETS = ("lucid", "release")


@dataclass(frozen=True)
class IsmConfig:
    """The ISM numbers, read from ``[guidance.styletex.ism]`` of the preset.

    Defaults: the StyleTex release (XZYW7/StyleTex ``configs/styletex.yaml`` and
    ``style_guidance.py``), which keeps LucidDreamer's own defaults except delta_t (LucidDreamer
    anneals 100 -> 80; the release 100 -> 50) and the grad scale (LucidDreamer's lambda 0.1 is kept).
    """

    warmup_steps: int = 1500  # warm_up_rate = 1 - min(step / 1500, 1)   (release)
    t_min: int = 20  # min_step_percent 0.02 of 1000   (LucidDreamer / release)
    t_max: int = 500  # max_step_percent 0.5 of 1000 once warm-up is over   (LucidDreamer / release)
    t_max_warmup: int = 480  # + 480 * warm_up_rate: 980 (= 0.98) at the start   (LucidDreamer / release)
    delta_t: int = 50  # the interval t - s after warm-up   (release; LucidDreamer 80)
    delta_t_start: int = 100  # the interval at the start, annealed to delta_t   (release, LucidDreamer)
    inversion_jump: int = 200  # xs_delta_t: DDIM jumps of 200 timesteps   (LucidDreamer / release)
    inversion_max_jumps: int = 5  # xs_inv_steps   (LucidDreamer / release)
    lambda_cfg: float = 7.5  # paper, Appendix "Training Details"
    lambda_style: float = 7.5  # paper, Appendix "Training Details"
    grad_scale: float = 0.1  # release grad_scale; LucidDreamer's lambda 0.1
    # "lucid": eps(x_s, s), LucidDreamer's target and the method's (docs/method.md, "The update").
    # "release": the score at the start of the last x0 -> x_s inversion jump, as the StyleTex release
    # does (offered for parity only).
    target: str = "lucid"
    # LucidDreamer starts the inversion at timestep 0 from q(x_0 | x0), i.e. with sqrt(1 - abar_0)
    # (about 0.03) of seeded noise; the release does the same. False starts from x0 exactly.
    start_noise: bool = True

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise UsageError(f"[guidance.styletex.ism] target = {self.target!r}: use one of {', '.join(TARGETS)}.")
        if not 0 <= self.t_min < self.t_max:
            raise UsageError("[guidance.styletex.ism] needs 0 <= t_min < t_max.")
        if self.t_max + self.t_max_warmup > 1000:
            raise UsageError("[guidance.styletex.ism] t_max + t_max_warmup must be at most 1000.")
        if self.inversion_jump < 1 or self.inversion_max_jumps < 1:
            raise UsageError("[guidance.styletex.ism] inversion_jump and inversion_max_jumps must be >= 1.")
        if self.delta_t < 0 or self.delta_t_start < self.delta_t:
            raise UsageError("[guidance.styletex.ism] needs 0 <= delta_t <= delta_t_start.")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IsmConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise UsageError(
                f"[guidance.styletex.ism] unknown key {unknown[0]!r}: use one of {', '.join(sorted(known))}."
            )
        return cls(**data)


@dataclass(frozen=True)
class Timesteps:
    t: int
    s: int
    delta_t: int
    warm_up_rate: float


def warm_up_rate(step: int, cfg: IsmConfig) -> float:
    return 1.0 - min(step / cfg.warmup_steps, 1.0) if cfg.warmup_steps > 0 else 0.0


def schedule(step: int, cfg: IsmConfig, generator: torch.Generator) -> Timesteps:
    """The release's schedule: delta_T = 50 + ceil(w * (100 - 50)), t ~ randint(20, 500 + 480 w)
    (high bound exclusive, as ``torch.randint``; LucidDreamer adds ``int(480 w)``), s = max(t - delta_T, 0)."""
    rate = warm_up_rate(step, cfg)
    delta_t = cfg.delta_t + math.ceil(rate * (cfg.delta_t_start - cfg.delta_t))
    high = cfg.t_max + int(cfg.t_max_warmup * rate)
    t = int(torch.randint(cfg.t_min, high, (1,), generator=generator).item())
    return Timesteps(t=t, s=max(t - delta_t, 0), delta_t=delta_t, warm_up_rate=rate)


def ddim_step(
    x: torch.Tensor, eps: torch.Tensor, t_from: int, t_to: int, alphas_cumprod: torch.Tensor
) -> torch.Tensor:
    """One deterministic (eta = 0) DDIM step from ``t_from`` to ``t_to`` (either direction): predict
    x0 from (x, eps), then re-noise it to ``t_to`` with the same eps (DDIM paper, Eq. 12)."""
    a_from = alphas_cumprod[t_from].to(x.dtype)
    a_to = alphas_cumprod[t_to].to(x.dtype)
    x0_pred = (x - (1 - a_from).sqrt() * eps) / a_from.sqrt()
    return a_to.sqrt() * x0_pred + (1 - a_to).sqrt() * eps


@dataclass
class Inversion:
    x: torch.Tensor  # the latent at the end timestep
    scores: list[tuple[int, torch.Tensor]] = field(default_factory=list)  # (timestep, eps) at each jump's start


def ddim_invert(
    x: torch.Tensor,
    t_from: int,
    t_to: int,
    predict: Predict,
    alphas_cumprod: torch.Tensor,
    *,
    jump: int,
    max_jumps: int,
) -> Inversion:
    """DDIM inversion from ``t_from`` up to ``t_to`` in jumps of ``jump`` timesteps (the last one
    shorter), at most ``max_jumps`` of them; the model is ``predict(., ., ("invert",))``."""
    scores: list[tuple[int, torch.Tensor]] = []
    current = t_from
    for _ in range(max_jumps):
        if current >= t_to:
            break
        nxt = min(current + jump, t_to)
        eps = predict(x, current, ("invert",))[0]
        scores.append((current, eps))
        x = ddim_step(x, eps, current, nxt, alphas_cumprod)
        current = nxt
    return Inversion(x=x, scores=scores)


def ism_weight(t: int, alphas_cumprod: torch.Tensor) -> float:
    """w(t) = sqrt((1 - abar_t) / abar_t) (LucidDreamer; the release uses the same)."""
    a = float(alphas_cumprod[t])
    return math.sqrt((1.0 - a) / a)


def ism_delta(
    eps_uncond: torch.Tensor,
    eps_y: torch.Tensor,
    eps_yref: torch.Tensor,
    eps_style: torch.Tensor,
    target: torch.Tensor,
    *,
    lambda_cfg: float,
    lambda_style: float,
) -> torch.Tensor:
    """The update direction of docs/method.md, "The update" (paper Eq. 7-8):

        delta = (eps(x_t; t) - target) + lambda_cfg (eps(x_t; t, y) - eps(x_t; t, y_ref))
                + lambda_style (eps_style(x_t; t, y, f_s) - eps(x_t; t))

    The release writes it as ``eps_hat = e_neg + 7.5 (e_txt - e_ref); grad = w (eps_hat - target +
    7.5 (e_sty - e_neg))``: expanded, that is the same sum term by term (e_neg = the unconditional
    prediction). Where the two differ is in how the predictions are made, not in this combination:
    the release evaluates y_ref with the IP-Adapter ON and zero image embeddings, whose projected
    tokens are not zero (the projection has a bias and a LayerNorm), so its e_ref carries a small
    constant image-token bias; here y_ref (and uncond, y) are evaluated with the style mask at 0,
    i.e. exactly no IP contribution, as the equation says.
    """
    return (eps_uncond - target) + lambda_cfg * (eps_y - eps_yref) + lambda_style * (eps_style - eps_uncond)


@dataclass
class IsmUpdate:
    grad: torch.Tensor  # grad_scale * w(t) * delta, shaped like x0 (not detached from nothing: no graph)
    delta: torch.Tensor
    weight: float
    x_s: torch.Tensor
    x_t: torch.Tensor
    target: torch.Tensor
    eps: dict[str, torch.Tensor]  # the four predictions at x_t, by condition name
    timesteps: Timesteps


@torch.no_grad()
def ism_update(
    x0: torch.Tensor,
    timesteps: Timesteps,
    predict: Predict,
    alphas_cumprod: torch.Tensor,
    cfg: IsmConfig,
    *,
    noise: torch.Tensor | None = None,
) -> IsmUpdate:
    """One ISM update for latents ``x0`` (B, C, h, w). ``noise`` is the seeded start noise (used
    when ``cfg.start_noise``). No gradient flows here: the caller turns ``grad`` into a loss."""
    x0 = x0.detach()
    t, s = timesteps.t, timesteps.s
    start = x0
    if cfg.start_noise:
        if noise is None:
            raise ValueError("ism_update: start_noise is on but no noise tensor was given")
        a0 = alphas_cumprod[0].to(x0.dtype)
        start = a0.sqrt() * x0 + (1 - a0).sqrt() * noise
    # x0 -> x_s: LucidDreamer starts at max(s - jump * max_jumps, 0), which is 0 for every s the
    # schedule makes (s < 1000 = 200 * 5); kept general for other presets.
    t_start = max(s - cfg.inversion_jump * cfg.inversion_max_jumps, 0)
    to_s = ddim_invert(
        start, t_start, s, predict, alphas_cumprod, jump=cfg.inversion_jump, max_jumps=cfg.inversion_max_jumps
    )
    x_s = to_s.x
    # x_s -> x_t in one step; its score eps(x_s, s) is LucidDreamer's target.
    eps_s = predict(x_s, s, ("invert",))[0]
    x_t = ddim_step(x_s, eps_s, s, t, alphas_cumprod)
    target = to_s.scores[-1][1] if cfg.target == "release" and to_s.scores else eps_s
    preds = predict(x_t, t, CONDITIONS)  # ONE batched call for the four conditions
    eps = dict(zip(CONDITIONS, preds.unbind(0), strict=True))
    delta = ism_delta(
        eps["uncond"],
        eps["y"],
        eps["y_ref"],
        eps["style"],
        target,
        lambda_cfg=cfg.lambda_cfg,
        lambda_style=cfg.lambda_style,
    )
    weight = ism_weight(t, alphas_cumprod)
    grad = cfg.grad_scale * weight * delta
    return IsmUpdate(
        grad=grad, delta=delta, weight=weight, x_s=x_s, x_t=x_t, target=target, eps=eps, timesteps=timesteps
    )


def ism_loss(x0: torch.Tensor, grad: torch.Tensor) -> torch.Tensor:
    """0.5 * ||x0 - sg(x0 - grad)||^2 summed, over the batch: d loss / d x0 = grad / B, so autograd
    carries the ISM gradient through the VAE encoder and the renderer into the field."""
    target = (x0 - grad.to(x0.dtype)).detach()
    return 0.5 * ((x0 - target) ** 2).sum() / x0.shape[0]
