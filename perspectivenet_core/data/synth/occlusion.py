"""Cheap occlusion: contact shadows under objects, dark room edges and corners, objects against walls.

Convention: every term is a factor in (0, 1] per pixel (flat, over the H·W pixels of
:class:`~.render.Raycast`) multiplying the light; terms multiply. Distances in metres,
hit points ``p`` (3, N) in L. No rays are traced: each term is a closed-form function
of the distance from the hit point to a plane or to an object's hull.
"""
from __future__ import annotations

import math

import numpy as np

from .placement import Placed, Room
from .render import Raycast

#: Width (metres) of the soft contact shadow around floor objects, and its darkest factor.
SHADOW_WIDTH, SHADOW_DARK = 0.25, 0.55
#: Room edges (floor–wall, wall–wall, ceiling–wall): darkest factor at the edge and its fall-off (metres).
EDGE_DARK, EDGE_WIDTH = 0.28, 0.22
#: Objects standing against a wall darken it: width of the soft shadow, darkest factor, and how close
#: (metres) the hull must come to the wall to count.
WALL_SHADOW_WIDTH, WALL_SHADOW_DARK, WALL_TOUCH = 0.12, 0.65, 0.12


def occlusion_factor(ray: Raycast, p: np.ndarray, objects: list[Placed], room: Room) -> np.ndarray:
    """(N,) product of all terms: floor contact shadows, room edges, walls behind objects."""
    out = room_edges(ray, p, room)
    out *= contact_shadows(ray, p, objects, room)
    out *= wall_shadows(ray, p, objects, room)
    return out


def _room_coords(p: np.ndarray, room: Room) -> tuple[np.ndarray, np.ndarray]:
    """Room-frame x and z of the points ``p`` (3, N)."""
    c, s = np.float32(math.cos(room.yaw)), np.float32(math.sin(room.yaw))
    return c * p[0] - s * p[2], s * p[0] + c * p[2]


def room_edges(ray: Raycast, p: np.ndarray, room: Room) -> np.ndarray:
    """(N,) darkening near the room's concave edges and corners, on the room and on objects.

    Per axis of the room the distance to the nearer of its two planes; a room pixel lies on
    one plane (its smallest distance, whose term is dropped) and is darkened by the other two, an object
    pixel by all three: ``Π (1 − EDGE_DARK · exp(−d / EDGE_WIDTH))``.
    """
    f32 = np.float32
    rx, rz = _room_coords(p, room)
    dist = np.stack([np.minimum(rx - f32(room.x0), f32(room.x1) - rx),
                     np.minimum(p[1] - f32(room.ceiling), f32(room.floor) - p[1]),
                     np.minimum(rz - f32(room.z0), f32(room.z1) - rz)])
    term = f32(1.0) - f32(EDGE_DARK) * np.exp(-np.maximum(dist, f32(0.0)) / f32(EDGE_WIDTH))
    prod = term[0] * term[1] * term[2]
    # A room pixel lies on its nearest plane: drop that plane's term, the smallest (the term grows with d).
    on_room = ray.part.ravel() < 0
    return np.where(on_room, prod / np.minimum(np.minimum(term[0], term[1]), term[2]), prod)


def contact_shadows(ray: Raycast, p: np.ndarray, objects: list[Placed], room: Room) -> np.ndarray:
    """(N,) factor ≤ 1 darkening the floor under and around objects standing on it."""
    H, W = ray.depth.shape
    out = np.ones(H * W, dtype=np.float32)
    floor = (ray.part.ravel() < 0) & (ray.face.ravel() == 4)
    idx = np.flatnonzero(floor)
    if not len(idx):
        return out
    fpx, fpz = p[0, idx], p[2, idx]
    for o in objects:
        bottom = o.centre[1] + o.model.extents[1] / 2
        if abs(bottom - room.floor) > 0.02:
            continue
        a, b = o.model.extents[0] / 2, o.model.extents[2] / 2
        rel_x, rel_z = fpx - o.centre[0], fpz - o.centre[2]
        near = (np.abs(rel_x) < a + b + SHADOW_WIDTH) & (np.abs(rel_z) < a + b + SHADOW_WIDTH)
        if not near.any():
            continue
        sel = np.flatnonzero(near)
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        lx = c * rel_x[sel] - s * rel_z[sel]
        lz = s * rel_x[sel] + c * rel_z[sel]
        dist = np.maximum(np.abs(lx) - a, np.abs(lz) - b)
        f = SHADOW_DARK + (1 - SHADOW_DARK) * np.clip(dist / SHADOW_WIDTH, 0.0, 1.0)
        out[idx[sel]] = np.minimum(out[idx[sel]], f)
    return out


def wall_shadows(ray: Raycast, p: np.ndarray, objects: list[Placed], room: Room) -> np.ndarray:
    """(N,) darkening of the walls around and behind annotated objects whose hull touches a wall.

    The factor falls with the Chebyshev distance of the wall point to the object's hull
    (in the object frame), from ``WALL_SHADOW_DARK`` at the hull to 1 at ``WALL_SHADOW_WIDTH``.
    """
    out = np.ones(p.shape[1], dtype=np.float32)
    wall = (ray.part.ravel() < 0) & (ray.face.ravel() < 4)
    idx = np.flatnonzero(wall)
    if not len(idx):
        return out
    wp = p[:, idx]
    for o in objects:
        if not o.annotate:
            continue
        ex, ez = o.model.extents[0] / 2, o.model.extents[2] / 2
        c, s = math.cos(o.yaw - room.yaw), math.sin(o.yaw - room.yaw)
        reach_x, reach_z = abs(c) * ex + abs(s) * ez, abs(s) * ex + abs(c) * ez  # the hull's half extents in room axes
        ox, oz = room.to_room(float(o.centre[0]), float(o.centre[2]))
        cx, cz = np.array([ox - reach_x, ox + reach_x]), np.array([oz - reach_z, oz + reach_z])
        gap = min(cx.min() - room.x0, room.x1 - cx.max(), cz.min() - room.z0, room.z1 - cz.max())
        if gap > WALL_TOUCH:
            continue
        half = o.model.extents / 2 + WALL_SHADOW_WIDTH
        rel = wp - o.centre[:, None].astype(np.float32)
        near = (np.abs(rel[1]) < half[1]) & (np.abs(rel[0]) < half[0] + half[2]) & (np.abs(rel[2]) < half[0] + half[2])
        if not near.any():
            continue
        sel = np.flatnonzero(near)
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        lx = c * rel[0, sel] - s * rel[2, sel]
        lz = s * rel[0, sel] + c * rel[2, sel]
        a, b, d = o.model.extents / 2
        dist = np.maximum(np.maximum(np.abs(lx) - a, np.abs(rel[1, sel]) - b), np.abs(lz) - d)
        f = WALL_SHADOW_DARK + (1 - WALL_SHADOW_DARK) * np.clip(dist / WALL_SHADOW_WIDTH, 0.0, 1.0)
        out[idx[sel]] = np.minimum(out[idx[sel]], f)
    return out
