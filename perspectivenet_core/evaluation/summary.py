"""The report dict of one evaluation: AP per class and key, Omni3D's summary, errors, camera, PR curves.

:func:`build_report` computes every figure from the accumulated matches (accumulation.py);
:func:`protocol_text` writes the rules in words; report.py writes the dict to disk.
"""
from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from ..categories import MAIN_CLASSES
from .accumulation import Accumulated, Accumulator
from .ap import coco_ap, voc_ap
from .config import EvalConfig, merges
from .errors import camera_errors, summarize_matches


def errors_key(kind: str, threshold: float) -> str:
    """The report's ``errors`` key of the pairs matched in ``kind`` ("2d" or "3d") at IoU ``threshold``."""
    if kind not in ("2d", "3d"):
        raise ValueError(f"errors_key: kind must be '2d' or '3d'; got {kind!r}")
    return f"match_{kind}@{threshold:g}"


def main_errors(report: dict) -> dict:
    """The errors of a report's main pairs: the detections matched in 2D at its ``iou2d_threshold``."""
    return report["errors"][errors_key("2d", report["config"]["iou2d_threshold"])]


def _nan_to_none(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def _mean(values: list[float]) -> float | None:
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else None


def build_report(cfg: EvalConfig, accumulated: Accumulated) -> dict:
    """Every figure of the evaluation as a JSON-serialisable dict (AP as fractions, None where undefined)."""
    index, acc, pairs, cam = accumulated.index, accumulated.acc, accumulated.pairs, accumulated.cam
    counts = accumulated.counts
    classes = list(acc.n_gt)
    main = MAIN_CLASSES if merges(cfg) else tuple(c for c in MAIN_CLASSES if c != "bin")
    report: dict[str, Any] = {"config": asdict(cfg), "protocol": protocol_text(cfg), "counts": counts}
    main_key = f"ap3d@{cfg.iou_threshold:g}"
    for key in [k for k in index if k.startswith("ap")]:
        row = index[key][0]
        per_class = {c: _nan_to_none(voc_ap(*acc.curves(c, row), int(acc.n_gt[c][row]))) for c in classes}
        per_class = {c: v for c, v in per_class.items() if acc.n_gt[c][row] > 0}
        report[key] = {
            "per_class": per_class, "mAP": _mean(list(per_class.values())),
            "main_classes": {c: per_class.get(c) for c in main},
            "main_mAP": _mean([per_class.get(c) for c in main]),
            "n_gt": {c: int(acc.n_gt[c][row]) for c in per_class},
        }
    report["main"] = {"metric": main_key, "mAP": report[main_key]["main_mAP"], "mAP_all": report[main_key]["mAP"]}
    report["omni3d"] = _omni3d(cfg, index, acc, classes)
    report["errors"] = {errors_key("2d", cfg.iou2d_threshold): _pairs_summary(pairs["2d"]),
                        errors_key("3d", cfg.iou_threshold): _pairs_summary(pairs["3d"])}
    report["camera"] = camera_errors(*(np.array(c, dtype=np.float64).reshape(-1) for c in zip(*cam))) if cam \
        else {"n_images": 0, "pitch_deg": None, "roll_deg": None}
    report["curves"] = {}
    row = index[main_key][0]
    for c in classes:
        if acc.n_gt[c][row] > 0:
            p, r = acc.curves(c, row)
            keep = np.unique(np.linspace(0, len(p) - 1, min(len(p), cfg.curve_points)).round().astype(int)) \
                if len(p) else np.zeros(0, dtype=int)
            report["curves"][c] = {"precision": p[keep].tolist(), "recall": r[keep].tolist()}
    return report


def _omni3d(cfg: EvalConfig, index: dict[str, list[int]], acc: Accumulator, classes: list[str]) -> dict:
    out: dict[str, Any] = {}
    for name in [*cfg.omni3d_depth_ranges, "2d", *(f"2d_{a}" for a in cfg.omni3d_area_ranges)]:
        per_class: dict[str, float] = {}
        per_threshold: dict[str, list[float]] = {}
        for t_idx, row in enumerate(index[f"omni3d_{name}"]):
            for c in classes:
                n_gt = int(acc.n_gt[c][row])
                if n_gt:
                    p, r = acc.curves(c, row)
                    per_threshold.setdefault(c, []).append(coco_ap(p, r, n_gt))
        per_class = {c: float(np.mean(v)) for c, v in per_threshold.items()}
        out[name] = {"AP": _mean(list(per_class.values())), "per_class": per_class}
    thr = list(cfg.omni3d_iou_thresholds)
    summary = {"AP3D": out["all"]["AP"], "AP2D": out["2d"]["AP"]}
    for label, key in (("AP3D-N", "near"), ("AP3D-M", "medium"), ("AP3D-F", "far")):
        summary[label] = out.get(key, {}).get("AP")
    for kind, key, wanted, thresholds in (("AP3D", "omni3d_all", (0.15, 0.25, 0.5), thr),
                                          ("AP2D", "omni3d_2d", (0.5, 0.75), list(cfg.omni3d_iou2d_thresholds))):
        for t in wanted:
            if t in thresholds:
                row = index[key][thresholds.index(t)]
                vals = [coco_ap(*acc.curves(c, row), int(acc.n_gt[c][row])) for c in classes if acc.n_gt[c][row]]
                summary[f"{kind}@{int(round(t * 100))}"] = _mean(vals)
    for label, key in (("AP2D-S", "2d_small"), ("AP2D-M", "2d_medium"), ("AP2D-L", "2d_large")):
        summary[label] = out.get(key, {}).get("AP")
    return {"summary": summary, "ranges": out}


def _pairs_summary(pairs: list) -> dict:
    if not pairs:
        empty = (np.zeros((0, 9, 2)), np.zeros((0, 9, 2)), np.zeros((0, 7)), np.zeros((0, 7)),
                 np.zeros(0, dtype=np.int64), np.zeros((0, 4)))
        return summarize_matches(*empty)
    return summarize_matches(*(np.concatenate(x) for x in zip(*pairs)))


def protocol_text(cfg: EvalConfig) -> list[str]:
    """The rules of this evaluation, in words, for the report."""
    rng = ", ".join(f"{k} [{lo:g}, {hi:g}] m" for k, (lo, hi) in cfg.omni3d_depth_ranges.items())
    areas = ", ".join(f"{k} [{lo:g}, {hi:g}] px²" for k, (lo, hi) in cfg.omni3d_area_ranges.items())
    f = cfg.omni3d_filter
    if cfg.protocol == "omni3d":
        head = [
            "Protocol 'omni3d' (Omni3D's own, cubercnn/data/datasets.py is_ignore and tools/train_net.py do_test): "
            "ground truth is ignored when behind the camera, not valid3D, with a dimension <= 0, lidar_pts == 0 or "
            f"segmentation_pts == 0 (-1 = unavailable), depth_error > {f.max_depth_error:g}, a 2D height "
            f"(bbox2D_trunc, else bbox2D_proj) <= {f.min_height_thres:g} or >= {f.max_height_thres:g} x the image "
            "height, "
            f"truncation >= {f.truncation_thres:g} or visibility <= {f.visibility_thres:g} (when >= 0); ground truth "
            "with no 2D box at all is dropped. A detection matched to ignored ground truth is neither TP nor FP.",
            "Classes: the data set's own categories, as they are (no merge)" +
            (f", only {', '.join(f.category_names)} scored (other annotations left out, other detections not "
             "scored)" if f.category_names else "") +
            "; predictions of our classes count as the one data set category that maps to them. 2D boxes: "
            "bbox2D_trunc, else bbox2D_proj, else bbox2D_tight. 3D IoU: exact IoU of the oriented boxes "
            "(center_cam, dimensions, R_cam) for every pair.",
        ]
    else:
        head = [
            f"Ignored ground truth: ignore flag set, or visibility < {cfg.min_visibility:g}, or truncation > "
            f"{cfg.max_truncation:g}. A detection matched to ignored ground truth is neither TP nor FP; ignored "
            "ground truth is not in the recall denominator. Same rules for every metric.",
            "Classes: " + ("recycle_bin and garbage_bin are merged into 'bin' (ground truth and predictions)."
                           if cfg.merge_classes else "no classes merged.") +
            " 3D IoU: exact for gravity-aligned boxes; the exact oriented-box IoU for a prediction tilted against "
            "the ground truth's gravity.",
        ]
    return head + [
        "Matching: per image and class, detections by decreasing score take the unmatched ground truth with "
        "the best IoU >= threshold (regular ground truth before ignored); a second detection of a matched "
        "object is a false positive.",
        f"AP3D@{cfg.iou_threshold:g} (main), @" + ", @".join(f"{t:g}" for t in cfg.extra_iou_thresholds) +
        f" and AP2D@{cfg.iou2d_threshold:g}: VOC 2010+ all-points AP; mAP = mean over classes with ground truth.",
        f"Omni3D AP3D: COCO 101-point AP over 3D IoU {cfg.omni3d_iou_thresholds[0]:g}:"
        f"{cfg.omni3d_iou_thresholds[-1]:g}, <= {cfg.omni3d_max_dets} detections per image and class; depth "
        f"(camera z of the centre) ranges {rng}; ground truth outside a range and unmatched detections outside "
        f"it are ignored. Omni3D AP2D: the same over 2D IoU 0.5:0.95, and by 2D box area {areas}.",
        f"Errors: over true positives of the 2D IoU >= {cfg.iou2d_threshold:g} matching (also given for the 3D "
        f"IoU >= {cfg.iou_threshold:g} matching). Perspective-point error = mean Euclidean pixel distance over "
        "the 9 points, averaged over pairs; the symmetry-aware figures (pp_px_sym, yaw_deg_sym) compare with the "
        "GT's equivalent labelling nearest to the prediction (categories.SYMMETRY_TURNS). Yaw error modulo 2pi "
        "(and modulo pi). Boxes are compared in the "
        "ground truth's level frame.",
    ]
