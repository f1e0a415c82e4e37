"""``evaluate(gt_records, predictions, config) -> dict``: every figure of one evaluation.

Two protocols (``EvalConfig.protocol``): ``"coop"`` (default) is the paper's, below;
``"omni3d"`` is Omni3D's own on Omni3D data (omni3d_protocol.py): Omni3D's ground-truth
filter, the data set's own categories (no merge), 2D boxes bbox2D_trunc, and the exact
oriented-box IoU for every pair; the AP definitions below stay the same.

Protocol "coop" (written into every report, see :func:`protocol_text`):

- Ground truth is *ignored* when its ``ignore`` flag is set, its visibility is below
  ``min_visibility`` or its truncation above ``max_truncation``. A detection matched
  to ignored ground truth is neither TP nor FP; ignored ground truth does not count
  in the recall denominator. The same rules hold for every metric below.
- Classes: ``recycle_bin`` and ``garbage_bin`` both count as ``bin`` (ground truth and
  predictions of either name are matched to each other), the paper's merge
  (categories.MERGED_CLASSES); every other class is its own.
- AP3D@t (the paper's Table 1 uses t = 0.15): per image and class, greedy matching by
  score at 3D IoU ≥ t (matching.py), VOC 2010+ all-points AP (ap.py); mAP = mean over
  the classes with regular ground truth.
- 3D IoU: exact for gravity-aligned boxes in the ground truth's level frame (iou.py); a
  prediction carrying its own gravity, tilted against the ground truth's, is scored with
  the exact oriented-box IoU (iou_oriented.py).
- AP2D@0.5: the same with 2D IoU.
- Omni3D: AP3D = COCO 101-point AP averaged over 3D IoU 0.05:0.05:0.5 and the classes,
  at most 100 detections per image and class; near / medium / far = ground truth with
  camera depth (z of the centre) in [0, 10] / [10, 35] / [35, 1e5] m (the rest ignored),
  unmatched detections outside the range ignored ("all" is [0, 1e5]); Omni3D's AP2D
  = the same over 2D IoU 0.5:0.05:0.95, with COCO's small / medium / large split on the
  2D box area (px²: [0, 32²], [32², 96²], [96², 1e10]; detections by their own box's area).
- Errors (errors.py) over TP pairs of the matching at 2D IoU ≥ 0.5 (primary) and at
  3D IoU ≥ t (also reported).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..data.records import ImageRecord
from .accumulation import COOP_IGNORE_REASONS, accumulate
from .config import OMNI3D_DEPTH_RANGES, PROTOCOLS, EvalConfig
from .predictions import as_image_predictions
from .staging import TILT_TOL, same_class_ious
from .summary import build_report, errors_key, main_errors, protocol_text

# The evaluation's parts: config.py (EvalConfig), staging.py (ground truth as arrays, same-class IoUs),
# accumulation.py (matching at every row, gathered over the data set), summary.py (the report dict).
__all__ = ["COOP_IGNORE_REASONS", "OMNI3D_DEPTH_RANGES", "PROTOCOLS", "TILT_TOL", "EvalConfig", "errors_key",
           "evaluate", "main_errors", "protocol_text"]


def evaluate(gt_records: Sequence[ImageRecord], predictions: Any, config: EvalConfig | None = None, *,
             dataset_categories: Sequence[str] | None = None) -> dict:
    """Evaluate predictions against ground truth.

    Args:
        gt_records: the ground-truth images (protocol "omni3d": read with
            ``read_dataset(..., categories="dataset")``, so that every object has its Omni3D fields).
        predictions: ``{image_id: Detections}``, a list of Detections aligned with
            ``gt_records``, a list of results dicts, or ``{image_id: ImagePredictions}``
            (see predictions.as_image_predictions). Images without an entry have no detection.
        config: EvalConfig (default settings if None).
        dataset_categories: protocol "omni3d": the data set's category names predictions are
            scored under (default: those of the ground-truth objects).

    Returns:
        The report dict (JSON-serialisable; AP values are fractions in [0, 1], None where
        undefined). See report.py for its layout on disk.
    """
    cfg = config or EvalConfig()
    ids = [rec.image_id for rec in gt_records]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})[:10]
        raise ValueError(f"ground truth has duplicate image ids: {dup}")
    if cfg.protocol == "omni3d" and dataset_categories is None:
        dataset_categories = sorted({o.omni3d.category_name for rec in gt_records for o in rec.objects
                                     if o.omni3d is not None})
    preds = as_image_predictions(predictions, gt_records,
                                 dataset_categories=dataset_categories if cfg.protocol == "omni3d" else None)
    scored = cfg.omni3d_filter.category_names if cfg.protocol == "omni3d" else ()
    if scored:  # cubercnn evaluates only its CATEGORY_NAMES: other detections are not scored
        preds = {i: p.select(np.array([n in scored for n in p.class_names], dtype=bool)) for i, p in preds.items()}
    return build_report(cfg, accumulate(same_class_ious(gt_records, preds, cfg), cfg))
