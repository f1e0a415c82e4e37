"""Equivalent labellings of a box whose object looks the same after a turn about the vertical.

A table looks the same after a half turn, a square stool after a quarter turn; for such an
object the ground truth's yaw, corner order and (for a quarter turn) the order of the two
horizontal extents are arbitrary. ``turns`` is the object's order of symmetry about L's y
axis: 1 (none: a chair's front matters), 2 (half turn) or 4 (quarter turn; square footprint).

Convention: relabelling ``k`` (k = 0 … turns − 1) turns the box by ``k · 2π / turns`` about
its vertical axis, so its corners are the same points under other names::

    half turn     (cx, cy, cz, dx, dy, dz, yaw + π)            corners a b c d e f g h ← c d a b g h e f
    quarter turn  (cx, cy, cz, dz, dy, dx, yaw + π/2)          corners a b c d e f g h ← d a b c h e f g

(a half turn is two quarter turns, :data:`QUARTER_TURN` applied twice).

(``a ← c`` reads: the relabelled box's corner a is the original's corner c.) The yaw is
wrapped to [−π, π). :func:`relabellings` pads every object to :data:`MAX_TURNS` labellings by
repeating its own, so a minimum over the last-but-one axis is a minimum over the object's
equivalent labellings.
"""
from __future__ import annotations

import math

import torch
from torch import Tensor

from ._tensor import numpy_io
from .boxes import wrap_angle

#: The most labellings an object has (a quarter-turn symmetric one).
MAX_TURNS = 4
#: Orders of symmetry accepted in ``turns``.
TURNS = (1, 2, 4)
#: Corner permutation of one quarter turn (yaw + π/2, dx ↔ dz): new corner i = old corner QUARTER[i].
QUARTER_TURN = (3, 0, 1, 2, 7, 4, 5, 6)


def _quarter_steps(turns: Tensor) -> Tensor:
    """Quarter turns of each of the MAX_TURNS labellings: Tensor[N, 4] int64 (0 repeated past ``turns``).

    turns 1 → (0, 0, 0, 0); 2 → (0, 2, 0, 2); 4 → (0, 1, 2, 3).
    """
    k = torch.arange(MAX_TURNS, device=turns.device)
    turns = turns.to(torch.int64)[:, None]
    return (k % turns) * (MAX_TURNS // turns)


def _point_permutation(quarters: Tensor) -> Tensor:
    """Index into [centre, a … h] of each labelling's points: Tensor[..., 9] for quarter counts Tensor[...]."""
    perms = [list(range(9))]
    for _ in range(MAX_TURNS - 1):
        perms.append([0] + [perms[-1][1 + QUARTER_TURN[i]] for i in range(8)])
    return torch.tensor(perms, device=quarters.device)[quarters]


@numpy_io
def relabellings(boxes: Tensor, points: Tensor, turns: Tensor) -> tuple[Tensor, Tensor]:
    """Every equivalent labelling of each box and its perspective points.

    Args:
        boxes (Tensor[N, 7]): (cx, cy, cz, dx, dy, dz, yaw) in L.
        points (Tensor[N, 9, 2]): perspective points [centre, a … h] of those boxes.
        turns (Tensor[N] int): order of symmetry of each object (1, 2 or 4).

    Returns:
        (Tensor[N, 4, 7], Tensor[N, 4, 9, 2]); labelling 0 is the input itself.

    >>> b, p = relabellings(torch.tensor([[0., 0, 2, 1, 1, 2, 0]]), torch.zeros(1, 9, 2), torch.tensor([4]))
    >>> [round(v, 4) for v in b[0, 1].tolist()]  # a quarter turn: dx and dz swap, yaw + 90°
    [0.0, 0.0, 2.0, 2.0, 1.0, 1.0, 1.5708]
    """
    bad = sorted({int(t) for t in turns.reshape(-1).tolist()} - set(TURNS))
    if bad:
        raise ValueError(f"turns must be in {TURNS}; got {bad}")
    q = _quarter_steps(turns.reshape(-1))  # (N, 4)
    out = boxes[:, None, :].expand(-1, MAX_TURNS, -1).clone()
    odd = (q % 2 == 1)
    out[..., 3] = torch.where(odd, boxes[:, None, 5], boxes[:, None, 3])
    out[..., 5] = torch.where(odd, boxes[:, None, 3], boxes[:, None, 5])
    out[..., 6] = wrap_angle(boxes[:, None, 6] + q.to(boxes.dtype) * (math.pi / 2))
    return out, _permuted_points(points, q)


@numpy_io
def relabel_points(points: Tensor, turns: Tensor) -> Tensor:
    """The perspective points [centre, a … h] of every labelling (:func:`relabellings`): Tensor[N, 4, 9, 2]."""
    return _permuted_points(points, _quarter_steps(turns.reshape(-1)))


def _permuted_points(points: Tensor, quarters: Tensor) -> Tensor:
    perm = _point_permutation(quarters)  # (N, 4, 9)
    return torch.gather(points[:, None].expand(-1, MAX_TURNS, -1, -1), 2,
                        perm[..., None].expand(-1, -1, -1, points.shape[-1]))


@numpy_io
def symmetric_yaw_error(pred_yaw: Tensor, gt_yaw: Tensor, turns: Tensor) -> Tensor:
    """|wrap(ŷ − y)| modulo the object's symmetry, radians in [0, π / turns].

    Args:
        pred_yaw (Tensor[N]): predicted yaw, radians.
        gt_yaw (Tensor[N]): ground-truth yaw, radians.
        turns (Tensor[N]): order of symmetry of each object, 1, 2 or 4.

    >>> symmetric_yaw_error(torch.tensor([3.0]), torch.tensor([0.0]), torch.tensor([2])).round(decimals=4)
    tensor([0.1416])
    """
    period = 2 * math.pi / turns.to(pred_yaw.dtype)
    d = torch.remainder(pred_yaw - gt_yaw, period)
    return torch.minimum(d, period - d)


@numpy_io
def best_relabelled_points(pred_points: Tensor, gt_points: Tensor, turns: Tensor) -> Tensor:
    """The GT perspective points in the equivalent labelling nearest to the prediction.

    Args:
        pred_points, gt_points (Tensor[N, 9, 2]) pixels; turns (Tensor[N]).

    Returns:
        Tensor[N, 9, 2]: per object, the labelling with the least mean point distance.
    """
    cands = relabel_points(gt_points, turns)
    dist = (cands - pred_points[:, None]).norm(dim=-1).nan_to_num(nan=float("inf")).mean(-1)  # (N, 4)
    best = dist.argmin(1) if len(dist) else torch.zeros(0, dtype=torch.int64)
    return cands[torch.arange(len(cands)), best]
