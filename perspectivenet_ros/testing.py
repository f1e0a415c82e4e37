"""Test helpers (like ``torch.testing``): a real rclpy graph with its own context, an executor thread, the detector
and a test node, for this package's tests, its benchmarks and a user's own pipeline tests.

Every test gets a fresh :class:`RosGraph` (fixture ``graph``), so nodes start and stop many
times in one process. Discovery here takes 0.05 s or ~3 s at random: nothing sleeps, every
wait polls a condition with a timeout.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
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

from perspectivenet_ros.conversions import rgb_to_image

#: Seconds a test waits for discovery or for one frame's markers before failing.
TIMEOUT_S = 20.0
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Overrides every test node starts with: detections to compare, deterministic inputs.
BASE_OVERRIDES = {"score_threshold": 0.0, "max_detections": 20, "input_reliability": "reliable",
                  "overlay": "off", "warn_throttle_s": 0.0}


def wait_for(predicate: Callable[[], bool], timeout: float = TIMEOUT_S, what: str = "condition"):
    """Poll ``predicate`` until it is truthy; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.002)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def child_env(**extra: str) -> dict[str, str]:
    """This process's environment for a child process that runs rclpy (a detector, a camera), plus ``extra``.

    The ROS wheels re-exec Python once to set the library path and mark it done: a child that
    inherits the mark without the path must bootstrap its own, so the mark is dropped then.
    """
    import os

    env = dict(os.environ)
    if "LD_LIBRARY_PATH" not in env:
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return {**env, "OMP_NUM_THREADS": "1", **extra}


def header(stamp_ns: int, frame_id: str = "camera_optical_frame") -> Header:
    h = Header(frame_id=frame_id)
    h.stamp.sec, h.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return h


def camera_info(K: np.ndarray, width: int, height: int, hdr: Header, D=None, model: str = "plumb_bob",
                P: np.ndarray | None = None) -> CameraInfo:
    info = CameraInfo(header=hdr, width=int(width), height=int(height), distortion_model=model)
    info.k = [float(v) for v in np.asarray(K, dtype=np.float64).reshape(-1)]
    info.d = [float(v) for v in (np.zeros(5) if D is None else np.asarray(D, dtype=np.float64))]
    info.r = [float(v) for v in np.eye(3).reshape(-1)]
    P = np.concatenate([np.asarray(K, dtype=np.float64), np.zeros((3, 1))], 1) if P is None else P
    info.p = [float(v) for v in np.asarray(P, dtype=np.float64).reshape(-1)]
    return info


def imu(accel, hdr: Header) -> Imu:
    msg = Imu(header=hdr)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (float(a) for a in accel)
    msg.orientation_covariance[0] = -1.0
    return msg


def stamp_of(msg) -> int:
    """Header stamp (ns) of a message, or of a MarkerArray's first marker (-1 if it has none)."""
    if not hasattr(msg, "header"):
        if not msg.markers:
            return -1
        msg = msg.markers[0]
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


class Collector:
    """Thread-safe list of received messages."""

    def __init__(self) -> None:
        self.messages: list = []
        self._lock = threading.Lock()

    def __call__(self, msg) -> None:
        with self._lock:
            self.messages.append(msg)

    def by_stamp(self, stamp_ns: int):
        with self._lock:
            for msg in self.messages:
                if stamp_of(msg) == stamp_ns:
                    return msg
        return None


class RosGraph:
    """One context, one spinning executor, a test node ``io``; nodes added with :meth:`add`."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.io = Node("perspectivenet_test_io", context=self.context)
        self.executor.add_node(self.io)
        self.nodes: list[Node] = []
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()
        self._stamp = 1_700_000_000 * 1_000_000_000

    def next_stamp(self, step_ns: int = 100_000_000) -> int:
        """A stamp ``step_ns`` after the previous one (stamps only grow, as a camera's do)."""
        self._stamp += step_ns
        return self._stamp

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def detector(self, predictor, lifecycle: bool = False, **overrides):
        """A DetectorNode (or the lifecycle one) in this graph with BASE_OVERRIDES + ``overrides``."""
        from perspectivenet_ros.detector_node import DetectorNode
        from perspectivenet_ros.lifecycle_node import LifecycleDetectorNode

        values = {**BASE_OVERRIDES, **overrides}
        params = [Parameter(k, value=v) for k, v in values.items()]
        cls = LifecycleDetectorNode if lifecycle else DetectorNode
        return self.add(cls(predictor, context=self.context, parameter_overrides=params))

    def remove(self, node: Node) -> None:
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def subscribe(self, msg_type, topic: str, qos=RELIABLE) -> Collector:
        collector = Collector()
        self.io.create_subscription(msg_type, topic, collector, qos)
        return collector

    def publisher(self, msg_type, topic: str, qos=RELIABLE):
        return self.io.create_publisher(msg_type, topic, qos)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=5)
        self._thread.join(timeout=5)  # spin() has returned before the nodes' entities are destroyed
        for node in list(self.nodes):
            node.destroy_node()
        self.io.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Camera:
    """Publishers for image (or compressed), camera_info and imu, and a markers subscription."""

    def __init__(self, graph: RosGraph, compressed: bool = False, node_name: str = "perspectivenet",
                 collect_markers: bool = True) -> None:
        """``collect_markers`` False: no markers subscription (a benchmark's own raw one is then alone)."""
        self.graph = graph
        self.image = graph.publisher(CompressedImage if compressed else Image,
                                     "image/compressed" if compressed else "image")
        self.info = graph.publisher(CameraInfo, "camera_info")
        self.imu = graph.publisher(Imu, "imu")
        self.markers = graph.subscribe(MarkerArray, f"/{node_name}/markers") if collect_markers else None

    def wait_connected(self, imu: bool = False) -> None:
        """Wait until the detector subscribes to image and camera_info (and ``imu``) and publishes markers."""
        wait_for(lambda: self.image.get_subscription_count() > 0 and self.info.get_subscription_count() > 0
                 and (not imu or self.imu.get_subscription_count() > 0)
                 and self.graph.io.count_publishers(self.markers_topic) > 0, what="the detector's topics")

    @property
    def markers_topic(self) -> str:
        return "/perspectivenet/markers"

    def send(self, image_msg, info: CameraInfo | None = None, imu_msg: Imu | None = None, *, wait: bool = True,
             timeout: float = TIMEOUT_S) -> MarkerArray | None:
        """Publish Imu, CameraInfo, then the image; with ``wait``, return its MarkerArray."""
        if imu_msg is not None:
            self.imu.publish(imu_msg)
        if info is not None:
            self.info.publish(info)
        self.image.publish(image_msg)
        if not wait:
            return None
        stamp = stamp_of(image_msg)
        return wait_for(lambda: self.markers.by_stamp(stamp), timeout, f"markers of the frame stamped {stamp}")

    def send_rgb(self, rgb: np.ndarray, K: np.ndarray, **kwargs) -> tuple[MarkerArray, Header]:
        hdr = header(self.graph.next_stamp())
        info = camera_info(K, rgb.shape[1], rgb.shape[0], hdr)
        return self.send(rgb_to_image(rgb, hdr), info, **kwargs), hdr


def run_camera(argv: list[str] | None = None) -> int:
    """A camera-driver stand-in in its own process: full-size rgb8 frames with sensor-data QoS.

    ``python -m perspectivenet_ros.testing --frames N --period S [--width W --height H]``: publishes
    ``image`` and ``camera_info`` as a camera driver does (``qos_profile_sensor_data``), warm-up frames
    (stamps from 1 s) every ``--period`` until a line arrives on stdin, then ``N`` frames stamped
    1000 s + k·period, then exits. Fast DDS settings come from the environment, as a driver's do.
    """
    import argparse
    import select
    import sys

    from rclpy.qos import qos_profile_sensor_data

    parser = argparse.ArgumentParser(description=run_camera.__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--period", type=float, default=0.5)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args(argv)
    rclpy.init()
    node = Node("perspectivenet_test_camera")
    image_pub = node.create_publisher(Image, "image", qos_profile_sensor_data)
    info_pub = node.create_publisher(CameraInfo, "camera_info", qos_profile_sensor_data)
    f = 0.9 * args.width
    K = np.array([[f, 0.0, (args.width - 1) / 2], [0.0, f, (args.height - 1) / 2], [0.0, 0.0, 1.0]])
    rgb = np.random.default_rng(0).integers(0, 256, (args.height, args.width, 3), dtype=np.uint8)

    def send(stamp_ns: int) -> None:
        hdr = header(stamp_ns)
        info_pub.publish(camera_info(K, args.width, args.height, hdr))
        image_pub.publish(rgb_to_image(rgb, hdr))

    stamp = 1_000_000_000
    while not select.select([sys.stdin], [], [], args.period)[0]:  # warm-up until told to start
        send(stamp)
        stamp += int(args.period * 1e9)
    sys.stdin.readline()
    for k in range(args.frames):
        send(1000 * 1_000_000_000 + int(k * args.period * 1e9))
        time.sleep(args.period)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(run_camera())
