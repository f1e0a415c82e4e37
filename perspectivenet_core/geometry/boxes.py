"""Gravity-aligned 3D boxes in the level frame L: layout, corners and edges.

Convention (fixed, see docs/design.md)::

    box = (cx, cy, cz, dx, dy, dz, yaw)       metres / radians, in L (y down)

    centre c; full extents along the object's own x, y (vertical), z axes;
    object rotation R_y(yaw) = [[cos, 0, sin], [0, 1, 0], [−sin, 0, cos]].
    corner_i = c + R_y(yaw) · (sx·dx/2, sy·dy/2, sz·dz/2)

              a -------- b          top face a b c d   (y = −dy/2, y is down)
             /|         /|
            d -------- c |          signs (sx, sy, sz):
            | e -------|- f           a −−−  b +−−  c +−+  d −−+
            |/         |/             e −+−  f ++−  g +++  h −++
            h -------- g          bottom face e f g h

Perspective points are the projections of ``[centre, a, b, c, d, e, f, g, h]``.
"""
from __future__ import annotations

import torch
from torch import Tensor

from ._tensor import check_last_dims, numpy_io
from .frames import rot_y

#: Names of the 8 corners, in the contract's order.
CORNER_ORDER: tuple[str, ...] = ("a", "b", "c", "d", "e", "f", "g", "h")
#: (sx, sy, sz) of each corner, in CORNER_ORDER.
CORNER_SIGNS: tuple[tuple[int, int, int], ...] = (
    (-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1),
    (-1, 1, -1), (1, 1, -1), (1, 1, 1), (-1, 1, 1),
)
#: Corner indices of the top face (y = −dy/2) and the bottom face, in cyclic order.
TOP_FACE: tuple[int, ...] = (0, 1, 2, 3)
BOTTOM_FACE: tuple[int, ...] = (4, 5, 6, 7)
#: Vertical edges ae bf cg dh (parallel to gravity).
VERTICAL_EDGES: tuple[tuple[int, int], ...] = ((0, 4), (1, 5), (2, 6), (3, 7))
#: Edges along the object's x axis: ab dc ef hg (all pointing +x).
X_EDGES: tuple[tuple[int, int], ...] = ((0, 1), (3, 2), (4, 5), (7, 6))
#: Edges along the object's z axis: ad bc eh fg (all pointing +z).
Z_EDGES: tuple[tuple[int, int], ...] = ((0, 3), (1, 2), (4, 7), (5, 6))
#: The 12 edges as corner index pairs.
EDGES: tuple[tuple[int, int], ...] = X_EDGES + Z_EDGES + VERTICAL_EDGES
#: Number of perspective points: the projected centre and the 8 corners.
NUM_PERSPECTIVE_POINTS = 9
#: Box parameter count and the slices of its layout.
BOX_DIM = 7
CENTER = slice(0, 3)
SIZE = slice(3, 6)
YAW = 6


@numpy_io
def box_corners(boxes: Tensor) -> Tensor:
    """The 8 corners of each box, in L, in the order ``a … h``.

    Args:
        boxes (Tensor[..., 7]): ``(cx, cy, cz, dx, dy, dz, yaw)``.

    Returns:
        Tensor[..., 8, 3]

    >>> box_corners(torch.tensor([0.0, 0.0, 0.0, 2.0, 4.0, 6.0, 0.0]))[0]
    tensor([-1., -2., -3.])
    """
    check_last_dims(boxes, (BOX_DIM,), "boxes")
    signs = torch.tensor(CORNER_SIGNS, dtype=boxes.dtype, device=boxes.device)
    half = boxes[..., None, SIZE] * signs / 2  # (..., 8, 3) in the object's frame
    R = rot_y(boxes[..., YAW])  # (..., 3, 3)
    return boxes[..., None, CENTER] + half @ R.transpose(-1, -2)


@numpy_io
def box_points(boxes: Tensor) -> Tensor:
    """``[centre, a, …, h]`` of each box in L: the 3D points behind the perspective points.

    Returns:
        Tensor[..., 9, 3]
    """
    return torch.cat([boxes[..., None, CENTER], box_corners(boxes)], -2)


@numpy_io
def wrap_angle(angle: Tensor) -> Tensor:
    """Angle wrapped to [−π, π).

    >>> wrap_angle(torch.tensor(3 * torch.pi / 2))
    tensor(-1.5708)
    """
    return torch.remainder(angle + torch.pi, 2 * torch.pi) - torch.pi
