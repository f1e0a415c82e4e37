"""The two ways the replay tool gets detections for a bag's frames: the live node, or direct calls.

Both take the bag's messages one at a time (``feed(topic, msgtype, time_ns, raw_cdr)``),
write ``/perspectivenet/markers`` (and ``/overlay``, and where vision_msgs is importable
``/perspectivenet/detections`` and ``/detections_2d``) into the recorder at the image's bag
time, and return the number of detections of each image answered (None otherwise). The direct
runner calls the node's own per-frame steps (:class:`.frame_processor.FrameProcessor`).
"""
from __future__ import annotations

import os
import sys
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, Imu
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from perspectivenet_core.data.bag import TYPE_MARKERS, open_typestore
from perspectivenet_core.data.bag_messages import BadInputError, stamp_ns
from perspectivenet_core.data.markers import count_detections

from . import detection_msgs
from .dds import use_large_frame_profile
from .frame_processor import FrameProcessor
from .params import DetectorParams

MARKERS_TOPIC, OVERLAY_TOPIC = "/perspectivenet/markers", "/perspectivenet/overlay"
DETECTIONS_TOPIC, DETECTIONS_2D_TOPIC = "/perspectivenet/detections", "/perspectivenet/detections_2d"
LABEL_INFO_TOPIC = "/perspectivenet/label_info"
MSG_TYPES = {"sensor_msgs/msg/Image": Image, "sensor_msgs/msg/CompressedImage": CompressedImage,
             "sensor_msgs/msg/CameraInfo": CameraInfo, "sensor_msgs/msg/Imu": Imu}
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Longest wait for the node's topics to be discovered.
DISCOVERY_TIMEOUT_S = 30.0
#: After the last frame of a forced-rate replay, how long outputs may still trickle in.
DRAIN_S = 1.0
_POLL_S = 0.05


def _rclpy_header(hdr) -> Header:
    out = Header(frame_id=str(hdr.frame_id))
    out.stamp.sec, out.stamp.nanosec = int(hdr.stamp.sec), int(hdr.stamp.nanosec)
    return out


class DirectRunner:
    """Frame preparation + Predictor in this thread, no DDS: the baseline of ``--through node``."""

    def __init__(self, predictor, params: DetectorParams, topics, recorder, **_) -> None:
        self.predictor, self.params, self.topics, self.recorder = predictor, params, topics, recorder
        self._typestore = open_typestore()
        self.frames = FrameProcessor()
        self.skipped: dict[str, int] = {}
        self.non_finite = 0  # detections dropped for a non-finite number
        self.sent = 0  # images fed

    def __enter__(self) -> DirectRunner:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def feed(self, topic: str, msgtype: str, time_ns: int, raw: bytes) -> int | None:
        if topic not in (self.topics.image, self.topics.camera_info, self.topics.imu):
            return None
        msg = self._typestore.deserialize_cdr(raw, msgtype)
        if topic == self.topics.camera_info:
            self.frames.add_camera_info(msg)
            return None
        if topic == self.topics.imu:
            self.frames.add_imu(msg)
            return None
        if not self.sent and self.frames.structured:
            self.recorder.write(LABEL_INFO_TOPIC, detection_msgs.label_info(
                self.predictor.class_names, self.params.score_threshold, _rclpy_header(msg.header)), time_ns)
        self.sent += 1
        try:  # the node's steps: pairing by stamp, preparation, inference, every output
            frame, _ = self.frames.prepare(msg, self.params)
            out = self.frames.run(self.predictor, frame, _rclpy_header(msg.header), self.params,
                                  overlay=self.params.overlay == "on")
        except BadInputError as error:
            self.skipped[error.kind] = self.skipped.get(error.kind, 0) + 1
            return None
        self.non_finite += out.non_finite
        self.recorder.write_raw(MARKERS_TOPIC, TYPE_MARKERS, time_ns, out.markers)
        if out.overlay is not None:
            self.recorder.write(OVERLAY_TOPIC, out.overlay, time_ns)
        if out.detections is not None:
            self.recorder.write_raw(DETECTIONS_TOPIC, detection_msgs.DETECTIONS_TYPE, time_ns, out.detections)
            self.recorder.write_raw(DETECTIONS_2D_TOPIC, detection_msgs.DETECTIONS_2D_TYPE, time_ns,
                                    out.detections_2d)
        return out.count

    def finish(self) -> dict:
        summary = {"frames_skipped": dict(self.skipped)}
        if self.non_finite:
            summary["detections_non_finite"] = self.non_finite
        return summary


class NodeRunner:
    """The DetectorNode in this process, fed the bag's raw CDR over real DDS.

    ``lockstep``: after each image, wait for its markers (and overlay) before returning, so
    no frame is dropped; otherwise return at once and record whatever the node answers.
    The node processes frames in the thread that calls :meth:`serve` (the replay's main
    thread, as in the executables); :meth:`feed` is then called from another thread.

    The replay owns its topics: its detector is named ``perspectivenet_replay_<pid>`` (its
    outputs are ``/perspectivenet_replay_<pid>/markers`` and ``…/overlay``; the output bag
    records them under the standard ``/perspectivenet/…`` names), so a detector already
    running on the same camera topics cannot mix its answers into the recording. Another
    *publisher* on the input topics (a live camera) would mix its frames with the bag's: the
    summary lists such publishers (``other_publishers_on_inputs``) and a warning says so;
    replay on a ``ROS_DOMAIN_ID`` of its own.
    """

    def __init__(self, predictor, params: DetectorParams, topics, recorder, *, lockstep: bool = True,
                 frame_timeout_s: float = 30.0) -> None:
        self.predictor, self.params, self.topics, self.recorder = predictor, params, topics, recorder
        self.lockstep, self.frame_timeout_s = lockstep, frame_timeout_s
        self._log_time: dict[int, int] = {}  # image stamp → its bag time
        self._answers: dict[int, int] = {}  # image stamp → detections, once its outputs are recorded
        self._overlays: set[int] = set()
        self._detections: dict[int, set[str]] = {}  # image stamp → its vision_msgs topics recorded
        self._first_image_ns: int | None = None  # bag time of the first image fed
        self._label_info = None  # the latched LabelInfo, until the first image gives it a bag time
        #: The node publishes vision_msgs (and the replay records them) where vision_msgs is importable.
        self.structured = detection_msgs.UNAVAILABLE is None
        self._cond = threading.Condition()
        self.timeouts = 0
        self.sent = 0
        self._stopped = threading.Event()
        self._drained = False

    def __enter__(self) -> NodeRunner:
        from .detector_node import DetectorNode

        use_large_frame_profile()  # before the process's first participant (no effect after it)
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        overrides = [Parameter(name, value=getattr(self.params, name)) for name in
                     ("score_threshold", "max_detections", "gravity_source", "pitch_deg", "roll_deg", "overlay",
                      "input_reliability", "compressed", "warn_throttle_s", "device")]
        topics = self.topics
        remaps = ["--ros-args", "-r", f"{'image/compressed' if topics.compressed else 'image'}:={topics.image}",
                  "-r", f"camera_info:={topics.camera_info}"] + (["-r", f"imu:={topics.imu}"] if topics.imu else [])
        self.executor = SingleThreadedExecutor(context=self.context)
        try:
            self.node = DetectorNode(self.predictor, context=self.context, parameter_overrides=overrides,
                                     cli_args=remaps, node_name=self.node_name, inference_thread=False)
            self.player = Node("perspectivenet_replay", context=self.context)
            self._publishers = {}
            for topic, msgtype in ((topics.image, "sensor_msgs/msg/CompressedImage" if topics.compressed
                                    else "sensor_msgs/msg/Image"),
                                   (topics.camera_info, "sensor_msgs/msg/CameraInfo"),
                                   (topics.imu if self.params.gravity_source == "imu" else None,
                                    "sensor_msgs/msg/Imu")):
                if topic is not None:  # the node subscribes to imu only for gravity_source imu
                    self._publishers[topic] = self.player.create_publisher(MSG_TYPES[msgtype], topic, RELIABLE)
            self.player.create_subscription(MarkerArray, self.own_topic("markers"), self._on_markers, RELIABLE)
            self.player.create_subscription(Image, self.own_topic("overlay"), self._on_overlay, RELIABLE)
            if self.structured:
                from .detector_node import LABEL_INFO_QOS

                for name, cls, topic in (("detections", detection_msgs.Detection3DArray, DETECTIONS_TOPIC),
                                         ("detections_2d", detection_msgs.Detection2DArray, DETECTIONS_2D_TOPIC)):
                    self.player.create_subscription(cls, self.own_topic(name),
                                                    lambda msg, topic=topic: self._on_detections(topic, msg), RELIABLE)
                self.player.create_subscription(detection_msgs.LabelInfo, self.own_topic("label_info"),
                                                self._on_label_info, LABEL_INFO_QOS)
            self.executor.add_node(self.node)
            self.executor.add_node(self.player)
            self._thread = threading.Thread(target=self.executor.spin, daemon=True)
            self._thread.start()
            self._wait_connected()
        except BaseException:
            self.__exit__()
            raise
        return self

    @property
    def node_name(self) -> str:
        return f"perspectivenet_replay_{os.getpid()}"

    def own_topic(self, name: str) -> str:
        """The replay detector's output topic ``name`` (markers, overlay)."""
        return f"/{self.node_name}/{name}"

    def _wait_connected(self) -> None:
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        outputs = [self.own_topic("markers")] + ([self.own_topic("overlay")] if self.params.overlay == "on" else [])
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self._publishers.values()) and \
                    all(self.player.count_publishers(t) > 0 for t in outputs):
                break
            time.sleep(0.005)
        else:
            raise RuntimeError(f"the detector node's topics were not discovered within {DISCOVERY_TIMEOUT_S} s")

    def __exit__(self, *exc) -> None:
        self.executor.shutdown(timeout_sec=5)
        if hasattr(self, "_thread"):
            self._thread.join(timeout=5)  # spin() has returned: no wait set holds the entities destroyed below
        for name in ("node", "player"):
            if hasattr(self, name):
                getattr(self, name).destroy_node()
        rclpy.try_shutdown(context=self.context)

    def _on_markers(self, msg: MarkerArray) -> None:
        stamp = stamp_ns(msg.markers[0].header) if msg.markers else -1
        self.recorder.write(MARKERS_TOPIC, msg, self._log_time.get(stamp, stamp))
        with self._cond:
            self._answers[stamp] = count_detections(msg)
            self._cond.notify_all()

    def _on_overlay(self, msg: Image) -> None:
        stamp = stamp_ns(msg.header)
        self.recorder.write(OVERLAY_TOPIC, msg, self._log_time.get(stamp, stamp))
        with self._cond:
            self._overlays.add(stamp)
            self._cond.notify_all()

    def _on_detections(self, topic: str, msg) -> None:
        stamp = stamp_ns(msg.header)
        self.recorder.write(topic, msg, self._log_time.get(stamp, stamp))
        with self._cond:
            self._detections.setdefault(stamp, set()).add(topic)
            self._cond.notify_all()

    def _on_label_info(self, msg) -> None:
        """Record the latched class map at the first image's bag time (held until that image is fed)."""
        with self._cond:
            if self._first_image_ns is None:
                self._label_info = msg
                return
        self.recorder.write(LABEL_INFO_TOPIC, msg, self._first_image_ns)

    def _answered(self, stamp: int) -> bool:
        return stamp in self._answers and (self.params.overlay != "on" or stamp in self._overlays) and (
            not self.structured or len(self._detections.get(stamp, ())) == 2)  # 3D and 2D arrays

    def feed(self, topic: str, msgtype: str, time_ns: int, raw: bytes) -> int | None:
        publisher = self._publishers.get(topic)
        if publisher is None:
            return None
        if topic != self.topics.image:
            publisher.publish(raw)
            return None
        stamp = stamp_ns(open_typestore().deserialize_cdr(raw, msgtype).header)
        self._log_time[stamp] = time_ns
        with self._cond:
            pending, self._label_info = self._label_info, None
            if self._first_image_ns is None:
                self._first_image_ns = time_ns
        if pending is not None:
            self.recorder.write(LABEL_INFO_TOPIC, pending, time_ns)
        skips_before = self._skips()
        publisher.publish(raw)
        self.sent += 1
        if not self.lockstep:
            return None
        deadline = time.monotonic() + self.frame_timeout_s
        with self._cond:
            while not self._answered(stamp):
                if self._stopped.is_set():
                    return None  # serving ended (Ctrl-C): no answer will come
                if self._skips() > skips_before:
                    return None  # the node skipped this frame (bad input; its log says why)
                if time.monotonic() > deadline:
                    self.timeouts += 1
                    return None
                self._cond.wait(_POLL_S)
            return self._answers[stamp]

    def serve(self) -> None:
        """Process the node's frames in the calling thread until :meth:`stop_serving` (or shutdown)."""
        self.node.core.serve(until_stopped=True)

    def drain(self) -> None:
        """Without lockstep: wait while answers still arrive (the node is served meanwhile)."""
        if not self.lockstep and not self._drained:
            last = -1
            while len(self._answers) != last and not self._stopped.is_set():
                last = len(self._answers)
                time.sleep(DRAIN_S)
        self._drained = True

    def stop_serving(self) -> None:
        """End :meth:`serve` (after the frame in progress); the node stops taking frames."""
        self._stopped.set()
        self.node.core.stop()

    def other_publishers(self) -> dict[str, int]:
        """Publishers on the input topics besides this replay's own (a live camera would mix its frames in)."""
        return {topic: count for topic in self._publishers
                if (count := self.player.count_publishers(topic) - 1) > 0}

    def _skips(self) -> int:
        return sum(self.node.stats.snapshot()["frames_skipped"].values())

    def finish(self) -> dict:
        self.drain()  # let the last answers arrive
        stats = self.node.stats.snapshot()
        others = self.other_publishers()
        if others:
            print(f"[perspectivenet-replay] warning: other publishers on the input topics {others}: their messages "
                  "reached the detector too; replay on a ROS_DOMAIN_ID of its own", file=sys.stderr)
        return {"other_publishers_on_inputs": others, "frames_sent": self.sent,
                "frames_with_markers": len(self._answers),
                "frames_dropped_by_node": stats["frames_dropped"], "frames_skipped": stats["frames_skipped"],
                "frames_timed_out": self.timeouts, "node_inference_ms": stats["inference_ms"],
                "node_processing_ms": stats["processing_ms"]}
