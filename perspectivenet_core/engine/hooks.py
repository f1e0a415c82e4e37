"""Evaluation hooks for the trainer: ``hook(model, iteration) -> {metric: value}``.

:func:`validation_loss_hook` is the generic one: the training losses on a validation
set, computed without gradients and without touching the model's state (BatchNorm
statistics frozen, RoI sampling seeded per image, the caller's RNG untouched).
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn.modules.batchnorm import _BatchNorm
from torch.utils.data import Dataset

from .trainer import SAMPLING_STREAM, EvalHook, _to, sample_seed


def validation_loss_hook(dataset: Dataset, device: torch.device, *, seed: int = 0,
                         max_images: int | None = None) -> EvalHook:
    """Mean of each ``loss_*`` (and their sum, ``val_loss``) over the first ``max_images`` images."""
    n = len(dataset) if max_images is None else min(len(dataset), max_images)  # type: ignore[arg-type]
    if n < 1:
        raise ValueError("validation set is empty")

    def hook(model: nn.Module, iteration: int) -> dict[str, float]:
        was_training = model.training
        model.train()  # losses need targets and training-mode heads
        norms = [m for m in model.modules() if isinstance(m, _BatchNorm)]
        for m in norms:
            m.eval()  # no running-statistics updates from validation data
        sums: dict[str, float] = {}
        try:
            with torch.no_grad(), torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
                for i in range(n):
                    torch.manual_seed(sample_seed(seed, i, SAMPLING_STREAM))
                    image, target = dataset[i]
                    losses = model([image.to(device)], [_to(target, device)])
                    for k, v in losses.items():
                        sums[k] = sums.get(k, 0.0) + float(v) / n
        finally:
            model.train(was_training)
        out = {f"val_{k}": v for k, v in sorted(sums.items())}
        out["val_loss"] = sum(sums.values())
        return out

    return hook
