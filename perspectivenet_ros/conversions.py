"""Message ↔ numpy converters for the node: plain functions, no ROS graph, no cv_bridge.

The decoding itself is the core's (``perspectivenet_core.data.bag_messages``: duck-typed,
so it reads rclpy messages and rosbags messages alike); this module adds what a live
stream needs on top — a size limit, an exact ``step × height`` check, intrinsics with
``P`` for rectification — and turns every problem into a :class:`BadInputError` whose
``kind`` is the diagnostics counter it increments.

Convention:
    Images come out as RGB ``uint8`` arrays ``(H, W, 3)``: ``mono16`` maps its full
    16-bit range linearly to 8 bits (``v / 257``), ``mono8`` is repeated over the three
    channels, alpha is dropped, ``step`` padding and ``is_bigendian`` are honoured.
"""
from __future__ import annotations

import array
from dataclasses import dataclass

import cv2
import numpy as np

from perspectivenet_core.data import bag_messages
from perspectivenet_core.geometry import pitch_roll_from_gravity

#: Raw encodings the node accepts (the core decodes a few aliases too).
ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8", "mono16")
#: Largest accepted image side (pixels) unless the caller passes another limit.
MAX_IMAGE_SIDE = 8192


class BadInputError(ValueError):
    """A message that cannot be used; ``kind`` is the diagnostics counter it increments."""

    def __init__(self, message: str, kind: str = "bad_image") -> None:
        super().__init__(message)
        self.kind = kind


def _check_size(width: int, height: int, max_side: int) -> None:
    if not (0 < width <= max_side and 0 < height <= max_side):
        raise BadInputError(f"image size {width}x{height} is outside 1..{max_side} pixels per side",
                            "bad_size")


def image_to_rgb(msg, *, max_side: int = MAX_IMAGE_SIDE) -> np.ndarray:
    """``sensor_msgs/Image`` → RGB uint8 ``(H, W, 3)``.

    Args:
        msg: any object with ``encoding, height, width, step, is_bigendian, data``.
        max_side: largest accepted width or height.

    Raises:
        BadInputError: unknown encoding (``bad_encoding``), absurd size (``bad_size``),
        ``step`` shorter than a row or ``len(data) != step * height`` (``bad_image``).
    """
    if msg.encoding not in ENCODINGS:
        raise BadInputError(f"unsupported image encoding {msg.encoding!r} (supported: {', '.join(ENCODINGS)})",
                            "bad_encoding")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    _check_size(width, height, max_side)
    size = len(memoryview(msg.data).cast("B"))
    if size != step * height:
        raise BadInputError(f"image data has {size} bytes, expected step*height = {step}*{height} "
                            f"= {step * height}", "bad_image")
    try:
        return bag_messages.image_from_msg(msg)
    except ValueError as error:
        raise BadInputError(str(error), "bad_image") from None


def compressed_to_rgb(msg, *, max_side: int = MAX_IMAGE_SIDE) -> np.ndarray:
    """``sensor_msgs/CompressedImage`` (JPEG or PNG) → RGB uint8 ``(H, W, 3)``.

    Raises:
        BadInputError: empty or undecodable data (``bad_compressed``), absurd size (``bad_size``).
    """
    size = len(memoryview(msg.data).cast("B"))
    if size == 0:
        raise BadInputError(f"compressed image ({msg.format!r}) has no data", "bad_compressed")
    try:
        rgb = bag_messages.image_from_msg(msg)
    except (ValueError, cv2.error) as error:
        raise BadInputError(f"compressed image ({msg.format!r}, {size} bytes) could not be decoded: {error}",
                            "bad_compressed") from None
    _check_size(rgb.shape[1], rgb.shape[0], max_side)
    return rgb


def rgb_to_image(rgb: np.ndarray, header, image_type=None):
    """RGB uint8 ``(H, W, 3)`` → an ``rgb8`` ``sensor_msgs/Image`` carrying ``header``.

    ``image_type`` defaults to rclpy's ``sensor_msgs.msg.Image``.
    """
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an RGB uint8 array (H, W, 3); got {rgb.dtype} {rgb.shape}")
    if image_type is None:
        from sensor_msgs.msg import Image as image_type
    msg = image_type()
    msg.header = header
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding, msg.is_bigendian, msg.step = "rgb8", 0, 3 * int(rgb.shape[1])
    msg.data = array.array("B", np.ascontiguousarray(rgb).tobytes())
    return msg


@dataclass(frozen=True)
class CameraModel:
    """A validated ``sensor_msgs/CameraInfo``: intrinsics, distortion and the size they apply to."""

    width: int
    height: int
    K: np.ndarray  # (3, 3) float64
    D: np.ndarray  # (n,) float64 distortion coefficients, maybe empty
    P: np.ndarray  # (3, 4) float64 projection matrix (zeros when unset)
    distortion_model: str

    @property
    def distorted(self) -> bool:
        """True when any distortion coefficient is non-zero."""
        return bool(self.D.size) and bool(np.any(self.D != 0.0))

    @property
    def key(self) -> tuple:
        """A hashable identity (for caching rectification maps)."""
        return (self.width, self.height, self.distortion_model, self.K.tobytes(), self.D.tobytes(),
                self.P.tobytes())


def camera_from_info(msg) -> CameraModel:
    """``sensor_msgs/CameraInfo`` → :class:`CameraModel`.

    Raises:
        BadInputError (kind ``bad_camera_info``): zero, negative or non-finite focal length or
        principal point (the core's check), non-finite distortion, or a zero image size.
    """
    try:
        K, D, width, height, model = bag_messages.camera_from_info(msg)
    except ValueError as error:
        raise BadInputError(str(error), "bad_camera_info") from None
    if width <= 0 or height <= 0:
        raise BadInputError(f"CameraInfo size {width}x{height} is not positive", "bad_camera_info")
    if not np.all(np.isfinite(D)):
        raise BadInputError(f"CameraInfo distortion {D.tolist()} is not finite", "bad_camera_info")
    P = np.asarray(msg.p, dtype=np.float64).reshape(3, 4)
    return CameraModel(width, height, K, D, P, model)


def gravity_from_imu(msg) -> tuple[float, float]:
    """``sensor_msgs/Imu`` (expressed in the camera optical frame) → ``(pitch, roll)`` radians.

    Convention:
        An accelerometer at rest reads ``a = −9.81·g``, so gravity is ``−a / |a|`` (the core's
        ``gravity_from_imu``); then ``pitch = asin(g_z)``, ``roll = atan2(−g_x, g_y)``. A level
        camera reads ``a = (0, −9.81, 0)`` → ``(0, 0)``.

    Raises:
        BadInputError (kind ``bad_imu``): zero or non-finite acceleration.
    """
    try:
        g = bag_messages.gravity_from_imu(msg)
    except ValueError as error:
        raise BadInputError(str(error), "bad_imu") from None
    pitch, roll = pitch_roll_from_gravity(g)
    return float(pitch), float(roll)
