"""Camera optical frame C and gravity-aligned level frame L.

Convention (fixed, see docs/design.md)::

    C (REP 103 optical)          L (level)
        z forward                    z forward, horizontal
       /                            /
      o---- x right                o---- x right, horizontal
      |                            |
      y down                       y down, along gravity

    p_C = R_cl · p_L,   R_cl = R_z(roll) · R_x(pitch)   (radians)

Pitch > 0: the camera looks down. Roll > 0 rotates the image content clockwise
about the optical axis. Gravity (unit, pointing down) in C is
``R_cl·(0, 1, 0) = (−sin r·cos p, cos r·cos p, sin p)``.
All functions are batched over leading dimensions and differentiable.
"""
from __future__ import annotations

import torch
from torch import Tensor

from ._tensor import EPS, as_tensor, check_last_dims, float_pair, numpy_io


def _rot(c: Tensor, s: Tensor, rows: tuple[tuple[int, ...], ...]) -> Tensor:
    one, zero = torch.ones_like(c), torch.zeros_like(c)
    table = {0: zero, 1: one, 2: c, 3: s, 4: -s}
    return torch.stack([torch.stack([table[i] for i in row], -1) for row in rows], -2)


@numpy_io
def rot_x(angle: Tensor) -> Tensor:
    """Right-handed rotation about x, ``[[1,0,0],[0,c,−s],[0,s,c]]``.

    Args:
        angle (Tensor[...]): radians.

    Returns:
        Tensor[..., 3, 3]
    """
    angle = torch.as_tensor(angle)
    return _rot(torch.cos(angle), torch.sin(angle), ((1, 0, 0), (0, 2, 4), (0, 3, 2)))


@numpy_io
def rot_y(angle: Tensor) -> Tensor:
    """Right-handed rotation about y, ``[[c,0,s],[0,1,0],[−s,0,c]]`` (the box yaw rotation).

    Convention: with y pointing down, a positive angle turns the object's x axis
    (1, 0, 0) towards −z: ``rot_y(yaw) @ (1, 0, 0) = (cos yaw, 0, −sin yaw)``.

    >>> rot_y(torch.tensor(torch.pi / 2)) @ torch.tensor([1.0, 0.0, 0.0])
    tensor([-4.3711e-08,  0.0000e+00, -1.0000e+00])
    """
    angle = torch.as_tensor(angle)
    return _rot(torch.cos(angle), torch.sin(angle), ((2, 0, 3), (0, 1, 0), (4, 0, 2)))


@numpy_io
def rot_z(angle: Tensor) -> Tensor:
    """Right-handed rotation about z, ``[[c,−s,0],[s,c,0],[0,0,1]]``."""
    angle = torch.as_tensor(angle)
    return _rot(torch.cos(angle), torch.sin(angle), ((2, 4, 0), (3, 2, 0), (0, 0, 1)))


@numpy_io
def R_cl(pitch: Tensor, roll: Tensor) -> Tensor:
    """Rotation from the level frame L to the camera frame C: ``R_z(roll) · R_x(pitch)``.

    Args:
        pitch (Tensor[...]): radians, > 0 looking down.
        roll (Tensor[...]): radians.

    Returns:
        Tensor[..., 3, 3] with ``p_C = R_cl @ p_L``.

    Convention: ``R_cl(p, r) @ (0, 1, 0)`` is gravity in C.

    >>> R_cl(torch.tensor(0.0), torch.tensor(0.0))
    tensor([[1., 0., 0.],
            [0., 1., 0.],
            [0., 0., 1.]])
    """
    pitch, roll = float_pair(pitch, roll)
    return rot_z(roll) @ rot_x(pitch)


@numpy_io
def gravity_from_pitch_roll(pitch: Tensor, roll: Tensor) -> Tensor:
    """Unit gravity (pointing down) in C: ``(−sin r·cos p, cos r·cos p, sin p)``.

    Returns:
        Tensor[..., 3]

    >>> gravity_from_pitch_roll(torch.tensor(0.0), torch.tensor(0.0)).abs()
    tensor([0., 1., 0.])
    """
    pitch, roll = torch.broadcast_tensors(*float_pair(pitch, roll))
    cp = torch.cos(pitch)
    return torch.stack([-torch.sin(roll) * cp, torch.cos(roll) * cp, torch.sin(pitch)], -1)


@numpy_io
def pitch_roll_from_gravity(g: Tensor) -> tuple[Tensor, Tensor]:
    """Pitch and roll (radians) from gravity in C (any length, pointing down).

    ``pitch = asin(g_z)``, ``roll = atan2(−g_x, g_y)``. An accelerometer at rest reads
    ``a = −9.81·g``, so pass ``-a`` for IMU data.

    Args:
        g (Tensor[..., 3]): gravity direction in the camera optical frame.

    Returns:
        (pitch, roll), each Tensor[...].

    >>> [round(float(a), 4) for a in pitch_roll_from_gravity(torch.tensor([-0.5, 1.0, 0.0]))]
    [0.0, 0.4636]
    """
    check_last_dims(g, (3,), "g")
    g = g / g.norm(dim=-1, keepdim=True).clamp_min(EPS)
    pitch = torch.asin(g[..., 2].clamp(-1 + 1e-7, 1 - 1e-7))
    roll = torch.atan2(-g[..., 0], g[..., 1])
    return pitch, roll


@numpy_io
def level_to_camera(points_l: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """Points from L to C: ``p_C = R_cl · p_L``.

    Args:
        points_l (Tensor[..., N, 3]): points in L; ``pitch``/``roll`` broadcast over ``...``.

    Returns:
        Tensor[..., N, 3] in C.
    """
    check_last_dims(points_l, (3,), "points_l")
    R = R_cl(as_tensor(pitch, points_l), as_tensor(roll, points_l))
    return points_l @ R.transpose(-1, -2)


@numpy_io
def camera_to_level(points_c: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """Points from C to L: ``p_L = R_clᵀ · p_C`` (inverse of :func:`level_to_camera`)."""
    check_last_dims(points_c, (3,), "points_c")
    R = R_cl(as_tensor(pitch, points_c), as_tensor(roll, points_c))
    return points_c @ R


@numpy_io
def matrix_to_quaternion(R: Tensor) -> Tensor:
    """Rotation matrix to a unit quaternion in ROS order ``(x, y, z, w)`` with ``w ≥ 0``.

    Args:
        R (Tensor[..., 3, 3])

    Returns:
        Tensor[..., 4]

    >>> matrix_to_quaternion(torch.eye(3))
    tensor([0., 0., 0., 1.])
    """
    check_last_dims(R, (3, 3), "R")
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Four candidate magnitudes (Shepperd); pick the best-conditioned one per item.
    q_abs = torch.sqrt(
        torch.stack(
            [1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], -1
        ).clamp_min(EPS)
    )
    r21, r12 = R[..., 2, 1], R[..., 1, 2]
    r02, r20 = R[..., 0, 2], R[..., 2, 0]
    r10, r01 = R[..., 1, 0], R[..., 0, 1]
    cands = torch.stack(
        [
            torch.stack([q_abs[..., 0] ** 2, r01 + r10, r02 + r20, r21 - r12], -1),
            torch.stack([r01 + r10, q_abs[..., 1] ** 2, r12 + r21, r02 - r20], -1),
            torch.stack([r02 + r20, r12 + r21, q_abs[..., 2] ** 2, r10 - r01], -1),
            torch.stack([r21 - r12, r02 - r20, r10 - r01, q_abs[..., 3] ** 2], -1),
        ],
        -2,
    ) / (2 * q_abs[..., :, None])
    best = q_abs.argmax(-1)
    q = torch.gather(cands, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., 3:] < 0, -q, q)


@numpy_io
def quaternion_to_matrix(q: Tensor) -> Tensor:
    """Quaternion in ROS order ``(x, y, z, w)`` (any length) to a rotation matrix.

    Returns:
        Tensor[..., 3, 3]
    """
    check_last_dims(q, (4,), "q")
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(EPS)
    x, y, z, w = q.unbind(-1)
    return torch.stack(
        [
            torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            torch.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            torch.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


@numpy_io
def yaw_to_quaternion(yaw: Tensor, pitch: Tensor, roll: Tensor) -> Tensor:
    """Orientation of a box in the camera optical frame as a quaternion ``(x, y, z, w)``.

    The box's rotation in C is ``R_cl(pitch, roll) · R_y(yaw)``: this is the
    ``pose.orientation`` of a CUBE marker (and Omni3D's ``R_cam``).

    >>> yaw_to_quaternion(torch.tensor(0.0), torch.tensor(0.0), torch.tensor(0.0))
    tensor([0., 0., 0., 1.])
    """
    yaw, pitch = float_pair(yaw, pitch)  # a float yaw takes the dtype of a tensor pitch
    return matrix_to_quaternion(R_cl(pitch, as_tensor(roll, yaw)) @ rot_y(yaw))


@numpy_io
def quaternion_to_yaw_pitch_roll(q: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Inverse of :func:`yaw_to_quaternion` for a gravity-aligned orientation.

    The rotation's y column is gravity in C, which gives pitch/roll; the rest is yaw.
    Use :func:`perspectivenet_core.geometry.omni3d.omni3d_to_box3d` (with ``gravity``)
    to check that an arbitrary rotation is gravity-aligned.

    Returns:
        (yaw, pitch, roll), each Tensor[...], radians, yaw in (−π, π].
    """
    R = quaternion_to_matrix(q)
    return yaw_pitch_roll_from_matrix(R)


@numpy_io
def yaw_pitch_roll_from_matrix(R: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """(yaw, pitch, roll) of ``R = R_cl(pitch, roll) · R_y(yaw)``; no alignment check."""
    pitch, roll = pitch_roll_from_gravity(R[..., :, 1])
    R_y = R_cl(pitch, roll).transpose(-1, -2) @ R
    yaw = torch.atan2(R_y[..., 0, 2], R_y[..., 0, 0])
    return yaw, pitch, roll
