"""Conversion between our Box3D-in-L (+ pitch/roll) and Omni3D's camera-frame fields.

Convention (fixed, see docs/design.md)::

    center_cam = R_cl · c
    dimensions = [dz, dy, dx]            Omni3D's (width, height, length)
    R_cam      = R_cl · R_y(yaw)         its y column is gravity in C
    bbox3D_cam = corners in C in Omni3D's order v0..v7, where
                 a, b, c, d, e, f, g, h = v0, v1, v5, v4, v3, v2, v6, v7

Omni3D's cube::

          v4 ------- v5        (ours: d ------- c)
         /|         /|
        v0 ------- v1|         (ours: a ------- b)
        | v7 ------|-v6        (ours: h ------- g)
        |/         |/
        v3 ------- v2          (ours: e ------- f)
"""
from __future__ import annotations

import math

import torch
from torch import Tensor

from ._tensor import check_last_dims, numpy_io
from .boxes import CENTER, SIZE, YAW, box_corners
from .frames import R_cl, camera_to_level, level_to_camera, pitch_roll_from_gravity, rot_y

#: ``ours[i] = omni3d[OMNI3D_CORNER_INDEX[i]]``; the map is its own inverse.
OMNI3D_CORNER_INDEX: tuple[int, ...] = (0, 1, 5, 4, 3, 2, 6, 7)
#: Default tolerance (radians / orthonormality residual) for gravity-alignment checks.
ALIGN_TOL = math.radians(1.0)


class NotGravityAlignedError(ValueError):
    """An Omni3D rotation is not a yaw about the image's gravity (or not a rotation)."""


@numpy_io
def box3d_to_omni3d(boxes: Tensor, pitch: Tensor, roll: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Boxes in L to Omni3D fields.

    Args:
        boxes (Tensor[..., 7]); pitch, roll (Tensor[...] or float) of the image.

    Returns:
        center_cam (Tensor[..., 3]), dimensions (Tensor[..., 3]) as ``[dz, dy, dx]``,
        R_cam (Tensor[..., 3, 3]), bbox3D_cam (Tensor[..., 8, 3]) in Omni3D's order.
    """
    check_last_dims(boxes, (7,), "boxes")
    pitch = torch.as_tensor(pitch, dtype=boxes.dtype, device=boxes.device).expand(boxes.shape[:-1])
    roll = torch.as_tensor(roll, dtype=boxes.dtype, device=boxes.device).expand(boxes.shape[:-1])
    Rcl = R_cl(pitch, roll)
    center_cam = (Rcl @ boxes[..., CENTER, None])[..., 0]
    dimensions = boxes[..., SIZE].flip(-1)
    R_cam = Rcl @ rot_y(boxes[..., YAW])
    corners_cam = level_to_camera(box_corners(boxes), pitch, roll)
    return center_cam, dimensions, R_cam, corners_cam[..., list(OMNI3D_CORNER_INDEX), :]


@numpy_io
def omni3d_to_box3d(
    center_cam: Tensor,
    dimensions: Tensor,
    R_cam: Tensor,
    gravity: Tensor | None = None,
    tol: float = ALIGN_TOL,
) -> tuple[Tensor, Tensor, Tensor]:
    """Omni3D fields to boxes in L plus the pitch/roll their rotations imply.

    Args:
        center_cam (Tensor[..., 3]), dimensions (Tensor[..., 3]) ``[w, h, l] = [dz, dy, dx]``,
        R_cam (Tensor[..., 3, 3]).
        gravity (Tensor[3] or Tensor[..., 3], optional): the image's gravity in C. If
            given, every ``R_cam[:, 1]`` must agree with it within ``tol`` radians and
            the boxes are expressed in the level frame of this gravity.

    Returns:
        boxes (Tensor[..., 7]), pitch (Tensor[...]), roll (Tensor[...]).

    Raises:
        NotGravityAlignedError: ``R_cam`` is not a rotation, or its y axis is not
            gravity. Nothing is silently projected.
    """
    check_last_dims(R_cam, (3, 3), "R_cam")
    eye = torch.eye(3, dtype=R_cam.dtype, device=R_cam.device)
    ortho = (R_cam @ R_cam.transpose(-1, -2) - eye).abs().amax(dim=(-1, -2))
    det = torch.linalg.det(R_cam)
    if bool((ortho > tol).any()) or bool((det < 0).any()):
        raise NotGravityAlignedError(
            f"R_cam is not a rotation: max |R·Rᵀ − I| = {float(ortho.max()):.3g}, min det = {float(det.min()):.3g}"
        )
    up = R_cam[..., :, 1]
    if gravity is not None:
        g = torch.as_tensor(gravity, dtype=R_cam.dtype, device=R_cam.device)
        g = g / g.norm(dim=-1, keepdim=True)
        angle = torch.acos((up * g).sum(-1).clamp(-1, 1))
        if bool((angle > tol).any()):
            raise NotGravityAlignedError(
                f"R_cam's y axis is {math.degrees(float(angle.max())):.2f}° away from gravity "
                f"(tolerance {math.degrees(tol):.2f}°): the box is not gravity-aligned"
            )
        up = g.expand_as(up)
    pitch, roll = pitch_roll_from_gravity(up)
    R_y = R_cl(pitch, roll).transpose(-1, -2) @ R_cam
    yaw = torch.atan2(R_y[..., 0, 2], R_y[..., 0, 0])
    centre = camera_to_level(center_cam[..., None, :], pitch, roll)[..., 0, :]
    boxes = torch.cat([centre, dimensions.flip(-1), yaw[..., None]], -1)
    return boxes, pitch, roll
