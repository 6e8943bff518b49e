"""The one place that turns ``--device`` into a torch device.

``auto`` is CUDA when a GPU is usable here, else the CPU; ``cpu``; ``cuda`` or ``cuda:N``. The name
is checked without torch (``check_device``: a planner may run on a machine without the GPU its tasks
will use); ``resolve_device`` also checks that the device exists here.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from .errors import UsageError

if TYPE_CHECKING:
    import torch

DEVICE_CHOICES = ("auto", "cpu", "cuda", "cuda:N")
_CUDA = re.compile(r"cuda(:\d+)?")


def check_device(device: str) -> str:
    """The device name, normalised ("CUDA:0" -> "cuda:0"); a UsageError for anything else."""
    name = (device or "auto").strip().lower()
    if name in ("auto", "cpu") or _CUDA.fullmatch(name):
        return name
    raise UsageError(f"--device {device}: unknown device; use auto, cpu or cuda[:N].")


def resolve_device(device: str | torch.device | None = "auto") -> torch.device:
    """The torch device to compute on; a UsageError naming --device when it is not available here."""
    import torch

    if isinstance(device, torch.device):
        return device
    name = check_device(device or "auto")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise UsageError(f"--device {device}: no CUDA GPU is available here; use --device cpu or auto.")
    return torch.device(name)
