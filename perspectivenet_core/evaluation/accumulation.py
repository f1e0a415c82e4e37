"""Matching and accumulation: every image's detections matched at every row, gathered over the data set.

A *row* is one matching (3D or 2D, one IoU threshold, optionally a depth or area range and a
cap on detections; matching.py). :func:`accumulate` matches each staged image at every row
and gathers all detections (class, score, TP / ignored per row), all ground truth (class,
ignored per row), the matched pairs of the two main rows (for the errors), the camera
estimates and the counts; :class:`Accumulator` turns them into per-class PR curves.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..categories import class_turns
from .ap import pr_curve
from .config import EvalConfig
from .matching import MatchRow, RowSet, match_image
from .omni3d_protocol import IGNORE_REASONS
from .staging import ImageIoUs

#: Why protocol "coop" ignores ground truth (counted in this order, each object once).
COOP_IGNORE_REASONS = ("flag", "visibility", "truncation")


def match_rows(cfg: EvalConfig) -> tuple[RowSet, dict[str, list[int]]]:
    """Every matching row of ``cfg`` and ``{report key: its row indices}``."""
    rows: list[MatchRow] = []
    index: dict[str, list[int]] = {}

    def add(key: str, new: list[MatchRow]) -> None:
        index[key] = list(range(len(rows), len(rows) + len(new)))
        rows.extend(new)

    for t in (cfg.iou_threshold, *cfg.extra_iou_thresholds):
        add(f"ap3d@{t:g}", [MatchRow("3d", t)])
    add(f"ap2d@{cfg.iou2d_threshold:g}", [MatchRow("2d", cfg.iou2d_threshold)])
    for name, rng in cfg.omni3d_depth_ranges.items():
        add(f"omni3d_{name}", [MatchRow("3d", t, rng, cfg.omni3d_max_dets) for t in cfg.omni3d_iou_thresholds])
    add("omni3d_2d", [MatchRow("2d", t, None, cfg.omni3d_max_dets) for t in cfg.omni3d_iou2d_thresholds])
    for name, rng in cfg.omni3d_area_ranges.items():
        add(f"omni3d_2d_{name}", [MatchRow("2d", t, rng, cfg.omni3d_max_dets, range_of="area")
                                  for t in cfg.omni3d_iou2d_thresholds])
    return RowSet(rows), index


class Accumulator:
    """All detections (class, score, tp and ignored per row) and all ground truth (class, ignored per row)."""

    def __init__(self, *, det_class: np.ndarray, scores: np.ndarray, tp: np.ndarray, ignored: np.ndarray,
                 gt_class: np.ndarray, gt_ignored: np.ndarray) -> None:
        self.det_class, self.scores, self.tp, self.ignored = det_class, scores, tp, ignored
        self.n_gt = {c: (~gt_ignored[:, gt_class == c]).sum(1) for c in sorted(set(gt_class) | set(det_class))}
        self._cache: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _sorted(self, cls: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(scores (D,), tp (R, D), ignored (R, D)) of one class, by decreasing score (stable); cached."""
        if cls not in self._cache:
            (idx,) = np.nonzero(self.det_class == cls)
            idx = idx[np.argsort(-self.scores[idx], kind="stable")]
            self._cache[cls] = self.scores[idx], self.tp[:, idx], self.ignored[:, idx]
        return self._cache[cls]

    def curves(self, cls: str, row: int) -> tuple[np.ndarray, np.ndarray]:
        """(precision, recall) of one class and row (ap.pr_curve)."""
        scores, tp, ignored = self._sorted(cls)
        return pr_curve(scores, tp[row], ignored[row], int(self.n_gt[cls][row]))


@dataclass
class Accumulated:
    """What the report is computed from (see the module doc)."""

    rows: RowSet
    index: dict[str, list[int]]  # report key → row indices
    acc: Accumulator
    pairs: dict[str, list]  # "2d", "3d": per image (pred / gt points, pred / gt boxes3d, turns, gt boxes2d)
    cam: list  # per image with a camera estimate: (pred pitch, gt pitch, pred roll, gt roll)
    counts: dict


def accumulate(images: Sequence[ImageIoUs], cfg: EvalConfig) -> Accumulated:
    """Match every staged image at every row of ``cfg`` and gather the results over the data set."""
    rows, index = match_rows(cfg)
    pairs = {"2d": [], "3d": []}
    main_rows = {"3d": index[f"ap3d@{cfg.iou_threshold:g}"][0], "2d": index[f"ap2d@{cfg.iou2d_threshold:g}"][0]}
    det_parts, gt_parts, cam = [], [], []
    for image in images:
        rec, gt, pr, gt_cls, pr_cls = image.rec, image.gt, image.pred, image.gt_classes, image.pred_classes
        codes = {c: i for i, c in enumerate(sorted(set(gt_cls) | set(pr_cls)))}
        b = pr.boxes2d
        m = match_image(rows, image.ious, pr.scores, pr.depth, gt["ignore"], gt["depth"],
                        np.array([codes[c] for c in pr_cls], dtype=np.int64),
                        np.array([codes[c] for c in gt_cls], dtype=np.int64),
                        det_area=(b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), gt_area=gt["area"])
        det_parts.append((pr_cls, pr.scores, m.tp, m.ignored))
        gt_parts.append((gt_cls, m.gt_ignored, gt["reasons"], gt["dropped"], gt.get("dropped_category", 0)))
        if pr.pitch is not None and pr.roll is not None:
            cam.append((pr.pitch, rec.pitch, pr.roll, rec.roll))
        for kind, row in main_rows.items():
            (d,) = np.nonzero(m.tp[row])
            if len(d):
                g = m.gt_index[row, d]
                turns = np.array([class_turns(c) for c in np.asarray(gt_cls, dtype=object)[g]], dtype=np.int64)
                pairs[kind].append((pr.points[d], gt["points"][g], pr.boxes3d[d], gt["boxes3d"][g], turns,
                                    gt["boxes2d"][g]))
    R = len(rows)
    det_class = np.concatenate([p[0] for p in det_parts]) if det_parts else np.zeros(0, dtype=object)
    acc = Accumulator(
        det_class=det_class.astype(object), scores=np.concatenate([np.zeros(0)] + [p[1] for p in det_parts]),
        tp=np.concatenate([np.zeros((R, 0), bool)] + [p[2] for p in det_parts], axis=1),
        ignored=np.concatenate([np.zeros((R, 0), bool)] + [p[3] for p in det_parts], axis=1),
        gt_class=np.concatenate([np.zeros(0, dtype=object)] + [p[0] for p in gt_parts]).astype(object),
        gt_ignored=np.concatenate([np.zeros((R, 0), bool)] + [p[1] for p in gt_parts], axis=1))
    reasons = IGNORE_REASONS if cfg.protocol == "omni3d" else COOP_IGNORE_REASONS
    pred_counts = {c: int((det_class == c).sum()) for c in sorted(set(det_class))}
    counts = {
        "images": len(images), "gt_objects": int(sum(len(p[0]) for p in gt_parts)),
        "predictions": int(len(det_class)),
        "gt_ignored": {r: int(sum(p[2][r].sum() for p in gt_parts)) for r in reasons},
        "predictions_per_class": pred_counts,
    }
    if cfg.protocol == "omni3d":
        counts["gt_dropped_no_2d_box"] = int(sum(p[3] for p in gt_parts))
        counts["gt_dropped_category"] = int(sum(p[4] for p in gt_parts))
    return Accumulated(rows, index, acc, pairs, cam, counts)
