"""Multi-scale patch statistics and the sliced Wasserstein distance between patch sets.

The building blocks of the embedded guidance, free of any model weights:
- a blurred image pyramid (5-tap binomial blur, then 2x average pooling) and its mask pyramid; with
  a mask the blur only averages foreground pixels, so the background never leaks in;
- patches gathered at sampled centres (k x k, optionally dilated so a few taps see long strokes);
- the sliced Wasserstein distance: project both sets on random unit directions, sort, compare
  quantiles. It matches whole distributions (palette proportions included) and never pairs a
  rendered patch with a particular style patch, so the style image cannot be pasted.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

_BINOMIAL = (1.0 / 16, 4.0 / 16, 6.0 / 16, 4.0 / 16, 1.0 / 16)


def _blur_axis(x: torch.Tensor, dim: int) -> torch.Tensor:
    """5-tap binomial along ``dim`` with replicate edges, as five shifted slices (on a CPU this is
    several times faster than a grouped 5x5 convolution of a small image)."""
    n = x.shape[dim]
    first, last = x.narrow(dim, 0, 1), x.narrow(dim, n - 1, 1)
    padded = torch.cat([first, first, x, last, last], dim=dim)
    out = padded.narrow(dim, 0, n) * _BINOMIAL[0]
    for k in range(1, 5):
        out = out + padded.narrow(dim, k, n) * _BINOMIAL[k]
    return out


def blur(images: torch.Tensor) -> torch.Tensor:
    """Separable 5-tap binomial blur of (B, C, H, W), replicate padding."""
    return _blur_axis(_blur_axis(images, 3), 2)


def erode(mask: torch.Tensor, size: int, dilation: int = 1) -> torch.Tensor:
    """1 where the whole (dilated) size x size footprint centred there is foreground (and inside)."""
    reach = (size // 2) * dilation
    if reach == 0:
        return mask
    outside = F.pad(1.0 - mask, (reach,) * 4, value=1.0)
    return 1.0 - F.max_pool2d(outside, size, stride=1, dilation=dilation)


def pyramid(
    images: torch.Tensor, levels: int, mask: torch.Tensor | None = None
) -> tuple[list[torch.Tensor], list[torch.Tensor] | None]:
    """Level 0 is the image; level k+1 = avgpool2(blur(level k)).

    With a mask the blur is a normalised convolution, blur(img * m) / blur(m): background color
    never leaks into the foreground, so edge pixels stay usable and coarse levels keep their
    patches on small or thin objects. A pooled pixel is foreground when most of it was."""
    imgs, masks = [images], None if mask is None else [mask]
    for _ in range(levels - 1):
        prev = imgs[-1]
        if min(prev.shape[-2:]) < 8:
            break
        if masks is None:
            imgs.append(F.avg_pool2d(blur(prev), 2))
            continue
        m = masks[-1]
        weight = blur(m)
        smooth = blur(prev * m) / weight.clamp_min(1e-6)
        imgs.append(F.avg_pool2d(smooth * m, 2) / F.avg_pool2d(m, 2).clamp_min(1e-6))
        masks.append((F.avg_pool2d(m, 2) > 0.5).to(m.dtype))
    return imgs, masks


def patch_offsets(width: int, size: int, dilation: int, device: torch.device) -> torch.Tensor:
    """Flat offsets (size*size,) of a dilated square patch around its centre in a row-major image."""
    r = torch.arange(size, device=device) - size // 2
    dy, dx = torch.meshgrid(r * dilation, r * dilation, indexing="ij")
    return (dy * width + dx).reshape(-1)


def gather_patches(image: torch.Tensor, centres: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """image (C, H, W); centres (M,) flat indices -> (M, C * K) patch vectors."""
    c = image.shape[0]
    flat = image.reshape(c, -1)
    idx = centres[:, None] + offsets[None, :]  # (M, K)
    return flat[:, idx].permute(1, 0, 2).reshape(idx.shape[0], -1)


def valid_centres(mask: torch.Tensor, size: int, dilation: int) -> torch.Tensor:
    """mask (H, W) -> flat indices of the centres whose whole patch is foreground."""
    ok = erode(mask[None, None], size, dilation)[0, 0]
    return torch.nonzero(ok.reshape(-1) > 0.5, as_tuple=False).reshape(-1)


def sample_patches(
    images: torch.Tensor, masks: torch.Tensor | None, size: int, dilation: int, count: int, gen: torch.Generator
) -> torch.Tensor:
    """Up to ``count`` random patches from a batch (B, C, H, W) whose footprint is all foreground."""
    b, _, h, w = images.shape
    offsets = patch_offsets(w, size, dilation, images.device)
    full = torch.ones((h, w), device=images.device)
    per_view = []
    for i in range(b):
        centres = valid_centres(full if masks is None else masks[i, 0], size, dilation)
        per_view.append((i, centres))
    total = sum(c.numel() for _, c in per_view)
    if total == 0:
        return images.new_zeros((0, images.shape[1] * size * size))
    chunks = []
    for i, centres in per_view:
        if centres.numel() == 0:
            continue
        want = max(1, round(count * centres.numel() / total))
        if centres.numel() > want:
            pick = torch.randperm(centres.numel(), generator=gen)[:want].to(centres.device)
            centres = centres[pick]
        chunks.append(gather_patches(images[i], centres, offsets))
    return torch.cat(chunks)


def random_directions(dim: int, count: int, gen: torch.Generator, device: torch.device) -> torch.Tensor:
    d = torch.randn((dim, count), generator=gen).to(device)
    return d / d.norm(dim=0, keepdim=True).clamp_min(1e-12)


def color_basis(pixels: torch.Tensor, floor: float = 0.1) -> torch.Tensor:
    """(S, 3) style pixels -> (3, 3) matrix mapping white noise to color directions shaped like the
    style's color spread (principal axes scaled by their std, plus ``floor`` of the largest std so
    no axis is ignored entirely). Largest column norm is 1."""
    centred = pixels - pixels.mean(0, keepdim=True)
    cov = centred.t() @ centred / max(1, pixels.shape[0] - 1)
    evals, evecs = torch.linalg.eigh(cov.double())
    std = evals.clamp_min(0).sqrt()
    std = std + floor * std.max().clamp_min(1e-6)
    basis = evecs * (std / std.max())[None, :]
    return basis.to(pixels.dtype)


def separable_directions(
    size: int, basis: torch.Tensor, count: int, gen: torch.Generator, device: torch.device
) -> torch.Tensor:
    """(3 * size * size, count) unit directions, each a random spatial filter times one random
    color direction drawn through ``basis``: patch statistics then move colors mostly along the
    style's own color axes (an ink style's grey axis), instead of inventing hues."""
    k = size * size
    spatial = torch.randn((count, k), generator=gen)
    color = torch.randn((count, 3), generator=gen) @ basis.t().cpu()
    d = (color[:, :, None] * spatial[:, None, :]).reshape(count, 3 * k).t()
    return (d / d.norm(dim=0, keepdim=True).clamp_min(1e-12)).to(device)


def sorted_projections(samples: torch.Tensor, directions: torch.Tensor) -> torch.Tensor:
    """(S, D) samples on (D, K) directions -> (K, S) projections, each row sorted (a contiguous
    last-dimension sort is several times faster than sorting down the columns)."""
    return torch.sort(directions.t() @ samples.t(), dim=-1).values


def quantiles(sorted_values: torch.Tensor, count: int) -> torch.Tensor:
    """Resample sorted (K, S) rows at ``count`` evenly spaced quantiles (linear interpolation)."""
    s = sorted_values.shape[1]
    if s == count:
        return sorted_values
    pos = (torch.arange(count, device=sorted_values.device, dtype=sorted_values.dtype) + 0.5) / count * s - 0.5
    pos = pos.clamp(0, s - 1)
    lo = pos.floor().long()
    hi = (lo + 1).clamp(max=s - 1)
    frac = pos - lo.to(pos.dtype)
    return sorted_values[:, lo] * (1 - frac) + sorted_values[:, hi] * frac


def sliced_wasserstein(
    samples: torch.Tensor, reference: torch.Tensor, directions: torch.Tensor, gen: torch.Generator | None = None
) -> torch.Tensor:
    """Mean squared quantile difference of the two sets' projections on ``directions`` (D, K).

    With ``gen``, a reference larger than ``samples`` is subsampled to the same size each call (a
    fresh random subset every step): sorting dominates the cost and the estimate stays unbiased
    across steps."""
    ours = sorted_projections(samples, directions)
    with torch.no_grad():
        if gen is not None and reference.shape[0] > samples.shape[0]:
            pick = torch.randperm(reference.shape[0], generator=gen)[: samples.shape[0]]
            reference = reference[pick.to(reference.device)]
        theirs = quantiles(sorted_projections(reference, directions), ours.shape[1])
    return ((ours - theirs) ** 2).mean()


def oriented_directions(
    size: int, dilation: int, basis: torch.Tensor, count: int, gen: torch.Generator, device: torch.device
) -> torch.Tensor:
    """(3 * size * size, count) unit directions whose spatial part is an elongated oriented filter
    (a ridge or an edge detector at a random angle, long along the stroke and thin across it),
    times a color direction drawn through ``basis``. Random Gaussian filters are mostly isotropic
    noise; matching the distribution of oriented line responses is what tells a long brush stroke
    from a round blotch (as steerable-filter histogram matching does in classic texture synthesis).
    ``dilation`` is only used to keep the filter's width about one pixel of the level."""
    r = torch.arange(size, dtype=torch.float32) - size // 2
    y, x = torch.meshgrid(r, r, indexing="ij")
    x, y = x.reshape(1, -1), y.reshape(1, -1)
    theta = torch.rand((count, 1), generator=gen) * torch.pi
    along = x * torch.cos(theta) + y * torch.sin(theta)
    across = -x * torch.sin(theta) + y * torch.cos(theta)
    width = (0.45 + 0.6 * torch.rand((count, 1), generator=gen)) / dilation**0.5
    length = size / 2.0
    envelope = torch.exp(-0.5 * (across / width) ** 2 - 0.5 * (along / length) ** 2)
    ridge = (1.0 - (across / width) ** 2) * envelope
    edge = across / width * envelope
    is_edge = (torch.rand((count, 1), generator=gen) < 0.5).float()
    spatial = is_edge * edge + (1.0 - is_edge) * ridge
    spatial = spatial - spatial.mean(dim=1, keepdim=True) * (1.0 - is_edge)
    color = torch.randn((count, 3), generator=gen) @ basis.t().cpu()
    d = (color[:, :, None] * spatial[:, None, :]).reshape(count, 3 * size * size).t()
    return (d / d.norm(dim=0, keepdim=True).clamp_min(1e-12)).to(device)
