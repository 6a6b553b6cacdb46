"""Where the learner runs: ``--device auto|cpu|cuda|cuda:N``.

Collection and evaluation always run on CPU (MuJoCo does); the networks, losses, optimizer and
replay storage follow the learner's device. ``auto`` is CUDA where torch sees a CUDA device;
naming ``cuda`` on a machine without one is an error, never a silent fall back to CPU.
"""

from __future__ import annotations

import re
from typing import Final

import torch

#: What ``--device`` accepts.
DEVICE_CHOICES: Final = ("auto", "cpu", "cuda", "cuda:N")
_PATTERN: Final = re.compile(r"auto|cpu|cuda(:\d+)?")


def check_device_name(name: str) -> None:
    """Raise a ``ValueError`` naming ``name`` unless it is one of ``DEVICE_CHOICES``."""
    if not isinstance(name, str) or _PATTERN.fullmatch(name) is None:
        raise ValueError(f"device={name!r}; allowed: {', '.join(DEVICE_CHOICES)} (N a CUDA device index)")


def resolve_device(name: str) -> torch.device:
    """The torch device ``name`` means on this machine (``auto``: CUDA if available, else CPU)."""
    check_device_name(name)
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(
                f"device={name!r}: this torch ({torch.__version__}) sees no CUDA device; "
                "use --device cpu, or auto (CUDA where there is one)"
            )
        count = torch.cuda.device_count()
        if (device.index or 0) >= count:
            raise ValueError(
                f"device={name!r}: this machine has {count} CUDA device(s), cuda:0 to cuda:{count - 1}"
            )
    return device
