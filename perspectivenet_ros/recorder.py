"""The replay tool's output bag, and the evaluation of a bag's detections against its ground truth.

:class:`BagRecorder` writes a rosbag2 directory (MCAP storage, ``metadata.yaml``) with
rosbags' Writer: raw CDR copied from the input bag, and rclpy messages serialised with
``rclpy.serialization.serialize_message`` (the same CDR), so both rosbags and
mcap + mcap-ros2-support read it back. Writes may come from several threads.

:func:`evaluate_bag` matches a bag's detection markers with ``/ground_truth/markers``
by header stamp and runs ``perspectivenet_core.evaluation.evaluate``.
"""
from __future__ import annotations

import threading
from pathlib import Path

from rclpy.serialization import serialize_message

from perspectivenet_core.data.bag import TOPIC_MARKERS, BagError, iter_messages, offered_qos, open_typestore, read_bag
from perspectivenet_core.data.bag_messages import stamp_ns

from .detection_msgs import boxes_from_detections
from .markers import boxes_from_markers, rebuilt_detections

#: Names of the evaluation outputs written beside the output bag.
EVAL_SUFFIX = "_eval"


def output_qos(depth: int, *, latched: bool = False):
    """The rosbags ``Qos`` of the node's outputs: reliable, volatile (``latched``: transient local), keep last N.

    Otherwise rmw's defaults: infinite deadline, lifespan and lease; automatic liveliness.
    """
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    infinite = QosTime(sec=9223372036, nsec=854775807)  # RMW_DURATION_INFINITE, as rosbag2 writes it
    durability = QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=durability, deadline=infinite, lifespan=infinite,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=infinite,
               avoid_ros_namespace_conventions=False)


def msgtype_of(msg) -> str:
    """``"pkg/msg/Name"`` of an rclpy message instance."""
    return f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"


class BagRecorder:
    """An MCAP rosbag2 bag being written; :meth:`close` (or the context manager) finalises it.

    Raises:
        BagError: the output exists already or cannot be created (naming the path).
    """

    def __init__(self, path: str | Path) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path}: output bag exists already; remove it or choose another --out")
        self._typestore = open_typestore()
        from . import detection_msgs

        if detection_msgs.UNAVAILABLE is None:
            detection_msgs.register_types(self._typestore)  # the node's vision_msgs outputs
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as error:
            raise BagError(f"{self.path}: cannot create the output bag ({error})") from None
        self._connections: dict[str, object] = {}
        self._offered: dict[str, list] = {}
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self._closed = False

    def offer(self, topic: str, profiles) -> None:
        """Record ``profiles`` (rosbags ``Qos``) as the QoS offered on ``topic`` (before its first message)."""
        self._offered[topic] = list(profiles)

    def write_raw(self, topic: str, msgtype: str, time_ns: int, data: bytes) -> None:
        """Append CDR bytes of ``msgtype`` on ``topic`` at ``time_ns``."""
        with self._lock:
            if self._closed:
                return
            connection = self._connections.get(topic)
            if connection is None:
                connection = self._writer.add_connection(topic, msgtype, typestore=self._typestore,
                                                         offered_qos_profiles=self._offered.get(topic, ()))
                self._connections[topic] = connection
            self._writer.write(connection, int(time_ns), data)
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def write(self, topic: str, msg, time_ns: int) -> None:
        """Append an rclpy message."""
        self.write_raw(topic, msgtype_of(msg), time_ns, serialize_message(msg))

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                self._writer.close()

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def evaluate_bag(path: str | Path, markers_topic: str, out_dir: str | Path | None = None, *,
                 plots: bool = True, detections_topic: str | None = None) -> tuple[dict, dict[str, Path]]:
    """Evaluate a bag's detections against ``/ground_truth/markers`` of the same bag.

    The detections are ``detections_topic``'s Detection3DArrays when the bag has that topic (the
    node's ``~/detections``), else ``markers_topic``'s CUBEs (bags recorded before the node
    published vision_msgs); both give the same boxes. Frames are the bag's images (read_bag);
    detections are matched to them by header stamp.

    Returns:
        (report dict, {name: path} of the files written into ``out_dir``, default
        ``<bag>_eval`` beside the bag).

    Raises:
        BagError: the bag has no ground truth or no ``markers_topic`` (naming the topics it has),
            or detections stamped like no image.
    """
    from perspectivenet_core.evaluation import evaluate, write_report

    path = Path(path)
    records = list(read_bag(path))
    if not any(rec.objects for rec in records):
        raise BagError(f"{path}: no ground truth on {TOPIC_MARKERS} to evaluate against")
    by_stamp = {rec.stamp_ns: rec for rec in records}
    topic = detections_topic if detections_topic is not None and detections_topic in offered_qos(path) \
        else markers_topic
    predictions = {}
    for _, _, _, msg in iter_messages(path, [topic], required=True):
        if topic == markers_topic:
            if not msg.markers:
                continue
            stamp, found = stamp_ns(msg.markers[0].header), boxes_from_markers(msg)
        else:
            stamp, found = stamp_ns(msg.header), boxes_from_detections(msg)
        rec = by_stamp.get(stamp)
        if rec is None:
            raise BagError(f"{path}: {topic} message stamped {stamp} ns matches no image")
        predictions[rec.image_id] = rebuilt_detections(*found, rec.K, rec.width, rec.height, rec.pitch, rec.roll)
    report = evaluate(records, predictions)
    report.setdefault("replay", {}).update(frames=len(records), frames_with_detections=len(predictions),
                                           markers_topic=markers_topic, detections_topic=topic)
    out = Path(out_dir) if out_dir is not None else path.with_name(path.name + EVAL_SUFFIX)
    return report, write_report(report, out, plots=plots)
