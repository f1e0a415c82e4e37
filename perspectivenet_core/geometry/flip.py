"""3D-consistent horizontal flip of an annotated image.

Convention: mirroring an image of width W maps ``u → W − 1 − u`` (pixel centres
at integers). In 3D this is ``x → −x`` in both C and L, so

- ``K``: ``cx → W − 1 − cx`` (and the skew changes sign); pitch stays, roll → −roll;
- a box ``(cx, cy, cz, dx, dy, dz, yaw)`` → ``(−cx, cy, cz, dx, dy, dz, −yaw)``;
- the mirrored box's corner with signs (sx, sy, sz) is the image of the old corner
  (−sx, sy, sz), so corners swap in pairs a↔b, c↔d, e↔f, g↔h (centre stays).
"""
from __future__ import annotations

import torch
from torch import Tensor

from ._tensor import as_tensor, check_last_dims, numpy_io
from .boxes import BOX_DIM, YAW, wrap_angle

#: Flipped perspective points: ``new[i] = mirror(old[FLIP_POINT_ORDER[i]])``.
FLIP_POINT_ORDER: tuple[int, ...] = (0, 2, 1, 4, 3, 6, 5, 8, 7)


@numpy_io
def flip_intrinsics(K: Tensor, width: Tensor) -> Tensor:
    """Intrinsics of the mirrored image: ``cx → W − 1 − cx``, skew → −skew.

    >>> flip_intrinsics(torch.tensor([[500.0, 0, 300], [0, 500, 240], [0, 0, 1]]), 640)[0, 2]
    tensor(339.)
    """
    check_last_dims(K, (3, 3), "K")
    K = K.clone()
    K[..., 0, 2] = as_tensor(width, K) - 1 - K[..., 0, 2]
    K[..., 0, 1] = -K[..., 0, 1]
    return K


@numpy_io
def flip_boxes3d(boxes: Tensor) -> Tensor:
    """Mirror boxes in L: ``cx → −cx``, ``yaw → −yaw`` (wrapped to [−π, π))."""
    check_last_dims(boxes, (BOX_DIM,), "boxes")
    out = boxes.clone()
    out[..., 0] = -boxes[..., 0]
    out[..., YAW] = wrap_angle(-boxes[..., YAW])
    return out


@numpy_io
def flip_points(points: Tensor, width: Tensor) -> Tensor:
    """Mirror pixel points (..., 2): ``u → W − 1 − u``."""
    out = points.clone()
    out[..., 0] = as_tensor(width, points) - 1 - points[..., 0]
    return out


@numpy_io
def flip_boxes2d(boxes: Tensor, width: Tensor) -> Tensor:
    """Mirror 2D boxes (..., 4) ``(x1, y1, x2, y2)``: ``(W − 1 − x2, y1, W − 1 − x1, y2)``."""
    check_last_dims(boxes, (4,), "boxes")
    w1 = as_tensor(width, boxes) - 1
    return torch.stack([w1 - boxes[..., 2], boxes[..., 1], w1 - boxes[..., 0], boxes[..., 3]], -1)


@numpy_io
def flip_perspective_points(points: Tensor, width: Tensor) -> Tensor:
    """Mirror perspective points (..., 9, 2) and re-order them to follow the contract."""
    check_last_dims(points, (9, 2), "points")
    return flip_points(points, width)[..., list(FLIP_POINT_ORDER), :]


@numpy_io
def flip_annotation(
    width: Tensor, K: Tensor, roll: Tensor, boxes3d: Tensor, boxes2d: Tensor, points: Tensor
) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    """Mirror a whole annotated image (pitch is unchanged by a horizontal flip).

    Args:
        width: image width W in pixels; K (Tensor[3, 3]); roll: radians;
        boxes3d (Tensor[N, 7]) in L; boxes2d (Tensor[N, 4]); points (Tensor[N, 9, 2]).

    Returns:
        (K, roll, boxes3d, boxes2d, points) of the mirrored image.
    """
    roll = as_tensor(roll, K)  # K's dtype: a float roll must not drop to float32
    return (
        flip_intrinsics(K, width),
        -roll,
        flip_boxes3d(boxes3d),
        flip_boxes2d(boxes2d, width),
        flip_perspective_points(points, width),
    )
