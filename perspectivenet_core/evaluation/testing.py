"""Test helpers (like ``torch.testing``): ground truth and detections built for evaluation tests and benchmarks."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.data.records import ImageRecord, ObjectRecord
from perspectivenet_core.geometry import perspective_points

K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
PITCH, ROLL = 0.1, 0.02


def make_object(category: str, box3d, *, pitch=PITCH, roll=ROLL, **kw) -> ObjectRecord:
    box = np.asarray(box3d, dtype=np.float64)
    pts = perspective_points(box, K, pitch, roll)
    return ObjectRecord(category=category, box2d=np.concatenate([pts.min(0), pts.max(0)]), box3d=box, points=pts, **kw)


def make_image(image_id: int, objects: list[ObjectRecord], *, pitch=PITCH, roll=ROLL) -> ImageRecord:
    return ImageRecord(image_id=image_id, width=640, height=480, K=K.copy(), pitch=pitch, roll=roll, objects=objects)


def box_at(x: float, z: float, size=(1.0, 1.0, 1.0), yaw=0.0, y=0.5) -> np.ndarray:
    return np.array([x, y, z, *size, yaw], dtype=np.float64)


def random_scene(rng, image_id: int, n: int, classes=CLASSES[:12]) -> ImageRecord:
    objects = []
    for _ in range(n):
        box = np.array([rng.uniform(-2, 2), rng.uniform(0, 1), rng.uniform(3, 8), *rng.uniform(0.3, 1.5, 3),
                        rng.uniform(-np.pi, np.pi)])
        objects.append(make_object(str(classes[rng.integers(len(classes))]), box))
    return make_image(image_id, objects)


@dataclass
class Dets:
    """The Predictor's Detections fields (duck-typed by the evaluator)."""

    class_names: list
    scores: np.ndarray
    boxes2d: np.ndarray
    points: np.ndarray
    boxes3d: np.ndarray
    pitch: float = PITCH
    roll: float = ROLL

    @property
    def class_ids(self):
        return np.array([CLASSES.index(n) for n in self.class_names])

    def __len__(self):
        return len(self.scores)


def dets(names, boxes3d, scores, *, pitch=PITCH, roll=ROLL) -> Dets:
    b = np.asarray(boxes3d, dtype=np.float64).reshape(-1, 7)
    pts = perspective_points(b, K, pitch, roll) if len(b) else np.zeros((0, 9, 2))
    b2 = np.concatenate([pts.min(1), pts.max(1)], 1) if len(b) else np.zeros((0, 4))
    return Dets(list(names), np.asarray(scores, dtype=np.float64), b2, pts, b, pitch, roll)


def dets_from_gt(rec: ImageRecord, rng=None, noise: float = 0.0, scores=None) -> Dets:
    """One detection per GT object, optionally with the centre, size and yaw perturbed."""
    boxes = np.array([o.box3d for o in rec.objects]).reshape(-1, 7)
    if noise and len(boxes):
        boxes = boxes + rng.normal(0.0, noise, boxes.shape) * [1, 1, 1, 0.3, 0.3, 0.3, 1]
        boxes[:, 3:6] = np.abs(boxes[:, 3:6]) + 0.05
    if scores is None:
        scores = rng.uniform(0.1, 1.0, len(boxes)) if rng is not None else np.linspace(1.0, 0.5, len(boxes))
    return dets([o.category for o in rec.objects], boxes, scores, pitch=rec.pitch, roll=rec.roll)
