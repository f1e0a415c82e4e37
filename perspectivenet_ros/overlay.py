"""The ``~/overlay`` picture: detections drawn on the (rectified) input image.

Drawing itself is the core's ``perspectivenet_core.visualization.draw_detections``
(2D boxes, the 9 perspective points numbered and coloured, the projected 3D edges,
labels); this only maps a Predictor's ``Detections`` onto its arguments.
"""
from __future__ import annotations

import numpy as np

from perspectivenet_core.categories import class_color


def overlay_labels(detections) -> list[str]:
    """``"<class> <score>"`` per detection, score with 2 decimals."""
    return [f"{name} {float(score):.2f}" for name, score in zip(detections.class_names, detections.scores)]


def overlay_colors(detections) -> list[tuple[int, int, int]]:
    """The markers' class colours as RGB 0..255, so the overlay and RViz agree."""
    return [tuple(int(round(255 * c)) for c in class_color(int(i))[:3]) for i in detections.class_ids]


def draw_overlay(rgb: np.ndarray, detections) -> np.ndarray:
    """A new (H, W, 3) uint8 image: ``rgb`` with ``detections`` drawn on it (``rgb`` is not modified)."""
    from perspectivenet_core.visualization import draw_detections

    return draw_detections(rgb, detections.boxes2d, detections.points, overlay_labels(detections),
                           overlay_colors(detections))
