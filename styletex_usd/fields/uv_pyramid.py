"""A multi-resolution UV-space texture: the CPU-fast field.

The image is ``sigmoid(sum of bilinearly upsampled levels)`` with levels of 8^2, 16^2, ... up to
``max_resolution``. Coarse levels move large areas at once, so a few dozen Adam steps already set
the palette's layout, while the fine levels carry strokes; a plain pixel grid optimised by the same
loss came out noisy and blocky.

Sampling follows USD st: st (0, 0) is the bottom-left of the image, and arrays keep row 0 at the top,
so a ``grid_sample`` grid is x = 2s - 1, y = 1 - 2t (align_corners=False, border clamping; st outside
[0, 1] is wrapped first, like the baked texture's "repeat" wrap mode).
Sampling every level at a point equals sampling the upsampled sum there (bilinear upsampling with
align_corners=False samples exactly the same source coordinates), so ``texture(R)`` and ``forward``
agree at texel centres; a test pins that.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .base import TextureField
from .registry import FIELDS


@dataclass(frozen=True)
class UVPyramidConfig:
    base_resolution: int = 8
    max_resolution: int = 512
    # Std of the seeded initial noise per level (logit units). A little noise breaks the symmetry a
    # distribution loss cannot break on a perfectly flat image (all patches would move alike).
    init_noise: float = 0.05
    init_color: tuple[float, float, float] = (0.5, 0.5, 0.5)  # color of the field at init
    # "bilinear" is fast; "bicubic" hides the faint level grid a bilinear pyramid can show.
    interpolation: str = "bilinear"
    # Learning-rate factor per level, finer levels by this much less than the next coarser one.
    # Adam moves every parameter by about lr whatever its gradient's size, so without it the many
    # fine texels (each seen by few pixels, with noisy gradients) turn into speckle.
    fine_lr_decay: float = 1.0
    # Optional coarse 3-D levels (a dense multi-resolution voxel pyramid over the bounding sphere,
    # 4^3 ... volume_max_resolution^3, queried by position) added to the UV levels' logits. UV
    # charts are cut apart by seams; large color masses laid out in 3-D continue across them, and
    # only the fine UV detail can still break at a seam. 0 = off (a pure UV field). With it on,
    # texture() returns None and the baker samples the field at surface points instead.
    volume_max_resolution: int = 0
    # Parameters are stored in an opponent color basis (grey axis + two chroma axes) and the chroma
    # axes are scaled by this factor. Adam moves every coordinate by about lr whatever its gradient,
    # which in RGB turns small, noisy per-channel gradients into hue speckle; here a step moves
    # luminance freely and hue only by chroma_scale of it. 1.0 = a plain rotation of RGB.
    chroma_scale: float = 1.0
    # Levels finer than this carry luminance only (one channel, on the grey axis), like a JPEG's
    # chroma subsampling: hue is laid out at up to this resolution, brush grain is tonal. Fine
    # levels are where noisy gradients live, and there they can then no longer invent hues.
    # 0 = every level carries full color.
    chroma_max_resolution: int = 0

    def __post_init__(self) -> None:
        if self.base_resolution < 1 or self.max_resolution < self.base_resolution:
            raise ValueError("need 1 <= base_resolution <= max_resolution")
        if self.interpolation not in ("bilinear", "bicubic"):
            raise ValueError(f"interpolation '{self.interpolation}' must be 'bilinear' or 'bicubic'")
        if not 0.0 < self.chroma_scale <= 1.0:
            raise ValueError("chroma_scale must be in (0, 1]")
        if self.volume_max_resolution < 0:
            raise ValueError("volume_max_resolution must be >= 0 (0 = off)")
        if not 0.0 < self.fine_lr_decay <= 1.0:
            raise ValueError("fine_lr_decay must be in (0, 1]")
        if len(self.init_color) != 3 or not all(0.0 < c < 1.0 for c in self.init_color):
            raise ValueError("init_color must be three values strictly between 0 and 1")

    def volume_resolutions(self) -> list[int]:
        sizes, r = [], 4
        while r <= self.volume_max_resolution:
            sizes.append(r)
            r *= 2
        return sizes

    def level_resolutions(self) -> list[int]:
        sizes, r = [], self.base_resolution
        while r < self.max_resolution:
            sizes.append(r)
            r *= 2
        sizes.append(self.max_resolution)
        return sizes


# Orthonormal opponent color basis, columns: grey (luminance), red-green, yellow-blue.
OPPONENT = torch.tensor(
    [
        [1 / 3**0.5, 1 / 2**0.5, 1 / 6**0.5],
        [1 / 3**0.5, -1 / 2**0.5, 1 / 6**0.5],
        [1 / 3**0.5, 0.0, -2 / 6**0.5],
    ]
)


@FIELDS.register("uv_pyramid")
class UVPyramidField(TextureField):
    config_class = UVPyramidConfig
    needs_uv = True

    def __init__(self, config: UVPyramidConfig | None = None, *, seed: int = 0):
        super().__init__()
        self.config = config or UVPyramidConfig()
        gen = torch.Generator().manual_seed(int(seed))
        sizes = self.config.level_resolutions()
        scale = torch.tensor([1.0, self.config.chroma_scale, self.config.chroma_scale])
        # Plain RGB parameters unless hue is to be damped or subsampled (see chroma_scale).
        plain = self.config.chroma_scale == 1.0 and self.config.chroma_max_resolution == 0
        self.register_buffer("to_rgb", torch.eye(3) if plain else OPPONENT @ torch.diag(scale), persistent=False)
        color = torch.tensor(self.config.init_color, dtype=torch.float32)
        bias = torch.linalg.solve(self.to_rgb, torch.log(color / (1.0 - color))).view(1, 3, 1, 1)
        grey = (torch.ones(3) if plain else torch.tensor([1.0, 0.0, 0.0])).view(1, 3, 1, 1)
        levels = []
        for i, r in enumerate(sizes):
            # Grey noise (luminance only): it breaks symmetry without seeding off-palette hues.
            level = torch.randn((1, 1, r, r), generator=gen) * self.config.init_noise
            if not self.luminance_only(r):
                level = level * grey
            if i == 0:
                level = level + bias  # the init color lives in the coarsest level
            levels.append(nn.Parameter(level))
        self.levels = nn.ParameterList(levels)
        self.volumes = nn.ParameterList(
            [
                nn.Parameter(torch.randn((1, 1, r, r, r), generator=gen) * grey[..., None] * self.config.init_noise)
                for r in self.config.volume_resolutions()
            ]
        )
        self.needs_positions = len(self.volumes) > 0

    def set_base_color(self, rgb: torch.Tensor) -> None:
        """Shift the coarsest level so the field's mean color becomes ``rgb`` (3,) in (0, 1):
        surfaces no view sees then end up in the style's dominant color, not the init grey."""
        with torch.no_grad():
            rgb = torch.as_tensor(rgb, dtype=torch.float32).clamp(0.02, 0.98).to(self.levels[0].device)
            target = torch.linalg.solve(self.to_rgb, torch.log(rgb / (1 - rgb)))
            current = torch.linalg.solve(self.to_rgb, torch.log(self.texture_mean() / (1 - self.texture_mean())))
            coarse = self.levels[0]
            coarse += (target - current).view(1, 3, 1, 1)[:, : coarse.shape[1]]

    def texture_mean(self) -> torch.Tensor:
        uv = (torch.rand((4096, 2), generator=torch.Generator().manual_seed(0))).to(self.levels[0].device)
        pos = torch.zeros((4096, 3), device=uv.device)
        with torch.no_grad():
            rgb = self.forward(pos, uv).mean(0)
        return rgb.clamp(0.02, 0.98)

    def luminance_only(self, resolution: int) -> bool:
        return 0 < self.config.chroma_max_resolution < resolution

    def param_groups(self, lr: float) -> list[dict]:
        """Adam parameter groups: level i (coarsest first) gets lr * decay^i."""
        groups = [{"params": [level], "lr": lr * self.config.fine_lr_decay**i} for i, level in enumerate(self.levels)]
        return groups + [{"params": [v], "lr": lr} for v in self.volumes]

    @staticmethod
    def st_to_grid(uv: torch.Tensor) -> torch.Tensor:
        return torch.stack([uv[..., 0] * 2.0 - 1.0, 1.0 - uv[..., 1] * 2.0], dim=-1)

    def logits_at(self, uv: torch.Tensor) -> torch.Tensor:
        """(N, 2) st -> (N, 3) pre-sigmoid sums of every level."""
        uv = uv.to(self.levels[0].dtype)
        # The output layer authors wrap "repeat": st outside [0, 1] reads the tiled image, as here.
        uv = torch.where((uv < 0) | (uv > 1), uv - torch.floor(uv), uv)
        grid = self.st_to_grid(uv).view(1, 1, -1, 2)
        total = None
        for level in self.levels:
            sample = F.grid_sample(
                level, grid, mode=self.config.interpolation, padding_mode="border", align_corners=False
            )
            if sample.shape[1] == 1:  # a luminance-only level: its value is on the grey axis
                sample = F.pad(sample, (0, 0, 0, 0, 0, 2))
            total = sample if total is None else total + sample
        return total.view(3, -1).t() @ self.to_rgb.t()

    def volume_logits_at(self, positions: torch.Tensor) -> torch.Tensor:
        """(N, 3) positions in [-1, 1] -> (N, 3) summed logits of the 3-D levels."""
        grid = positions.to(self.levels[0].dtype).view(1, 1, 1, -1, 3)  # x -> W, y -> H, z -> D
        total = None
        for volume in self.volumes:
            sample = F.grid_sample(volume, grid, mode="bilinear", padding_mode="border", align_corners=False)
            total = sample if total is None else total + sample
        return total.view(3, -1).t() @ self.to_rgb.t()

    def forward(self, positions: torch.Tensor | None, uv: torch.Tensor | None) -> torch.Tensor:
        if uv is None:
            raise ValueError("UVPyramidField needs uv (USD st) for every sample")
        logits = self.logits_at(uv)
        if self.needs_positions:
            if positions is None:
                raise ValueError("UVPyramidField with volume levels needs positions for every sample")
            logits = logits + self.volume_logits_at(positions)
        return torch.sigmoid(logits)

    def texture(self, resolution: int) -> torch.Tensor | None:
        """(R, R, 3) image, row 0 = top (t = 1): the field sampled at the R x R texel centres.
        None with volume levels (the color then depends on the surface point, not only on st)."""
        if self.needs_positions:
            return None
        centres = (torch.arange(resolution, dtype=torch.float32) + 0.5) / resolution
        t, s = torch.meshgrid(1.0 - centres, centres, indexing="ij")  # row 0 -> t near 1
        uv = torch.stack([s, t], dim=-1).reshape(-1, 2).to(self.levels[0].device)
        with torch.no_grad():
            rgb = self.forward(None, uv)  # type: ignore[arg-type]
        return rgb.reshape(resolution, resolution, 3)
