"""Evaluation hooks for the trainer: ``hook(model, iteration) -> {metric: value}``.

:func:`validation_loss_hook` is the generic one: the training losses on a validation
set, computed without gradients and without touching the model's state (BatchNorm
statistics frozen, RoI sampling seeded per image, the caller's RNG untouched).
:func:`detection_metrics_hook` runs the model as a :class:`~perspectivenet_core.predictor.Predictor`
on the validation images and reports the evaluation module's AP figures;
:func:`combine_hooks` merges several hooks' metrics.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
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


def detection_metrics_hook(records: Sequence[Any], root: str | Path | None, device: torch.device, *,
                           class_names: Sequence[str], config: Any, max_images: int | None = None) -> EvalHook:
    """AP3D / AP2D (``perspectivenet_core.evaluation.evaluate``) of the model on ``records``.

    Args:
        records: ground-truth ImageRecords (images loaded from ``root``).
        class_names, config: the model's class names and ModelConfig (as a checkpoint holds them).

    Returns:
        A hook giving ``val_mAP3d`` (all classes), ``val_mAP3d_main`` (the paper's 10), ``val_mAP2d``,
        and the mean symmetry-aware perspective-point and yaw errors of the 2D-matched detections,
        ``val_pp_px_sym`` and ``val_yaw_deg_sym``; a figure that is undefined (no detections, no
        ground truth) is left out.
    """
    from ..evaluation import EvalConfig, evaluate, main_errors
    from ..predictor import Predictor
    from ..checkpoint import CheckpointMeta

    records = list(records)[:max_images]
    images = [rec.load_image(root) for rec in records]
    eval_cfg = EvalConfig()

    def hook(model: nn.Module, iteration: int) -> dict[str, float]:
        meta = CheckpointMeta(path=Path("<training model>"), format_version="", config=config.to_dict(),
                              class_names=list(class_names),
                              class_mean_sizes=model.class_mean_sizes.detach().cpu().numpy().astype(np.float64))
        was_training = model.training
        try:
            predictor = Predictor(model, meta, device)
            dets = {rec.image_id: predictor.predict(img, rec.K, rec.pitch, rec.roll)
                    for rec, img in zip(records, images)}
        finally:
            model.train(was_training)
        report = evaluate(records, dets, eval_cfg)
        ap2d = report[f"ap2d@{eval_cfg.iou2d_threshold:g}"]
        errors = main_errors(report)
        figures = {"val_mAP3d": report["main"]["mAP_all"], "val_mAP3d_main": report["main"]["mAP"],
                   "val_mAP2d": ap2d["mAP"], "val_pp_px_sym": errors["pp_px_sym"]["mean"],
                   "val_yaw_deg_sym": errors["yaw_deg_sym"]["mean"]}
        return {k: float(v) for k, v in figures.items() if v is not None}

    return hook


def combine_hooks(*hooks: EvalHook) -> EvalHook:
    """One hook returning the union of the metrics of ``hooks`` (run in order)."""
    def hook(model: nn.Module, iteration: int) -> dict[str, float]:
        out: dict[str, float] = {}
        for h in hooks:
            out.update(h(model, iteration))
        return out

    return hook
