"""The two ways the replay tool gets detections for a bag's frames: the live node, or direct calls.

Both take the bag's messages one at a time (``feed(topic, msgtype, time_ns, raw_cdr)``),
write ``/perspectivenet/markers`` (and ``/overlay``) into the recorder at the image's bag
time, and return the number of detections of each image answered (None otherwise).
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
from perspectivenet_core.data.bag_messages import BadInputError, camera_from_info, stamp_ns
from perspectivenet_core.data.markers import count_detections

from .dds import use_large_frame_profile
from .inputs import CAMERA_INFO_KEEP, IMU_KEEP, StampedBuffer, paired_inputs
from .params import DetectorParams
from .pipeline import detect, frame_outputs, prepare_frame
from .rectify import Rectifier

MARKERS_TOPIC, OVERLAY_TOPIC = "/perspectivenet/markers", "/perspectivenet/overlay"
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
        self._cameras, self._imus = StampedBuffer(CAMERA_INFO_KEEP), StampedBuffer(IMU_KEEP)
        self._rectifier = Rectifier()
        self.skipped: dict[str, int] = {}
        self.non_finite = 0  # detections dropped for a non-finite number

    def __enter__(self) -> DirectRunner:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def feed(self, topic: str, msgtype: str, time_ns: int, raw: bytes) -> int | None:
        if topic not in (self.topics.image, self.topics.camera_info, self.topics.imu):
            return None
        msg = self._typestore.deserialize_cdr(raw, msgtype)
        if topic == self.topics.camera_info:
            try:
                camera = camera_from_info(msg)
            except BadInputError as error:
                camera = error
            self._cameras.add(stamp_ns(msg.header), camera)
            return None
        if topic == self.topics.imu:
            self._imus.add(stamp_ns(msg.header), msg)
            return None
        try:  # the node's steps: pairing by stamp, preparation, inference
            camera, imu = paired_inputs(stamp_ns(msg.header), self._cameras, self._imus, self.params)
            frame = prepare_frame(msg, camera, imu, self.params, self._rectifier)
            detections, non_finite = detect(self.predictor, frame, self.params)  # the node's own step
        except BadInputError as error:
            self.skipped[error.kind] = self.skipped.get(error.kind, 0) + 1
            return None
        self.non_finite += non_finite
        header = _rclpy_header(msg.header)
        markers, image = frame_outputs(detections, frame, header, overlay=self.params.overlay == "on")
        self.recorder.write_raw(MARKERS_TOPIC, TYPE_MARKERS, time_ns, markers)
        if image is not None:
            self.recorder.write(OVERLAY_TOPIC, image, time_ns)
        return len(detections)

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

    def _answered(self, stamp: int) -> bool:
        return stamp in self._answers and (self.params.overlay != "on" or stamp in self._overlays)

    def feed(self, topic: str, msgtype: str, time_ns: int, raw: bytes) -> int | None:
        publisher = self._publishers.get(topic)
        if publisher is None:
            return None
        if topic != self.topics.image:
            publisher.publish(raw)
            return None
        stamp = stamp_ns(open_typestore().deserialize_cdr(raw, msgtype).header)
        self._log_time[stamp] = time_ns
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
