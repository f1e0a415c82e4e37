"""Ray casting of the room and the object parts: depth, part ids, instance mask, RGB.

Convention: rays start at the camera centre (origin of L) with directions
``d = R_clᵀ K⁻¹ (u, v, 1)`` per pixel centre, so a hit at ray parameter t has
depth t along C's z. Each part is intersected with the slab test, restricted to
the screen rectangle of its projected corners; a z-buffer keeps the nearest hit.
A curved part (parts.SHAPES) is the box ∩ its quadric: where the ray meets the box,
the quadric is solved in the part frame scaled by the half sizes (so the solid is a
unit cylinder, a sphere of radius r or a cone of radii ≤ 1) from the box entry point
on, which keeps the quadratic well conditioned in float32 even for thin parts; the
hit interval is the box's ∩ the quadric's. The room (an axis-aligned box in room
coordinates) is what every ray hits last.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...geometry import box_corners
from .camera import Camera
from .parts import BOX, CONE, CYLINDER, CYLINDER_X, CYLINDER_Z, ROUNDED
from .placement import Placed, Room

#: Parts with a corner closer to the image plane than this (metres) are cast over the whole image.
NEAR = 0.05


@dataclass
class PartTable:
    """All parts of a scene in L, flattened: one row per part."""

    centre: np.ndarray  # (P, 3) float64
    half: np.ndarray  # (P, 3) float64 half sizes
    yaw: np.ndarray  # (P,) float64
    owner: np.ndarray  # (P,) int64 index into the placed objects
    material: np.ndarray  # (P,) int32
    colour: np.ndarray  # (P, 3) float32
    phase: np.ndarray  # (P,) float32
    shape: np.ndarray  # (P,) int8 (parts.SHAPES)
    param: np.ndarray  # (P,) float32 shape parameter

    @staticmethod
    def from_objects(objects: list[Placed]) -> "PartTable":
        cs, hs, ys, ow, ms, cols, ph, sh, pa = [], [], [], [], [], [], [], [], []
        for i, o in enumerate(objects):
            parts = o.model.parts
            cs.append(o.to_level(parts[:, :3]))
            hs.append(parts[:, 3:] / 2)
            ys.append(np.full(len(parts), o.yaw))
            ow.append(np.full(len(parts), i))
            ms.append(o.model.materials)
            cols.append(o.model.colours)
            ph.append(o.model.phases)
            sh.append(o.model.shapes)
            pa.append(o.model.params)
        cat = np.concatenate
        return PartTable(cat(cs), cat(hs), cat(ys), cat(ow), cat(ms), cat(cols), cat(ph), cat(sh), cat(pa))


@dataclass
class RoomLook:
    """Surface colours and materials of a room: walls (left, right, back, front), floor, ceiling."""

    colours: np.ndarray  # (6, 3) float32
    materials: tuple[int, ...]  # 6 material ids
    phase: float


@dataclass
class Raycast:
    """What each pixel sees."""

    depth: np.ndarray  # (H, W) float32, metres along C's z
    part: np.ndarray  # (H, W) int32, part index or −1 (room)
    face: np.ndarray  # (H, W) int8 room face (0..3 walls, 4 floor, 5 ceiling) where part == −1
    curved: np.ndarray  # (H, W) bool: the visible part is entered through its curved surface, not a box face
    unoccluded: np.ndarray  # (num_objects,) int64: in-image pixels of each object rendered alone


def _part_corners(t: PartTable) -> np.ndarray:
    """(P, 8, 3) corners of each part in L, in :func:`~perspectivenet_core.geometry.box_corners` order."""
    return box_corners(np.concatenate([t.centre, 2 * t.half, t.yaw[:, None]], 1))


def screen_rects(t: PartTable, cam: Camera) -> np.ndarray:
    """(P, 4) int pixel rectangles ``(u0, v0, u1, v1)`` (end-exclusive) covering each part; may be empty."""
    corners = _part_corners(t) @ cam.R.T  # in C
    z = corners[..., 2]
    p = corners @ cam.K.T
    uv = p[..., :2] / np.maximum(z, NEAR)[..., None]
    lo = np.floor(uv.min(1)).astype(np.int64) - 1
    hi = np.ceil(uv.max(1)).astype(np.int64) + 2
    behind = z.min(1) < NEAR
    lo[behind] = 0
    hi[behind] = (cam.width, cam.height)
    lo = np.clip(lo, 0, [cam.width, cam.height])
    hi = np.clip(hi, 0, [cam.width, cam.height])
    return np.concatenate([lo, hi], 1)


def cast_room(d: np.ndarray, room: Room) -> tuple[np.ndarray, np.ndarray]:
    """Exit distance of each ray from the room box, and the face it leaves through.

    The camera is inside (``x0 < 0 < x1`` etc.), so of the two planes of a slab the
    exit is the one with the positive ray parameter: ``max(lo / d, hi / d)``.
    """
    c, s = np.float32(math.cos(room.yaw)), np.float32(math.sin(room.yaw))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_x = np.float32(1.0) / (c * d[0] - s * d[2])
        inv_y = np.float32(1.0) / d[1]
        inv_z = np.float32(1.0) / (s * d[0] + c * d[2])
    tx = np.maximum(np.float32(room.x0) * inv_x, np.float32(room.x1) * inv_x)
    ty = np.maximum(np.float32(room.ceiling) * inv_y, np.float32(room.floor) * inv_y)
    tz = np.maximum(np.float32(room.z0) * inv_z, np.float32(room.z1) * inv_z)
    face = (inv_x > 0).astype(np.int8)
    sel = ty < tx
    face[sel] = np.where(inv_y[sel] > 0, 4, 5)
    t = np.minimum(tx, ty)
    sel = tz < t
    face[sel] = np.where(inv_z[sel] > 0, 3, 2)
    return np.minimum(t, tz), face


def rounded_radius(param: float) -> float:
    """Radius (in half-size units) of a ROUNDED part's ellipsoid: √3 (the box) … 1 (inscribed)."""
    return math.sqrt(3.0) - param * (math.sqrt(3.0) - 1.0)


def cone_radii(param: float) -> tuple[float, float]:
    """A CONE's section radius ``α + β·y`` (half-size units, y = +1 the bottom, −1 the top): (α, β)."""
    bottom = 1.0 / max(1.0, param)
    top = param * bottom
    return (bottom + top) / 2, (bottom - top) / 2


def quadric_interval(shape: int, param: float, p: tuple, d: tuple, length: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameters ``(s_in, s_out)`` of ``p + s·d`` inside the shape's quadric, clipped to ``[0, length]``.

    ``p`` and ``d`` are tuples of three (N,) float32 arrays in the part frame scaled by the half
    sizes, ``p`` on the box surface (the box entry) and ``length`` the ray's length inside the
    box; a miss has ``s_in > s_out``. The solid is ``f(s) = A s² + 2B s + C ≤ 0``; where
    ``A < 0`` (a ray steeper than a cone's side) it is the outside of the roots, of which only
    the part inside the box counts (a convex solid ∩ a segment is one interval).
    """
    f32 = np.float32
    (px, py, pz), (dx, dy, dz) = p, d
    if shape == CYLINDER:
        A, B, C = dx * dx + dz * dz, px * dx + pz * dz, px * px + pz * pz - f32(1.0)
    elif shape == CYLINDER_X:
        A, B, C = dy * dy + dz * dz, py * dy + pz * dz, py * py + pz * pz - f32(1.0)
    elif shape == CYLINDER_Z:
        A, B, C = dx * dx + dy * dy, px * dx + py * dy, px * px + py * py - f32(1.0)
    elif shape == ROUNDED:
        r2 = f32(rounded_radius(param) ** 2)
        A, B, C = dx * dx + dy * dy + dz * dz, px * dx + py * dy + pz * dz, px * px + py * py + pz * pz - r2
    elif shape == CONE:
        al, be = cone_radii(param)
        rad = f32(al) + f32(be) * py
        bdy = f32(be) * dy
        A = dx * dx + dz * dz - bdy * bdy
        B = px * dx + pz * dz - rad * bdy
        C = px * px + pz * pz - rad * rad
    else:
        raise ValueError(f"no quadric for part shape {shape!r}")
    zero = np.zeros_like(length)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = B * B - A * C
        root = np.sqrt(np.maximum(disc, f32(0.0)))
        # Roots without cancellation: q = −(B + sign(B)·√disc), s = q / A and C / q.
        q = -(B + np.copysign(root, B))
        s1, s2 = q / A, C / q
    lo, hi = np.minimum(s1, s2), np.maximum(s1, s2)
    convex, real, start_inside = A > 0, disc >= 0, C <= 0
    # A > 0: inside between the roots. Otherwise inside outside them (everywhere if no real root):
    # from the start to the first root when the box entry is inside, else from the second on.
    s_in = np.where(convex, np.maximum(lo, zero), np.where(start_inside, zero, hi))
    s_out = np.where(convex | (start_inside & real & (lo >= 0)), np.minimum(np.where(convex, hi, lo), length),
                     length)
    miss = (convex & ~real) | np.isnan(s_in)
    s_in = np.where(miss, length + f32(1.0), s_in)
    return s_in, s_out


def cast(cam: Camera, room: Room, table: PartTable, num_objects: int, d: np.ndarray) -> Raycast:
    """Z-buffered ray cast of all parts in front of the room; counts each object's unoccluded pixels."""
    depth, face = cast_room(d, room)
    part = np.full(depth.shape, -1, dtype=np.int32)
    curved = np.zeros(depth.shape, dtype=bool)
    rects = screen_rects(table, cam)
    cos, sin = np.cos(table.yaw), np.sin(table.yaw)
    # Per-object union rectangle, to accumulate the object's unoccluded coverage.
    orect = np.zeros((num_objects, 4), dtype=np.int64)
    orect[:, :2] = (cam.width, cam.height)
    for k in range(len(rects)):
        o = table.owner[k]
        orect[o, :2] = np.minimum(orect[o, :2], rects[k, :2])
        orect[o, 2:] = np.maximum(orect[o, 2:], rects[k, 2:])
    cover = [np.zeros((max(r[3] - r[1], 0), max(r[2] - r[0], 0)), dtype=bool) for r in orect]
    for k, (u0, v0, u1, v1) in enumerate(rects):
        if u1 <= u0 or v1 <= v0:
            continue
        c, s = np.float32(cos[k]), np.float32(sin[k])
        dx, dy, dz = d[0, v0:v1, u0:u1], d[1, v0:v1, u0:u1], d[2, v0:v1, u0:u1]
        cx, cy, cz = table.centre[k]
        o_loc = (-(cos[k] * cx - sin[k] * cz), -cy, -(sin[k] * cx + cos[k] * cz))
        dirs = (c * dx - s * dz, dy, s * dx + c * dz)
        tn = tf = None
        with np.errstate(divide="ignore", invalid="ignore"):
            for a in range(3):
                inv = np.float32(1.0) / dirs[a]
                t1 = (np.float32(-table.half[k, a] - o_loc[a])) * inv
                t2 = (np.float32(table.half[k, a] - o_loc[a])) * inv
                lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
                tn = lo if tn is None else np.maximum(tn, lo)
                tf = hi if tf is None else np.minimum(tf, hi)
        hit = (tn <= tf) & (tn > 0)
        if not hit.any():
            continue
        entered_curved = None
        if table.shape[k] != BOX:
            idx = np.flatnonzero(hit)
            inv_h = [np.float32(1.0 / max(table.half[k, a], 1e-6)) for a in range(3)]
            t0 = tn.ravel()[idx]
            dl = tuple(dirs[a].ravel()[idx] * inv_h[a] for a in range(3))
            pl = tuple((np.float32(o_loc[a]) + t0 * dirs[a].ravel()[idx]) * inv_h[a] for a in range(3))
            s_in, s_out = quadric_interval(int(table.shape[k]), float(table.param[k]), pl, dl,
                                           tf.ravel()[idx] - t0)
            inside = s_in <= s_out
            hit.ravel()[idx] = inside
            tn.ravel()[idx] = t0 + s_in
            entered_curved = np.zeros(hit.shape, dtype=bool)
            entered_curved.ravel()[idx] = inside & (s_in > 0)
            if not inside.any():
                continue
        o = table.owner[k]
        ou0, ov0 = orect[o, 0], orect[o, 1]
        cover[o][v0 - ov0:v1 - ov0, u0 - ou0:u1 - ou0] |= hit
        zb = depth[v0:v1, u0:u1]
        closer = hit & (tn < zb)
        zb[closer] = tn[closer]
        part[v0:v1, u0:u1][closer] = k
        curved[v0:v1, u0:u1][closer] = False if entered_curved is None else entered_curved[closer]
    unoccluded = np.array([int(cv.sum()) for cv in cover], dtype=np.int64)
    return Raycast(depth, part, face, curved, unoccluded)
