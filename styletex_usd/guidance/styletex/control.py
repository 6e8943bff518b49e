"""Control images for the normal and depth ControlNets, from the ray-cast G-buffers.

Input conventions are the G-buffer's (geometry/gbuffer.py): camera space is OpenGL's (+X right, +Y up,
the camera looks down -Z, so a surface facing the camera has normal (0, 0, +1)); ``depth`` is the
positive distance along the view axis, 0 on background.

Normal map, BAE convention (control_v11p_sd15_normalbae). Pinned by two sources read for this:
- the ControlNet-v1-1-nightly README on Normal 1.1: "colors are correct (blue is front, red is left,
  green is top)", and its annotator (annotator/normalbae) encodes the estimator's unit normal n as
  color = (n + 1) / 2 with no channel reorder;
- the StyleTex release (renderers/texture_rasterizer.py) maps OpenGL view-space normals to
  0.5 * (n + 1) and then flips the x channel "to match bae system".
So, with n in OpenGL camera space:
    R = (1 - n_x) / 2   -> a surface facing screen-LEFT (n = (-1, 0, 0)) is red (1, .5, .5)
    G = (1 + n_y) / 2   -> a surface facing UP (n = (0, 1, 0)) is green (.5, 1, .5)
    B = (1 + n_z) / 2   -> a surface facing the camera (n = (0, 0, 1)) is blue (.5, .5, 1)
and a surface facing screen-right is (0, .5, .5) (cyan). Background (0.5, 0.5, 1.0) (release).

Depth map (control_v11f1p_sd15_depth, trained on MiDaS-style inverse depth: near bright): the view's
foreground depth min-max normalised per view, near = 1, far = 0, background 0, repeated to 3 channels
(release). A view whose foreground has one depth only (a plane facing the camera) is all "near" = 1,
so it does not vanish into the background.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

NORMAL_BACKGROUND = (0.5, 0.5, 1.0)
DEPTH_BACKGROUND = 0.0


@dataclass
class ControlImages:
    normal: torch.Tensor  # (B, 3, H, W) in [0, 1]
    depth: torch.Tensor  # (B, 3, H, W) in [0, 1]


def normal_control(normal_view: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, 3, H, W) camera-space unit normals + (B, 1, H, W) mask -> BAE-colored (B, 3, H, W)."""
    n = normal_view.detach().float()
    color = torch.stack([(1.0 - n[:, 0]) * 0.5, (1.0 + n[:, 1]) * 0.5, (1.0 + n[:, 2]) * 0.5], dim=1)
    background = torch.tensor(NORMAL_BACKGROUND, dtype=color.dtype, device=color.device).view(1, 3, 1, 1)
    m = (mask.detach() > 0.5).to(color.dtype)
    return (color * m + background * (1.0 - m)).clamp(0.0, 1.0)


def depth_control(depth: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) view-axis distance + mask -> (B, 3, H, W) near-bright normalised depth."""
    d = depth.detach().float()
    fg = mask.detach() > 0.5
    inf = torch.tensor(float("inf"), dtype=d.dtype, device=d.device)
    near = torch.where(fg, d, inf).amin(dim=(1, 2, 3), keepdim=True)
    far = torch.where(fg, d, -inf).amax(dim=(1, 2, 3), keepdim=True)
    span = far - near
    flat = ~(span > 1e-6)  # one depth only, or no foreground at all
    span = torch.where(flat, torch.ones_like(span), span)
    value = torch.where(flat, torch.ones_like(d), (far - d) / span)
    value = torch.where(fg, value, torch.full_like(d, DEPTH_BACKGROUND))
    return value.clamp(0.0, 1.0).expand(-1, 3, -1, -1).contiguous()


def control_images(
    normal_view: torch.Tensor, depth: torch.Tensor, mask: torch.Tensor, resolution: int
) -> ControlImages:
    """Both control images at ``resolution`` (the ControlNets see the render size, 512 for SD1.5)."""
    normal = normal_control(normal_view, mask)
    depth_img = depth_control(depth, mask)
    if normal.shape[-1] != resolution or normal.shape[-2] != resolution:
        size = (resolution, resolution)
        normal = F.interpolate(normal, size=size, mode="bilinear", align_corners=False, antialias=True)
        depth_img = F.interpolate(depth_img, size=size, mode="bilinear", align_corners=False, antialias=True)
    return ControlImages(normal=normal.clamp(0, 1), depth=depth_img.clamp(0, 1))
