"""Head health: what each head of a trained model computes, measured on ground-truth RoIs.

A loss that stops falling can mean that the features hold no more, or that a head stopped reading
them. This module tells the two apart for any checkpoint, per head (the 2D box head, the 3D head,
the perspective-point head, the camera head), from the model run on a data set with the
ground-truth 2D boxes as RoIs (so every head sees the same objects, whatever the RPN finds):

- ``effective_rank``: exp of the entropy of the normalised singular values of the centred hidden
  activations (Roy & Vetterli, 2007): 1 when every RoI gives the same vector up to scale, up to
  the layer's width;
- ``dead_share``: the share of hidden units never active (ReLU output 0 on every RoI);
- ``input_mean_abs`` and ``preactivation_mean_abs``: the scale of the head's input and of its
  first layer's pre-activations (a scale in the hundreds saturates a head trained by AdamW at 1e-3);
- ``within_class``: how much the head's output varies between RoIs of one class — for the 3D
  head the mean KL divergence (nats) of each RoI's yaw-bin distribution from its class mean, for
  the perspective-point head the RMS spread of the points (in extended-box units) about their class
  mean, for the 2D head that of the class logits, for the camera head the spread of the pitch;
- ``probe``: a linear probe of the yaw bin (non-symmetric classes, the class one-hot added to every
  feature set, trained on 80 % of the images and tested on the rest): bin accuracy and mean yaw
  error (degrees) on the class alone, on the head's input, on its hidden layer and on the fused features
  its predictor reads; beside them the head's own yaw bins on the same test objects.

:func:`measure` returns all of it as a JSON-ready dict; :func:`markdown_table` renders the table of
docs/model-selection.md. ``tools/head_health.py`` is the command line.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..categories import CLASSES, symmetry_turns
from ..geometry import scale_points

#: The heads reported, in table order.
HEADS = ("box2d", "box3d", "pp", "camera")
#: Share of images whose objects train the probe (the rest test it).
PROBE_TRAIN_SHARE = 0.8


def effective_rank(activations: Tensor) -> float:
    """exp(entropy of the normalised singular values) of the centred rows of ``activations`` (Tensor[N, D]).

    >>> round(effective_rank(torch.eye(4)), 3)
    3.0
    >>> effective_rank(torch.ones(5, 3))
    0.0
    """
    x = activations.double()
    x = x - x.mean(0, keepdim=True)
    s = torch.linalg.svdvals(x)
    total = s.sum()
    if total <= 1e-12 * max(1.0, float(x.abs().max())):
        return 0.0
    p = s / total
    p = p[p > 0]
    return float(torch.exp(-(p * p.log()).sum()))


def dead_share(hidden: Tensor) -> float:
    """Share of units (columns of a ReLU output Tensor[N, D]) that are 0 on every row."""
    return float((hidden.amax(0) <= 0).double().mean())


def _mlp(head: nn.Module, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """The ``TwoMLPHead`` of torchvision by hand: (flattened input, first pre-activation, hidden output)."""
    flat = x.flatten(1)
    pre = head.fc6(flat)
    return flat, pre, F.relu(head.fc7(F.relu(pre)))


def _layer_stats(inputs: Tensor, pre: Tensor, hidden: Tensor) -> dict[str, float]:
    return {"effective_rank": round(effective_rank(hidden), 2), "width": int(hidden.shape[1]),
            "dead_share": round(dead_share(hidden), 3), "input_mean_abs": round(float(inputs.abs().mean()), 4),
            "preactivation_mean_abs": round(float(pre.abs().mean()), 3)}


@torch.no_grad()
def collect(model: nn.Module, dataset: Any, indices: Sequence[int]) -> dict[str, Any]:
    """Run ``model`` (eval mode) on ``dataset`` items with their GT boxes as RoIs; every head's activations.

    Args:
        dataset: a :class:`~perspectivenet_core.data.dataset.SceneDataset` (no flips) or anything whose
            items are ``(image Tensor[3, H, W] in [0, 1], target)`` with SceneDataset's target keys.

    Returns:
        per-RoI tensors (``labels`` 0-based, ``yaw``, ``image``, per head its input, first pre-activation
        and hidden output, the 3D head's yaw logits, the points, the class logits) and per image the
        camera head's (input, pre-activation, hidden, pitch).
    """
    model.eval()
    heads = model.roi_heads
    rows: dict[str, list[Tensor]] = {}
    cam_rows: dict[str, list[Tensor]] = {}

    def add(store: dict[str, list[Tensor]], **items: Tensor) -> None:
        for key, value in items.items():
            value = value.detach().cpu()
            store.setdefault(key, []).append(value.float() if value.is_floating_point() else value)

    for i in indices:
        image, target = dataset[i]
        keep = ~target["ignore"].to(torch.bool)
        if not bool(keep.any()):
            continue
        image_list, _ = model.transform([image])
        (h, w), (rh, rw) = image.shape[-2:], image_list.image_sizes[0]
        sx, sy = torch.tensor(rw / w), torch.tensor(rh / h)
        features = model.backbone(image_list.tensors)
        boxes = scale_points(target["boxes"][keep].float(), sx, sy)
        pooled = heads.box_roi_pool(features, [boxes], image_list.image_sizes)
        labels = target["labels"][keep] - 1
        n = len(labels)
        idx = torch.arange(n)
        x2, p2, h2 = _mlp(heads.box_head, pooled)
        logits, _ = heads.box_predictor(heads.box_head(pooled))
        x3, p3, h3 = _mlp(heads.box3d_head, pooled)
        f_pp = None
        if heads.pp_head is not None:
            xp, pp_pre, hp = _mlp(heads.pp_head, pooled)
            f_pp = heads.pp_head(pooled)
            points = heads.pp_predictor(f_pp)[idx, labels]
            add(rows, pp_input=xp, pp_pre=pp_pre, pp_hidden=hp, points=points.flatten(1))
        fused, _ = heads.fusion(heads.box3d_head(pooled), f_pp)
        out3 = heads.box3d_predictor(fused)
        add(rows, labels=labels, yaw=target["boxes3d"][keep][:, 6].float(), image=torch.full((n,), i),
            box2d_input=x2, box2d_pre=p2, box2d_hidden=h2, class_logits=logits, box3d_input=x3, box3d_pre=p3,
            box3d_hidden=h3, fused=fused, yaw_logits=out3["yaw_logits"][idx, labels])
        if model.camera_head is not None:
            cam = model.camera_head
            xc = features["pool"].mean(dim=(2, 3))
            pc = cam.fc[0](xc)
            hc = F.relu(pc)
            out = cam.out(hc)
            res = dict(zip(cam.splits, out.split(list(cam.splits.values()), dim=-1)))
            pitch = model.pitch_coder.decode_logits(res["pitch_logits"], res["pitch_res"])
            add(cam_rows, camera_input=xc, camera_pre=pc, camera_hidden=hc, pitch=pitch,
                pitch_gt=target["pitch"].float().reshape(1))
    data = {k: torch.cat(v) for k, v in rows.items()}
    data.update({k: torch.cat(v) for k, v in cam_rows.items()})
    return data


def _class_spread(values: Tensor, labels: Tensor) -> float:
    """RMS distance of each row of ``values`` from its class mean."""
    total, count = 0.0, 0
    for c in labels.unique():
        v = values[labels == c]
        total += float((v - v.mean(0, keepdim=True)).pow(2).sum(1).sum())
        count += len(v)
    return math.sqrt(total / max(1, count))


def _yaw_kl(logits: Tensor, labels: Tensor) -> float:
    """Mean KL(p_i ‖ mean of p over i's class), nats, of the yaw-bin distributions."""
    p = logits.softmax(-1).double()
    kl = []
    for c in labels.unique():
        pc = p[labels == c]
        mean = pc.mean(0, keepdim=True)
        kl.append((pc * (pc.clamp_min(1e-12).log() - mean.clamp_min(1e-12).log())).sum(1))
    return float(torch.cat(kl).mean()) if kl else 0.0


def _train_split(images: Tensor, seed: int) -> Tensor:
    """Bool mask of the rows whose image is among a seeded PROBE_TRAIN_SHARE of the images."""
    ids = images.unique()
    rng = np.random.default_rng(seed)
    train_ids = torch.as_tensor(rng.permutation(ids.numpy())[: max(1, int(PROBE_TRAIN_SHARE * len(ids)))])
    return torch.isin(images, train_ids)


def linear_probe(features: Tensor | None, labels: Tensor, yaw: Tensor, images: Tensor, *, num_classes: int,
                 bins: int = 12, steps: int = 300, weight_decay: float = 1e-3, seed: int = 0) -> dict[str, float]:
    """Yaw-bin probe: logistic regression on ``features`` (Tensor[N, D] or None: the class alone) + class one-hot.

    Features are standardised on the training rows; the split is by image (``images``). Returns the
    test bin accuracy, the mean absolute yaw error (degrees) of the predicted bin centres, and the counts.
    """
    onehot = F.one_hot(labels.long(), num_classes).float()
    x = onehot if features is None else torch.cat([features.float(), onehot], 1)
    width = 2 * math.pi / bins
    target = (((yaw + math.pi) % (2 * math.pi)) // width).long().clamp(0, bins - 1)
    train = _train_split(images, seed)
    test = ~train
    if int(test.sum()) == 0 or int(train.sum()) == 0:
        raise ValueError("linear_probe: too few images to split into training and test objects")
    mean, std = x[train].mean(0), x[train].std(0).clamp_min(1e-6)
    x = (x - mean) / std
    torch.manual_seed(seed)
    probe = nn.Linear(x.shape[1], bins)
    optimizer = torch.optim.LBFGS(probe.parameters(), lr=0.5, max_iter=steps, history_size=20,
                                  line_search_fn="strong_wolfe")

    def closure() -> Tensor:
        optimizer.zero_grad()
        loss = F.cross_entropy(probe(x[train]), target[train]) + weight_decay * probe.weight.pow(2).sum()
        loss.backward()
        return loss

    with torch.enable_grad():
        optimizer.step(closure)
    with torch.no_grad():
        pred = probe(x[test]).argmax(1)
    centre = -math.pi + (pred.double() + 0.5) * width
    error = torch.remainder(centre - yaw[test].double() + math.pi, 2 * math.pi) - math.pi
    return {"bin_accuracy": round(float((pred == target[test]).double().mean()), 3),
            "yaw_error_deg": round(float(error.abs().mean() * 180 / math.pi), 1),
            "train_objects": int(train.sum()), "test_objects": int(test.sum())}


def own_yaw_bins(logits: Tensor, yaw: Tensor, images: Tensor) -> dict[str, float]:
    """The 3D head's own yaw bins (its most likely bin's centre) on the probe's test objects, for comparison."""
    bins = logits.shape[1]
    width = 2 * math.pi / bins
    target = (((yaw + math.pi) % (2 * math.pi)) // width).long().clamp(0, bins - 1)
    test = ~_train_split(images, 0)  # the same split as linear_probe's
    pred = logits[test].argmax(1)
    centre = -math.pi + (pred.double() + 0.5) * width
    error = torch.remainder(centre - yaw[test].double() + math.pi, 2 * math.pi) - math.pi
    return {"bin_accuracy": round(float((pred == target[test]).double().mean()), 3),
            "yaw_error_deg": round(float(error.abs().mean() * 180 / math.pi), 1),
            "train_objects": int((~test).sum()), "test_objects": int(test.sum())}


def measure(model: nn.Module, dataset: Any, indices: Sequence[int], *, probe: bool = True) -> dict[str, Any]:
    """Every head's figures (module docstring) on ``dataset[indices]`` with GT RoIs; a JSON-ready dict."""
    data = collect(model, dataset, indices)
    labels = data["labels"]
    report: dict[str, Any] = {"rois": int(len(labels)), "images": int(len(data["image"].unique()))}
    report["box2d"] = {**_layer_stats(data["box2d_input"], data["box2d_pre"], data["box2d_hidden"]),
                       "within_class": {"class_logit_spread": round(_class_spread(data["class_logits"], labels), 4)}}
    report["box3d"] = {**_layer_stats(data["box3d_input"], data["box3d_pre"], data["box3d_hidden"]),
                       "fused_effective_rank": round(effective_rank(data["fused"]), 2),
                       "within_class": {"yaw_kl_to_class_mean": round(_yaw_kl(data["yaw_logits"], labels), 4)}}
    if "pp_hidden" in data:
        report["pp"] = {**_layer_stats(data["pp_input"], data["pp_pre"], data["pp_hidden"]),
                        "within_class": {"point_spread": round(_class_spread(data["points"], labels), 4)}}
    if "camera_hidden" in data:
        report["camera"] = {**_layer_stats(data["camera_input"], data["camera_pre"], data["camera_hidden"]),
                            "within_class": {"pitch_std_deg": round(float(data["pitch"].std() * 180 / math.pi), 3)}}
    if probe:
        turns = torch.as_tensor(symmetry_turns())
        asym = turns[labels] == 1 if len(turns) > int(labels.max()) else torch.ones_like(labels, dtype=torch.bool)
        args = dict(labels=labels[asym], yaw=data["yaw"][asym], images=data["image"][asym],
                    num_classes=len(CLASSES))
        report["probe"] = {"class_only": linear_probe(None, **args),
                           "box3d_input": linear_probe(data["box3d_input"][asym], **args),
                           "box3d_hidden": linear_probe(data["box3d_hidden"][asym], **args),
                           "box3d_fused": linear_probe(data["fused"][asym], **args),
                           "model_output": own_yaw_bins(data["yaw_logits"][asym], data["yaw"][asym],
                                                        data["image"][asym])}
    return report


def markdown_table(reports: dict[str, dict[str, Any]]) -> str:
    """One row per (model, head): rank, dead units, scales and within-class variation; then the probes."""
    lines = ["| model | head | effective rank (of width) | dead units | input mean abs | pre-activation mean abs "
             "| within-class variation |", "|---|---|---|---|---|---|---|"]
    for name, report in reports.items():
        for head in HEADS:
            if head not in report:
                continue
            r = report[head]
            (what, value), = r["within_class"].items()
            lines.append(f"| {name} | {head} | {r['effective_rank']} ({r['width']}) | {100 * r['dead_share']:.0f} % "
                         f"| {r['input_mean_abs']} | {r['preactivation_mean_abs']} | {what} {value} |")
    if any("probe" in r for r in reports.values()):
        lines += ["", "| model | yaw probe on | bin accuracy | yaw error (deg) | objects (train / test) |",
                  "|---|---|---|---|---|"]
        for name, report in reports.items():
            for where, p in report.get("probe", {}).items():
                lines.append(f"| {name} | {where.replace('_', ' ')} | {100 * p['bin_accuracy']:.1f} % "
                             f"| {p['yaw_error_deg']} | {p['train_objects']} / {p['test_objects']} |")
    return "\n".join(lines) + "\n"


def load_for_health(path: str | Path) -> nn.Module:
    """The checkpoint's model in eval mode (CPU), for :func:`measure`."""
    from ..checkpoint import load_model

    model, _ = load_model(path)
    return model.eval()
