"""The detector's inputs: the image's one-slot mailbox, QoS per input, and pairing by stamp.

An image is paired with the CameraInfo and the Imu *nearest to it in stamp* (not simply the
latest ones): each arrives on its own topic and at its own rate, so the latest CameraInfo may
belong to the next frame and the latest Imu sample to a moment after it. :class:`StampedBuffer`
keeps the last few of one input by header stamp; :func:`paired_inputs` chooses, within
``camera_info_tolerance_s`` and (through :func:`pipeline.gravity`) ``imu_timeout_s``.

QoS, one profile per input (each follows the convention of the publishers it meets):

| input | reliability | depth |
|---|---|---|
| ``image`` | ``input_reliability`` (default best effort, matches every publisher) | 1 (latest frame) |
| ``camera_info`` | the image's: a camera driver (image_transport's CameraPublisher) publishes both alike | 10 |
| ``imu`` | best effort (IMU drivers publish sensor-data QoS; it matches reliable ones too) | 50 |

Every input also takes ROS 2's standard per-topic overrides, e.g.
``-p qos_overrides./imu.subscription.reliability:=reliable`` (read-only, set at start-up).
"""
from __future__ import annotations

import threading
from collections import deque

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from perspectivenet_core.data.bag_messages import BadInputError
from .params import DetectorParams

#: Subscription depths: one image (latest-frame), a few CameraInfos, a burst of Imu samples.
IMAGE_DEPTH, CAMERA_INFO_DEPTH, IMU_DEPTH = 1, 10, 50
#: How many of each are kept for pairing (an Imu at 400 Hz: more than a second).
CAMERA_INFO_KEEP, IMU_KEEP = 30, 500


def _qos(depth: int, reliability: str) -> QoSProfile:
    policy = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=policy)


def input_qos(params: DetectorParams) -> dict[str, QoSProfile]:
    """``{"image", "camera_info", "imu"}`` → the subscription QoS of that input (see the module doc)."""
    return {"image": _qos(IMAGE_DEPTH, params.input_reliability),
            "camera_info": _qos(CAMERA_INFO_DEPTH, params.input_reliability),
            "imu": _qos(IMU_DEPTH, "best_effort")}


class LatestFrame:
    """A one-slot mailbox: ``put`` overwrites (reporting a drop), ``take`` waits for an item."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item = None
        self._closed = False

    def put(self, item) -> bool:
        """Store ``item``; True if it replaced one nobody took (a dropped frame)."""
        with self._cond:
            replaced = self._item is not None
            self._item = item
            self._cond.notify_all()
            return replaced

    def take(self, timeout: float):
        """The newest item (removing it), or None after ``timeout`` s or once closed."""
        with self._cond:
            self._cond.wait_for(lambda: self._item is not None or self._closed, timeout)
            item, self._item = self._item, None
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def reopen(self) -> None:
        """Empty and open again (the inputs start anew)."""
        with self._cond:
            self._item, self._closed = None, False


class StampedBuffer:
    """The last ``maxlen`` items of one input with their header stamps (ns), in arrival order."""

    def __init__(self, maxlen: int) -> None:
        self._items: deque[tuple[int, object]] = deque(maxlen=maxlen)

    def add(self, stamp_ns: int, item) -> None:
        self._items.append((int(stamp_ns), item))

    def __len__(self) -> int:
        return len(self._items)

    def latest(self):
        """The item that arrived last, or None."""
        return self._items[-1][1] if self._items else None

    def nearest(self, stamp_ns: int) -> tuple[object, int] | None:
        """``(item, |stamp difference| ns)`` of the item nearest to ``stamp_ns`` (the later one on a tie)."""
        if not self._items:
            return None
        best = min(reversed(self._items), key=lambda pair: abs(pair[0] - stamp_ns))
        return best[1], abs(best[0] - stamp_ns)

    def reaches(self, stamp_ns: int, within_ns: float) -> bool:
        """Whether an item stamped in ``[stamp_ns, stamp_ns + within_ns]`` has arrived (no nearer one can follow).

        Only items within the pairing distance count: one stamped far ahead (a driver's clock
        jump, ``nanosec`` = 4e9) says nothing about whether the image's own item is still on
        its way, so it must not make every later image stop waiting for it.
        """
        return any(stamp_ns <= stamp <= stamp_ns + within_ns for stamp, _ in self._items)


def paired_inputs(image_stamp_ns: int, cameras: StampedBuffer, imus: StampedBuffer, params: DetectorParams):
    """``(CameraModel, Imu message or None)`` for the image stamped ``image_stamp_ns``.

    The CameraInfo nearest in stamp; with ``camera_info_tolerance_s`` = 0 the latest whatever its stamp
    (for publishers that leave it zero). The Imu nearest in stamp when ``gravity_source`` is ``imu``
    (its distance is checked against ``imu_timeout_s`` by :func:`pipeline.gravity`).

    Raises:
        BadInputError: no CameraInfo yet (``no_camera_info``), the paired one was invalid (its own
        kind), or it is further than the tolerance (``stale_camera_info``).
    """
    tolerance_ns = params.camera_info_tolerance_s * 1e9
    if tolerance_ns > 0:
        near = cameras.nearest(image_stamp_ns)
    else:
        near = None if not len(cameras) else (cameras.latest(), 0)
    if near is None:
        raise BadInputError("no CameraInfo received on 'camera_info' yet", "no_camera_info")
    camera, distance_ns = near
    if isinstance(camera, BadInputError):  # a stored refusal
        raise camera.fresh()
    if tolerance_ns > 0 and distance_ns > tolerance_ns:
        raise BadInputError(f"the CameraInfo nearest in stamp is {distance_ns * 1e-9:.3f} s away from the image "
                            f"(camera_info_tolerance_s = {params.camera_info_tolerance_s:g}; 0 takes the latest "
                            "whatever its stamp)", "stale_camera_info")
    imu = None
    if params.gravity_source == "imu":
        near = imus.nearest(image_stamp_ns)
        imu = None if near is None else near[0]
    return camera, imu


def inputs_ready(image_stamp_ns: int, cameras: StampedBuffer, imus: StampedBuffer, params: DetectorParams) -> bool:
    """Whether waiting longer cannot give the image a nearer CameraInfo (or Imu)."""
    if params.camera_info_tolerance_s > 0:
        camera_ok = cameras.reaches(image_stamp_ns, params.camera_info_tolerance_s * 1e9)
    else:
        camera_ok = len(cameras) > 0
    return camera_ok and (params.gravity_source != "imu" or imus.reaches(image_stamp_ns, params.imu_timeout_s * 1e9))
