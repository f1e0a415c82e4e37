"""A picture a reviewer can look at to check the geometry conventions by eye.

    .venv/bin/python tools/geometry_picture.py --out geometry.png

Draws a few boxes standing on a floor grid (different yaws, a camera with pitch > 0,
i.e. looking down, and a small roll) on a blank 640×480 image, with the horizon line.
What to look for:

- every box is a box: its bottom face (e f g h) lies on the floor grid, its top face
  (a b c d, lighter edges) is above it, vertical edges are parallel to the grid's up;
- point 0 (white) is the box centre; points 1…4 (a…d) are on the top face, 5…8 (e…h) on
  the bottom, a above e, b above f, etc.;
- the horizon is above the image centre (the camera looks down) and tilted by the roll;
- the yaw-0 box's a→b edge runs along the camera's x (right), a→d away from the camera.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np

from perspectivenet_core import geometry as G
from perspectivenet_core.visualization import default_thickness, draw_detections

WIDTH, HEIGHT = 640, 480
K = np.array([[520.0, 0.0, (WIDTH - 1) / 2], [0.0, 520.0, (HEIGHT - 1) / 2], [0.0, 0.0, 1.0]])
PITCH, ROLL = 0.2, 0.05  # radians: looking down, slight roll
CAMERA_HEIGHT = 1.3  # metres above the floor; the floor is y = +CAMERA_HEIGHT in L
BACKGROUND = (32, 32, 40)
GRID_COLOR, HORIZON_COLOR = (80, 80, 96), (150, 150, 170)
#: (name, dx, dy, dz, x, z, yaw): boxes standing on the floor, centre at (x, floor − dy/2, z).
OBJECTS = (
    ("yaw 0", 0.9, 0.9, 0.6, -1.5, 4.0, 0.0),
    ("yaw 0.6", 1.8, 0.8, 0.9, 0.3, 6.0, 0.6),
    ("yaw -0.9", 0.6, 1.8, 0.5, 1.7, 4.6, -0.9),
    ("yaw pi/4", 0.5, 0.5, 0.5, -0.2, 3.2, math.pi / 4),
)


def scene() -> tuple[np.ndarray, list[str]]:
    """The boxes (N, 7) in L and their labels."""
    boxes = np.array([[x, CAMERA_HEIGHT - dy / 2, z, dx, dy, dz, yaw] for _, dx, dy, dz, x, z, yaw in OBJECTS])
    return boxes, [name for name, *_ in OBJECTS]


def _segments_on_floor() -> np.ndarray:
    """Floor grid lines as pairs of points in L (M, 2, 3), 0.5 m apart, 1.5 m … 10 m ahead."""
    ys = CAMERA_HEIGHT
    along_x = [((-4.0, ys, z), (4.0, ys, z)) for z in np.arange(1.5, 10.01, 0.5)]
    along_z = [((x, ys, 1.5), (x, ys, 10.0)) for x in np.arange(-4.0, 4.01, 0.5)]
    return np.array(along_x + along_z)


def _project_l(points_l: np.ndarray) -> np.ndarray:
    return G.project(G.level_to_camera(points_l, np.array(PITCH), np.array(ROLL)), K)


def render() -> np.ndarray:
    """The picture as an RGB uint8 array (HEIGHT, WIDTH, 3)."""
    image = np.full((HEIGHT, WIDTH, 3), BACKGROUND, np.uint8)
    t = default_thickness(HEIGHT, WIDTH)
    for p0, p1 in _project_l(_segments_on_floor()):  # floor points are all in front of the camera
        cv2.line(image, tuple(int(round(c)) for c in p0), tuple(int(round(c)) for c in p1), GRID_COLOR, 1, cv2.LINE_AA)
    # The horizon is the image of the horizontal plane through the camera (y = 0 in L).
    left, right = _project_l(np.array([[-100.0, 0.0, 100.0], [100.0, 0.0, 100.0]]))
    cv2.line(image, tuple(int(round(c)) for c in left), tuple(int(round(c)) for c in right), HORIZON_COLOR, t,
             cv2.LINE_AA)
    cv2.putText(image, "horizon", (8, int(left[1]) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, HORIZON_COLOR, 1, cv2.LINE_AA)
    cv2.drawMarker(image, (int(K[0, 2]), int(K[1, 2])), HORIZON_COLOR, cv2.MARKER_CROSS, 12, 1)  # principal point
    boxes, labels = scene()
    points = G.perspective_points(boxes, K, np.array(PITCH), np.array(ROLL))
    boxes2d = np.concatenate([points[:, 1:].min(1), points[:, 1:].max(1)], -1)
    image = draw_detections(image, boxes2d, points, labels)
    caption = f"pitch {PITCH:+.2f} (looking down)  roll {ROLL:+.2f}  top face a b c d lighter"
    cv2.putText(image, caption, (8, HEIGHT - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (220, 220, 220), 1, cv2.LINE_AA)
    return image


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="PNG file to write")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), cv2.cvtColor(render(), cv2.COLOR_RGB2BGR)):
        raise OSError(f"Could not write the picture to {args.out}")
    print(args.out)
    return args.out


if __name__ == "__main__":
    main()
