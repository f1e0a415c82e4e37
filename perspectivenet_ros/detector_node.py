"""The ``detector`` node: images (+ CameraInfo, Imu) in, 3D detection markers and an overlay out.

Topics (relative, so remappable): subscribes ``image`` (``sensor_msgs/Image``) or, with
``compressed:=true``, ``image/compressed`` (``CompressedImage``), ``camera_info`` and, while
``gravity_source`` is ``imu`` (only then), ``imu``, each with its own QoS (:mod:`.inputs`);
publishes ``~/markers`` (MarkerArray, the layout of docs/design.md), ``~/overlay`` (rgb8 Image,
only when subscribed or ``overlay:=on``) and ``/diagnostics``.
Every output carries the input image's header.

Latest-frame semantics: the image callback only stores the newest message in a one-slot
mailbox (:class:`.inputs.LatestFrame`); a worker thread takes it, pairs it with the CameraInfo and Imu
nearest in stamp (:func:`.inputs.paired_inputs`), prepares it
(:mod:`.pipeline`), calls the Predictor and publishes. A frame replaced before the
worker took it is counted as dropped, so memory stays flat however fast the camera is.
:class:`DetectorCore` holds all of this for one node, so :class:`DetectorNode` and the
lifecycle variant (:mod:`.lifecycle_node`) only decide *when* each part starts and stops.
"""
from __future__ import annotations

import socket
import threading
import time

from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, Imu
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray
from diagnostic_msgs.msg import DiagnosticArray

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from perspectivenet_core.data.bag_messages import BadInputError, stamp_ns

from . import detection_msgs
from . import params as parameters
from .diagnostics import DetectorStats, diagnostic_array
from .frame_processor import FrameProcessor
from .inputs import LatestFrame, input_qos
from .model import (apply_settings, check_class_filter, check_gravity_source, load_predictor, model_label, ready_line,
                    resolve_device)

NODE_NAME = "perspectivenet"
#: /diagnostics hardware_id: the machine the node runs on (the device is a value of its own).
HARDWARE_ID = socket.gethostname()
#: How long the worker waits for the CameraInfo (or Imu) stamped at or after an image before
#: pairing it with the nearest one so far: image and CameraInfo travel on separate topics and race.
INPUT_GRACE_S = 0.25
#: Output QoS: reliable, so a replay waiting for each frame's markers receives every one.
OUTPUT_DEPTH = 5
#: ``~/label_info``: latched (transient local, depth 1), as vision_msgs' LabelInfo convention asks.
LABEL_INFO_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
_POLL_S = 0.1


class DetectorCore:
    """Parameters, inputs, worker and outputs of one detector node.

    Args:
        node: the rclpy (or lifecycle) node the entities belong to.
        predictor: a ready Predictor (tests hand in a small real one); None: loaded from
            the ``model_path``/``device`` parameters by :meth:`load`.

    Raises:
        parameters.ParameterError: an invalid parameter value, naming it.
    """

    def __init__(self, node: Node, predictor=None, *, reloadable: bool = False, inference_thread: bool = True) -> None:
        self.node = node
        self.predictor = predictor
        self._owns_predictor = predictor is None
        self._loaded = False  # between load() and release(): model_path/device are fixed
        self.stats = DetectorStats()
        self._lock = threading.Lock()  # predictor settings vs. inference
        self._inputs = threading.Condition()  # the CameraInfo / Imu buffers
        self.frames = FrameProcessor()  # pairing buffers (guarded by _inputs), undistortion, every output
        self._imu_subscription = None
        self.camera_infos_received = 0
        self.imus_received = 0
        self._slot = LatestFrame()
        self._inference_thread = inference_thread
        self._worker: threading.Thread | None = None
        self._stop = threading.Event()
        self._running = threading.Event()  # between start() and stop()
        self._busy = threading.Lock()  # held while a frame is processed
        self._subscriptions: list = []
        self._publishers: list = []
        self.markers_pub = self.overlay_pub = self.diagnostics_pub = None
        self.detections_pub = self.detections_2d_pub = self.label_info_pub = None
        self._label_info_sent: tuple | None = None
        self._timer = None
        self._last_warning: dict[str, float] = {}
        self._waiting_since: float | None = None
        node.add_on_set_parameters_callback(self._validate_parameters)
        self.params = parameters.declare(node, reloadable)
        node.add_post_set_parameters_callback(self._apply_parameters)

    # --- model -------------------------------------------------------------------------
    def load(self) -> None:
        """Load the Predictor from the parameters (unless one was handed in) and apply settings."""
        if self.predictor is None:
            self.predictor = load_predictor(self.params)
        self._loaded = True
        check_class_filter(self.params.class_filter, self.predictor)
        check_gravity_source(self.params.gravity_source, self.predictor)
        with self._lock:
            apply_settings(self.predictor, self.params)

    def release(self) -> None:
        """Drop the Predictor this core loaded (a handed-in one stays for the next configure)."""
        if self._owns_predictor:
            self.predictor = None
        self._loaded = False
        self.frames.reset()

    # --- outputs -----------------------------------------------------------------------
    def open_outputs(self, create_publisher=None) -> None:
        """Create ``~/markers``, ``~/overlay``, the vision_msgs outputs, ``/diagnostics`` and the timer.

        ``~/detections`` (Detection3DArray), ``~/detections_2d`` (Detection2DArray) and the latched
        ``~/label_info`` exist where vision_msgs is importable; otherwise the node says once why not.
        """
        create = create_publisher or self.node.create_publisher
        self.markers_pub = create(MarkerArray, "~/markers", OUTPUT_DEPTH)
        self.overlay_pub = create(Image, "~/overlay", OUTPUT_DEPTH)
        self.diagnostics_pub = create(DiagnosticArray, "/diagnostics", OUTPUT_DEPTH)
        self._publishers = [self.markers_pub, self.overlay_pub, self.diagnostics_pub]
        if detection_msgs.UNAVAILABLE is None:
            self.detections_pub = create(detection_msgs.Detection3DArray, "~/detections", OUTPUT_DEPTH)
            self.detections_2d_pub = create(detection_msgs.Detection2DArray, "~/detections_2d", OUTPUT_DEPTH)
            self.label_info_pub = create(detection_msgs.LabelInfo, "~/label_info", LABEL_INFO_QOS)
            self._publishers += [self.detections_pub, self.detections_2d_pub, self.label_info_pub]
        else:
            self.node.get_logger().warning(f"~/detections, ~/detections_2d and ~/label_info are off: "
                                           f"{detection_msgs.UNAVAILABLE}; markers and overlay are published")
        self._timer = self.node.create_timer(self.params.diagnostics_period_s, self.publish_diagnostics)

    def publish_label_info(self) -> None:
        """(Re)publish ``~/label_info`` when the class map or the score threshold changed since the last one."""
        if self.label_info_pub is None or self.predictor is None:
            return
        names = tuple(self.predictor.class_names)
        key = (names, float(self.params.score_threshold))
        if key == self._label_info_sent:
            return
        msg = detection_msgs.label_info(names, key[1], Header(stamp=self.node.get_clock().now().to_msg()))
        self.label_info_pub.publish(msg)
        self._label_info_sent = key

    def close_outputs(self, destroy_publisher=None) -> None:
        destroy = destroy_publisher or self.node.destroy_publisher
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None
        for publisher in self._publishers:
            destroy(publisher)
        self._publishers = []
        self.markers_pub = self.overlay_pub = self.diagnostics_pub = None
        self.detections_pub = self.detections_2d_pub = self.label_info_pub = None

    def publish_diagnostics(self) -> None:
        if self.diagnostics_pub is None:
            return
        self.diagnostics_pub.publish(diagnostic_array(
            self.stats.snapshot(), name=f"{self.node.get_fully_qualified_name()}: PerspectiveNet detector",
            hardware_id=HARDWARE_ID, model=model_label(self.params, self.predictor), device=self._device(),
            stamp=self.node.get_clock().now().to_msg()))

    def _device(self) -> str:
        return str(getattr(self.predictor, "device", self.params.device))

    # --- inputs and worker -------------------------------------------------------------
    @property
    def runs_own_thread(self) -> bool:
        """Whether frames are processed in a thread of the core's own (else the caller runs :meth:`serve`)."""
        return self._inference_thread

    def start(self) -> None:
        """Subscribe to the inputs and start the inference worker."""
        qos = input_qos(self.params)
        if self.params.compressed:
            self._subscriptions.append(self._subscribe(CompressedImage, "image/compressed", self._on_image,
                                                       qos["image"]))
        else:
            self._subscriptions.append(self._subscribe(Image, "image", self._on_image, qos["image"]))
        self._subscriptions.append(self._subscribe(CameraInfo, "camera_info", self._on_camera_info,
                                                   qos["camera_info"]))
        self._update_imu_subscription()
        self._stop.clear()
        self._slot.reopen()
        self._running.set()
        self._label_info_sent = None  # (an activated lifecycle publisher: latched again from here)
        self.publish_label_info()
        if self._inference_thread:
            self._worker = threading.Thread(target=self.serve, kwargs={"until_stopped": True},
                                            name="perspectivenet-worker", daemon=True)
            self._worker.start()
        inputs = self._subscriptions + ([self._imu_subscription] if self._imu_subscription else [])
        topics = {"in": ", ".join(sub.topic_name for sub in inputs),
                  "out": ", ".join(pub.topic_name for pub in self._publishers if pub is not None)
                  or f"{self.node.get_fully_qualified_name()}/markers"}
        self.node.get_logger().info(ready_line(self.params, self.predictor, topics))

    def _subscribe(self, msg_type, topic: str, callback, qos):
        """A subscription with ``qos``, which ROS's ``qos_overrides.<topic>.subscription.*`` parameters override."""
        return self.node.create_subscription(msg_type, topic, callback, qos,
                                             qos_overriding_options=QoSOverridingOptions.with_default_policies())

    def _update_imu_subscription(self) -> None:
        """Subscribe to ``imu`` while ``gravity_source`` is ``imu`` (and the inputs are open), else not."""
        wanted = self.params.gravity_source == "imu" and bool(self._subscriptions)
        if wanted and self._imu_subscription is None:
            self._imu_subscription = self._subscribe(Imu, "imu", self._on_imu, input_qos(self.params)["imu"])
        elif not wanted and self._imu_subscription is not None:
            self.node.destroy_subscription(self._imu_subscription)
            self._imu_subscription = None

    def stop(self) -> None:
        """Unsubscribe and stop the worker (after the frame in progress)."""
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)
        self._subscriptions = []
        self._update_imu_subscription()
        self._stop.set()
        self._running.clear()
        self._slot.close()
        with self._inputs:
            self._inputs.notify_all()
        if self._worker is not None:
            self._worker.join()
            self._worker = None
        elif threading.current_thread() is not getattr(self, "_serving_thread", None):
            with self._busy:  # the frame in progress (inference in the caller's thread) is done
                pass

    @property
    def image_topic(self) -> str:
        return self._subscriptions[0].topic_name if self._subscriptions else "image"

    def _on_image(self, msg) -> None:
        self.stats.frame_received(self._slot.put((msg, time.monotonic())))

    def _on_camera_info(self, msg: CameraInfo) -> None:
        with self._inputs:
            self.frames.add_camera_info(msg)
            self.camera_infos_received += 1
            self._inputs.notify_all()

    def _on_imu(self, msg: Imu) -> None:
        with self._inputs:
            self.frames.add_imu(msg)
            self.imus_received += 1
            self._inputs.notify_all()

    def serve(self, until_stopped: bool = False) -> None:
        """Take each newest frame and process it, in the calling thread, until ROS shuts down.

        The node's own worker thread runs this (``until_stopped``: until :meth:`stop`); with
        ``inference_thread=False`` the caller runs it instead — the executables do, in their main
        thread, where inference runs as fast as the Predictor called directly (a thread that did
        not load the model ran the shipped model ~1.5× slower with 2 torch threads, measured).
        Between a :meth:`stop` and the next :meth:`start` it waits.
        """
        self._serving_thread = threading.current_thread()
        while self.node.context.ok() and not (until_stopped and self._stop.is_set()):
            if not self._running.wait(_POLL_S):
                continue
            item = self._slot.take(_POLL_S)
            if item is None:
                continue
            with self._busy:
                try:
                    self._process(*item)
                except Exception as error:  # one frame never ends the loop (bad input has its own path)
                    if self._stop.is_set() or not self.node.context.ok():
                        continue  # shutting down: publishers may already be gone
                    self._report_internal_error(error)

    def _report_internal_error(self, error: Exception) -> None:
        """Count and log a frame that failed inside the node; a failure while reporting is counted, never raised."""
        self.stats.frame_skipped("internal_error")
        try:
            self._log("internal_error", f"frame failed: {type(error).__name__}: {error}", error=True)
        except Exception:  # the loop must outlive its own error path (a logger that refuses, a closed stream)
            self.stats.report_failed()

    def _paired_inputs(self, stamp: int):
        """The CameraInfo and Imu nearest to ``stamp``, once newer ones arrived (or after INPUT_GRACE_S)."""
        def ready() -> bool:
            return self._stop.is_set() or self.frames.ready(stamp, self.params)

        with self._inputs:
            self._inputs.wait_for(ready, INPUT_GRACE_S)
            return self.frames.pair(stamp, self.params)

    def _process(self, msg, received: float) -> None:
        params = self.params
        cpu_start = time.thread_time()
        notes: list[str] = []
        try:
            rgb = self.frames.decode(msg, params, notes)
            camera, imu = self._paired_inputs(stamp_ns(msg.header))
            frame = self.frames.prepare_rgb(rgb, camera, imu, params, stamp_ns(msg.header))
        except BadInputError as error:
            if error.kind == "damaged_compressed":
                self.stats.frame_damaged()
            self._skip(error.kind, str(error))
            return
        self._waiting_since = None
        if notes:  # the codec warned but the picture is whole: used, and counted as damaged
            self.stats.frame_damaged()
            self._log("decoder_warning", f"decoder warning on a frame that is used: {'; '.join(notes)} "
                      f"({self.stats.snapshot()['frames_damaged']} damaged frames so far)")
        if camera.frame_id and camera.frame_id != msg.header.frame_id:
            self._log("frame_id_mismatch", f"CameraInfo frame_id {camera.frame_id!r} differs from the image's "
                      f"{msg.header.frame_id!r}; the detections are published in the image's frame")
        overlay = params.overlay == "on" or (
            params.overlay == "auto" and self.overlay_pub.get_subscription_count() > 0)
        timings: dict[str, float] = {}
        try:
            with self._lock:
                outputs = self.frames.run(self.predictor, frame, msg.header, params, overlay=overlay,
                                          timings=timings)
        except BadInputError as error:
            self._skip(error.kind, str(error))
            return
        non_finite = outputs.non_finite
        if non_finite:
            self.stats.detections_dropped_non_finite(non_finite)
            self._log("non_finite", f"{non_finite} detection(s) with a non-finite box or point dropped, not "
                      f"published (K {camera.K.tolist()}; {self.stats.snapshot()['detections_non_finite']} so far)")
        inference_s, inference_cpu_s = timings["inference_s"], timings["inference_cpu_s"]
        self.markers_pub.publish(outputs.markers)
        if outputs.overlay is not None:
            self.overlay_pub.publish(outputs.overlay)
        if self.detections_pub is not None and outputs.detections is not None:
            self.detections_pub.publish(outputs.detections)
            self.detections_2d_pub.publish(outputs.detections_2d)
        stamp = msg.header.stamp
        latency_s = self.node.get_clock().now().nanoseconds * 1e-9 - (stamp.sec + stamp.nanosec * 1e-9)
        glue_cpu_s = time.thread_time() - cpu_start - inference_cpu_s  # this thread's CPU outside predict
        self.stats.frame_done(inference_s, time.monotonic() - received, latency_s, outputs.count, overlay,
                              stamp_ns(msg.header), glue_cpu_s)

    def _skip(self, kind: str, text: str) -> None:
        self.stats.frame_skipped(kind)
        if kind == "no_camera_info":
            now = time.monotonic()
            self._waiting_since = self._waiting_since or now
            if now - self._waiting_since < self.params.camera_info_timeout_s:
                return  # CameraInfo usually follows the first images within moments
            text = f"no CameraInfo received on 'camera_info' for {now - self._waiting_since:.1f} s"
        count = self.stats.snapshot()["frames_skipped"].get(kind, 0)
        self._log(kind, f"frame skipped: {text} [image topic {self.image_topic}] ({count} '{kind}' skips so far)")

    def _log(self, kind: str, text: str, error: bool = False) -> None:
        """One warning (or error) per ``kind`` per ``warn_throttle_s``, on one line (rclpy's throttle is per
        call site; log parsers read lines, so newlines from OpenCV's messages become spaces).
        """
        now = time.monotonic()
        if now - self._last_warning.get(kind, -float("inf")) < self.params.warn_throttle_s:
            return
        self._last_warning[kind] = now
        line = " ".join(text.split())
        # One call site per severity: rclpy refuses a call site whose severity changes between calls.
        if error:
            self.node.get_logger().error(line)
        else:
            self.node.get_logger().warning(line)

    # --- parameters --------------------------------------------------------------------
    def _validate_parameters(self, changed) -> SetParametersResult:
        for parameter in changed:
            reason = parameters.check(parameter.name, parameter.value)
            if reason is None and parameter.name in parameters.RELOADABLE:
                reason = self._reload_reason(parameter.name, parameter.value)
            if reason is None and parameter.name == "class_filter" and self.predictor is not None:
                try:
                    check_class_filter(list(parameter.value or []), self.predictor)
                except parameters.ParameterError as error:
                    reason = str(error)
            if reason is None and parameter.name == "gravity_source":
                try:
                    check_gravity_source(parameter.value, self.predictor)
                except parameters.ParameterError as error:
                    reason = str(error)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _reload_reason(self, name: str, value) -> str | None:
        """Why ``model_path``/``device`` cannot take ``value`` now (the lifecycle node, while unconfigured)."""
        if not hasattr(self, "params"):
            return None  # declaring: start-up values are checked by load()
        if self._loaded:
            return (f"parameter '{name}' changes only while the node is unconfigured: deactivate and clean up "
                    "first, then configure loads the model again")
        if name == "device":
            try:
                resolve_device(value)
            except parameters.ParameterError as error:
                return str(error)
        return None

    def _apply_parameters(self, changed) -> None:
        if not hasattr(self, "params"):
            return  # still declaring
        self.params = parameters.updated(self.params, changed)
        if any(p.name == "gravity_source" for p in changed):
            self._update_imu_subscription()
        if self.predictor is not None:
            with self._lock:
                apply_settings(self.predictor, self.params)
            self.publish_label_info()  # the score threshold may have changed


class DetectorNode(Node):
    """The detector as a plain node: model loaded, outputs and inputs open on construction.

    Args:
        predictor: a ready Predictor, or None to load it from the ``model_path`` parameter.
        inference_thread: process frames in a thread of the node's own; False: the caller runs
            ``node.core.serve()`` (the executable does, in its main thread).
        node_name, **kwargs: passed to ``rclpy.node.Node`` (``context``, ``namespace``,
            ``parameter_overrides``, ``cli_args`` …).
    """

    def __init__(self, predictor=None, *, node_name: str = NODE_NAME, inference_thread: bool = True,
                 **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        try:
            self.core = DetectorCore(self, predictor, inference_thread=inference_thread)
            self.core.load()
        except Exception:
            super().destroy_node()
            raise
        self.core.open_outputs()
        self.core.start()

    @property
    def stats(self) -> DetectorStats:
        return self.core.stats

    def destroy_node(self) -> None:
        self.core.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script ``detector``: run the node until SIGINT/SIGTERM."""
    from .main import run

    return run(lambda: DetectorNode(inference_thread=False), args)
