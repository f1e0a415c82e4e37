"""The one module that owns frames, box layout, corner order and pixel conventions.

See docs/design.md ("Coordinate frames", "3D boxes and corner order", "Pixel conventions")
for the contracts; every function here is batched torch (differentiable, any device,
float32/float64) and also accepts numpy.
Angles are radians everywhere.
"""
from .boxes import (
    BOTTOM_FACE, BOX_DIM, CORNER_ORDER, CORNER_SIGNS, EDGES, NUM_PERSPECTIVE_POINTS, TOP_FACE,
    VERTICAL_EDGES, X_EDGES, Z_EDGES, box_corners, box_points, wrap_angle,
)
from .camera import (
    backproject, clip_boxes2d, denormalize_points, normalize_points, perspective_points, project,
    ray_angle, scale_intrinsics, scale_points,
)
from .flip import (
    FLIP_POINT_ORDER, flip_annotation, flip_boxes2d, flip_boxes3d, flip_intrinsics, flip_perspective_points,
    flip_points,
)
from .frames import (
    R_cl, camera_to_level, gravity_from_pitch_roll, level_to_camera, matrix_to_quaternion,
    pitch_roll_from_gravity, quaternion_to_matrix, quaternion_to_yaw_pitch_roll, rot_x, rot_y, rot_z,
    yaw_pitch_roll_from_matrix, yaw_to_quaternion,
)
from .symmetry import MAX_TURNS, best_relabelled_points, relabel_points, relabellings, symmetric_yaw_error
from .omni3d import OMNI3D_CORNER_INDEX, NotGravityAlignedError, box3d_to_omni3d, omni3d_to_box3d

__all__ = [name for name in dir() if not name.startswith("_")]
