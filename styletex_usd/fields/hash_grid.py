"""The paper's texture field: a multi-resolution hash grid (Instant-NGP) and a small MLP.

Pure PyTorch, so it always runs (slowly on a CPU; the UV pyramid is the CPU-fast field). Level l has
resolution floor(base * scale^l); its corner (x, y, z) indexes a table of ``2^log2_table_size``
feature vectors by the standard spatial hash ``(x*1) ^ (y*2654435761) ^ (z*805459861) mod T``, or
directly (x + y*(R+1) + z*(R+1)^2) on the coarse levels whose grid fits in the table, as
tiny-cuda-nn does. Features are trilinearly interpolated, concatenated over levels and decoded by an
MLP (one hidden layer, ReLU, sigmoid output).

When ``backend = "auto"`` and ``tinycudann`` is importable with CUDA available, tiny-cuda-nn's fused
encoding is used instead (same hyper-parameters); that path is optional and untested on CPU-only
machines.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .base import TextureField
from .registry import FIELDS

PRIMES = (1, 2654435761, 805459861)


@dataclass(frozen=True)
class HashGridConfig:
    levels: int = 16
    features_per_level: int = 2
    log2_table_size: int = 19
    base_resolution: int = 16
    per_level_scale: float = 1.4473
    hidden_width: int = 64
    hidden_layers: int = 1
    init_range: float = 1e-4  # table entries start uniform in [-r, r], as in Instant-NGP
    backend: str = "torch"  # "torch" or "auto" (tiny-cuda-nn when importable and on CUDA)

    def __post_init__(self) -> None:
        if self.levels < 1 or self.features_per_level < 1 or not 4 <= self.log2_table_size <= 24:
            raise ValueError("need levels >= 1, features_per_level >= 1, 4 <= log2_table_size <= 24")
        if self.backend not in ("torch", "auto"):
            raise ValueError(f"backend '{self.backend}' must be 'torch' or 'auto'")

    def level_resolutions(self) -> list[int]:
        return [int(self.base_resolution * self.per_level_scale**level) for level in range(self.levels)]


def level_indices(corner: torch.Tensor, resolution: int, table_size: int) -> torch.Tensor:
    """(..., 3) int64 grid corners of one level -> (...,) table rows."""
    side = resolution + 1
    if side**3 <= table_size:
        return corner[..., 0] + corner[..., 1] * side + corner[..., 2] * side * side
    hashed = (corner[..., 0] * PRIMES[0]) ^ (corner[..., 1] * PRIMES[1]) ^ (corner[..., 2] * PRIMES[2])
    return hashed & (table_size - 1)


class HashGridEncoding(nn.Module):
    def __init__(self, config: HashGridConfig, gen: torch.Generator):
        super().__init__()
        self.config = config
        self.table_size = 2**config.log2_table_size
        self.resolutions = config.level_resolutions()
        tables = []
        for res in self.resolutions:
            rows = min(self.table_size, (res + 1) ** 3)
            init = (torch.rand((rows, config.features_per_level), generator=gen) * 2 - 1) * config.init_range
            tables.append(nn.Parameter(init))
        self.tables = nn.ParameterList(tables)
        # Offsets of the 8 cube corners, (8, 3).
        self.register_buffer(
            "corner_offsets",
            torch.tensor([[(c >> 0) & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)], dtype=torch.int64),
            persistent=False,
        )

    @property
    def output_dim(self) -> int:
        return self.config.levels * self.config.features_per_level

    def forward(self, unit: torch.Tensor) -> torch.Tensor:
        """unit: (N, 3) in [0, 1] -> (N, levels * features)."""
        outs = []
        for table, res in zip(self.tables, self.resolutions, strict=True):
            scaled = unit * res
            base = torch.floor(scaled).clamp(0, res - 1)
            frac = scaled - base  # in [0, 1]; exactly 1 on the upper boundary
            base = base.long()
            corners = base[:, None, :] + self.corner_offsets[None]  # (N, 8, 3)
            rows = level_indices(corners, res, self.table_size)
            bits = self.corner_offsets.to(frac.dtype)  # (8, 3)
            weights = torch.where(bits[None] > 0, frac[:, None, :], 1.0 - frac[:, None, :]).prod(-1)
            feats = table[rows]  # (N, 8, F)
            outs.append((feats * weights[..., None]).sum(1))
        return torch.cat(outs, dim=-1)


def _seeded_linear(fan_in: int, fan_out: int, gen: torch.Generator) -> nn.Linear:
    """nn.Linear initialised from ``gen`` (PyTorch's default init reads the global RNG)."""
    layer = nn.Linear(fan_in, fan_out)
    bound = 1.0 / fan_in**0.5
    with torch.no_grad():
        layer.weight.copy_((torch.rand(layer.weight.shape, generator=gen) * 2 - 1) * bound)
        layer.bias.copy_((torch.rand(layer.bias.shape, generator=gen) * 2 - 1) * bound)
    return layer


@FIELDS.register("hash_grid")
class HashGridField(TextureField):
    config_class = HashGridConfig
    needs_uv = False

    def __init__(self, config: HashGridConfig | None = None, *, seed: int = 0):
        super().__init__()
        self.config = config or HashGridConfig()
        gen = torch.Generator().manual_seed(int(seed))
        self.tcnn_encoding = None
        if self.config.backend == "auto" and _tcnn_usable():
            import tinycudann as tcnn  # optional; untested here (no CUDA)

            self.tcnn_encoding = tcnn.Encoding(
                3,
                {
                    "otype": "HashGrid",
                    "n_levels": self.config.levels,
                    "n_features_per_level": self.config.features_per_level,
                    "log2_hashmap_size": self.config.log2_table_size,
                    "base_resolution": self.config.base_resolution,
                    "per_level_scale": self.config.per_level_scale,
                },
                seed=int(seed) & 0xFFFFFFFF,
            )
            self.encoding = None
            width_in = self.tcnn_encoding.n_output_dims
        else:
            self.encoding = HashGridEncoding(self.config, gen)
            width_in = self.encoding.output_dim
        layers: list[nn.Module] = []
        for _ in range(self.config.hidden_layers):
            layers += [_seeded_linear(width_in, self.config.hidden_width, gen), nn.ReLU()]
            width_in = self.config.hidden_width
        layers.append(_seeded_linear(width_in, 3, gen))
        self.mlp = nn.Sequential(*layers)

    def set_base_color(self, rgb: torch.Tensor) -> None:
        """Make the output bias the logit of ``rgb``: at init (tiny table entries) the whole surface
        is then the style's dominant color, and so are surfaces no view sees."""
        with torch.no_grad():
            rgb = torch.as_tensor(rgb, dtype=torch.float32).clamp(0.02, 0.98)
            last = self.mlp[-1]
            last.bias.copy_(torch.log(rgb / (1 - rgb)).to(last.bias))

    @property
    def runs_on_cpu(self) -> bool:
        return self.tcnn_encoding is None  # tiny-cuda-nn's encoding has no CPU implementation

    def forward(self, positions: torch.Tensor, uv: torch.Tensor | None = None) -> torch.Tensor:
        unit = ((positions + 1.0) * 0.5).clamp(0.0, 1.0)
        if self.tcnn_encoding is not None:
            feats = self.tcnn_encoding(unit).float()
        else:
            feats = self.encoding(unit.to(self.mlp[0].weight.dtype))
        return torch.sigmoid(self.mlp(feats))


def _tcnn_usable() -> bool:
    try:
        import tinycudann  # noqa: F401 - imported only to see whether it loads
    except Exception:  # noqa: BLE001 - a broken tiny-cuda-nn build (any import error) means the PyTorch backend
        return False
    return torch.cuda.is_available()
