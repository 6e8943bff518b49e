"""Rendering views of a texture field from G-buffers that were ray-cast once.

Geometry is fixed during optimisation, so a ``ViewBank`` keeps, for every view, only its foreground
pixels (normalised positions, uvs, flat pixel indices) as torch tensors, plus the per-view mask,
depth and camera-space normals. Rendering a batch of views queries the field once, at those
foreground pixels only, and scatters the colors into background-colored images; the scatter is
differentiable, so gradients flow from the images back into the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from .datatypes import MeshData
from .fields.base import TextureField
from .geometry.gbuffer import GBuffer
from .guidance.base import RenderedViews


def normalized_positions(points: np.ndarray, mesh: MeshData) -> np.ndarray:
    """World positions -> [-1, 1] of the object's bounding sphere, exactly as the baker does it."""
    from .bake import normalize_positions  # one definition shared with the baker

    return np.asarray(normalize_positions(mesh, points), dtype=np.float32)


@dataclass
class ViewBank:
    """Every view's foreground samples, concatenated; view i owns rows offsets[i]:offsets[i+1]."""

    positions: torch.Tensor  # (N, 3) float32 in [-1, 1]
    uv: torch.Tensor | None  # (N, 2) float32 USD st, or None when the mesh has no UVs
    pixel: torch.Tensor  # (N,) int64 flat index row * W + col inside its view
    offsets: list[int]  # (V + 1,) row offsets into the concatenated samples
    mask: torch.Tensor  # (V, 1, H, W) float {0, 1}
    depth: torch.Tensor  # (V, 1, H, W)
    normal_view: torch.Tensor  # (V, 3, H, W)

    @property
    def count(self) -> int:
        return len(self.offsets) - 1

    @property
    def resolution(self) -> tuple[int, int]:
        return int(self.mask.shape[2]), int(self.mask.shape[3])

    @classmethod
    def from_gbuffers(cls, gbuffers: Sequence[GBuffer], mesh: MeshData) -> ViewBank:
        if not gbuffers:
            raise ValueError(f"<{mesh.prim_path}>: no views to render (zero G-buffers)")
        h, w = gbuffers[0].resolution
        positions, uvs, pixels, offsets = [], [], [], [0]
        has_uv = all(g.uv is not None for g in gbuffers)
        for g in gbuffers:
            if g.resolution != (h, w):
                raise ValueError(f"<{mesh.prim_path}>: views differ in resolution")
            flat = np.flatnonzero(g.mask.reshape(-1))
            positions.append(normalized_positions(g.position.reshape(-1, 3)[flat].astype(np.float64), mesh))
            if has_uv:
                uvs.append(g.uv.reshape(-1, 2)[flat].astype(np.float32))
            pixels.append(flat.astype(np.int64))
            offsets.append(offsets[-1] + flat.size)
        return cls(
            positions=torch.from_numpy(np.concatenate(positions)),
            uv=torch.from_numpy(np.concatenate(uvs)) if has_uv else None,
            pixel=torch.from_numpy(np.concatenate(pixels)),
            offsets=offsets,
            mask=torch.from_numpy(np.stack([g.mask for g in gbuffers]).astype(np.float32))[:, None],
            depth=torch.from_numpy(np.stack([g.depth for g in gbuffers]).astype(np.float32))[:, None],
            normal_view=torch.from_numpy(np.stack([g.normal_view for g in gbuffers]).astype(np.float32))
            .permute(0, 3, 1, 2)
            .contiguous(),
        )

    def to(self, device: torch.device | str) -> ViewBank:
        return ViewBank(
            positions=self.positions.to(device),
            uv=None if self.uv is None else self.uv.to(device),
            pixel=self.pixel.to(device),
            offsets=list(self.offsets),
            mask=self.mask.to(device),
            depth=self.depth.to(device),
            normal_view=self.normal_view.to(device),
        )


def render_views(
    field: TextureField, bank: ViewBank, indices: Sequence[int], background: float | Sequence[float] = 1.0
) -> RenderedViews:
    """Render views ``indices`` of ``bank``: (B, 3, H, W) colors over ``background``."""
    indices = [int(i) for i in indices]
    h, w = bank.resolution
    device = bank.positions.device
    rows = torch.cat([torch.arange(bank.offsets[i], bank.offsets[i + 1], device=device) for i in indices])
    if field.needs_uv and bank.uv is None:
        raise ValueError("this texture field needs UVs but the views were cast without them")
    colors = field(bank.positions[rows], None if bank.uv is None else bank.uv[rows])  # (n, 3)
    # Target slot of each sample in the flat (B*H*W) image.
    view_of_row = torch.cat(
        [
            torch.full((bank.offsets[i + 1] - bank.offsets[i],), b, dtype=torch.int64, device=device)
            for b, i in enumerate(indices)
        ]
    )
    slot = view_of_row * (h * w) + bank.pixel[rows]
    bg = torch.as_tensor(background, dtype=colors.dtype, device=device).reshape(-1)
    flat = bg.expand(3).repeat(len(indices) * h * w, 1)  # (B*H*W, 3) background
    flat = flat.index_put((slot,), colors)  # out-of-place: differentiable w.r.t. colors
    rgb = flat.view(len(indices), h, w, 3).permute(0, 3, 1, 2)
    idx = torch.tensor(indices, device=device)
    return RenderedViews(rgb=rgb, mask=bank.mask[idx], depth=bank.depth[idx], normal_view=bank.normal_view[idx])
