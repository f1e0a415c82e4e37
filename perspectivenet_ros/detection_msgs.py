"""Detections as ``vision_msgs`` (Detection3DArray, Detection2DArray, LabelInfo) and back.

The structured output robot pipelines consume (trackers, planners, semantic maps; the message
type Isaac ROS and depthai-ros detectors publish, which ``vision_msgs_rviz_plugins`` draws):

- ``Detection3D.bbox.center``: the box centre and orientation in the camera optical frame (the
  image's ``frame_id``): the rotation ``R_cl(pitch, roll) · R_y(yaw)``, so the box's own x, y, z axes
  are its length, height (down, along gravity) and width; ``bbox.size`` the full extents in metres
  (dx, dy, dz), as the markers' CUBE;
- ``results``: one ``ObjectHypothesisWithPose``: ``class_id`` the class name, ``score`` in [0, 1],
  ``pose.pose`` the box centre again, ``pose.covariance`` all zero (unknown); ``id`` empty (no tracking);
- ``Detection2D.bbox``: the 2D box (centre, size in pixels, ``theta`` 0) of the same detection, with
  the same hypothesis;
- ``LabelInfo``: the model's class map (``class_id`` 0..C−1 in the checkpoint's order, ``class_name``)
  and the score threshold.

``vision_msgs`` is ``ros-jazzy-vision-msgs`` on a ROS install; ``make venv`` builds it from
``interfaces/vision_msgs/`` where it is missing. Without it :data:`UNAVAILABLE` says why and the node
publishes markers only.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from perspectivenet_core.geometry import level_to_camera, yaw_to_quaternion

try:
    from vision_msgs.msg import (BoundingBox2D, BoundingBox3D, Detection2D, Detection2DArray, Detection3D,
                                 Detection3DArray, LabelInfo, ObjectHypothesisWithPose, VisionClass)
except ImportError as error:  # the node then publishes markers only
    UNAVAILABLE: str | None = f"vision_msgs is not importable ({error})"
else:
    UNAVAILABLE = None

DETECTIONS_TYPE = "vision_msgs/msg/Detection3DArray"
DETECTIONS_2D_TYPE = "vision_msgs/msg/Detection2DArray"
LABEL_INFO_TYPE = "vision_msgs/msg/LabelInfo"


def _poses(detections) -> tuple[np.ndarray, np.ndarray]:
    """Box centres (N, 3) in the camera optical frame and orientations (N, 4) ``(x, y, z, w)``."""
    boxes = np.asarray(detections.boxes3d, dtype=np.float64).reshape(-1, 7)
    n = len(boxes)
    pitch, roll = float(detections.pitch), float(detections.roll)
    centres = np.asarray(level_to_camera(boxes[:, :3], pitch, roll), dtype=np.float64).reshape(n, 3)
    quats = np.asarray(yaw_to_quaternion(boxes[:, 6], np.full(n, pitch), np.full(n, roll)),
                       dtype=np.float64).reshape(n, 4)
    return centres, quats


def _hypothesis(name: str, score: float, centre, quat) -> ObjectHypothesisWithPose:
    h = ObjectHypothesisWithPose()
    h.hypothesis.class_id, h.hypothesis.score = str(name), float(score)
    p = h.pose.pose
    p.position.x, p.position.y, p.position.z = (float(v) for v in centre)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in quat)
    return h


def detection_arrays(detections, header) -> tuple[Detection3DArray, Detection2DArray]:
    """One frame's Predictor ``Detections`` as (Detection3DArray, Detection2DArray), both stamped with ``header``."""
    centres, quats = _poses(detections)
    boxes = np.asarray(detections.boxes3d, dtype=np.float64).reshape(-1, 7)
    boxes2d = np.asarray(detections.boxes2d, dtype=np.float64).reshape(-1, 4)
    out3, out2 = Detection3DArray(header=header), Detection2DArray(header=header)
    for i, (name, score) in enumerate(zip(detections.class_names, np.asarray(detections.scores).tolist())):
        d3 = Detection3D(header=header, results=[_hypothesis(name, score, centres[i], quats[i])])
        d3.bbox = BoundingBox3D()
        d3.bbox.center = d3.results[0].pose.pose
        d3.bbox.size.x, d3.bbox.size.y, d3.bbox.size.z = (float(v) for v in boxes[i, 3:6])
        out3.detections.append(d3)
        x1, y1, x2, y2 = boxes2d[i].tolist()
        d2 = Detection2D(header=header, results=d3.results)
        d2.bbox = BoundingBox2D(size_x=x2 - x1, size_y=y2 - y1)
        d2.bbox.center.position.x, d2.bbox.center.position.y = (x1 + x2) / 2, (y1 + y2) / 2
        out2.detections.append(d2)
    return out3, out2


def label_info(class_names, score_threshold: float, header) -> LabelInfo:
    """The model's class map (ids 0..C−1 in its order) and the score threshold."""
    return LabelInfo(header=header, threshold=float(score_threshold),
                     class_map=[VisionClass(class_id=i, class_name=str(n)) for i, n in enumerate(class_names)])


def boxes_from_detections(msg) -> tuple[np.ndarray, list[str], np.ndarray, float | None, float | None]:
    """``(boxes3d (N, 7) in L, class names, scores, pitch, roll)`` of a Detection3DArray (rclpy or rosbags).

    The inverse of :func:`detection_arrays`, as :func:`.markers.boxes_from_markers` is of the markers;
    pitch and roll are None for a frame without detections.
    """
    from perspectivenet_core.data.markers import box_from_cube

    boxes, names, scores = [], [], []
    pitch = roll = None
    for d in msg.detections:
        c = d.bbox.center
        box, pitch, roll = box_from_cube(np.array([c.position.x, c.position.y, c.position.z]),
                                         np.array([c.orientation.x, c.orientation.y, c.orientation.z,
                                                   c.orientation.w]),
                                         np.array([d.bbox.size.x, d.bbox.size.y, d.bbox.size.z]))
        best = max(d.results, key=lambda r: r.hypothesis.score)
        boxes.append(box)
        names.append(best.hypothesis.class_id)
        scores.append(best.hypothesis.score)
    return (np.asarray(boxes, dtype=np.float64).reshape(-1, 7), names, np.asarray(scores, dtype=np.float64),
            pitch, roll)


def definitions_folder() -> Path:
    """The installed vision_msgs' ``share/vision_msgs/msg`` (its ``.msg`` files).

    From the ament index where ROS set one up, else beside the imported package, which rosidl installs
    as ``<prefix>/lib/pythonX.Y/site-packages/vision_msgs`` next to ``<prefix>/share/vision_msgs``.

    Raises:
        FileNotFoundError: no such folder (vision_msgs not installed as a ROS package).
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        pass
    else:
        try:
            return Path(get_package_share_directory("vision_msgs")) / "msg"
        except (PackageNotFoundError, OSError, ValueError, LookupError):  # OSError: no AMENT_PREFIX_PATH
            pass
    import vision_msgs

    for location in vision_msgs.__path__:
        prefix = Path(location).parent.parent.parent.parent
        folder = prefix / "share" / "vision_msgs" / "msg"
        if folder.is_dir():
            return folder
    raise FileNotFoundError(f"vision_msgs' message definitions (share/vision_msgs/msg) not found beside "
                            f"{list(vision_msgs.__path__)}")


def register_types(typestore) -> None:
    """Register vision_msgs' message types in a rosbags ``typestore`` (to write and read bags with them)."""
    from rosbags.typesys import get_types_from_msg

    folder = definitions_folder()
    types = {}
    for path in sorted(folder.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"vision_msgs/msg/{path.stem}"))
    typestore.register(types)


# --- CDR straight from the arrays (as marker_cdr does for the markers) ---------------------------------------
_U32, _STAMP, _F64 = struct.Struct("<I"), struct.Struct("<iI"), struct.Struct("<d")
_ZERO_COVARIANCE = b"\x00" * (36 * 8)


def _string(text: str) -> bytes:
    data = text.encode()
    return _U32.pack(len(data) + 1) + data + b"\x00"


class _Writer:
    """CDR (little endian) after the 4-byte encapsulation header: alignment counted from its end."""

    def __init__(self) -> None:
        self.chunks, self.offset = [b"\x00\x01\x00\x00"], 0

    def put(self, data: bytes, align: int = 1) -> None:
        pad = -self.offset % align
        if pad:
            self.chunks.append(b"\x00" * pad)
        self.chunks.append(data)
        self.offset += pad + len(data)

    def bytes(self) -> bytes:
        return b"".join(self.chunks)


def detection_arrays_cdr(detections, sec: int, nanosec: int, frame_id: str) -> tuple[bytes, bytes]:
    """:func:`detection_arrays` as serialized messages (Detection3DArray, Detection2DArray), without rclpy objects."""
    centres, quats = _poses(detections)
    boxes = np.asarray(detections.boxes3d, dtype=np.float64).reshape(-1, 7)
    boxes2d = np.asarray(detections.boxes2d, dtype=np.float64).reshape(-1, 4)
    header = _STAMP.pack(int(sec), int(nanosec)) + _string(frame_id)
    poses = np.concatenate([centres, quats], 1).astype("<f8")
    sizes = boxes[:, 3:6].astype("<f8")
    centre2d = np.stack([(boxes2d[:, 0] + boxes2d[:, 2]) / 2, (boxes2d[:, 1] + boxes2d[:, 3]) / 2,
                         np.zeros(len(boxes2d)), boxes2d[:, 2] - boxes2d[:, 0], boxes2d[:, 3] - boxes2d[:, 1]],
                        1).astype("<f8")  # position x, y, theta, size_x, size_y
    scores = np.asarray(detections.scores, dtype=np.float64).reshape(-1)
    names = [_string(str(n)) for n in detections.class_names]
    out = []
    for two_d in (False, True):
        w = _Writer()
        w.put(header, 4)
        w.put(_U32.pack(len(names)), 4)
        for i, name in enumerate(names):
            w.put(header, 4)
            w.put(_U32.pack(1), 4)  # results: one hypothesis
            w.put(name, 4)
            w.put(_F64.pack(float(scores[i])), 8)
            w.put(poses[i].tobytes() + _ZERO_COVARIANCE, 8)  # pose.pose, pose.covariance
            if two_d:
                w.put(centre2d[i].tobytes(), 8)  # bbox: center (position, theta), size_x, size_y
            else:
                w.put(poses[i].tobytes() + sizes[i].tobytes(), 8)  # bbox: center, size
            w.put(_string(""), 4)  # id
        out.append(w.bytes())
    return out[0], out[1]
