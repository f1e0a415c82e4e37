"""Encodings of the 3D targets: bins + in-bin residuals (CooP style) and class-relative sizes.

Convention::

    BinResidualCoder(low, high, num_bins):  width w = (high − low) / B,
        bin b covers [low + b·w, low + (b+1)·w), centre c_b = low + (b + ½)·w
        encode(x) → (b, r) with b = clamp(floor((x − low) / w), 0, B − 1), r = (x − c_b) / w
        decode(b, r) = c_b + r·w                         (exact inverse, also outside the range:
                                                           the residual of an edge bin extrapolates)
    periodic=True (yaw): x is first wrapped to [low, high) and decode wraps again.

    Size:  t = log(size / mean_size[class]),  size = mean_size[class] · exp(t)

Distances are metres, angles radians.
"""
from __future__ import annotations

import torch
from torch import Tensor

#: Sizes are clamped to this (metres) before the log, so zero-size annotations stay finite.
MIN_SIZE = 1e-3


class BinResidualCoder:
    """Scalar ↔ (bin index, residual in bin widths) over ``[low, high)`` split into ``num_bins``.

    Args:
        low, high (float): range covered by the bins.
        num_bins (int): number of equal bins.
        periodic (bool): wrap values into ``[low, high)`` (angles).

    >>> coder = BinResidualCoder(0.0, 10.0, 10)
    >>> coder.encode(torch.tensor([3.7]))
    (tensor([3]), tensor([0.2000]))
    >>> coder.decode(torch.tensor([3]), torch.tensor([0.2]))
    tensor([3.7000])
    """

    def __init__(self, low: float, high: float, num_bins: int, *, periodic: bool = False) -> None:
        if not low < high or num_bins < 1:
            raise ValueError(f"BinResidualCoder needs low < high and num_bins >= 1; got {low}, {high}, {num_bins}")
        self.low, self.high, self.num_bins, self.periodic = float(low), float(high), int(num_bins), periodic
        self.width = (self.high - self.low) / self.num_bins

    def _wrap(self, x: Tensor) -> Tensor:
        span = self.high - self.low
        return torch.remainder(x - self.low, span) + self.low

    def centres(self, like: Tensor) -> Tensor:
        """Bin centres, Tensor[B], with the dtype/device of ``like``."""
        b = torch.arange(self.num_bins, dtype=like.dtype, device=like.device)
        return self.low + (b + 0.5) * self.width

    def encode(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Values (Tensor[...]) → (bin index Tensor[...] int64, residual Tensor[...] in bin widths)."""
        x = torch.nan_to_num(x)
        if self.periodic:
            x = self._wrap(x)
        b = torch.floor((x - self.low) / self.width).clamp(0, self.num_bins - 1).to(torch.int64)
        r = (x - (self.low + (b.to(x.dtype) + 0.5) * self.width)) / self.width
        return b, r

    def decode(self, bins: Tensor, residuals: Tensor) -> Tensor:
        """(bin index Tensor[...], residual Tensor[...]) → values Tensor[...]."""
        x = self.low + (bins.to(residuals.dtype) + 0.5 + residuals) * self.width
        return self._wrap(x) if self.periodic else x

    def decode_logits(self, logits: Tensor, residuals: Tensor) -> Tensor:
        """Predictions → values: the most likely bin and its residual.

        Args:
            logits (Tensor[..., B]): bin scores; residuals (Tensor[..., B]): one residual per bin.

        Returns:
            Tensor[...]; differentiable with respect to the residuals.
        """
        b = logits.argmax(-1)
        r = residuals.gather(-1, b[..., None])[..., 0]
        return self.decode(b, r)


def encode_size(size: Tensor, mean_size: Tensor) -> Tensor:
    """Sizes relative to the class mean size: ``log(size / mean)``.

    Args:
        size (Tensor[..., 3]): (dx, dy, dz) metres; mean_size (Tensor[..., 3]): the class's mean.

    Returns:
        Tensor[..., 3]

    >>> encode_size(torch.tensor([2.0, 1.0, 1.0]), torch.tensor([1.0, 1.0, 1.0]))
    tensor([0.6931, 0.0000, 0.0000])
    """
    return torch.log(size.clamp_min(MIN_SIZE) / mean_size.clamp_min(MIN_SIZE))


#: Encoded sizes are clamped to ±this before exp, so a wild prediction stays finite (e^6 ≈ 400×).
MAX_LOG_SIZE = 6.0


def decode_size(encoded: Tensor, mean_size: Tensor) -> Tensor:
    """Inverse of :func:`encode_size`: ``mean · exp(t)`` (t clamped to ±MAX_LOG_SIZE)."""
    return mean_size.clamp_min(MIN_SIZE) * torch.exp(encoded.clamp(-MAX_LOG_SIZE, MAX_LOG_SIZE))
