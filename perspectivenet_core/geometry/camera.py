"""Pinhole projection, perspective points, extended-RoI normalisation and intrinsics.

Convention (fixed, see docs/design.md): pixels follow OpenCV/ROS — ``(u, v)`` with
integer coordinates at pixel centres, ``[u v 1]ᵀ ∝ K · p_C``. A pixel ``i`` covers
``[i − ½, i + ½]``; an image of width W spans ``u ∈ [−½, W − ½]``.

Extended RoI: for a box ``(x1, y1, x2, y2)`` with ``w = x2 − x1``, ``h = y2 − y1``
the extended box is ``(x1 − w/2, y1 − h/2, x2 + w/2, y2 + h/2)`` and a point
normalises to ``((u − x1 + w/2) / 2w, (v − y1 + h/2) / 2h)``.
"""
from __future__ import annotations

import torch
from torch import Tensor

from ._tensor import EPS, as_tensor, check_last_dims, numpy_io
from .boxes import box_points
from .frames import camera_to_level, level_to_camera

#: Points closer to the image plane than this (metres) are clamped before division.
MIN_DEPTH = 1e-6


@numpy_io
def project(points_c: Tensor, K: Tensor) -> Tensor:
    """Project points in C to pixels.

    Args:
        points_c (Tensor[..., N, 3]): points in the camera optical frame, z > 0.
        K (Tensor[..., 3, 3]): intrinsics, broadcast over ``...``.

    Returns:
        Tensor[..., N, 2] pixel coordinates ``(u, v)``. Depths below MIN_DEPTH are
        clamped, so points behind the camera give finite but meaningless pixels.

    >>> K = torch.tensor([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> project(torch.tensor([[1.0, 0.5, 5.0]]), K)
    tensor([[420., 290.]])
    """
    check_last_dims(points_c, (3,), "points_c")
    check_last_dims(K, (3, 3), "K")
    uvw = points_c @ K.transpose(-1, -2)
    return uvw[..., :2] / uvw[..., 2:].clamp_min(MIN_DEPTH)


@numpy_io
def perspective_points(boxes: Tensor, K: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """The 9 perspective points of boxes in L: projections of ``[centre, a, …, h]``.

    Args:
        boxes (Tensor[..., 7]): boxes in L.
        K (Tensor[..., 3, 3]), pitch, roll (Tensor[...] or float): the camera,
            broadcast over the boxes' leading dimensions.

    Returns:
        Tensor[..., 9, 2] pixels.
    """
    pitch, roll = as_tensor(pitch, boxes), as_tensor(roll, boxes)
    pts_c = level_to_camera(box_points(boxes), pitch, roll)
    return project(pts_c, K)


@numpy_io
def backproject(uv: Tensor, distance: Tensor, K: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """Point in L seen at pixel ``uv`` at ``distance`` from the camera centre.

    This composes PerspectiveNet's 3D box centre from its first perspective point.

    Args:
        uv (Tensor[..., 2]): pixels; distance (Tensor[...]): metres (Euclidean, from
            the camera centre, not depth); K (Tensor[..., 3, 3]); pitch, roll (Tensor[...]).

    Returns:
        Tensor[..., 3] in L.

    >>> K = torch.tensor([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> backproject(torch.tensor([320.0, 240.0]), torch.tensor(5.0), K, 0.0, 0.0)
    tensor([0., 0., 5.])
    """
    check_last_dims(uv, (2,), "uv")
    check_last_dims(K, (3, 3), "K")
    pix = torch.cat([uv, torch.ones_like(uv[..., :1])], -1)
    ray = torch.linalg.solve(K.expand(*pix.shape[:-1], 3, 3), pix[..., None])[..., 0]
    ray = ray / ray.norm(dim=-1, keepdim=True).clamp_min(EPS)
    p_c = ray * as_tensor(distance, uv)[..., None]
    return camera_to_level(p_c[..., None, :], as_tensor(pitch, uv), as_tensor(roll, uv))[..., 0, :]


@numpy_io
def ray_angle(points: Tensor) -> Tensor:
    """Angle about L's y axis of the rays from the camera centre through ``points``, radians.

    ``R_y(θ)`` turns L's z axis onto the ray's horizontal direction, so an object on that ray
    with yaw ``θ + a`` shows the camera the side that one straight ahead with yaw ``a`` does
    (``ModelConfig.yaw_frame="ray"``).

    Args:
        points (Tensor[..., 3]): in L.

    Returns:
        Tensor[...].

    >>> ray_angle(torch.tensor([1.0, 0.3, 1.0]))
    tensor(0.7854)
    """
    check_last_dims(points, (3,), "points")
    return torch.atan2(points[..., 0], points[..., 2])


def _extended(rois: Tensor) -> tuple[Tensor, Tensor]:
    """Origin (x1 − w/2, y1 − h/2) and size (2w, 2h) of extended RoIs, sizes kept ≥ EPS."""
    check_last_dims(rois, (4,), "rois")
    wh = (rois[..., 2:] - rois[..., :2]).clamp_min(EPS)
    return rois[..., :2] - wh / 2, 2 * wh


@numpy_io
def normalize_points(points: Tensor, rois: Tensor) -> Tensor:
    """Pixels to ``[0, 1]`` coordinates of each RoI's extended (doubled) box.

    Args:
        points (Tensor[..., P, 2]): pixels; rois (Tensor[..., 4]): ``(x1, y1, x2, y2)``.

    Returns:
        Tensor[..., P, 2]; a point inside the RoI maps into [0.25, 0.75].

    >>> normalize_points(torch.tensor([[10.0, 20.0]]), torch.tensor([10.0, 20.0, 30.0, 60.0]))
    tensor([[0.2500, 0.2500]])
    """
    origin, size = _extended(rois)
    return (points - origin[..., None, :]) / size[..., None, :]


@numpy_io
def denormalize_points(points: Tensor, rois: Tensor) -> Tensor:
    """Inverse of :func:`normalize_points`: extended-RoI coordinates to pixels."""
    origin, size = _extended(rois)
    return points * size[..., None, :] + origin[..., None, :]


@numpy_io
def scale_intrinsics(K: Tensor, sx: Tensor, sy: Tensor) -> Tensor:
    """Intrinsics of an image resized by ``(sx, sy)`` (new size / old size).

    Convention: pixel centres stay at integers, so ``u' = sx·(u + ½) − ½``:
    ``fx' = sx·fx``, ``cx' = sx·(cx + ½) − ½`` (likewise for y).

    >>> scale_intrinsics(torch.tensor([[500.0, 0, 319.5], [0, 500, 239.5], [0, 0, 1]]), 0.5, 0.5)
    tensor([[250.0000,   0.0000, 159.5000],
            [  0.0000, 250.0000, 119.5000],
            [  0.0000,   0.0000,   1.0000]])
    """
    check_last_dims(K, (3, 3), "K")
    sx, sy = as_tensor(sx, K), as_tensor(sy, K)
    one = torch.ones_like(sx)
    S = torch.stack(
        [torch.stack([sx, 0 * sx, (sx - 1) / 2], -1), torch.stack([0 * sy, sy, (sy - 1) / 2], -1),
         torch.stack([0 * one, 0 * one, one], -1)], -2,
    )
    return S @ K


@numpy_io
def scale_points(points: Tensor, sx: Tensor, sy: Tensor) -> Tensor:
    """Pixel coordinates after resizing the image by ``(sx, sy)``: ``u' = sx·(u + ½) − ½``.

    Works for points (..., 2) and for boxes (..., 4) in ``(x1, y1, x2, y2)`` layout.
    """
    sx, sy = as_tensor(sx, points), as_tensor(sy, points)
    s = torch.stack([sx, sy] * (points.shape[-1] // 2), -1)
    return s * (points + 0.5) - 0.5


@numpy_io
def clip_boxes2d(boxes: Tensor, width: Tensor, height: Tensor) -> Tensor:
    """Clip 2D boxes (..., 4) ``(x1, y1, x2, y2)`` to the image frame ``[−½, W − ½] × [−½, H − ½]``.

    Convention: pixel centres at integers, so the frame's edges lie half a pixel outside
    the first and last pixel centres.

    >>> clip_boxes2d(torch.tensor([-3.0, 10.0, 700.0, 500.0]), 640, 480).tolist()
    [-0.5, 10.0, 639.5, 479.5]
    """
    check_last_dims(boxes, (4,), "boxes")
    hi = torch.stack([as_tensor(width, boxes), as_tensor(height, boxes)] * 2) - 0.5
    return torch.minimum(boxes.clamp_min(-0.5), hi)
