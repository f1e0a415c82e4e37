"""Gravity of an Omni3D image and its objects' boxes in the level frame L.

Convention (docs/design.md): an object's ``R_cam = R_cl(pitch, roll) · R_y(yaw)``, so its
y column is gravity in C. Omni3D files do not store the camera's pitch/roll; the
image's gravity is taken from its *first* valid object (``valid3D``, in front of
the camera, ``R_cam`` a rotation; failing that, any ``valid3D`` rotation) and every
other object is checked against it within :data:`~perspectivenet_core.geometry.omni3d.ALIGN_TOL`.
"""
from __future__ import annotations

import numpy as np

from ..geometry import R_cl, camera_to_level, gravity_from_pitch_roll, omni3d_to_box3d, pitch_roll_from_gravity
from ..geometry.omni3d import ALIGN_TOL
from ._json_fields import FieldReader

#: Margin on the tolerance when converting boxes already checked here (avoids re-raising at the boundary).
_CONVERT_TOL = 2 * ALIGN_TOL


def _fields(a: FieldReader, strict: bool):
    """(center_cam, dimensions, R_cam) or None when unusable (only allowed if not strict)."""
    if strict:
        dims = a.array("dimensions", (3,))
        if (dims <= 0).any():
            a.fail(f"must be positive extents [w, h, l] in metres; got {dims.tolist()}", "dimensions")
        return a.array("center_cam", (3,)), dims, a.array("R_cam", (3, 3))
    parts = a.try_array("center_cam", (3,)), a.try_array("dimensions", (3,)), a.try_array("R_cam", (3, 3))
    return None if any(p is None for p in parts) else parts


def _is_rotation(R: np.ndarray) -> bool:
    return bool(np.abs(R @ R.T - np.eye(3)).max() <= ALIGN_TOL and np.linalg.det(R) > 0)


def image_gravity(anns: list[FieldReader]) -> np.ndarray | None:
    """Unit gravity in C from the first usable object of an image, or None."""
    for want_front in (True, False):
        for a in anns:
            if not a.bool("valid3D", True) or (want_front and a.bool("behind_camera", False)):
                continue
            fields = _fields(a, strict=False)
            if fields is not None and _is_rotation(fields[2]):
                g = fields[2][:, 1]
                return g / np.linalg.norm(g)
    return None


def resolve_boxes(
    image: FieldReader,
    all_anns: list[FieldReader],
    kept: list[FieldReader],
    image_pitch_roll: tuple[float, float] | None,
) -> tuple[np.ndarray, float, float, list[bool], list[bool], bool]:
    """Boxes in L of the ``kept`` annotations and the image's pitch/roll.

    Args:
        all_anns: every annotation of the image (gravity may come from any of them).
        kept: the annotations to convert; ``valid3D`` ones must have well-formed
            center_cam / dimensions / R_cam (else DatasetFormatError naming the field).
        image_pitch_roll: the image entry's own pitch/roll (our extra), if present.

    Returns:
        boxes (np.ndarray[len(kept), 7]), pitch, roll, aligned (per kept object:
        False if a valid3D object is not a yaw about the image's gravity), valid
        (per kept object: valid3D and usable 3D fields), gravity_known.
    """
    if image_pitch_roll is not None:
        pitch, roll = image_pitch_roll
        g = gravity_from_pitch_roll(np.array([pitch], dtype=np.float64), np.array([roll], dtype=np.float64))[0]
        g = np.asarray(g, dtype=np.float64)
        known = True
    else:
        g = image_gravity(all_anns)
        known = g is not None
        if g is None:
            pitch, roll, g = 0.0, 0.0, np.array([0.0, 1.0, 0.0])
        else:
            p, r = pitch_roll_from_gravity(g)
            pitch, roll = float(p), float(r)
    n = len(kept)
    boxes = np.zeros((n, 7))
    aligned, valid = [True] * n, [False] * n
    todo = []
    for j, a in enumerate(kept):
        fields = _fields(a, strict=a.bool("valid3D", True))
        if fields is None:
            continue  # not valid3D and no usable 3D: placeholder box, ignored
        valid[j] = a.bool("valid3D", True)
        center, dims, R = fields
        angle = np.arccos(np.clip(R[:, 1] @ g / max(np.linalg.norm(R[:, 1]), 1e-12), -1, 1))
        if _is_rotation(R) and angle <= ALIGN_TOL:
            todo.append((j, center, dims, R))
            continue
        if valid[j]:
            aligned[j] = False
        # Nearest gravity-aligned box, kept only so the (ignored) object can be drawn.
        R_l = R_cl(np.array([pitch], dtype=np.float64), np.array([roll], dtype=np.float64))[0].T @ R
        yaw = np.arctan2(R_l[0, 2], R_l[0, 0])
        centre = camera_to_level(center[None], float(pitch), float(roll))[0]
        boxes[j] = np.concatenate([centre, dims[::-1], [yaw]])
    if todo:
        idx = [t[0] for t in todo]
        b, _, _ = omni3d_to_box3d(
            np.stack([t[1] for t in todo]), np.stack([t[2] for t in todo]), np.stack([t[3] for t in todo]),
            gravity=g, tol=_CONVERT_TOL,
        )
        boxes[idx] = b
    return boxes, float(pitch), float(roll), aligned, valid, known
