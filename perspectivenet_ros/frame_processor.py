"""One frame's way through the detector, from its messages to every output: the node's and the replay's.

:class:`FrameProcessor` holds what a stream of frames needs between frames — the CameraInfo and Imu
buffers the images are paired from, and the undistortion maps — and turns one image message into
all outputs (:class:`FrameOutputs`): the MarkerArray (CDR bytes), the overlay, the Detection3DArray
and Detection2DArray. The ``detector`` node (:mod:`.detector_node`) and the replay's direct runner
(:mod:`.runners`) both call it, so an output is added in one place. It creates no ROS entity; the
caller publishes or records, and decides when to wait for inputs (the node waits, a bag does not).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from perspectivenet_core.data.bag_messages import BadInputError, camera_from_info, stamp_ns

from . import detection_msgs
from .inputs import CAMERA_INFO_KEEP, IMU_KEEP, StampedBuffer, inputs_ready, paired_inputs
from .params import DetectorParams
from .pipeline import PreparedFrame, decode, detect, frame_outputs, normalized_header, prepare_rgb
from .rectify import Rectifier


@dataclass
class FrameOutputs:
    """Everything one frame gives (each stamped with the image's header)."""

    markers: bytes  # visualization_msgs/MarkerArray, serialized (DELETEALL, then 4 markers per detection)
    overlay: object | None  # sensor_msgs/Image, or None when not asked for
    detections: bytes | None  # vision_msgs/Detection3DArray, serialized; None without vision_msgs
    detections_2d: bytes | None  # vision_msgs/Detection2DArray, serialized; None without vision_msgs
    count: int  # detections published
    non_finite: int  # detections dropped for a non-finite number


class FrameProcessor:
    """Pairing buffers, undistortion and the per-frame steps of one input stream.

    Args:
        structured: also build the vision_msgs outputs (default: where vision_msgs is importable).
    """

    def __init__(self, *, structured: bool | None = None) -> None:
        self.cameras = StampedBuffer(CAMERA_INFO_KEEP)  # CameraModel, or the BadInputError of a bad CameraInfo
        self.imus = StampedBuffer(IMU_KEEP)
        self.rectifier = Rectifier()
        self.structured = detection_msgs.UNAVAILABLE is None if structured is None else bool(structured)

    def reset(self) -> None:
        """Forget the undistortion maps (a new model or configuration)."""
        self.rectifier = Rectifier()

    def add_camera_info(self, msg) -> None:
        """Check a CameraInfo and keep it (a refused one is kept as its refusal, for the frames it pairs with)."""
        try:
            camera = camera_from_info(msg)
        except BadInputError as error:
            camera = error
        self.cameras.add(stamp_ns(msg.header), camera)

    def add_imu(self, msg) -> None:
        self.imus.add(stamp_ns(msg.header), msg)

    def ready(self, stamp: int, params: DetectorParams) -> bool:
        """Whether waiting longer cannot give the image stamped ``stamp`` a nearer CameraInfo (or Imu)."""
        return inputs_ready(stamp, self.cameras, self.imus, params)

    def decode(self, msg, params: DetectorParams, notes: list[str] | None = None):
        """An Image or CompressedImage → RGB uint8 (H, W, 3), checked (``notes``: the codec's harmless warnings)."""
        return decode(msg, max_side=params.max_image_side, notes=notes)

    def pair(self, stamp: int, params: DetectorParams):
        """``(CameraModel, Imu or None)`` for the image stamped ``stamp`` (the caller holds its buffers' lock).

        Raises:
            BadInputError: no, a refused or a stale CameraInfo (see :func:`.inputs.paired_inputs`).
        """
        return paired_inputs(stamp, self.cameras, self.imus, params)

    def prepare_rgb(self, rgb, camera, imu, params: DetectorParams, stamp: int) -> PreparedFrame:
        """A decoded image with its paired inputs: size check, undistortion, gravity (:func:`.pipeline.prepare_rgb`)."""
        return prepare_rgb(rgb, camera, imu, params, self.rectifier, stamp)

    def prepare(self, msg, params: DetectorParams, notes: list[str] | None = None):
        """Decode, pair and prepare one image message at once (a bag's frames: nothing to wait for).

        Returns:
            ``(PreparedFrame, CameraModel)``.

        Raises:
            BadInputError: the frame cannot be used (its ``kind`` names the diagnostics counter).
        """
        rgb = self.decode(msg, params, notes)
        stamp = stamp_ns(msg.header)
        camera, imu = self.pair(stamp, params)
        return self.prepare_rgb(rgb, camera, imu, params, stamp), camera

    def run(self, predictor, frame: PreparedFrame, header, params: DetectorParams, *, overlay: bool,
            timings: dict | None = None) -> FrameOutputs:
        """Inference on a prepared frame and every output, stamped with ``header`` (an rclpy Header).

        ``timings`` (optional) receives ``inference_s`` and ``inference_cpu_s``: the Predictor's own wall and
        thread CPU time, without the outputs.

        Raises:
            BadInputError: kind ``inference_error`` when the model cannot run on the frame.
        """
        start, cpu_start = time.perf_counter(), time.thread_time()
        detections, non_finite = detect(predictor, frame, params)
        if timings is not None:
            timings["inference_s"] = time.perf_counter() - start
            timings["inference_cpu_s"] = time.thread_time() - cpu_start
        header = normalized_header(header)
        markers, image = frame_outputs(detections, frame, header, overlay=overlay)
        d3 = d2 = None
        if self.structured:  # serialized directly, as the markers (a third of the time of rclpy objects)
            d3, d2 = detection_msgs.detection_arrays_cdr(detections, int(header.stamp.sec), int(header.stamp.nanosec),
                                                         header.frame_id)
        return FrameOutputs(markers=markers, overlay=image, detections=d3, detections_2d=d2, count=len(detections),
                            non_finite=non_finite)
