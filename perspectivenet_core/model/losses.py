"""PerspectiveNet's losses as module-level functions (torchvision ``fastrcnn_loss`` style).

Every function takes per-RoI tensors of the positive RoIs (N may be 0), returns a
scalar that is finite for degenerate inputs (parallel or zero-length edges, zero-size
RoIs, points at infinity or NaN) and, for N = 0, zero but connected to the graph.

Convention: points are in the RoI's extended box normalised to [0, 1]
(``geometry.normalize_points``), order [centre, a, …, h] (corner i at index i + 1).
Targets are clamped to ``TARGET_RANGE`` there, so a ground-truth point far outside
the RoI (or at infinity) gives a bounded loss.

Consistency losses (L_p = L_d1 + L_d2 + L_grav) use homogeneous image lines of the
edges, ``l = p × q`` normalised to (at most) unit length, ``l / sqrt(|l|² + ε)`` with
ε = LINE_EPS, which keeps gradients bounded for short or collapsed edges:

* L_d1 / L_d2 (x / z edges, four each): concurrency of the four lines, the mean over
  the 4 triples of ``det[l_i, l_j, l_k]²``. ``|det| ≤ 1`` for unit vectors and is 0
  iff the three lines meet in one point — a point at infinity (parallel image lines)
  included — so the loss is bounded and exact for any projection of a cuboid.
* L_grav (four vertical edges): *concurrency at the known vertical vanishing point*
  ``v = K·g`` (g gravity in C from pitch/roll): the mean of ``(l̂_i · v̂)²``. This is
  zero for the exact projection of a gravity-aligned box under any pitch and roll
  (parallelism of the vertical edges' image slopes would be exact only at zero pitch),
  and bounded in [0, 1] with vertical or parallel edges.

Both are squared rather than absolute: |·| pushes with constant strength right up to
the optimum and, enabled on a poorly trained branch, drags the points towards the
trivial solutions (collapsed edges) faster than L_pp pulls them back; the square's
gradient vanishes at concurrency.
"""
from __future__ import annotations

import itertools

import torch
import torch.nn.functional as F
from torch import Tensor

from ..geometry import VERTICAL_EDGES, X_EDGES, Z_EDGES, box_corners, gravity_from_pitch_roll, normalize_points
from ..geometry import perspective_points as project_boxes

#: Normalised point targets (and projections) are clamped to this range of the extended box.
TARGET_RANGE = (-1.0, 2.0)
#: Transition of every smooth L1 (torchvision's box regression value).
SMOOTH_L1_BETA = 1.0 / 9.0
#: Lines are normalised as l / sqrt(|l|² + LINE_EPS): unit length for edges much longer than
#: sqrt(LINE_EPS) = 0.1 of the extended RoI, shorter edges (unreliable directions, huge
#: gradients when unit-normalised) are down-weighted; concurrency (the zero set) is unchanged.
LINE_EPS = 1e-2


def _bounded(points: Tensor) -> Tensor:
    return torch.nan_to_num(points, nan=0.5).clamp(*TARGET_RANGE)


def _zero(*tensors: Tensor) -> Tensor:
    """A zero that keeps the graph: the sum of the inputs times 0 (finite inputs only)."""
    return sum(torch.nan_to_num(t).sum() * 0.0 for t in tensors)


def perspective_point_loss(pred: Tensor, target: Tensor) -> Tensor:
    """L_pp: MSE between predicted and ground-truth points of the ground-truth class.

    Args:
        pred (Tensor[N, 9, 2]): predicted points, normalised extended-RoI coordinates.
        target (Tensor[N, 9, 2]): ground truth in the same coordinates.
    Both are clamped to TARGET_RANGE (a no-op for the branch's [0, 1] predictions).
    """
    if pred.shape[0] == 0:
        return _zero(pred)
    return F.mse_loss(_bounded(pred), _bounded(target).to(pred.dtype))


def _unit_lines(points: Tensor, edges: tuple[tuple[int, int], ...]) -> Tensor:
    """Homogeneous lines through the corner pairs ``edges``, norm < 1 (≈ 1 unless short): Tensor[N, E, 3]."""
    corners = _bounded(points)[:, 1:]  # corner i at points index i + 1
    hom = torch.cat([corners, torch.ones_like(corners[..., :1])], -1)
    i, j = zip(*edges)
    lines = torch.linalg.cross(hom[:, list(i)], hom[:, list(j)], dim=-1)
    return lines * torch.rsqrt((lines * lines).sum(-1, keepdim=True) + LINE_EPS)


def concurrency_loss(points: Tensor, edges: tuple[tuple[int, int], ...]) -> Tensor:
    """Mean ``det²`` over all triples of the edges' unit image lines (0 iff concurrent).

    Args:
        points (Tensor[N, 9, 2]): perspective points (any affine image coordinates).
        edges: corner index pairs (``X_EDGES`` or ``Z_EDGES``).

    Returns:
        scalar in [0, 1] (mean of squared determinants).
    """
    if points.shape[0] == 0:
        return _zero(points)
    lines = _unit_lines(points, edges)
    dets = [torch.sum(lines[:, a] * torch.linalg.cross(lines[:, b], lines[:, c], dim=-1), -1)
            for a, b, c in itertools.combinations(range(len(edges)), 3)]
    return torch.stack(dets, -1).square().mean()


def vertical_vanishing_point(rois: Tensor, K: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """Unit homogeneous vertical vanishing point ``K·g`` in each RoI's normalised extended box.

    Args:
        rois (Tensor[N, 4]) pixels; K (Tensor[N, 3, 3]); pitch, roll (Tensor[N]).

    Returns:
        Tensor[N, 3]; may lie at infinity (third component 0).
    """
    v = (K @ gravity_from_pitch_roll(pitch, roll)[..., None])[..., 0]
    wh = (rois[:, 2:] - rois[:, :2]).clamp_min(1e-9)
    origin, size = rois[:, :2] - wh / 2, 2 * wh
    v = torch.cat([(v[:, :2] - origin * v[:, 2:]) / size, v[:, 2:]], -1)
    v = torch.nan_to_num(v, nan=0.0, posinf=1e30, neginf=-1e30)
    return v / v.norm(dim=-1, keepdim=True).clamp_min(1e-30)


def gravity_loss(points: Tensor, vanishing_point: Tensor) -> Tensor:
    """L_grav: mean ``(l̂ · v̂)²`` of the vertical edges' unit lines and the vertical vanishing point.

    Args:
        points (Tensor[N, 9, 2]): normalised extended-RoI coordinates.
        vanishing_point (Tensor[N, 3]): from :func:`vertical_vanishing_point`, same coordinates.

    Returns:
        scalar in [0, 1].
    """
    if points.shape[0] == 0:
        return _zero(points, vanishing_point)
    lines = _unit_lines(points, VERTICAL_EDGES)
    return (lines * vanishing_point[:, None, :].to(lines.dtype)).sum(-1).square().mean()


def perspective_consistency_losses(points: Tensor, rois: Tensor, K: Tensor, pitch: Tensor,
                                   roll: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """(L_d1, L_d2, L_grav) of predicted points (Tensor[N, 9, 2] normalised) in their RoIs."""
    vp = vertical_vanishing_point(rois, K, pitch, roll)
    return concurrency_loss(points, X_EDGES), concurrency_loss(points, Z_EDGES), gravity_loss(points, vp)


def bin_residual_loss(logits: Tensor, residuals: Tensor, target_bin: Tensor, target_res: Tensor) -> Tensor:
    """CE over bins + smooth L1 of the ground-truth bin's residual (L_dis, L_ori, camera).

    Args:
        logits (Tensor[N, B]): bin scores.
        residuals (Tensor[N, B]): residual per bin.
        target_bin (Tensor[N] int64): ground-truth bin.
        target_res (Tensor[N]): ground-truth residual in that bin.
    """
    if logits.shape[0] == 0:
        return _zero(logits, residuals)
    r = residuals.gather(1, target_bin[:, None])[:, 0]
    return F.cross_entropy(logits, target_bin) + F.smooth_l1_loss(r, target_res, beta=SMOOTH_L1_BETA)


def size_loss(pred: Tensor, target: Tensor) -> Tensor:
    """L_size: smooth L1 between encoded sizes (log(size / class mean)), Tensor[N, 3] each."""
    if pred.shape[0] == 0:
        return _zero(pred)
    return F.smooth_l1_loss(pred, target, beta=SMOOTH_L1_BETA)


def corner_loss(pred_boxes3d: Tensor, gt_boxes3d: Tensor) -> Tensor:
    """L_box3d: smooth L1 (metres) between the 8 corners of predicted and GT boxes in L, Tensor[N, 7] each."""
    if pred_boxes3d.shape[0] == 0:
        return _zero(pred_boxes3d)
    return F.smooth_l1_loss(box_corners(pred_boxes3d), box_corners(gt_boxes3d), beta=SMOOTH_L1_BETA)


def projection_loss(pred_boxes3d: Tensor, gt_points: Tensor, rois: Tensor, K: Tensor, pitch: Tensor,
                    roll: Tensor) -> Tensor:
    """L_proj: MSE between the projected predicted box and the GT points, normalised in the RoI.

    Both sides are clamped to TARGET_RANGE.

    Args:
        pred_boxes3d (Tensor[N, 7]): predicted boxes in L.
        gt_points (Tensor[N, 9, 2]): GT perspective points, pixels.
        rois (Tensor[N, 4]): RoIs, pixels.
        K (Tensor[N, 3, 3]): camera intrinsics.
        pitch (Tensor[N]): camera pitch.
        roll (Tensor[N]): camera roll.
    """
    if pred_boxes3d.shape[0] == 0:
        return _zero(pred_boxes3d)
    proj = project_boxes(pred_boxes3d, K, pitch, roll)
    pred = _bounded(normalize_points(proj, rois))
    return F.mse_loss(pred, _bounded(normalize_points(gt_points, rois)))


def center_offset_loss(pred: Tensor, gt_center: Tensor, rois: Tensor) -> Tensor:
    """S1: smooth L1 of the projected centre as an offset from the RoI centre in RoI sizes.

    Args:
        pred (Tensor[N, 2]): predicted offsets.
        gt_center (Tensor[N, 2]): GT projected centre, pixels.
        rois (Tensor[N, 4]): RoIs, pixels.
    """
    if pred.shape[0] == 0:
        return _zero(pred)
    target = encode_center_offset(gt_center, rois)
    return F.smooth_l1_loss(pred, target.clamp(*TARGET_RANGE), beta=SMOOTH_L1_BETA)


def encode_center_offset(center: Tensor, rois: Tensor) -> Tensor:
    """``(centre − RoI centre) / (w, h)`` for Tensor[N, 2] pixels, Tensor[N, 4] RoIs."""
    wh = (rois[:, 2:] - rois[:, :2]).clamp_min(1e-9)
    return torch.nan_to_num((center - (rois[:, :2] + rois[:, 2:]) / 2) / wh)


def decode_center_offset(offset: Tensor, rois: Tensor) -> Tensor:
    """Inverse of :func:`encode_center_offset`: pixels Tensor[N, 2]."""
    return (rois[:, :2] + rois[:, 2:]) / 2 + offset * (rois[:, 2:] - rois[:, :2])
