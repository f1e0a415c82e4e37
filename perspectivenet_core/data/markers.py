"""The MarkerArray layout of detections and ground truth, free of any ROS import.

docs/design.md fixes the layout: one ``DELETEALL`` marker, then per object, in the
image's frame and with its stamp, markers sharing the object's ``id``:

- ns ``boxes``: CUBE, pose = centre + orientation ``R_cl·R_y(yaw)`` in the optical
  frame, scale = (dx, dy, dz), text = ``"<class> <score>"``: the machine-readable record;
- ns ``edges``: LINE_LIST of the 12 edges; ns ``labels``: TEXT_VIEW_FACING;
- ns ``perspective_points``: SPHERE_LIST of ``[centre, a … h]`` in 3D.

:func:`detection_markers` gives plain :class:`MarkerSpec` objects; the node
(rclpy messages) and the bag writer (rosbags messages) each turn them into their
message type with a few lines, and :func:`box_from_cube` rebuilds the Box3D.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..categories import class_color
from ..geometry import (
    EDGES, box_points, camera_to_level, level_to_camera, quaternion_to_yaw_pitch_roll, yaw_to_quaternion,
)

# visualization_msgs/Marker constants.
CUBE, LINE_LIST, SPHERE_LIST, TEXT_VIEW_FACING = 1, 5, 7, 9
ADD, DELETEALL = 0, 3
NS_BOXES, NS_EDGES, NS_LABELS, NS_POINTS = "boxes", "edges", "labels", "perspective_points"
#: Line width (m), sphere diameter (m) and text height (m) of the drawn markers.
LINE_WIDTH, SPHERE_SIZE, TEXT_HEIGHT = 0.02, 0.05, 0.12
#: Alpha of the CUBE (translucent so the edges stay visible).
CUBE_ALPHA = 0.25


@dataclass
class MarkerSpec:
    """One visualization_msgs/Marker's content (frame and stamp come from the image)."""

    ns: str = ""
    id: int = 0
    type: int = CUBE
    action: int = ADD
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # r, g, b, a
    points: list[tuple[float, float, float]] = field(default_factory=list)
    text: str = ""


def cube_text(name: str, score: float) -> str:
    """``"<class> <score>"`` as the CUBE's text (score with 4 decimals)."""
    return f"{name} {score:.4f}"


def parse_cube_text(text: str) -> tuple[str, float]:
    """Inverse of :func:`cube_text`; ``ValueError`` naming the text if malformed."""
    name, sep, score = text.rpartition(" ")
    try:
        if not sep or not name:
            raise ValueError
        return name, float(score)
    except ValueError:
        raise ValueError(f"CUBE marker text {text!r} is not '<class> <score>'") from None


@dataclass(frozen=True)
class MarkerFields:
    """Marker contents as arrays, one row per marker (frame and stamp come from the image).

    The same information as a list of :class:`MarkerSpec`, laid out for writing many markers at
    once (the node serializes these straight to CDR, ``perspectivenet_ros.marker_cdr``).
    """

    ns: list[str]
    ids: np.ndarray  # (M,) int
    types: np.ndarray  # (M,) int
    actions: np.ndarray  # (M,) int
    poses: np.ndarray  # (M, 10) float64: position (3), orientation x, y, z, w (4), scale (3)
    colors: np.ndarray  # (M, 4) float64 r, g, b, a
    points: list[np.ndarray]  # M arrays (k, 3) float64
    texts: list[str]

    def __len__(self) -> int:
        return len(self.ns)

    @classmethod
    def from_specs(cls, specs: list[MarkerSpec]) -> MarkerFields:
        return cls(ns=[s.ns for s in specs], ids=np.array([s.id for s in specs], dtype=np.int64),
                   types=np.array([s.type for s in specs], dtype=np.int64),
                   actions=np.array([s.action for s in specs], dtype=np.int64),
                   poses=np.array([(*s.position, *s.orientation, *s.scale) for s in specs],
                                  dtype=np.float64).reshape(-1, 10),
                   colors=np.array([s.color for s in specs], dtype=np.float64).reshape(-1, 4),
                   points=[np.asarray(s.points, dtype=np.float64).reshape(-1, 3) for s in specs],
                   texts=[s.text for s in specs])

    def specs(self) -> list[MarkerSpec]:
        """The same markers as :class:`MarkerSpec` (Python floats)."""
        poses, colors = self.poses.tolist(), self.colors.tolist()
        return [MarkerSpec(ns=self.ns[m], id=int(self.ids[m]), type=int(self.types[m]), action=int(self.actions[m]),
                           position=tuple(poses[m][:3]), orientation=tuple(poses[m][3:7]), scale=tuple(poses[m][7:]),
                           color=tuple(colors[m]), points=[tuple(p) for p in self.points[m].tolist()],
                           text=self.texts[m])
                for m in range(len(self))]


def detection_marker_fields(
    boxes3d: np.ndarray,
    pitch: float,
    roll: float,
    class_names: list[str],
    scores: np.ndarray,
    class_indices: np.ndarray | None = None,
) -> MarkerFields:
    """The design's MarkerArray for boxes in L seen by a camera with ``pitch``/``roll``, as arrays.

    Args:
        boxes3d (np.ndarray[N, 7]): boxes in L.
        class_names (list[str]): N names; scores (np.ndarray[N]): 1 for ground truth.
        class_indices (np.ndarray[N], optional): for colours; defaults to 0.

    Returns:
        ``1 + 4·N`` markers: DELETEALL, then per object boxes, edges, labels, points.
    """
    boxes3d = np.asarray(boxes3d, dtype=np.float64).reshape(-1, 7)
    n = len(boxes3d)
    if len(class_names) != n or len(scores) != n:
        raise ValueError(f"got {n} boxes, {len(class_names)} class names and {len(scores)} scores")
    m = 1 + 4 * n
    idx = np.zeros(n, dtype=np.int64) if class_indices is None else np.asarray(class_indices)
    quats = yaw_to_quaternion(boxes3d[:, 6], np.full(n, pitch), np.full(n, roll)).reshape(n, 4)
    pts = level_to_camera(box_points(boxes3d), pitch, roll).reshape(n, 9, 3)  # in C: centre, a … h
    corners = pts[:, 1:]
    tops = corners[:, :4].mean(1)
    poses = np.zeros((n, 4, 10))  # per object: boxes, edges, labels, points
    poses[:, :, 6] = 1.0  # identity orientation (w)
    poses[:, 0, :3], poses[:, 0, 3:7], poses[:, 0, 7:] = pts[:, 0], quats, boxes3d[:, 3:6]
    poses[:, 1, 7] = LINE_WIDTH
    poses[:, 2, :3] = tops - np.array([0.0, TEXT_HEIGHT, 0.0])
    poses[:, 2, 9] = TEXT_HEIGHT
    poses[:, 3, 7:] = SPHERE_SIZE
    colors = np.repeat(np.array([class_color(int(k)) for k in idx], dtype=np.float64).reshape(n, 1, 4), 4, 1)
    colors[:, 0, 3] = CUBE_ALPHA
    edge_points = corners[:, [j for e in EDGES for j in e]]
    no_points = np.zeros((0, 3))
    points, texts = [no_points], [""]
    for i in range(n):
        points += [no_points, edge_points[i], no_points, pts[i]]
        score = float(scores[i])
        texts += [cube_text(class_names[i], score), "", f"{class_names[i]} {score:.2f}", ""]
    default = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    return MarkerFields(
        ns=[""] + [NS_BOXES, NS_EDGES, NS_LABELS, NS_POINTS] * n,
        ids=np.concatenate([[0], np.repeat(np.arange(n), 4)]).astype(np.int64),
        types=np.concatenate([[CUBE], np.tile([CUBE, LINE_LIST, TEXT_VIEW_FACING, SPHERE_LIST], n)]).astype(np.int64),
        actions=np.concatenate([[DELETEALL], np.full(4 * n, ADD)]).astype(np.int64),
        poses=np.concatenate([default[None], poses.reshape(-1, 10)]), points=points, texts=texts,
        colors=np.concatenate([np.ones((1, 4)), colors.reshape(-1, 4)]).reshape(m, 4),
    )


def detection_markers(
    boxes3d: np.ndarray,
    pitch: float,
    roll: float,
    class_names: list[str],
    scores: np.ndarray,
    class_indices: np.ndarray | None = None,
) -> list[MarkerSpec]:
    """:func:`detection_marker_fields` as ``1 + 4·N`` :class:`MarkerSpec` (the bag writer's and the tests' form)."""
    return detection_marker_fields(boxes3d, pitch, roll, class_names, scores, class_indices).specs()


def cube_arrays(marker: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(position (3,), orientation (4,) (x, y, z, w), scale (3,))`` float64 of a CUBE marker
    (an rclpy or a rosbags message: both have the same fields).
    """
    p, q, s = marker.pose.position, marker.pose.orientation, marker.scale
    return (np.array([p.x, p.y, p.z], dtype=np.float64), np.array([q.x, q.y, q.z, q.w], dtype=np.float64),
            np.array([s.x, s.y, s.z], dtype=np.float64))


def count_detections(markers: Any) -> int:
    """Detections in a MarkerArray of :func:`detection_markers`: its ``boxes`` CUBEs."""
    return sum(1 for m in markers.markers if m.ns == NS_BOXES and m.type == CUBE)


def box_from_cube(
    position: np.ndarray, orientation: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """Rebuild a Box3D in L, and the camera pitch/roll, from a ``boxes`` CUBE marker.

    Args:
        position (3,), orientation (4,) ``(x, y, z, w)``, scale (3,) — as in the marker.

    Returns:
        (box3d (7,), pitch, roll): the orientation's y axis is gravity in C.
    """
    yaw, pitch, roll = quaternion_to_yaw_pitch_roll(np.asarray(orientation, dtype=np.float64))
    centre_l = camera_to_level(np.asarray(position, dtype=np.float64)[None], float(pitch), float(roll))[0]
    box = np.concatenate([centre_l, np.asarray(scale, dtype=np.float64), [float(yaw)]])
    return box, float(pitch), float(roll)
