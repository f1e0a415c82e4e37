"""One frame's way from messages to the Predictor's inputs, shared by the node and the replay tool.

``image message + latest CameraInfo (+ Imu) → RGB image, K, pitch, roll`` as plain
functions: decoding (the core's bag_messages), intrinsics matched by size, undistortion
(rectify), the gravity source. Anything unusable raises
:class:`~perspectivenet_core.data.bag_messages.BadInputError` whose ``kind`` names the
diagnostics counter; the caller decides to skip the frame and warn.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from perspectivenet_core.data.bag_messages import BadInputError, CameraModel, gravity_from_imu, image_from_msg, stamp_ns
from perspectivenet_core.geometry import pitch_roll_from_gravity

from .conversions import rgb_to_image
from .marker_cdr import marker_array_cdr
from .markers import detection_fields
from .overlay import draw_overlay
from .params import DetectorParams
from .rectify import Rectifier


@dataclass
class PreparedFrame:
    """What the Predictor needs for one image."""

    rgb: np.ndarray  # (H, W, 3) uint8, rectified when the camera is distorted and rectify=auto
    K: np.ndarray  # (3, 3) float64 intrinsics of ``rgb``
    pitch: float | None  # radians; None: the model's learned camera head
    roll: float | None


def decode(msg, *, max_side: int, notes: list[str] | None = None) -> np.ndarray:
    """An Image or CompressedImage message → RGB uint8 (H, W, 3): the core's checked decoder.

    ``notes`` collects the codec's harmless warnings on a frame that is used (see ``image_from_msg``).
    """
    return image_from_msg(msg, max_side=max_side, notes=notes)


def gravity(params: DetectorParams, imu_msg, image_stamp_ns: int | None = None) -> tuple[float | None, float | None]:
    """``(pitch, roll)`` from the configured source; ``(None, None)`` for the learned head.

    Convention: ``gravity_source=imu`` reads the latest Imu, expressed in the camera optical
    frame (no tf lookup), refused when its stamp is more than ``imu_timeout_s`` away from the
    image's; ``fixed`` converts ``pitch_deg``/``roll_deg`` to radians.
    """
    if params.gravity_source == "model":
        return None, None
    if params.gravity_source == "fixed":
        return math.radians(params.pitch_deg), math.radians(params.roll_deg)
    if imu_msg is None:
        raise BadInputError("gravity_source is 'imu' but no Imu message has been received on 'imu'", "no_imu")
    if image_stamp_ns is not None:
        age_s = abs(image_stamp_ns - stamp_ns(imu_msg.header)) * 1e-9
        if age_s > params.imu_timeout_s:
            raise BadInputError(f"the latest Imu is {age_s:.3f} s away from the image (imu_timeout_s = "
                                f"{params.imu_timeout_s})", "stale_imu")
    pitch, roll = pitch_roll_from_gravity(gravity_from_imu(imu_msg))
    return float(pitch), float(roll)


def prepare_frame(
    image_msg, camera: CameraModel | None, imu_msg, params: DetectorParams, rectifier: Rectifier,
) -> PreparedFrame:
    """Decode ``image_msg``, then :func:`prepare_rgb`."""
    rgb = decode(image_msg, max_side=params.max_image_side)
    return prepare_rgb(rgb, camera, imu_msg, params, rectifier, stamp_ns(image_msg.header))


def prepare_rgb(
    rgb: np.ndarray, camera: CameraModel | None, imu_msg, params: DetectorParams, rectifier: Rectifier,
    image_stamp_ns: int | None = None,
) -> PreparedFrame:
    """Pick the decoded image's intrinsics from ``camera``, undistort it, read gravity.

    Raises:
        BadInputError: no CameraInfo (``no_camera_info``), a CameraInfo of another size
        (``camera_info_mismatch``), no or unusable Imu (``no_imu``, ``bad_imu``).
    """
    height, width = rgb.shape[:2]
    if camera is None:
        raise BadInputError("no CameraInfo received on 'camera_info' yet", "no_camera_info")
    if (camera.width, camera.height) != (width, height):
        raise BadInputError(f"CameraInfo is for {camera.width}x{camera.height} but the image is {width}x{height}",
                            "camera_info_mismatch")
    K = camera.K
    if params.rectify == "auto" and camera.distorted:
        rgb, K = rectifier.rectify(rgb, camera)
    pitch, roll = gravity(params, imu_msg, image_stamp_ns)
    return PreparedFrame(rgb=rgb, K=K, pitch=pitch, roll=roll)


def detect(predictor, frame: PreparedFrame, params: DetectorParams):
    """The Predictor on a prepared frame, restricted to ``params.class_filter``: the node's and the direct
    replay's one inference step.

    Returns:
        ``(Detections, n)``: only detections whose every number is finite (:meth:`Detections.finite`);
        ``n`` is how many were dropped for not being so (they are never published).

    Raises:
        BadInputError: kind ``inference_error`` when the model cannot run on the frame (e.g. no camera head).
    """
    try:
        detections = predictor.predict(frame.rgb, frame.K, pitch=frame.pitch, roll=frame.roll)
    except (ValueError, RuntimeError) as error:
        raise BadInputError(f"inference failed: {error}", "inference_error") from error
    finite = detections.finite()
    return detections.select(finite).of_classes(params.class_filter), int(np.count_nonzero(~finite))


def frame_outputs(detections, frame: PreparedFrame, header, *, overlay: bool) -> tuple[bytes, object]:
    """``(MarkerArray as CDR bytes, overlay Image or None)`` of one frame's detections, stamped with ``header``.

    The markers come serialized (:func:`.marker_cdr.marker_array_cdr`): ``Publisher.publish`` sends the
    bytes as they are and the recorder writes them, with no rclpy message objects in between.
    """
    header = normalized_header(header)
    stamp = header.stamp
    markers = marker_array_cdr(detection_fields(detections), int(stamp.sec), int(stamp.nanosec), header.frame_id)
    return markers, (rgb_to_image(draw_overlay(frame.rgb, detections), header) if overlay else None)


def normalized_header(header):
    """``header``, or a copy whose stamp has ``nanosec`` < 1e9 (the excess carried into ``sec``: the same instant).

    builtin_interfaces/Time requires ``nanosec`` < 1e9; a publisher that breaks that gets its
    outputs stamped with the instant it meant (pairing reads ``sec·1e9 + nanosec`` likewise).
    """
    if int(header.stamp.nanosec) < 1_000_000_000:
        return header
    out = copy.copy(header)
    out.stamp = copy.copy(header.stamp)
    out.stamp.sec, out.stamp.nanosec = divmod(stamp_ns(header), 1_000_000_000)
    return out
