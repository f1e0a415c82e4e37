"""MarkerSpec (perspectivenet_core.data.markers) → rclpy ``visualization_msgs`` and back.

The layout itself — DELETEALL, then per detection ``boxes`` / ``edges`` / ``labels`` /
``perspective_points`` — lives in the core (:func:`detection_markers`); this module only
fills messages, so the node, the replay tool and the tests share one adapter.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from perspectivenet_core.data.markers import (NS_BOXES, MarkerFields, MarkerSpec, box_from_cube, cube_arrays,
                                              detection_marker_fields, parse_cube_text)
from perspectivenet_core.geometry import clip_boxes2d, perspective_points


#: Template copied for every marker: Marker() builds ~10 default sub-messages (texture, mesh
#: file, lifetime …) that a detection never sets; a shallow copy shares those instead (4× faster).
_TEMPLATE = Marker()


def marker_from_spec(spec: MarkerSpec, header) -> Marker:
    """One :class:`MarkerSpec` as a ``visualization_msgs/Marker`` in ``header``'s frame and stamp.

    The unused sub-messages (lifetime, texture, mesh_file) are shared between markers: treat
    the result as read-only, or assign new sub-messages rather than mutating those.
    """
    marker = copy.copy(_TEMPLATE)
    marker.header = header
    marker.ns, marker.id, marker.type, marker.action = spec.ns, int(spec.id), int(spec.type), int(spec.action)
    (px, py, pz), (qx, qy, qz, qw) = spec.position, spec.orientation
    marker.pose = Pose(position=Point(x=float(px), y=float(py), z=float(pz)),
                       orientation=Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)))
    sx, sy, sz = spec.scale
    marker.scale = Vector3(x=float(sx), y=float(sy), z=float(sz))
    r, g, b, a = spec.color
    marker.color = ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
    marker.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in spec.points]
    marker.text = spec.text
    return marker


def marker_array(specs: list[MarkerSpec], header) -> MarkerArray:
    """The specs, in order, as one ``MarkerArray``; every marker carries ``header``."""
    return MarkerArray(markers=[marker_from_spec(spec, header) for spec in specs])


def detection_fields(detections) -> MarkerFields:
    """A Predictor's ``Detections`` as the design's markers (CUBE text ``"<class> <score>"``), as arrays."""
    return detection_marker_fields(detections.boxes3d, detections.pitch, detections.roll,
                                   list(detections.class_names), detections.scores, detections.class_ids)


def detections_to_markers(detections, header) -> MarkerArray:
    """A Predictor's ``Detections`` as the design's MarkerArray, as rclpy message objects.

    The node publishes the same message serialized directly (:mod:`.marker_cdr`, several times faster).
    """
    return marker_array(detection_fields(detections).specs(), header)


def boxes_from_markers(markers) -> tuple[np.ndarray, list[str], np.ndarray, float | None, float | None]:
    """Rebuild the detections of a MarkerArray from its ``boxes`` CUBEs (rclpy or rosbags messages).

    Returns:
        (boxes3d (N, 7) in L, class names (N), scores (N), pitch, roll) — pitch/roll of the last
        CUBE (all CUBEs of one frame share them), None when there are none.
    """
    boxes, names, scores = [], [], []
    pitch = roll = None
    for marker in markers.markers:
        if marker.ns != NS_BOXES or marker.type != Marker.CUBE:
            continue
        box, pitch, roll = box_from_cube(*cube_arrays(marker))
        name, score = parse_cube_text(marker.text)
        boxes.append(box)
        names.append(name)
        scores.append(score)
    boxes3d = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    return boxes3d, names, np.asarray(scores, dtype=np.float64), pitch, roll


@dataclass
class MarkerDetections:
    """Detections rebuilt from a MarkerArray, shaped like the Predictor's ``Detections`` (N objects).

    The markers carry the 3D boxes only, so ``points`` are the boxes' projections with the
    image's K and ``boxes2d`` their bounds clipped to the image.
    """

    class_names: list[str]
    scores: np.ndarray  # (N,)
    boxes3d: np.ndarray  # (N, 7) in L
    points: np.ndarray  # (N, 9, 2) px
    boxes2d: np.ndarray  # (N, 4) px
    pitch: float
    roll: float

    def __len__(self) -> int:
        return len(self.scores)


def detections_from_markers(markers, K: np.ndarray, width: int, height: int,
                            pitch: float = 0.0, roll: float = 0.0) -> MarkerDetections:
    """:class:`MarkerDetections` of a MarkerArray's CUBEs; ``pitch``/``roll`` used when it has none."""
    return rebuilt_detections(*boxes_from_markers(markers), K, width, height, pitch, roll)


def rebuilt_detections(boxes: np.ndarray, names: list[str], scores: np.ndarray, cube_pitch: float | None,
                       cube_roll: float | None, K: np.ndarray, width: int, height: int,
                       pitch: float = 0.0, roll: float = 0.0) -> MarkerDetections:
    """:class:`MarkerDetections` of rebuilt boxes in L (their camera's pitch/roll, else ``pitch``/``roll``)."""
    if cube_pitch is not None:
        pitch, roll = cube_pitch, cube_roll
    points = perspective_points(boxes, np.asarray(K, dtype=np.float64), pitch, roll)  # (N, 9, 2), N may be 0
    boxes2d = clip_boxes2d(np.concatenate([points.min(1), points.max(1)], 1), float(width), float(height))
    return MarkerDetections(names, scores, boxes, points, boxes2d, float(pitch), float(roll))
