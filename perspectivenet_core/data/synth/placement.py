"""Room, placed objects and the placement primitives (floor, wall, on top of furniture).

Convention: everything is in the level frame L with the camera at the origin; the
floor is ``y = room.floor`` (the camera height, y down). The room is a box whose
horizontal axes are turned by ``room.yaw`` about y: room coordinates are
``r = R_y(yaw)ᵀ p``. An object's yaw ψ turns its frame (parts.py) into L:
``p = centre + R_y(ψ) q``. Two objects intersect when their footprints (oriented
rectangles in the floor plane, separating-axis test) and their vertical extents overlap.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...geometry import box_corners, rot_y
from .camera import Camera
from .parts import ObjectModel

#: Clearance kept between objects and between objects and walls (metres).
GAP = 0.01
#: Every box corner of an object must be at least this far in front of the camera (metres).
MIN_CORNER_DEPTH = 0.5
#: An object's projected centre must fall inside the image grown by this share of its size.
VIEW_MARGIN = 0.08
#: An object's projected box may span at most this share of the image width and height.
MAX_IMAGE_SPAN = 1.1

#: Room walls, by index: (name, yaw of an object whose back is against the wall, relative to room yaw).
WALL_LEFT, WALL_RIGHT, WALL_BACK, WALL_FRONT = range(4)
WALL_BACK_YAW = (-math.pi / 2, math.pi / 2, math.pi, 0.0)


@dataclass
class Room:
    """An empty room around the camera."""

    yaw: float  # rotation of the room's axes about L's y axis
    x0: float  # room-frame bounds of the walls (the camera, at the origin, is inside)
    x1: float
    z0: float
    z1: float
    floor: float  # y of the floor in L (> 0: the camera height)
    ceiling: float  # y of the ceiling in L (< 0)

    def to_room(self, x: float, z: float) -> tuple[float, float]:
        """L (x, z) → room (x, z)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * x - s * z, s * x + c * z

    def from_room(self, x: float, z: float) -> tuple[float, float]:
        """Room (x, z) → L (x, z)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * x + s * z, -s * x + c * z


@dataclass
class Placed:
    """An object model at a pose in L."""

    model: ObjectModel
    centre: np.ndarray  # (3,) hull centre in L
    yaw: float
    parent: int = -1  # index of the supporting object (-1: floor or wall)
    annotate: bool = True  # False for room clutter (doors, windows): rendered, never annotated

    @property
    def category(self) -> str:
        return self.model.category

    def box3d(self) -> np.ndarray:
        """(7,) float64 Box3D in L: ``(cx, cy, cz, dx, dy, dz, yaw)``."""
        return np.concatenate([self.centre, self.model.extents, [self.yaw]])

    def to_level(self, q: np.ndarray) -> np.ndarray:
        """Points (..., 3) in the object frame → L."""
        return self.centre + q @ rot_y(np.array(self.yaw)).T

    def corners(self) -> np.ndarray:
        """(8, 3) hull corners in L, in :func:`~perspectivenet_core.geometry.box_corners` order."""
        return box_corners(self.box3d())


def boxes_intersect(a: Placed, b: Placed, gap: float = GAP) -> bool:
    """Whether the boxes of ``a`` and ``b``, grown by ``gap / 2`` each, overlap."""
    ha, hb = a.model.extents / 2, b.model.extents / 2
    if abs(a.centre[1] - b.centre[1]) >= ha[1] + hb[1] + gap:
        return False
    dx, dz = b.centre[0] - a.centre[0], b.centre[2] - a.centre[2]
    axes = []
    for o in (a, b):
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        axes.append(((c, -s), (s, c)))  # object x and z axes in L (x, z)
    for ux, uz in (axes[0][0], axes[0][1], axes[1][0], axes[1][1]):
        ra = ha[0] * abs(axes[0][0][0] * ux + axes[0][0][1] * uz) + ha[2] * abs(axes[0][1][0] * ux + axes[0][1][1] * uz)
        rb = hb[0] * abs(axes[1][0][0] * ux + axes[1][0][1] * uz) + hb[2] * abs(axes[1][1][0] * ux + axes[1][1][1] * uz)
        if abs(dx * ux + dz * uz) >= ra + rb + gap:
            return False
    return True


class Layout:
    """Objects placed so far in one room, and the tests a new placement must pass."""

    def __init__(self, room: Room, camera: Camera) -> None:
        self.room = room
        self.camera = camera
        self.objects: list[Placed] = []

    def inside_room(self, p: Placed) -> bool:
        """Footprint inside the walls and top below the ceiling."""
        if p.centre[1] - p.model.extents[1] / 2 < self.room.ceiling + GAP:
            return False
        room = self.room
        for x, _, z in p.corners():
            rx, rz = room.to_room(float(x), float(z))
            if not (room.x0 + GAP / 2 <= rx <= room.x1 - GAP / 2 and room.z0 + GAP / 2 <= rz <= room.z1 - GAP / 2):
                return False
        return True

    def in_view(self, p: Placed) -> bool:
        """All corners well in front of the camera and the centre near or inside the image."""
        cam = self.camera
        uv, z = cam.project(np.vstack([p.centre[None], p.corners()]))
        if z[1:].min() < MIN_CORNER_DEPTH:
            return False
        span = uv[1:].max(0) - uv[1:].min(0)
        if span[0] > MAX_IMAGE_SPAN * cam.width or span[1] > MAX_IMAGE_SPAN * cam.height:
            return False
        mu, mv = VIEW_MARGIN * span
        u, v = uv[0]
        return -mu <= u <= cam.width - 1 + mu and -mv <= v <= cam.height - 1 + mv

    def free(self, p: Placed, ignore: int = -1) -> bool:
        """No intersection with any placed object other than ``ignore`` (the new object's support)."""
        return not any(boxes_intersect(p, o) for i, o in enumerate(self.objects) if i != ignore)

    def try_add(self, p: Placed, *, need_view: bool = True) -> int:
        """Add ``p`` if it fits (room, view, free space); its index, or −1."""
        if not self.inside_room(p) or (need_view and not self.in_view(p)) or not self.free(p, p.parent):
            return -1
        self.objects.append(p)
        return len(self.objects) - 1

    # --- candidate poses -------------------------------------------------------------
    def on_floor(self, model: ObjectModel, x: float, z: float, yaw: float, parent: int = -1) -> Placed:
        """``model`` standing on the floor with its centre above L's (x, z)."""
        y = self.room.floor - model.extents[1] / 2
        return Placed(model, np.array([x, y, z]), yaw, parent)

    def against_wall(self, model: ObjectModel, wall: int, along: float, bottom: float | None = None) -> Placed:
        """``model`` with its back against ``wall`` at room coordinate ``along`` on that wall.

        ``bottom`` is its height above the floor (None: on the floor).
        """
        room, half = self.room, model.extents[2] / 2 + GAP
        rx, rz = {
            WALL_LEFT: (room.x0 + half, along), WALL_RIGHT: (room.x1 - half, along),
            WALL_BACK: (along, room.z0 + half), WALL_FRONT: (along, room.z1 - half),
        }[wall]
        x, z = room.from_room(rx, rz)
        h = 0.0 if bottom is None else bottom
        y = room.floor - h - model.extents[1] / 2
        return Placed(model, np.array([x, y, z]), room.yaw + WALL_BACK_YAW[wall])

    def wall_point_in_view(self, rng: np.random.Generator) -> tuple[int, float]:
        """A wall and a room coordinate along it, seen in a random horizontal direction of the view."""
        cam = self.camera
        half_fov = math.atan2(cam.width / 2, cam.K[0, 0])
        a = rng.uniform(-half_fov, half_fov)
        dx, dz = self.room.to_room(math.sin(a), math.cos(a))
        room = self.room
        best = (math.inf, WALL_FRONT, 0.0)
        for wall, (t_num, d, other) in enumerate([(room.x0, dx, dz), (room.x1, dx, dz), (room.z0, dz, dx),
                                                  (room.z1, dz, dx)]):
            if abs(d) > 1e-9 and t_num / d > 0 and t_num / d < best[0]:
                best = (t_num / d, wall, other * t_num / d)
        return best[1], best[2]

    def on_top(self, model: ObjectModel, parent: int, u: float, w: float, rel_yaw: float) -> Placed | None:
        """``model`` on the parent's first support surface, at relative position (u, w) in [0, 1]²."""
        sup = self.objects[parent]
        if not sup.model.supports:
            return None
        x0, x1, z0, z1, ys = sup.model.supports[0]
        c, s = abs(math.cos(rel_yaw)), abs(math.sin(rel_yaw))
        hx = c * model.extents[0] / 2 + s * model.extents[2] / 2
        hz = s * model.extents[0] / 2 + c * model.extents[2] / 2
        if x1 - x0 < 2 * hx or z1 - z0 < 2 * hz:
            return None
        qx = x0 + hx + u * (x1 - x0 - 2 * hx)
        qz = z0 + hz + w * (z1 - z0 - 2 * hz)
        q = np.array([qx, ys - model.extents[1] / 2, qz])
        return Placed(model, sup.to_level(q), sup.yaw + rel_yaw, parent)
