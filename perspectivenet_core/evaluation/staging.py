"""Staging for matching: per image, the ground truth as arrays and the IoU of every same-class pair.

Protocol "coop" reads the ground truth here (:func:`gt_arrays`; protocol "omni3d": omni3d_protocol.py).
All images' same-class pairs are scored in one vectorised call per kind: the exact
gravity-aligned 3D IoU (iou.py), or the exact oriented-box IoU (iou_oriented.py) where a box is
tilted against the image's level frame, and always under protocol "omni3d".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..data.records import ImageRecord
from ..geometry import level_to_camera, rot_y
from .config import EvalConfig, merged, merges
from .iou import iou2d_paired, iou3d_paired
from .iou_oriented import OrientedBoxes, iou3d_oriented_paired
from .omni3d_protocol import ground_truth_arrays
from .predictions import ImagePredictions

#: A box whose vertical axis is further than this (radians) from the level frame's y axis is tilted.
TILT_TOL = 1e-9


def gt_arrays(rec: ImageRecord, cfg: EvalConfig) -> dict[str, Any]:
    """One image's ground truth: names, boxes3d, centres / sizes / rotations (exact boxes in L), boxes2d,
    points, ignore, depth, area, reasons ({reason: (G,) bool}), dropped.
    """
    if cfg.protocol == "omni3d":
        gt = ground_truth_arrays(rec, cfg.omni3d_filter)
    else:
        gt = _coop_gt_arrays(rec, cfg)
    b = gt["boxes2d"]
    gt["area"] = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    return gt


def _coop_gt_arrays(rec: ImageRecord, cfg: EvalConfig) -> dict[str, Any]:
    objs = rec.objects
    flag = np.array([bool(o.ignore) for o in objs], dtype=bool)
    vis = np.array([o.visibility < cfg.min_visibility for o in objs], dtype=bool)
    trunc = np.array([o.truncation > cfg.max_truncation for o in objs], dtype=bool)
    boxes = np.array([o.box3d for o in objs], dtype=np.float64).reshape(-1, 7)
    for k, o in enumerate(objs):
        for field_name in ("box3d", "box2d", "points"):
            if not np.isfinite(np.asarray(getattr(o, field_name), dtype=np.float64)).all():
                raise ValueError(f"ground truth image {rec.image_id}: object {k} ({o.category}): field {field_name!r} "
                                 f"contains NaN or infinity")
    depth = level_to_camera(boxes[:, :3], np.array(rec.pitch), np.array(rec.roll))[:, 2]
    return {
        "names": [merged(o.category, merges(cfg)) for o in objs],
        "boxes3d": boxes, "boxes2d": np.array([o.box2d for o in objs], dtype=np.float64).reshape(-1, 4),
        "centres": boxes[:, :3], "sizes": boxes[:, 3:6],
        "rotations": np.asarray(rot_y(boxes[:, 6]), dtype=np.float64).reshape(-1, 3, 3),
        "points": np.array([o.points for o in objs], dtype=np.float64).reshape(-1, 9, 2),
        "ignore": flag | vis | trunc, "depth": depth,
        "reasons": {"flag": flag, "visibility": vis & ~flag, "truncation": trunc & ~flag & ~vis}, "dropped": 0,
    }


@dataclass(frozen=True)
class ImageIoUs:
    """One image staged for matching: its ground truth, predictions, classes and same-class IoUs."""

    rec: ImageRecord
    gt: dict[str, Any]  # _gt_arrays
    pred: ImagePredictions
    gt_classes: np.ndarray  # (G,) object: merged class names
    pred_classes: np.ndarray  # (D,) object
    ious: dict[str, np.ndarray]  # "3d", "2d": (D, G), -1 for pairs of different classes


def same_class_ious(gt_records: Sequence[ImageRecord], preds: dict, cfg: EvalConfig) -> list[ImageIoUs]:
    """Per image, the :class:`ImageIoUs` of its same-class (prediction, GT) pairs.

    IoUs are computed for same-class pairs only, all images in one vectorised call;
    other entries are −1 (never a match). A pair takes the exact oriented-box IoU when
    either box is tilted against the image's level frame, or always under protocol "omni3d"
    (Omni3D's box3d_overlap); else iou3d (the same value for gravity-aligned boxes).
    """
    staged = []
    parts: dict[str, list[np.ndarray]] = {k: [] for k in (
        "p7", "g7", "p2", "g2", "pc", "ps", "pR", "gc", "gs", "gR", "exact")}
    for rec in gt_records:
        gt, pr = gt_arrays(rec, cfg), preds[rec.image_id]
        gt_cls = np.array(gt["names"], dtype=object)
        pr_cls = np.array([merged(n, merges(cfg)) for n in pr.class_names], dtype=object)
        di, gi = np.nonzero(pr_cls[:, None] == gt_cls[None]) if len(pr_cls) and len(gt_cls) else (
            np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        pr_rot = pr.rotations if pr.rotations is not None else \
            np.asarray(rot_y(pr.boxes3d[:, 6]), dtype=np.float64).reshape(-1, 3, 3)
        exact = np.full(len(di), cfg.protocol == "omni3d") | _tilted(pr_rot)[di] | _tilted(gt["rotations"])[gi]
        for key, arr in (("p7", pr.boxes3d[di]), ("g7", gt["boxes3d"][gi]), ("p2", pr.boxes2d[di]),
                         ("g2", gt["boxes2d"][gi]), ("pc", pr.boxes3d[di, :3]), ("ps", pr.boxes3d[di, 3:6]),
                         ("pR", pr_rot[di]), ("gc", gt["centres"][gi]), ("gs", gt["sizes"][gi]),
                         ("gR", gt["rotations"][gi]), ("exact", exact)):
            parts[key].append(arr)
        staged.append((rec, gt, pr, gt_cls, pr_cls, di, gi))
    widths = {"p7": (7,), "g7": (7,), "p2": (4,), "g2": (4,), "pc": (3,), "ps": (3,), "pR": (3, 3), "gc": (3,),
              "gs": (3,), "gR": (3, 3), "exact": ()}
    flat = {k: np.concatenate([np.zeros((0, *widths[k]), dtype=bool if k == "exact" else np.float64)] + v)
            for k, v in parts.items()}
    values = {"3d": _pair_ious3d(flat), "2d": iou2d_paired(flat["p2"], flat["g2"])}
    out, offset = [], 0
    for rec, gt, pr, gt_cls, pr_cls, di, gi in staged:
        ious = {}
        for kind, v in values.items():
            ious[kind] = np.full((len(pr_cls), len(gt_cls)), -1.0)
            ious[kind][di, gi] = v[offset:offset + len(di)]
        offset += len(di)
        out.append(ImageIoUs(rec=rec, gt=gt, pred=pr, gt_classes=gt_cls, pred_classes=pr_cls, ious=ious))
    return out


def _tilted(rotations: np.ndarray) -> np.ndarray:
    """(N,) bool: whether each box's vertical axis leaves the level frame's y axis (by more than TILT_TOL)."""
    return np.linalg.norm(rotations[:, :, 1] - [0.0, 1.0, 0.0], axis=1) > TILT_TOL


def _pair_ious3d(flat: dict[str, np.ndarray]) -> np.ndarray:
    """3D IoU of the staged pairs: iou3d for gravity-aligned pairs, the oriented-box IoU where ``exact``."""
    exact = flat["exact"]
    out = np.zeros(len(exact))
    out[~exact] = iou3d_paired(flat["p7"][~exact], flat["g7"][~exact])
    if exact.any():
        out[exact] = iou3d_oriented_paired(OrientedBoxes(flat["pc"][exact], flat["ps"][exact], flat["pR"][exact]),
                                           OrientedBoxes(flat["gc"][exact], flat["gs"][exact], flat["gR"][exact]))
    return out
