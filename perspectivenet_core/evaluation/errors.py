"""Errors of matched detections: perspective points, 3D attributes, camera pitch and roll.

Convention::

    perspective-point error of a pair = mean over the 9 points [centre, a … h] of the
        Euclidean pixel distance ‖p̂_i − p_i‖₂; the reported figure is the mean over
        matched pairs (= the mean over all 9·N point distances), in input-image pixels
    centre error      ‖ĉ − c‖ (m)
    distance error    | ‖ĉ‖ − ‖c‖ | (m) and / ‖c‖ (relative): distance from the camera centre
    size error        |d̂ − d| per axis (dx, dy, dz) (m) and |d̂ − d| / d (relative)
    yaw error         |wrap(ŷ − y)| in [0°, 180°] (modulo 2π) and min(e, 180° − e)
                      (modulo π, for objects symmetric under a half turn)
    symmetry-aware    ``pp_px_sym`` / ``yaw_deg_sym``: the same against the GT's equivalent
                      labelling nearest to the prediction (geometry.symmetry; the class's
                      order of symmetry, categories.SYMMETRY_TURNS); the fixed-order figures
                      are the paper's and stay comparable with it
    relative PP error the pair's perspective-point error / its GT 2D box diagonal (``pp_rel_diag``)
    pitch / roll      |wrap(p̂ − p)| in degrees, once per image that has a prediction

Boxes are compared in the ground truth's level frame (see predictions.py).
"""
from __future__ import annotations

import numpy as np

from ..geometry import best_relabelled_points, symmetric_yaw_error, wrap_angle

#: Bin edges (px) of the perspective-point error histogram; the last bin collects the rest.
PP_HIST_EDGES = np.concatenate([np.arange(0.0, 50.0, 2.0), [50.0, np.inf]])


def perspective_point_errors(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-point Euclidean pixel distances.

    Args:
        pred, gt (np.ndarray[N, 9, 2]): perspective points of matched pairs.

    Returns:
        np.ndarray[N, 9] distances in pixels.

    >>> gt = np.zeros((1, 9, 2)); pred = gt.copy(); pred[0, :, 0] = 3.0; pred[0, 0] = (3.0, 4.0)
    >>> perspective_point_errors(pred, gt).mean(1)  # (5 + 8 · 3) / 9
    array([3.22222222])
    """
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.shape[1:] != (9, 2):
        raise ValueError(f"Expected two arrays of shape (N, 9, 2); got {pred.shape} and {gt.shape}")
    return np.linalg.norm(pred - gt, axis=-1)


def angle_error_deg(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """|wrap(pred − gt)| in degrees, in [0, 180].

    >>> angle_error_deg(np.array([np.pi - 0.1]), np.array([-np.pi + 0.1])).round(4)
    array([11.4592])
    """
    diff = wrap_angle(np.asarray(pred, dtype=np.float64) - np.asarray(gt, dtype=np.float64))
    return np.degrees(np.abs(diff))


def box_errors(pred: np.ndarray, gt: np.ndarray) -> dict[str, np.ndarray]:
    """Attribute errors of matched 3D boxes.

    Args:
        pred, gt (np.ndarray[N, 7]): boxes in the ground truth's level frame.

    Returns:
        dict of arrays: ``center_m`` (N), ``distance_m`` (N), ``distance_rel`` (N),
        ``size_m`` (N, 3), ``size_rel`` (N, 3), ``yaw_deg`` (N), ``yaw_sym_deg`` (N).
    """
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 2 or pred.shape[1] != 7:
        raise ValueError(f"Expected two arrays of shape (N, 7); got {pred.shape} and {gt.shape}")
    dist_p, dist_g = np.linalg.norm(pred[:, :3], axis=1), np.linalg.norm(gt[:, :3], axis=1)
    yaw = angle_error_deg(pred[:, 6], gt[:, 6])
    size = np.abs(pred[:, 3:6] - gt[:, 3:6])
    return {
        "center_m": np.linalg.norm(pred[:, :3] - gt[:, :3], axis=1),
        "distance_m": np.abs(dist_p - dist_g),
        "distance_rel": np.abs(dist_p - dist_g) / np.maximum(dist_g, 1e-9),
        "size_m": size,
        "size_rel": size / np.maximum(gt[:, 3:6], 1e-9),
        "yaw_deg": yaw,
        "yaw_sym_deg": np.minimum(yaw, 180.0 - yaw),
    }


def _stats(x: np.ndarray) -> dict[str, float | None]:
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return {"mean": None, "median": None}
    return {"mean": float(x.mean()), "median": float(np.median(x))}


def summarize_matches(pred_points: np.ndarray, gt_points: np.ndarray, pred_boxes: np.ndarray,
                      gt_boxes: np.ndarray, turns: np.ndarray | None = None,
                      gt_boxes2d: np.ndarray | None = None) -> dict:
    """Perspective-point and 3D attribute error figures of N matched pairs.

    ``turns`` (np.ndarray[N] of 1, 2, 4; default all 1) gives each pair's order of symmetry for
    the symmetry-aware figures; ``gt_boxes2d`` (np.ndarray[N, 4]) the diagonals of ``pp_rel_diag``.

    Returns:
        dict: ``n_pairs``; ``pp_px`` {mean, median} of the per-pair mean distance,
        ``pp_px_per_point`` (9 means, ``[centre, a … h]``), ``pp_px_coord_mae`` (mean
        absolute error per coordinate); ``pp_hist`` {edges, counts} of per-pair errors;
        and {mean, median} of each attribute error (``size_*`` averaged over the 3 axes,
        plus ``size_m_per_axis`` means of dx, dy, dz); ``pp_px_sym``, ``yaw_deg_sym`` (symmetry-aware)
        and ``pp_rel_diag`` {mean, median}.
    """
    n = len(gt_boxes)
    pred_points, gt_points = pred_points.reshape(n, 9, 2), gt_points.reshape(n, 9, 2)
    pred_boxes, gt_boxes = pred_boxes.reshape(n, 7), gt_boxes.reshape(n, 7)
    turns = np.ones(n, dtype=np.int64) if turns is None else np.asarray(turns, dtype=np.int64).reshape(n)
    pts = perspective_point_errors(pred_points, gt_points)
    box = box_errors(pred_boxes, gt_boxes)
    per_pair = pts.mean(1)
    sym_points = best_relabelled_points(pred_points, gt_points, turns.astype(np.float64))
    yaw_sym = np.degrees(symmetric_yaw_error(pred_boxes[:, 6], gt_boxes[:, 6], turns.astype(np.float64)))
    counts, _ = np.histogram(per_pair, bins=PP_HIST_EDGES)
    out: dict = {
        "n_pairs": int(n),
        "pp_px": _stats(per_pair),
        "pp_px_per_point": pts.mean(0).tolist() if n else None,
        "pp_px_coord_mae": float(np.abs(pred_points - gt_points).mean()) if n else None,
        "pp_hist": {"edges": [float(e) if np.isfinite(e) else None for e in PP_HIST_EDGES],
                    "counts": counts.tolist()},
    }
    for key, value in box.items():
        out[key] = _stats(value.mean(1) if value.ndim == 2 else value)
    out["pp_px_sym"] = _stats(perspective_point_errors(pred_points, sym_points).mean(1))
    out["yaw_deg_sym"] = _stats(yaw_sym)
    if gt_boxes2d is not None:
        b = np.asarray(gt_boxes2d, dtype=np.float64).reshape(n, 4)
        diag = np.maximum(np.hypot(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]), 1e-9)
        out["pp_rel_diag"] = _stats(per_pair / diag)
    out["size_m_per_axis"] = box["size_m"].mean(0).tolist() if n else None
    return out


def camera_errors(pred_pitch: np.ndarray, gt_pitch: np.ndarray, pred_roll: np.ndarray,
                  gt_roll: np.ndarray) -> dict:
    """Pitch and roll errors (degrees) over images with a predicted camera.

    All arrays are np.ndarray[I] of radians, one entry per image that has a prediction.

    Args:
        pred_pitch (np.ndarray[I]): predicted pitch, radians.
        gt_pitch (np.ndarray[I]): ground-truth pitch, radians.
        pred_roll (np.ndarray[I]): predicted roll, radians.
        gt_roll (np.ndarray[I]): ground-truth roll, radians.
    """
    return {
        "n_images": int(len(gt_pitch)),
        "pitch_deg": _stats(angle_error_deg(pred_pitch, gt_pitch)),
        "roll_deg": _stats(angle_error_deg(pred_roll, gt_roll)),
    }
