"""MCAP bags (rosbag2, storage ``mcap``) of image records, written and read with rosbags.

One frame per record at ``rate_hz``; frame i has stamp ``start_ns + round(i·10⁹/rate_hz)``
on every message (header stamp = log time) and ``header.frame_id = frame_id``:

| topic | type | content |
|---|---|---|
| ``/camera/image_raw`` | sensor_msgs/Image ``rgb8`` | or ``/camera/image_raw/compressed``, CompressedImage ``jpeg`` |
| ``/camera/camera_info`` | sensor_msgs/CameraInfo | K, D = 0 (plumb_bob), R = I, P = [K 0], size |
| ``/imu/data`` | sensor_msgs/Imu | ``linear_acceleration = −9.81·g_C``, ``orientation_covariance[0] = −1`` |
| ``/ground_truth/markers`` | visualization_msgs/MarkerArray | :func:`.markers.detection_markers`, score 1 |

QoS offered for every topic: reliable, volatile, keep_last 10. ``metadata.yaml``
(version 9, with message counts, type hashes and QoS) is written by rosbags.

What a bag does *not* carry, so :func:`read_bag` cannot give it back: the visible 2D
box (it returns the projected box clipped to the image), visibility (1), the
``ignore`` flag (False), object ids beyond the marker id, image ids (frame index),
depth and instance masks.
"""
from __future__ import annotations

import shutil
import struct
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..categories import CLASS_TO_ID
from ..geometry import gravity_from_pitch_roll, omni3d_to_box3d, perspective_points, pitch_roll_from_gravity
from ..geometry import NotGravityAlignedError, clip_boxes2d, quaternion_to_matrix
from .bag_messages import (
    camera_from_info, camera_info_msg, compressed_image_msg, gravity_from_imu, header, image_from_msg, image_msg,
    imu_msg, marker_array_msg, open_typestore, stamp_ns,
)
from .markers import CUBE, NS_BOXES, ADD, box_from_cube, cube_arrays, detection_markers, parse_cube_text
from .records import ImageRecord, ObjectRecord

__all__ = [
    "BagError", "TOPIC_IMAGE", "TOPIC_COMPRESSED", "TOPIC_INFO", "TOPIC_IMU", "TOPIC_MARKERS",
    "write_bag", "read_bag", "iter_messages", "open_typestore", "image_from_msg", "camera_from_info",
    "gravity_from_imu",
]

TOPIC_IMAGE, TOPIC_COMPRESSED = "/camera/image_raw", "/camera/image_raw/compressed"
TOPIC_INFO, TOPIC_IMU, TOPIC_MARKERS = "/camera/camera_info", "/imu/data", "/ground_truth/markers"
TYPE_IMAGE, TYPE_COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"
TYPE_INFO, TYPE_IMU, TYPE_MARKERS = ("sensor_msgs/msg/CameraInfo", "sensor_msgs/msg/Imu",
                                     "visualization_msgs/msg/MarkerArray")
#: Default stamp of the first frame (2023-11-14T22:13:20Z), ns.
DEFAULT_START_NS = 1_700_000_000 * 1_000_000_000
QOS_DEPTH = 10
#: A frame is complete once the log time is this far past its stamp (recorded messages of one
#: frame arrive within it; in bags from :func:`write_bag` log time equals the stamp).
SYNC_WINDOW_NS = 500_000_000


class BagError(ValueError):
    """A bag is missing, truncated, unreadable or inconsistent; the message names the file."""


def _qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, QOS_DEPTH, QosReliability.RELIABLE, QosDurability.VOLATILE, zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


def write_bag(
    path: str | Path,
    records: Iterable[ImageRecord],
    *,
    image_format: str = "rgb8",
    rate_hz: float = 5.0,
    frame_id: str = "camera_optical_frame",
    start_ns: int = DEFAULT_START_NS,
    root: str | Path | None = None,
    with_imu: bool = True,
    with_ground_truth: bool = True,
) -> Path:
    """Write records as a rosbag2 MCAP bag directory; returns ``path``.

    Args:
        path: bag directory to create (must not exist).
        records: the image records to write, one frame each.
        image_format: ``"rgb8"`` (sensor_msgs/Image) or ``"jpeg"`` (CompressedImage).
        rate_hz: frame rate of the stamps.
        frame_id: ``header.frame_id`` of every message.
        start_ns: stamp of the first frame, ns.
        root: where records' image files live.
        with_imu: write ``/imu/data``.
        with_ground_truth: write ``/ground_truth/markers``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

    if image_format not in ("rgb8", "jpeg"):
        raise ValueError(f"image_format must be 'rgb8' or 'jpeg'; got {image_format!r}")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0; got {rate_hz}")
    path = Path(path)
    ts = open_typestore()
    if path.exists():
        raise BagError(f"{path}: exists already; a bag is never overwritten")
    image_topic, image_type = ((TOPIC_IMAGE, TYPE_IMAGE) if image_format == "rgb8"
                               else (TOPIC_COMPRESSED, TYPE_COMPRESSED))
    try:
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            topics = [(TOPIC_INFO, TYPE_INFO), (TOPIC_IMU, TYPE_IMU), (image_topic, image_type),
                      (TOPIC_MARKERS, TYPE_MARKERS)]
            skip = {TOPIC_IMU} if not with_imu else set()
            skip |= {TOPIC_MARKERS} if not with_ground_truth else set()
            conns = {topic: writer.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=[_qos()])
                     for topic, msgtype in topics if topic not in skip}
            for i, rec in enumerate(records):
                t = int(start_ns) + round(i * 1e9 / rate_hz)
                for topic, msgtype, msg in _frame_messages(rec, header(t, frame_id), image_format, root):
                    if topic in conns:
                        writer.write(conns[topic], t, ts.serialize_cdr(msg, msgtype))
    except BaseException as e:
        shutil.rmtree(path, ignore_errors=True)  # never leave a half-written bag that looks complete
        if isinstance(e, WriterError):
            raise BagError(f"{path}: cannot write bag ({e})") from None
        raise
    return path


def _frame_messages(rec: ImageRecord, hdr: Any, image_format: str, root) -> list[tuple[str, str, Any]]:
    rgb = rec.load_image(root)
    if rgb.shape != (rec.height, rec.width, 3):
        raise ValueError(f"image {rec.image_id}: pixels {rgb.shape} do not match {rec.height}×{rec.width}")
    g = gravity_from_pitch_roll(np.array([rec.pitch], dtype=np.float64), np.array([rec.roll], dtype=np.float64))[0]
    boxes = np.array([o.box3d for o in rec.objects], dtype=np.float64).reshape(-1, 7)
    names = [o.category for o in rec.objects]
    specs = detection_markers(boxes, rec.pitch, rec.roll, names, np.ones(len(names)),
                              np.array([CLASS_TO_ID[n] for n in names], dtype=np.int64))
    image = (TOPIC_IMAGE, TYPE_IMAGE, image_msg(rgb, hdr)) if image_format == "rgb8" else (
        TOPIC_COMPRESSED, TYPE_COMPRESSED, compressed_image_msg(rgb, hdr))
    return [
        (TOPIC_INFO, TYPE_INFO, camera_info_msg(rec.K, rec.width, rec.height, hdr)),
        (TOPIC_IMU, TYPE_IMU, imu_msg(g, hdr)),
        image,
        (TOPIC_MARKERS, TYPE_MARKERS, marker_array_msg(specs, hdr)),
    ]


def _reader_errors() -> tuple[type[BaseException], ...]:
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag2 import ReaderError

    return (AnyReaderError, ReaderError, struct.error, EOFError, OSError, KeyError, ValueError, IndexError)


def _bag_path(path: str | Path) -> Path:
    """``path`` as a Path, or BagError if it is neither an existing bag directory nor a ``.mcap`` file."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (directory with metadata.yaml, or .mcap file)")
    if path.is_file() and path.suffix != ".mcap":
        raise BagError(f"{path}: not a bag (expected a directory or a .mcap file)")
    return path


def offered_qos(path: str | Path) -> dict[str, list]:
    """``{topic: [rosbags Qos, …]}``: the QoS profiles the bag records as offered on each topic (maybe none).

    Raises:
        BagError naming the file when it is missing or unreadable.
    """
    from rosbags.highlevel import AnyReader

    path = _bag_path(path)
    try:
        with AnyReader([path], default_typestore=open_typestore()) as reader:
            return {c.topic: list(getattr(c.ext, "offered_qos_profiles", None) or []) for c in reader.connections}
    except _reader_errors() as e:
        raise BagError(f"{path}: unreadable or truncated bag ({type(e).__name__}: {e})") from None


def iter_messages(path: str | Path, topics: Iterable[str] | None = None, *, deserialize: bool = True,
                  required: bool = False) -> Iterator[tuple[str, str, int, Any]]:
    """``(topic, msgtype, log_time_ns, message)`` of a bag directory or bare ``.mcap``, in time order.

    Messages are deserialised with the bag's own type definitions (Jazzy's if it has none);
    with ``deserialize=False`` the fourth item is the raw CDR ``bytes`` (to copy or republish).

    Args:
        path: bag directory or ``.mcap`` file.
        topics: the topics to read (None: every topic). A topic the bag does not have gives
            no message; a filter that matches no topic gives none at all.
        deserialize: decode messages (else raw CDR bytes).
        required: every topic of ``topics`` must be in the bag (for a caller that needs them).

    Raises:
        BagError naming the file when it is missing, truncated or unreadable, and (``required``)
        when a topic is missing: the message lists the topics the bag has.
    """
    from rosbags.highlevel import AnyReader

    path = _bag_path(path)
    wanted = None if topics is None else set(topics)
    errors = _reader_errors()
    try:
        with AnyReader([path], default_typestore=open_typestore()) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            if required and wanted is not None and (missing := wanted - {c.topic for c in conns}):
                have = sorted({c.topic for c in reader.connections})
                raise BagError(f"{path}: no topic {', '.join(sorted(missing))} in this bag; it has {have}")
            if not conns:  # rosbags reads an empty connection list as "all of them"
                return
            for conn, t, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype) if deserialize else bytes(raw)
                yield conn.topic, conn.msgtype, int(t), msg
    except BagError:
        raise
    except errors as e:
        raise BagError(f"{path}: unreadable or truncated bag ({type(e).__name__}: {e})") from None


def read_bag(path: str | Path) -> Iterator[ImageRecord]:
    """Image records of a bag written by :func:`write_bag` (or a recording with those topics).

    A frame is the image and the messages sharing its header stamp, logged within
    :data:`SYNC_WINDOW_NS` of it; CameraInfo and Imu fall back to the latest ones received.
    Pitch/roll come from the Imu (its frame is taken to be the camera's), else from the first
    ground-truth CUBE, else 0 (warned).
    Objects come from ``/ground_truth/markers`` ns ``boxes`` CUBEs; see the module
    docstring for what a bag does not carry. ``image_id`` = frame index.

    Raises:
        BagError naming the file (missing, truncated, no CameraInfo, bad message).
    """
    path = Path(path)
    pending: dict[int, dict[str, Any]] = {}
    latest: dict[str, Any] = {}
    index = 0
    for topic, _, t, msg in iter_messages(path, (TOPIC_IMAGE, TOPIC_COMPRESSED, TOPIC_INFO, TOPIC_IMU, TOPIC_MARKERS)):
        for s in sorted(s for s in pending if s < t - SYNC_WINDOW_NS):
            if (rec := _frame(path, index, s, pending.pop(s), latest)) is not None:
                index += 1
                yield rec
        kind = "image" if topic in (TOPIC_IMAGE, TOPIC_COMPRESSED) else topic
        if topic == TOPIC_MARKERS:
            stamp = stamp_ns(msg.markers[0].header) if msg.markers else t
        else:
            stamp = stamp_ns(msg.header)
        if topic in (TOPIC_INFO, TOPIC_IMU):
            latest[topic] = msg
        pending.setdefault(stamp, {})[kind] = msg
    for s in sorted(pending):
        if (rec := _frame(path, index, s, pending.pop(s), latest)) is not None:
            index += 1
            yield rec


def _frame(path: Path, index: int, stamp: int, msgs: dict[str, Any], latest: dict[str, Any]) -> ImageRecord | None:
    if "image" not in msgs:
        return None
    where = f"{path}: frame {index} (stamp {stamp} ns)"
    info = msgs.get(TOPIC_INFO, latest.get(TOPIC_INFO))
    if info is None:
        raise BagError(f"{where}: no {TOPIC_INFO} message before the image")
    try:
        rgb = image_from_msg(msgs["image"])
        camera = camera_from_info(info)
        K, width, height = camera.K, camera.width, camera.height
        imu = msgs.get(TOPIC_IMU, latest.get(TOPIC_IMU))
        g = gravity_from_imu(imu) if imu is not None else None
    except ValueError as e:
        raise BagError(f"{where}: {e}") from None
    if rgb.shape[:2] != (height, width):
        raise BagError(f"{where}: image is {rgb.shape[1]}×{rgb.shape[0]} but CameraInfo says {width}×{height}")
    cubes = [m for m in (msgs[TOPIC_MARKERS].markers if TOPIC_MARKERS in msgs else [])
             if m.ns == NS_BOXES and m.type == CUBE and m.action == ADD]
    if g is None and cubes:
        _, p, r = box_from_cube(*cube_arrays(cubes[0]))
        g = gravity_from_pitch_roll(np.array([p]), np.array([r]))[0]
    if g is None:
        warnings.warn(f"{where}: no Imu and no ground-truth box: pitch = roll = 0 assumed", stacklevel=3)
        g = np.array([0.0, 1.0, 0.0])
    pitch, roll = (float(v) for v in pitch_roll_from_gravity(np.asarray(g, dtype=np.float64)))
    objects = [_object(where, m, K, g, pitch, roll, width, height) for m in cubes]
    return ImageRecord(image_id=index, width=width, height=height, K=K, pitch=pitch, roll=roll,
                       objects=[o for o in objects if o is not None], image=rgb, stamp_ns=stamp)


def _object(where: str, m: Any, K: np.ndarray, g: np.ndarray, pitch: float, roll: float,
            width: int, height: int) -> ObjectRecord | None:
    name, _ = parse_cube_text(m.text)
    if name not in CLASS_TO_ID:
        warnings.warn(f"{where}: CUBE {m.id} has unknown class {name!r}; skipped", stacklevel=4)
        return None
    position, orientation, scale = cube_arrays(m)
    R = quaternion_to_matrix(orientation)
    ignore = False
    try:
        box, _, _ = omni3d_to_box3d(position, scale[::-1].copy(), R, gravity=g)
    except NotGravityAlignedError as e:
        warnings.warn(f"{where}: CUBE {m.id} is not aligned with the Imu's gravity ({e}); marked ignore",
                      stacklevel=4)
        box, _, _ = box_from_cube(position, orientation, scale)
        ignore = True
    points = perspective_points(box, K, pitch, roll)
    proj = np.concatenate([points.min(0), points.max(0)])
    clipped = clip_boxes2d(proj, float(width), float(height))
    area = float(np.prod(proj[2:] - proj[:2]))
    truncation = 1.0 - float(np.prod(clipped[2:] - clipped[:2])) / area if area > 0 else 0.0
    return ObjectRecord(category=name, box2d=clipped, box3d=box, points=points,
                        truncation=min(max(truncation, 0.0), 1.0), ignore=ignore, object_id=int(m.id))
