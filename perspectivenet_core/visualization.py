"""Drawing detections on an image: 2D boxes, the 9 perspective points and the projected 3D edges.

One function, :func:`draw_detections`, shared by the ROS node's ``~/overlay``, the
SynthRooms preview and ``tools/geometry_picture.py``. It is plain
numpy + OpenCV (a handful of cv2 calls per object, no per-pixel Python).

Convention (see docs/design.md and :mod:`perspectivenet_core.geometry`): pixel coordinates
``(u, v)`` with integer values at pixel centres, as OpenCV draws them. Perspective point
0 is the projected centre, points 1…8 are the corners a…h, so the 3D edge between
corners ``(i, j)`` of :data:`~perspectivenet_core.geometry.EDGES` joins points
``i + 1`` and ``j + 1``. Colours are RGB, 0–255, for an RGB image.
"""
from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from .categories import class_color
from .geometry import EDGES, NUM_PERSPECTIVE_POINTS, TOP_FACE

#: Colour of each perspective point index (0 = centre, 1…8 = corners a…h), RGB.
POINT_COLORS: tuple[tuple[int, int, int], ...] = (
    (255, 255, 255),  # 0 centre
    (230, 25, 75), (245, 130, 48), (255, 225, 25), (210, 245, 60),  # a b c d: top face
    (60, 180, 75), (70, 240, 240), (0, 130, 200), (240, 50, 230),  # e f g h: bottom face
)
#: Edges (as perspective point index pairs) of the top face, drawn in a lighter tint.
TOP_EDGES: tuple[tuple[int, int], ...] = tuple((i + 1, j + 1) for i, j in EDGES if i in TOP_FACE and j in TOP_FACE)
OTHER_EDGES: tuple[tuple[int, int], ...] = tuple((i + 1, j + 1) for i, j in EDGES if (i + 1, j + 1) not in TOP_EDGES)
#: How much white is mixed into an object's colour for its top face.
TOP_TINT = 0.5
#: The 2D box is drawn thinner and darker (this factor) than the 3D edges, so the two never blur.
BOX2D_SHADE = 0.6
#: Fixed-point bits for sub-pixel drawing (cv2 ``shift``).
SHIFT = 4
#: Segments are clipped to the image grown by this fraction on each side (keeps cv2 in int range).
CLIP_MARGIN = 0.5
#: Reference image size (longer side, pixels) for thickness 2 and font scale 0.5.
REFERENCE_SIZE = 640


def default_thickness(height: int, width: int) -> int:
    """Line thickness in pixels for an image size: 2 at 640 px (longer side), at least 1."""
    return max(1, round(2 * max(height, width) / REFERENCE_SIZE))


def default_font_scale(height: int, width: int) -> float:
    """cv2 font scale for an image size: 0.5 at 640 px (longer side), at least 0.3."""
    return max(0.3, 0.5 * max(height, width) / REFERENCE_SIZE)


def draw_detections(
    image_rgb: np.ndarray,
    boxes2d: np.ndarray | None = None,
    points: np.ndarray | None = None,
    labels: Sequence[str] | None = None,
    colors: Sequence[Sequence[int]] | np.ndarray | None = None,
    *,
    thickness: int | None = None,
    font_scale: float | None = None,
    point_ids: bool = True,
) -> np.ndarray:
    """Draw 2D boxes, perspective points (numbered, coloured per index), 3D edges and labels.

    Args:
        image_rgb (ndarray[H, W, 3] uint8): RGB image; it is not modified.
        boxes2d (ndarray[N, 4], optional): ``(x1, y1, x2, y2)`` pixels, drawn thinner and darker
            than the 3D edges.
        points (ndarray[N, 9, 2], optional): perspective points ``[centre, a … h]`` in pixels;
            the 12 edges of each box are drawn between them (top face a b c d lighter).
        labels (sequence of N str, optional): text per object, above its 2D box (or its centre point).
        colors (N RGB triples 0–255, optional): per-object colour; default a stable palette by index.
        thickness, font_scale: default scale with the image size (:func:`default_thickness`,
            :func:`default_font_scale`).
        point_ids: write each point's index 0…8 next to it.

    Returns:
        ndarray[H, W, 3] uint8, a new image. Non-finite coordinates are skipped; edges leaving
        the image are clipped, so points behind the camera (huge pixels) are harmless.

    Raises:
        ValueError: naming the argument whose shape, length or dtype is wrong.
    """
    image = np.asarray(image_rgb)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"Expected image_rgb to be uint8 (H, W, 3); got {image.dtype} {image.shape}")
    height, width = image.shape[:2]
    boxes2d = _as_array(boxes2d, (4,), "boxes2d")
    points = _as_array(points, (NUM_PERSPECTIVE_POINTS, 2), "points")
    n = _count(boxes2d=boxes2d, points=points, labels=labels, colors=colors)
    thickness = default_thickness(height, width) if thickness is None else int(thickness)
    font_scale = default_font_scale(height, width) if font_scale is None else float(font_scale)
    palette = _colors(colors, n)
    out = image.copy()
    for k in range(n):
        color = palette[k]
        if boxes2d is not None and np.isfinite(boxes2d[k]).all():
            x1, y1, x2, y2 = _fixed(np.clip(boxes2d[k], -CLIP_MARGIN * width, (1 + CLIP_MARGIN) * width))
            shade = tuple(int(BOX2D_SHADE * c) for c in color)
            cv2.rectangle(out, (x1, y1), (x2, y2), shade, max(1, thickness // 2), cv2.LINE_AA, SHIFT)
        if points is not None:
            top = tuple(int(c + TOP_TINT * (255 - c)) for c in color)
            _polylines(out, points[k], OTHER_EDGES, color, thickness)
            _polylines(out, points[k], TOP_EDGES, top, thickness)
            _draw_points(out, points[k], thickness, font_scale if point_ids else None)
        if labels is not None:
            anchor = _label_anchor(None if boxes2d is None else boxes2d[k], None if points is None else points[k])
            if anchor is not None:  # just above the object, clear of its top corners' markers
                _draw_label(out, labels[k], (anchor[0], anchor[1] - 2 * thickness - 2), color, thickness, font_scale)
    return out


def _as_array(x: np.ndarray | None, tail: tuple[int, ...], name: str) -> np.ndarray | None:
    if x is None:
        return None
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1 + len(tail) or a.shape[1:] != tail:
        raise ValueError(f"Expected {name} to have shape (N, {', '.join(map(str, tail))}); got {a.shape}")
    return a


def _count(**items: object) -> int:
    """The common object count N of all given per-object inputs (ValueError naming a mismatch)."""
    lengths = {name: len(v) for name, v in items.items() if v is not None}  # type: ignore[arg-type]
    if len(set(lengths.values())) > 1:
        raise ValueError(f"Per-object inputs disagree on the number of objects: {lengths}")
    return next(iter(lengths.values()), 0)


def _colors(colors: Sequence[Sequence[int]] | np.ndarray | None, n: int) -> list[tuple[int, int, int]]:
    if colors is None:
        return [tuple(int(255 * c) for c in class_color(k)[:3]) for k in range(n)]
    c = np.asarray(colors)
    if n == 0 and c.size == 0:  # no detections: an empty list has shape (0,), not (0, 3)
        return []
    if c.shape != (n, 3) or (c < 0).any() or (c > 255).any():
        raise ValueError(f"Expected colors to be N = {n} RGB triples in 0..255; got shape {c.shape}")
    return [tuple(int(v) for v in row) for row in c]


def _fixed(x: np.ndarray) -> np.ndarray:
    """Pixel coordinates to cv2's fixed point (``shift`` = SHIFT)."""
    return np.round(np.asarray(x) * (1 << SHIFT)).astype(np.int64)


def _polylines(image: np.ndarray, pts: np.ndarray, pairs: Sequence[tuple[int, int]], color, thickness: int) -> None:
    """Draw the segments ``pts[i]–pts[j]`` for ``(i, j)`` in pairs, clipped to the (grown) image."""
    idx = np.asarray(pairs)
    p0, p1 = pts[idx[:, 0]], pts[idx[:, 1]]
    height, width = image.shape[:2]
    lo = -CLIP_MARGIN * np.array([width, height])
    hi = (1 + CLIP_MARGIN) * np.array([width, height])
    p0, p1, keep = _clip_segments(p0, p1, lo, hi)
    if keep.any():
        segments = _fixed(np.stack([p0[keep], p1[keep]], 1)).astype(np.int32)
        cv2.polylines(image, list(segments), False, color, thickness, cv2.LINE_AA, SHIFT)


def _clip_segments(p0: np.ndarray, p1: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Liang–Barsky clipping of segments (M, 2) to the box [lo, hi]; returns (p0, p1, kept mask)."""
    finite = np.isfinite(p0).all(-1) & np.isfinite(p1).all(-1)
    p0, p1 = np.where(finite[:, None], p0, 0.0), np.where(finite[:, None], p1, 0.0)
    d = p1 - p0
    t0, t1 = np.zeros(len(p0)), np.ones(len(p0))
    with np.errstate(divide="ignore", invalid="ignore"):
        for q, p in ((p0 - lo, -d), (hi - p0, d)):  # inside where p·t ≤ q, per axis
            for axis in range(2):
                t = q[:, axis] / p[:, axis]
                t0 = np.where(p[:, axis] < 0, np.maximum(t0, t), t0)  # entering through this side
                t1 = np.where(p[:, axis] > 0, np.minimum(t1, t), t1)  # leaving through it
                finite &= ~((p[:, axis] == 0) & (q[:, axis] < 0))  # parallel and outside
    keep = finite & (t0 <= t1)
    return p0 + t0[:, None] * d, p0 + t1[:, None] * d, keep


def _draw_points(image: np.ndarray, pts: np.ndarray, thickness: int, font_scale: float | None) -> None:
    height, width = image.shape[:2]
    radius = thickness + 1
    for i, (u, v) in enumerate(pts):
        if not (np.isfinite(u) and np.isfinite(v)) or not (-radius <= u <= width + radius
                                                           and -radius <= v <= height + radius):
            continue
        centre = tuple(int(c) for c in _fixed([u, v]))
        r = (radius + 1 if i == 0 else radius) << SHIFT
        cv2.circle(image, centre, r, POINT_COLORS[i], -1, cv2.LINE_AA, SHIFT)
        cv2.circle(image, centre, r, (0, 0, 0), 1, cv2.LINE_AA, SHIFT)
        if font_scale is not None:
            org = (int(u) + radius + 1, int(v) - radius - 1)
            cv2.putText(image, str(i), org, cv2.FONT_HERSHEY_SIMPLEX, 0.8 * font_scale, POINT_COLORS[i],
                        max(1, thickness // 2), cv2.LINE_AA)


def _label_anchor(box: np.ndarray | None, pts: np.ndarray | None) -> tuple[int, int] | None:
    """Top-left of the 2D box, else the top-most finite perspective point, else None."""
    if box is not None and np.isfinite(box).all():
        return int(box[0]), int(box[1])
    if pts is not None:
        finite = pts[np.isfinite(pts).all(-1)]
        if len(finite):
            return int(finite[:, 0].min()), int(finite[:, 1].min())
    return None


def _draw_label(image: np.ndarray, text: str, anchor: tuple[int, int], color, thickness: int,
                font_scale: float) -> None:
    """``text`` on a filled background in ``color``, just above ``anchor``, kept inside the image."""
    height, width = image.shape[:2]
    weight = max(1, thickness // 2)
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, font_scale, weight)
    x = int(np.clip(anchor[0], 0, max(0, width - tw - 2)))
    y = int(np.clip(anchor[1], th + base + 2, height - 1))
    cv2.rectangle(image, (x, y - th - base - 2), (x + tw + 2, y), color, -1)
    ink = (0, 0, 0) if sum(color) > 3 * 128 else (255, 255, 255)  # readable on light and dark colours
    cv2.putText(image, text, (x + 1, y - base - 1), cv2.FONT_HERSHEY_SIMPLEX, font_scale, ink, weight, cv2.LINE_AA)
