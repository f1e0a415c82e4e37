"""The one rule for device strings, shared by the Predictor, the trainer and the ROS node."""
from __future__ import annotations

import torch


def resolve_device(device: str | torch.device, local_rank: int = 0) -> torch.device:
    """``cpu`` | ``cuda`` | ``cuda:N`` | ``auto`` (cuda if available) → a device; a bare ``cuda`` picks ``local_rank``.

    Raises:
        RuntimeError: a cuda device is asked for and CUDA is not available.
        ValueError: anything else than the four spellings.
    """
    if isinstance(device, torch.device):
        device = str(device)
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise RuntimeError(f"device {device!r} requested but CUDA is not available (torch {torch.__version__})")
        return torch.device(device if ":" in device else f"cuda:{local_rank}")
    if device != "cpu":
        raise ValueError(f"device must be 'cpu', 'cuda', 'cuda:N' or 'auto'; got {device!r}")
    return torch.device("cpu")
