"""One set of arguments per public geometry function, for the numpy/torch and gradient tests.

``cases(degenerate=False)`` gives generic inputs; ``degenerate=True`` puts them on the
values where formulas are most likely to break: yaw = 0, pitch = roll = 0, the identity
rotation, and points on the image border.
"""
from __future__ import annotations

import math

import numpy as np

from perspectivenet_core import geometry as G

WIDTH = 640.0
HEIGHT = 480.0


def cases(degenerate: bool = False) -> dict[str, tuple]:
    """``{function name: positional args}``, every array float64 numpy."""
    rng = np.random.default_rng(1 if degenerate else 0)
    n = 3
    boxes = np.column_stack([
        rng.uniform(-1, 1, n), rng.uniform(-0.5, 1, n), rng.uniform(3, 8, n),
        rng.uniform(0.3, 1.5, (n, 3)), np.zeros(n) if degenerate else rng.uniform(-3, 3, n),
    ])
    pitch = np.array(0.0 if degenerate else 0.25)
    roll = np.array(0.0 if degenerate else -0.12)
    angles = np.zeros(n) if degenerate else rng.uniform(-3, 3, n)
    K = np.array([[520.0, 0.0, 319.5], [0.0, 510.0, 239.5], [0.0, 0.0, 1.0]])
    width = np.array(WIDTH)
    pts = G.perspective_points(boxes, K, pitch, roll)
    if degenerate:  # perspective points on the image border
        pts[:, :, 0] = np.where(np.arange(9) % 2 == 0, -0.5, WIDTH - 0.5)
    boxes2d = np.concatenate([pts.min(-2), pts.max(-2)], -1)
    R = np.repeat(np.eye(3)[None], n, 0) if degenerate else G.R_cl(angles, angles[::-1]) @ G.rot_y(angles[::-1])
    q = G.matrix_to_quaternion(R)
    g = G.gravity_from_pitch_roll(pitch, roll)
    center_cam, dims, R_cam, _ = G.box3d_to_omni3d(boxes, pitch, roll)
    uv = pts[:, 0]
    distance = np.linalg.norm(boxes[:, :3], axis=-1)
    p3 = boxes[:, :3]
    turns = np.array([1.0, 2.0, 4.0])  # one object of each order of symmetry
    sx, sy = (np.array(1.0), np.array(1.0)) if degenerate else (np.array(0.5), np.array(1.7))
    return {
        "R_cl": (angles, angles[::-1]),  # a negative-stride view on purpose
        "backproject": (uv, distance, K, pitch, roll),
        "best_relabelled_points": (pts + 1.5, pts, turns),
        "box3d_to_omni3d": (boxes, pitch, roll),
        "box_corners": (boxes,),
        "box_points": (boxes,),
        "camera_to_level": (p3, pitch, roll),
        "clip_boxes2d": (boxes2d, width, np.array(HEIGHT)),
        "denormalize_points": (G.normalize_points(pts, boxes2d), boxes2d),
        "flip_annotation": (width, K, roll, boxes, boxes2d, pts),
        "flip_boxes2d": (boxes2d, width),
        "flip_boxes3d": (boxes,),
        "flip_intrinsics": (K, width),
        "flip_perspective_points": (pts, width),
        "flip_points": (pts, width),
        "gravity_from_pitch_roll": (angles, angles[::-1]),
        "level_to_camera": (p3, pitch, roll),
        "matrix_to_quaternion": (R,),
        "normalize_points": (pts, boxes2d),
        "omni3d_to_box3d": (center_cam, dims, R_cam, g),
        "perspective_points": (boxes, K, pitch, roll),
        "pitch_roll_from_gravity": (np.stack([g, g * 2.0]),),
        "project": (G.level_to_camera(p3, pitch, roll), K),
        "quaternion_to_matrix": (q,),
        "quaternion_to_yaw_pitch_roll": (q,),
        "ray_angle": (p3,),
        "rot_x": (angles,),
        "rot_y": (angles,),
        "rot_z": (angles,),
        "relabel_points": (pts, turns),
        "relabellings": (boxes, pts, turns),
        "scale_intrinsics": (K, sx, sy),
        "scale_points": (pts, sx, sy),
        "symmetric_yaw_error": (angles, angles[::-1], turns),
        "wrap_angle": (angles + (0.0 if degenerate else 2 * math.pi),),
        "yaw_pitch_roll_from_matrix": (R,),
        "yaw_to_quaternion": (angles, pitch, roll),
    }
