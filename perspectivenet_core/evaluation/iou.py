"""Exact IoU of gravity-aligned 3D boxes and of 2D image boxes, for all N × M pairs.

Convention::

    box = (cx, cy, cz, dx, dy, dz, yaw) in the level frame L (y down, see docs/design.md)

    footprint  = the bottom face e f g h projected on the x–z plane: a rectangle,
                 counter-clockwise in (x, z) coordinates (box_corners, BOTTOM_FACE)
    vertical   = [cy − dy/2, cy + dy/2]
    IoU        = area(footprint_a ∩ footprint_b) · overlap(vertical_a, vertical_b)
                 / (vol_a + vol_b − intersection)

The footprint intersection is computed with Green's theorem: the boundary of the
intersection of two convex polygons is made of the parts of A's edges inside B and
the parts of B's edges inside A, so ``area = ½ Σ cross(start, end)`` over those parts.
Each part is one Liang–Barsky clip of an edge against the other rectangle in that
rectangle's own frame — fixed-size array work, vectorised over pairs, no sorting;
for the part ``[t0, t1]`` of the edge ``p + t·d``, ``cross(p + t0·d, p + t1·d) =
(t1 − t0)·cross(p, d)``, and ``cross(p, d)`` is known in closed form per edge.
An edge lying on the other rectangle's boundary line (touching or shared faces) is
counted once: A's edge if both run the same way (shared boundary), neither if they
run opposite ways (the rectangles only touch).
"""
from __future__ import annotations

import numpy as np

from ..geometry import BOTTOM_FACE, box_corners

#: Points closer than this (metres) to a rectangle's edge line lie on it.
LINE_TOL = 1e-9
#: Edges whose direction makes a sine below this with an axis are parallel to it.
PARALLEL_TOL = 1e-9
#: Intersections below this fraction of the smaller footprint are round-off: 0.
AREA_TOL = 1e-12
#: Pairs processed at once (bounds the temporary arrays to a few tens of MB).
CHUNK = 1 << 12


def _check_boxes(boxes: np.ndarray, name: str) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 7:
        raise ValueError(f"Expected {name} to have shape (N, 7); got {b.shape}")
    if not np.isfinite(b).all():
        rows = np.nonzero(~np.isfinite(b).all(1))[0][:10].tolist()
        raise ValueError(f"{name} contains NaN or infinity (rows {rows})")
    if (b[:, 3:6] < 0).any():
        raise ValueError(f"{name} has negative extents (rows {np.nonzero((b[:, 3:6] < 0).any(1))[0][:10].tolist()})")
    return b


def _footprint_signs() -> tuple[np.ndarray, np.ndarray]:
    """(sx, sz) of the footprint corners in BOTTOM_FACE order, read off geometry.box_corners."""
    unit = box_corners(np.array([0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 0.0]))[list(BOTTOM_FACE)]
    return unit[:, 0], unit[:, 2]


#: Footprint corner signs (e f g h: counter-clockwise in (x, z)), the step to the next
#: corner, and cross(corner, step) per edge for unit half extents (2 for a CCW rectangle).
SX, SZ = _footprint_signs()
_NEXT = [1, 2, 3, 0]
DSX, DSZ = SX[_NEXT] - SX, SZ[_NEXT] - SZ
KAPPA = SX * DSZ - SZ * DSX


def _clip_lengths(px, pz, dx, dz, hx, hz, keep_shared: bool) -> np.ndarray:
    """Liang–Barsky: the fraction ``t1 − t0`` of each edge ``p + t·d`` (t ∈ [0, 1]) inside
    the rectangle ``|x| ≤ hx, |z| ≤ hz``.

    Args:
        px, pz, dx, dz (P, 4): edge starts and steps in the rectangle's frame; hx, hz (P, 1).
        keep_shared: whether an edge on the rectangle's boundary line running the same
            way as the rectangle's edge there is kept (True for A's edges, False for B's).

    Returns:
        (P, 4) in [0, 1].
    """
    length = np.abs(dx) + np.abs(dz)
    t0 = np.zeros_like(px)
    t1 = np.ones_like(px)
    # Outward normal of a counter-clockwise edge: (dz, −dx).
    for p, d, h, normal in ((px, dx, hx, dz), (pz, dz, hz, -dx)):
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            ta, tb = (-h - p) * inv, (h - p) * inv
        lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
        parallel = np.abs(d) <= PARALLEL_TOL * length
        if parallel.any():
            dist = (np.abs(p) - np.broadcast_to(h, p.shape))[parallel]  # < 0 inside the slab
            on_line = np.abs(dist) <= LINE_TOL
            same_way = np.sign(normal[parallel]) == np.sign(p[parallel])
            inside = (dist < -LINE_TOL) | (on_line & same_way & keep_shared)
            lo[parallel] = np.where(inside, 0.0, 1.0)
            hi[parallel] = np.where(inside, 1.0, 0.0)
        np.maximum(t0, lo, out=t0)
        np.minimum(t1, hi, out=t1)
    return np.clip(t1 - t0, 0.0, None)


def _edges(cx, cz, ux, uz, wx, wz, hx, hz):
    """Corners (starts) and steps of a rectangle's 4 edges: centre c, unit axes u, w, half extents (P, 1)."""
    ax, az, bx, bz = hx * ux, hx * uz, hz * wx, hz * wz
    px, pz = cx + SX * ax + SZ * bx, cz + SX * az + SZ * bz
    return px, pz, DSX * ax + DSZ * bx, DSX * az + DSZ * bz


def footprint_intersection(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Area of the intersection of the x–z footprints of paired boxes.

    Green's theorem about A's centre: A's edges clipped to B (in B's frame), each part
    weighing ``cross(corner − c_A, step) = hx·hz·κ``, plus B's edges clipped to A (in
    A's frame), weighing ``cross(corner, step)``. In (x, z) coordinates a yaw φ acts as
    ``[[cos φ, sin φ], [−sin φ, cos φ]]`` (R_y's x–z block), so B's frame sees A turned by
    ``θ = yaw_a − yaw_b``.

    Args:
        a, b (np.ndarray[P, 7]): box pairs ``(a[i], b[i])``.

    Returns:
        np.ndarray[P] areas in m².
    """
    def col(x):
        return x[:, None]

    ca, sa, cb, sb = np.cos(a[:, 6]), np.sin(a[:, 6]), np.cos(b[:, 6]), np.sin(b[:, 6])
    ct, st = ca * cb + sa * sb, sa * cb - ca * sb  # cos θ, sin θ
    hxa, hza, hxb, hzb = col(a[:, 3] / 2), col(a[:, 5] / 2), col(b[:, 3] / 2), col(b[:, 5] / 2)
    ex, ez = a[:, 0] - b[:, 0], a[:, 2] - b[:, 2]  # c_a − c_b in L
    # A in B's frame: centre R(−yaw_b)(c_a − c_b), axes R(θ)e_x = (cos θ, −sin θ), R(θ)e_z = (sin θ, cos θ).
    px, pz, dx, dz = _edges(col(cb * ex - sb * ez), col(sb * ex + cb * ez), col(ct), col(-st), col(st), col(ct),
                            hxa, hza)
    s1 = (_clip_lengths(px, pz, dx, dz, hxb, hzb, keep_shared=True) * KAPPA).sum(1) * (hxa * hza)[:, 0]
    # B in A's frame: centre o = R(−yaw_a)(c_b − c_a), axes R(−θ)e_x = (cos θ, sin θ), R(−θ)e_z = (−sin θ, cos θ).
    ox, oz = col(-(ca * ex - sa * ez)), col(-(sa * ex + ca * ez))
    px, pz, dx, dz = _edges(ox, oz, col(ct), col(st), col(-st), col(ct), hxb, hzb)
    weight = hxb * hzb * KAPPA + (ox * dz - oz * dx)  # cross(corner, step) about A's centre
    s2 = (_clip_lengths(px, pz, dx, dz, hxa, hza, keep_shared=False) * weight).sum(1)
    area = 0.5 * (s1 + s2)
    smaller = np.minimum(a[:, 3] * a[:, 5], b[:, 3] * b[:, 5])
    # Round-off of touching footprints (≈ 1e-17 m²) is no overlap.
    return np.where(area <= AREA_TOL * smaller, 0.0, np.minimum(area, smaller))


def _vertical_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Overlap of the vertical extents ``[cy − dy/2, cy + dy/2]`` of broadcast box arrays (may be < 0)."""
    return np.minimum(a[..., 1] + a[..., 4] / 2, b[..., 1] + b[..., 4] / 2) - \
        np.maximum(a[..., 1] - a[..., 4] / 2, b[..., 1] - b[..., 4] / 2)


def _iou3d_of_pairs(a: np.ndarray, b: np.ndarray, height: np.ndarray) -> np.ndarray:
    """The IoU of checked box pairs ``(a[i], b[i])`` whose vertical overlap is ``height[i]``: np.ndarray[P]."""
    out = np.zeros(len(a))
    for s in range(0, len(a), CHUNK):
        i = slice(s, s + CHUNK)
        inter = footprint_intersection(a[i], b[i]) * height[i]
        union = a[i, 3:6].prod(1) + b[i, 3:6].prod(1) - inter
        out[i] = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return out


def _may_overlap(a: np.ndarray, b: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Whether broadcast boxes can meet: vertical overlap and meeting circumscribed footprint circles."""
    r = np.hypot(a[..., 3], a[..., 5]) / 2 + np.hypot(b[..., 3], b[..., 5]) / 2
    return (height > 0) & ((a[..., 0] - b[..., 0]) ** 2 + (a[..., 2] - b[..., 2]) ** 2 < r ** 2)


def iou3d_paired(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """3D IoU of the pairs ``(boxes_a[i], boxes_b[i])``.

    Args:
        boxes_a, boxes_b (np.ndarray[P, 7]): in the same level frame.

    Returns:
        np.ndarray[P] float64 in [0, 1].
    """
    a, b = _check_boxes(boxes_a, "boxes_a"), _check_boxes(boxes_b, "boxes_b")
    if a.shape != b.shape:
        raise ValueError(f"iou3d_paired needs boxes of one shape; got {a.shape} and {b.shape}")
    out = np.zeros(len(a))
    height = _vertical_overlap(a, b)
    (cand,) = np.nonzero(_may_overlap(a, b, height))
    out[cand] = _iou3d_of_pairs(a[cand], b[cand], height[cand])
    return np.clip(out, 0.0, 1.0)


def iou3d(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """3D IoU of every pair of gravity-aligned boxes.

    Args:
        boxes_a (np.ndarray[N, 7]), boxes_b (np.ndarray[M, 7]): ``(cx, cy, cz, dx, dy, dz, yaw)``
            in the same level frame. Zero-volume boxes have IoU 0.

    Returns:
        np.ndarray[N, M] float64 in [0, 1].

    >>> box = np.array([[0.0, 0.0, 5.0, 2.0, 1.0, 1.0, 0.0]])
    >>> float(iou3d(box, box + [0.0, 0.0, 0.5, 0, 0, 0, 0])[0, 0])  # half overlap along z
    0.3333333333333333
    """
    a, b = _check_boxes(boxes_a, "boxes_a"), _check_boxes(boxes_b, "boxes_b")
    out = np.zeros((len(a), len(b)))
    if len(a) == 0 or len(b) == 0:
        return out
    height = _vertical_overlap(a[:, None], b[None])
    ii, jj = np.nonzero(_may_overlap(a[:, None], b[None], height))
    out[ii, jj] = _iou3d_of_pairs(a[ii], b[jj], height[ii, jj])
    return np.clip(out, 0.0, 1.0)


def _iou2d(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The IoU of broadcast (..., 4) arrays of (x1, y1, x2, y2) boxes; empty boxes have IoU 0."""
    area_a = np.clip(a[..., 2] - a[..., 0], 0, None) * np.clip(a[..., 3] - a[..., 1], 0, None)
    area_b = np.clip(b[..., 2] - b[..., 0], 0, None) * np.clip(b[..., 3] - b[..., 1], 0, None)
    w = np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0])
    h = np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1])
    inter = np.clip(w, 0, None) * np.clip(h, 0, None)
    union = area_a + area_b - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def iou2d_paired(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """The IoU of the pairs ``(boxes_a[i], boxes_b[i])`` of (x1, y1, x2, y2) boxes: np.ndarray[P]."""
    a, b = np.asarray(boxes_a, dtype=np.float64), np.asarray(boxes_b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"iou2d_paired needs two (P, 4) arrays; got {a.shape} and {b.shape}")
    return _iou2d(a, b)


def iou2d(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """The IoU of every pair of image boxes.

    Args:
        boxes_a (np.ndarray[N, 4]), boxes_b (np.ndarray[M, 4]): ``(x1, y1, x2, y2)`` pixels
            (continuous coordinates: the area of a box is ``(x2 − x1)(y2 − y1)``).

    Returns:
        np.ndarray[N, M] float64 in [0, 1]; empty boxes have IoU 0.

    >>> float(iou2d(np.array([[0.0, 0, 2, 2]]), np.array([[1.0, 0, 3, 2]]))[0, 0])
    0.3333333333333333
    """
    a, b = np.asarray(boxes_a, dtype=np.float64), np.asarray(boxes_b, dtype=np.float64)
    for x, name in ((a, "boxes_a"), (b, "boxes_b")):
        if x.ndim != 2 or x.shape[1] != 4:
            raise ValueError(f"Expected {name} to have shape (N, 4); got {x.shape}")
    return _iou2d(a[:, None], b[None])
