"""Greedy matching of one image's detections of one class to its ground truth.

Protocol (SUN RGB-D / CooP / PerspectiveNet, and COCO's for the ignore rules)::

    detections are visited by decreasing score (ties: input order);
    each takes the unmatched ground truth with the best IoU ≥ threshold,
      preferring ground truth that is not ignored (COCO: a detection falls back on
      an ignored object only when no regular one is left above the threshold);
    a detection matched to regular ground truth is a true positive; a second
      detection of an already matched object finds it taken: false positive
      (unless it falls back on another object);
    a detection matched to ignored ground truth is *ignored*: neither TP nor FP;
    an unmatched detection is a false positive, except where the row says that
      unmatched detections outside its depth range, or beyond its max-detections
      cap, are ignored (Omni3D's near / medium / far and maxDets rules).

Many *rows* (an IoU kind, a threshold, a depth range, a cap) are matched in one pass:
the loop over detections is shared and every numpy operation covers all rows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Offset that makes every regular ground truth outrank every ignored one in the greedy choice.
_PREFER_REGULAR = 2.0


@dataclass(frozen=True)
class MatchRow:
    """One matching setting."""

    kind: str  # "3d" or "2d": which IoU matrix the row uses
    threshold: float  # a match needs IoU ≥ threshold
    depth_range: tuple[float, float] | None = None  # (lo, hi): GT outside → ignored (Omni3D), see range_of
    max_dets: int | None = None  # detections ranked beyond this (per image and class) are left out
    range_of: str = "depth"  # what depth_range bounds: "depth" (metres) or the 2D box "area" (px², COCO's)

    def __post_init__(self) -> None:
        if self.range_of not in ("depth", "area"):
            raise ValueError(f"MatchRow.range_of must be 'depth' or 'area'; got {self.range_of!r}")


class RowSet:
    """The rows of one evaluation as arrays, prepared once for all groups."""

    def __init__(self, rows: list[MatchRow]):
        if not rows:
            raise ValueError("RowSet needs at least one MatchRow")
        self.rows = list(rows)
        self.kinds = sorted({r.kind for r in rows})
        self.kind_index = np.array([self.kinds.index(r.kind) for r in rows])
        self.threshold = np.array([r.threshold for r in rows], dtype=np.float64)
        self.lo = np.array([-np.inf if r.depth_range is None else r.depth_range[0] for r in rows])
        self.hi = np.array([np.inf if r.depth_range is None else r.depth_range[1] for r in rows])
        self.max_dets = np.array([np.iinfo(np.int64).max if r.max_dets is None else r.max_dets for r in rows])
        self.on_area = np.array([r.range_of == "area" for r in rows])

    def __len__(self) -> int:
        return len(self.rows)


@dataclass
class GroupMatch:
    """Matching result of one (image, class) group for every row.

    tp, ignored (np.ndarray[R, D] bool): per row, per detection in the group's input order.
    gt_index (np.ndarray[R, D] int): matched ground-truth index, −1 when unmatched.
    n_gt (np.ndarray[R] int): regular (not ignored) ground truth per row.
    gt_ignored (np.ndarray[R, G] bool): whether each ground truth is ignored in each row.
    """

    tp: np.ndarray
    ignored: np.ndarray
    gt_index: np.ndarray
    n_gt: np.ndarray
    gt_ignored: np.ndarray


def _rank_within_class(order: np.ndarray, det_class: np.ndarray) -> np.ndarray:
    """Rank of each detection by score among the detections of its class (0 = best)."""
    D = len(order)
    cls_sorted = det_class[order]
    by = np.argsort(cls_sorted, kind="stable")
    blocks = cls_sorted[by]
    starts = np.concatenate([[0], np.nonzero(blocks[1:] != blocks[:-1])[0] + 1])
    pos = np.arange(D) - np.repeat(starts, np.diff(np.concatenate([starts, [D]])))
    rank = np.empty(D, dtype=np.int64)
    rank[order[by]] = pos
    return rank


def match_image(
    rows: RowSet,
    ious: dict[str, np.ndarray],
    scores: np.ndarray,
    det_depth: np.ndarray,
    gt_ignore: np.ndarray,
    gt_depth: np.ndarray,
    det_class: np.ndarray | None = None,
    gt_class: np.ndarray | None = None,
    *,
    det_area: np.ndarray | None = None,
    gt_area: np.ndarray | None = None,
) -> GroupMatch:
    """Match one image's detections against its ground truth, class by class, for all rows.

    Args:
        rows: the R settings.
        ious: ``{"3d": np.ndarray[D, G], "2d": np.ndarray[D, G]}`` (the kinds the rows use).
        scores (np.ndarray[D]): detection scores. det_depth (np.ndarray[D]): detection
            depths (camera z of the centre, metres).
        gt_ignore (np.ndarray[G] bool): ground truth ignored by the ignore rules.
        gt_depth (np.ndarray[G]): ground-truth depths.
        det_class (np.ndarray[D] int), gt_class (np.ndarray[G] int): classes; a detection
            only matches ground truth of its class (None: all one class). Greedy order and
            the max-detections cap are per class, so this equals matching class by class.
        det_area (np.ndarray[D]), gt_area (np.ndarray[G]): 2D box areas (px²), for rows whose
            range bounds the area (None: zeros).

    Returns:
        GroupMatch (with ``gt_ignored`` (R, G): the ignore state of each GT per row).
    """
    R, D, G = len(rows), len(scores), len(gt_ignore)
    det_class = np.zeros(D, dtype=np.int64) if det_class is None else np.asarray(det_class)
    gt_class = np.zeros(G, dtype=np.int64) if gt_class is None else np.asarray(gt_class)
    lo, hi = rows.lo[:, None], rows.hi[:, None]
    det_area = np.zeros(D) if det_area is None else np.asarray(det_area, dtype=np.float64)
    gt_area = np.zeros(G) if gt_area is None else np.asarray(gt_area, dtype=np.float64)
    gt_value = np.where(rows.on_area[:, None], gt_area[None], gt_depth[None])  # (R, G): what the range bounds
    det_value = np.where(rows.on_area[:, None], det_area[None], det_depth[None])  # (R, D)
    ignore = gt_ignore[None] | (gt_value < lo) | (gt_value > hi)  # (R, G)
    det_out = (det_value < lo) | (det_value > hi)  # (R, D): ignored when unmatched
    order = np.argsort(-scores, kind="stable")
    if D > rows.max_dets.min():
        excluded = _rank_within_class(order, det_class)[None] >= rows.max_dets[:, None]  # (R, D)
    else:
        excluded = np.zeros((R, D), dtype=bool)
    n_gt = (~ignore).sum(1)
    gt_index = np.full((R, D), -1, dtype=np.int64)
    if D and G:
        stack = np.stack([ious[k] for k in rows.kinds])  # (K, D, G)
        iou = stack[rows.kind_index][:, order]  # (R, D, G), score order
        valid = (iou >= rows.threshold[:, None, None]) & (det_class[order][:, None] == gt_class[None])
        key = np.where(valid, iou + _PREFER_REGULAR * ~ignore[:, None, :], -1.0)
        key[excluded[:, order]] = -1.0
        taken = np.zeros((R, G), dtype=bool)
        ar = np.arange(R)
        for step, d in enumerate(order):
            k = np.where(taken, -1.0, key[:, step])
            m = k.argmax(1)
            ok = k[ar, m] >= 0
            gt_index[ok, d] = m[ok]
            taken[ar[ok], m[ok]] = True
    matched = gt_index >= 0
    on_ignored = matched & np.take_along_axis(ignore, np.clip(gt_index, 0, None), 1) if G else matched
    tp = matched & ~on_ignored
    ignored = on_ignored | (~matched & det_out) | excluded
    return GroupMatch(tp=tp, ignored=ignored, gt_index=gt_index, n_gt=n_gt, gt_ignored=ignore)


def match_same_class(iou: np.ndarray, scores: np.ndarray, det_class: np.ndarray, gt_class: np.ndarray,
                     threshold: float) -> np.ndarray:
    """:func:`match_image` with one row and no ignore rules: each detection's matched ground truth.

    Detections by decreasing score (ties: input order) take the unmatched ground truth of their
    class with the best IoU ≥ ``threshold`` (ties: the first).

    Args:
        iou (np.ndarray[D, G]): the IoUs (2D or 3D) of detections and ground truth.
        scores (np.ndarray[D]): detection scores.
        det_class (np.ndarray[D]), gt_class (np.ndarray[G]): class labels (names or ids).
        threshold: the least IoU of a match.

    Returns:
        np.ndarray[D] int: the ground-truth index matched to each detection (input order), −1 if none.

    >>> match_same_class(np.array([[0.6, 0.7], [0.9, 0.0]]), np.array([0.5, 0.8]), np.array(["a", "a"]),
    ...                  np.array(["a", "a"]), 0.5)
    array([1, 0])
    """
    D, G = np.shape(iou)
    codes = {c: k for k, c in enumerate(sorted({*np.asarray(det_class).tolist(), *np.asarray(gt_class).tolist()}))}
    m = match_image(RowSet([MatchRow("2d", threshold)]), {"2d": np.asarray(iou, dtype=np.float64)},
                    np.asarray(scores, dtype=np.float64), np.zeros(D), np.zeros(G, dtype=bool), np.zeros(G),
                    np.array([codes[c] for c in np.asarray(det_class).tolist()], dtype=np.int64),
                    np.array([codes[c] for c in np.asarray(gt_class).tolist()], dtype=np.int64))
    return m.gt_index[0]
