"""Where the error is: evaluation with one predicted quantity replaced by the ground truth, and the other way.

MonoDLE (Ma et al., CVPR 2021, Table 1) showed on KITTI that replacing the predicted depth by the
ground truth lifts AP far more than replacing the orientation: the study tells which head the next
work should go to. Here every detection matched to a ground-truth object (same class, 2D IoU ≥ 0.5;
for the class oracle any class) gets one quantity of that object:

- ``class_box2d``: its class and 2D box;
- ``distance``: its centre moved along its own ray to the object's distance from the camera;
- ``size``: the object's extents;
- ``yaw``: the object's yaw;
- ``points``: the object's perspective points, and the centre turned onto the object's centre ray
  at the predicted distance (PerspectiveNet places the centre by backprojecting its centre point).

:func:`oracle_study` evaluates the predictions as they are, with each quantity from the ground
truth, with all of them, and with all of them but one (the prediction put back); unmatched
detections (false positives) stay as predicted throughout. Boxes are compared in the ground truth's
level frame, so predictions made with the ground truth's camera pitch and roll are the ones to use;
the learned camera is its own row (:func:`camera_row`).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..data.records import ImageRecord
from ..geometry import level_to_camera, rot_y
from .config import EvalConfig
from .evaluator import evaluate
from .iou import iou2d
from .predictions import ImagePredictions, as_image_predictions

QUANTITIES = ("class_box2d", "distance", "size", "yaw", "points")
#: 2D IoU at which a detection counts as finding a ground-truth object.
MATCH_IOU = 0.5


def _match(pred: ImagePredictions, rec: ImageRecord, any_class: bool) -> list[tuple[int, int]]:
    """Greedy by score: (detection, object) pairs at 2D IoU ≥ MATCH_IOU, same class unless ``any_class``."""
    objects = [k for k, o in enumerate(rec.objects) if not o.ignore]
    if not len(pred) or not objects:
        return []
    gt_boxes = np.stack([rec.objects[k].box2d for k in objects])
    iou = iou2d(np.asarray(pred.boxes2d, dtype=np.float64), gt_boxes)
    taken: set[int] = set()
    pairs = []
    for d in np.argsort(-np.asarray(pred.scores), kind="stable"):
        best, best_iou = None, MATCH_IOU
        for j, k in enumerate(objects):
            if k in taken or iou[d, j] < best_iou:
                continue
            if not any_class and rec.objects[k].category != pred.class_names[d]:
                continue
            best, best_iou = k, iou[d, j]
        if best is not None:
            taken.add(best)
            pairs.append((int(d), best))
    return pairs


def replace(pred: ImagePredictions, rec: ImageRecord, quantities: Sequence[str]) -> ImagePredictions:
    """``pred`` with ``quantities`` (of :data:`QUANTITIES`) of each matched detection from the ground truth."""
    unknown = sorted(set(quantities) - set(QUANTITIES))
    if unknown:
        raise ValueError(f"unknown oracle quantities {unknown}; expected some of {QUANTITIES}")
    out = dataclasses.replace(pred, class_names=list(pred.class_names), boxes2d=np.array(pred.boxes2d, dtype=float),
                              boxes3d=np.array(pred.boxes3d, dtype=float), points=np.array(pred.points, dtype=float),
                              depth=np.array(pred.depth, dtype=float),
                              rotations=None if pred.rotations is None else np.array(pred.rotations, dtype=float))
    for d, k in _match(pred, rec, any_class="class_box2d" in quantities):
        obj = rec.objects[k]
        box = out.boxes3d[d]
        if "class_box2d" in quantities:
            out.class_names[d], out.boxes2d[d] = obj.category, obj.box2d
        if "points" in quantities:
            out.points[d] = obj.points
            box[:3] = obj.box3d[:3] / np.linalg.norm(obj.box3d[:3]) * np.linalg.norm(box[:3])
        if "distance" in quantities:
            box[:3] *= np.linalg.norm(obj.box3d[:3]) / max(np.linalg.norm(box[:3]), 1e-9)
        if "size" in quantities:
            box[3:6] = obj.box3d[3:6]
        if "yaw" in quantities:
            box[6] = obj.box3d[6]
            if out.rotations is not None:  # the box axes in the GT level frame: a yaw about its vertical
                out.rotations[d] = np.asarray(rot_y(np.array(box[6])), dtype=float)
        out.depth[d] = float(level_to_camera(box[:3], np.array(rec.pitch), np.array(rec.roll))[2])
    return out


def _figures(report: dict) -> dict[str, float | None]:
    errors = report["errors"]["match_2d@0.5"]

    def mean(key: str) -> float | None:
        value = errors.get(key)
        return None if value is None else round(float(value["mean"]), 3)

    return {"mAP3D": report["main"]["mAP"], "metric": report["main"]["metric"],
            "AP2D@0.5": report["ap2d@0.5"]["main_mAP"],
            "yaw_sym_deg": mean("yaw_deg_sym"), "pp_px_sym": mean("pp_px_sym"), "distance_rel": mean("distance_rel")}


def oracle_study(gt_records: Sequence[ImageRecord], predictions: Any, config: EvalConfig | None = None
                 ) -> dict[str, dict[str, float | None]]:
    """Figures of each row: ``predicted``, ``gt <q>`` per quantity, ``all gt``, ``all gt but <q>`` per quantity."""
    preds = as_image_predictions(predictions, gt_records)
    by_id = {rec.image_id: rec for rec in gt_records}
    rows = [("predicted", ())] + [(f"gt {q}", (q,)) for q in QUANTITIES] + [("all gt", QUANTITIES)]
    rows += [(f"all gt but {q}", tuple(x for x in QUANTITIES if x != q)) for q in QUANTITIES]
    out = {}
    for name, quantities in rows:
        changed = {i: replace(p, by_id[i], quantities) if quantities else p for i, p in preds.items()}
        out[name] = _figures(evaluate(gt_records, changed, config))
    return out


def camera_row(gt_records: Sequence[ImageRecord], learned_camera_predictions: Any,
               config: EvalConfig | None = None) -> dict[str, float | None]:
    """The figures of predictions made with the model's own camera pitch and roll (compare: ``predicted``)."""
    return _figures(evaluate(gt_records, learned_camera_predictions, config))


def markdown_table(rows: Mapping[str, Mapping[str, float | None]]) -> str:
    """The study as a table (AP in %, errors in their units)."""
    keys = ("mAP3D", "AP2D@0.5", "yaw_sym_deg", "pp_px_sym", "distance_rel")
    metric = next(iter(rows.values()), {}).get("metric", "ap3d")
    head = (f"| predictions | mAP ({metric}) | AP2D@0.5 | yaw error, sym. (deg) | perspective points, sym. (px) "
            "| distance error (rel.) |")
    lines = [head, "|---|---|---|---|---|---|"]
    for name, figures in rows.items():
        cells = []
        for key in keys:
            value = figures.get(key)
            cells.append("–" if value is None else (f"{100 * value:.1f}" if key.startswith(("mAP", "AP")) else
                                                    f"{value:.3g}"))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
