"""A ``sensor_msgs/CameraInfo`` checked into a :class:`CameraModel` (re-exported by :mod:`.bag_messages`).

Finite is not enough: fx = 1e300 passes ``isfinite`` and the geometry overflows to NaN
downstream, and a P whose last row is zero makes ``cv2.initUndistortRectifyMap`` raise on
every frame. So intrinsics must lie in a physical range, relative to the image size:

- focal lengths fx, fy in ``FOCAL_RANGE`` × the longer image side (0.01: a field of view of
  ~178°; 1000: 0.06°), skew |K[0, 1]| ≤ fx and K[1, 0] ≈ 0;
- the principal point within one image size of the image: cx in [−W, 2W], cy in [−H, 2H];
- ``K[2] = (0, 0, 1)``; P, when the camera is distorted (P is then the rectified image's
  camera matrix), unset (all zeros: K is used) or the same checks on ``P[:, :3]`` with
  ``P[2] = (0, 0, 1, 0)``.

Convention (REP 104): ``binning_x/y`` (0 or 1: none) and ``roi`` (all zeros: the full image)
describe an image cut out of, then binned from, the full-resolution sensor that K describes.
For an undistorted camera they are applied: the image is ``(roi.width or width) / binning_x``
wide and ``K' = diag(1/bx, 1/by, 1) · [[1, 0, −x_offset], [0, 1, −y_offset], [0, 0, 1]] · K``.
(as ROS's image_geometry.PinholeCameraModel does, no half-pixel shift). A distorted camera
with binning or ROI is refused (rectifying it needs the full-resolution
maps cut and scaled, which is not done here).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .input_errors import BadInputError

#: Focal length range, as a multiple of the longer image side.
FOCAL_RANGE = (0.01, 1000.0)
#: The principal point may lie this many image sizes outside the image (cx in [−W, 2W]).
PRINCIPAL_POINT_MARGIN = 1.0
#: |K[1, 0]| allowed, relative to fy (a camera matrix is upper triangular).
LOWER_TRIANGLE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class CameraModel:
    """A validated ``sensor_msgs/CameraInfo``: intrinsics, distortion and the size they apply to."""

    width: int
    height: int
    K: np.ndarray  # (3, 3) float64
    D: np.ndarray  # (n,) float64 distortion coefficients, maybe empty
    P: np.ndarray  # (3, 4) float64 projection matrix (zeros when unset)
    distortion_model: str
    frame_id: str = ""  # the CameraInfo's header.frame_id (not part of the key)

    @property
    def distorted(self) -> bool:
        """True when any distortion coefficient is non-zero."""
        return bool(self.D.size) and bool(np.any(self.D != 0.0))

    @property
    def key(self) -> tuple:
        """A hashable identity (for caching rectification maps)."""
        return (self.width, self.height, self.distortion_model, self.K.tobytes(), self.D.tobytes(),
                self.P.tobytes())


def intrinsics_problem(M: np.ndarray, width: int, height: int) -> str | None:
    """Why the camera matrix ``M`` (3, 3) is outside the physical range for a ``width`` × ``height`` image, or None.

    >>> intrinsics_problem(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), 640, 480) is None
    True
    >>> intrinsics_problem(np.array([[1e300, 0, 320], [0, 1e300, 240], [0, 0, 1]]), 640, 480)
    'focal lengths fx=1e+300, fy=1e+300 are outside 6.4..640000 px (0.01..1000 x the longer side 640)'
    """
    if not np.isfinite(M).all():
        return "not finite"
    if not np.allclose(M[2], [0.0, 0.0, 1.0]):
        return f"last row {M[2].tolist()} is not (0, 0, 1)"
    fx, fy, side = float(M[0, 0]), float(M[1, 1]), max(width, height)
    low, high = FOCAL_RANGE[0] * side, FOCAL_RANGE[1] * side
    if not (low <= fx <= high and low <= fy <= high):
        return (f"focal lengths fx={fx:.6g}, fy={fy:.6g} are outside {low:.6g}..{high:.6g} px "
                f"({FOCAL_RANGE[0]:g}..{FOCAL_RANGE[1]:g} x the longer side {side})")
    cx, cy, m = float(M[0, 2]), float(M[1, 2]), PRINCIPAL_POINT_MARGIN
    if not (-m * width <= cx <= (1 + m) * width and -m * height <= cy <= (1 + m) * height):
        return (f"principal point ({cx:.6g}, {cy:.6g}) is more than {m:g} image size outside the "
                f"{width}x{height} image")
    if abs(M[0, 1]) > fx or abs(M[1, 0]) > LOWER_TRIANGLE_TOLERANCE * fy:
        return f"skew {M[0, 1]:.6g} (|s| <= fx) or K[1,0] = {M[1, 0]:.6g} (~0) out of range"
    return None


def _binning_and_roi(msg: Any) -> tuple[int, int, int, int, int, int]:
    """``(bx, by, x_offset, y_offset, roi_width, roi_height)``; 1, 1, 0, 0, 0, 0 when unused."""
    roi = getattr(msg, "roi", None)
    offsets = (0, 0, 0, 0) if roi is None else (int(roi.x_offset), int(roi.y_offset), int(roi.width), int(roi.height))
    return (max(1, int(getattr(msg, "binning_x", 0))), max(1, int(getattr(msg, "binning_y", 0))), *offsets)


def camera_from_info(msg: Any) -> CameraModel:
    """A sensor_msgs/CameraInfo, checked, as a :class:`CameraModel` of the image it describes.

    Raises:
        BadInputError (kind ``bad_camera_info``): a zero image size; K (or, for a distorted
        camera, a set P) outside the physical range of :func:`intrinsics_problem`; non-finite
        distortion; binning or ROI on a distorted camera, or an ROI outside the sensor.
    """
    width, height = int(msg.width), int(msg.height)
    if width <= 0 or height <= 0:
        raise BadInputError(f"CameraInfo size {width}x{height} is not positive", "bad_camera_info")
    K = np.array(msg.k, dtype=np.float64).reshape(3, 3)
    problem = intrinsics_problem(K, width, height)
    if problem is not None:
        raise BadInputError(f"CameraInfo K is not a calibrated camera matrix ({problem}): {K.tolist()}",
                            "bad_camera_info")
    D = np.array(msg.d, dtype=np.float64).reshape(-1)
    if not np.isfinite(D).all():
        raise BadInputError(f"CameraInfo distortion {D.tolist()} is not finite", "bad_camera_info")
    P = np.array(msg.p, dtype=np.float64).reshape(3, 4)
    model = CameraModel(width, height, K, D, P, str(msg.distortion_model), str(msg.header.frame_id))
    if model.distorted and np.any(P != 0.0):  # P is the rectified image's camera matrix
        problem = intrinsics_problem(P[:, :3], width, height)
        if problem is None and (not np.isfinite(P[:, 3]).all() or P[2, 3] != 0.0):
            problem = f"last column {P[:, 3].tolist()} is not finite with P[2,3] = 0"
        if problem is not None:
            raise BadInputError(f"CameraInfo P cannot be the rectified camera matrix ({problem}): {P.tolist()}",
                                "bad_camera_info")
    bx, by, x0, y0, rw, rh = _binning_and_roi(msg)
    if (bx, by, rw, rh) == (1, 1, 0, 0):
        return model
    if model.distorted:
        raise BadInputError(f"CameraInfo has binning {bx}x{by} / roi {rw}x{rh}+{x0}+{y0} and distortion: "
                            "rectifying a binned or cropped image is not supported (rectify upstream, e.g. "
                            "image_proc)", "bad_camera_info")
    rw, rh = (rw, rh) if (rw, rh) != (0, 0) else (width, height)
    if x0 + rw > width or y0 + rh > height or rw < bx or rh < by:
        raise BadInputError(f"CameraInfo roi {rw}x{rh}+{x0}+{y0} (binning {bx}x{by}) does not fit the "
                            f"{width}x{height} sensor", "bad_camera_info")
    to_image = np.diag([1.0 / bx, 1.0 / by, 1.0]) @ np.array([[1.0, 0, -x0], [0, 1.0, -y0], [0, 0, 1.0]])
    return CameraModel(rw // bx, rh // by, to_image @ K, D, to_image @ P, model.distortion_model, model.frame_id)
