"""Precision–recall curves and average precision (VOC all-points and COCO 101-point).

Convention::

    detections of one class over all images, sorted by decreasing score; ignored
    detections are dropped; the curve has one point per distinct score, after all
    detections of that score (so AP does not depend on the order of tied detections;
    COCO's code instead keeps their mergesort order — identical without ties):
    recall    = cumTP / n_gt        (n_gt = regular, not ignored, ground truth)
    precision = cumTP / (cumTP + cumFP)

    VOC 2010+ ("all points", SUN RGB-D / CooP / PerspectiveNet):
        precision made monotone (p(r) = max over r' ≥ r), AP = Σ Δrecall · p
    COCO / Omni3D (101 points): AP = mean over r ∈ {0, 0.01, …, 1} of the monotone
        precision at the first point reaching recall r (0 where none does)

A class without regular ground truth has no AP (NaN); a class with ground truth but
no (non-ignored) detection has AP 0.
"""
from __future__ import annotations

import numpy as np

#: COCO's recall thresholds 0:0.01:1.
COCO_RECALL_THRESHOLDS = np.linspace(0.0, 1.0, 101)


def pr_curve(scores: np.ndarray, tp: np.ndarray, ignored: np.ndarray, n_gt: int) -> tuple[np.ndarray, np.ndarray]:
    """Precision and recall at each distinct score, in decreasing score order.

    Args:
        scores (np.ndarray[D]), tp (np.ndarray[D] bool), ignored (np.ndarray[D] bool):
            one class's detections over all images.
        n_gt: regular ground truth of the class.

    Returns:
        precision, recall (np.ndarray[S]) at the S distinct scores of the non-ignored
        detections; recall is NaN when ``n_gt == 0``.

    >>> pr_curve(np.array([0.9, 0.5, 0.5]), np.array([True, False, True]), np.zeros(3, bool), 2)
    (array([1.        , 0.66666667]), array([0.5, 1. ]))
    """
    scores = np.asarray(scores, dtype=np.float64)
    order = np.argsort(-scores, kind="stable")
    keep = ~np.asarray(ignored, dtype=bool)[order]
    hits = np.asarray(tp, dtype=bool)[order][keep]
    s = scores[order][keep]
    last = np.concatenate([s[1:] != s[:-1], [True]]) if len(s) else np.zeros(0, dtype=bool)
    ctp = np.cumsum(hits, dtype=np.float64)[last]
    cfp = np.cumsum(~hits, dtype=np.float64)[last]
    precision = ctp / np.maximum(ctp + cfp, 1.0)
    recall = ctp / n_gt if n_gt > 0 else np.full_like(ctp, np.nan)
    return precision, recall


def voc_ap(precision: np.ndarray, recall: np.ndarray, n_gt: int) -> float:
    """VOC 2010+ all-points AP: area under the monotone precision–recall curve.

    >>> # 2 GT; detections TP, FP, TP → recall .5, .5, 1; precision 1, .5, .667
    >>> round(voc_ap(np.array([1, 0.5, 2 / 3]), np.array([0.5, 0.5, 1.0]), 2), 4)
    0.8333
    """
    if n_gt <= 0:
        return float("nan")
    if len(precision) == 0:
        return 0.0
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[0.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    step = np.nonzero(mrec[1:] != mrec[:-1])[0]
    return float(np.sum((mrec[step + 1] - mrec[step]) * mpre[step + 1]))


def coco_ap(precision: np.ndarray, recall: np.ndarray, n_gt: int,
            recall_thresholds: np.ndarray = COCO_RECALL_THRESHOLDS) -> float:
    """COCO-style interpolated AP (Omni3D's AP3D uses it with 101 recall points).

    >>> round(coco_ap(np.array([1, 0.5, 2 / 3]), np.array([0.5, 0.5, 1.0]), 2), 4)  # 51·1 + 50·⅔, / 101
    0.835
    """
    if n_gt <= 0:
        return float("nan")
    if len(precision) == 0:
        return 0.0
    mono = np.maximum.accumulate(precision[::-1])[::-1]
    idx = np.searchsorted(recall, recall_thresholds, side="left")
    q = np.where(idx < len(mono), mono[np.minimum(idx, len(mono) - 1)], 0.0)
    return float(q.mean())
