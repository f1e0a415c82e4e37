"""The room around the camera: size, orientation, camera position inside it, surfaces."""
from __future__ import annotations

import math

import numpy as np

from . import palettes as P
from .camera import Camera
from .placement import Room
from .render import RoomLook

#: Room width / depth / height ranges (metres) and the room's yaw range (degrees) w.r.t. the view.
ROOM_WIDTH, ROOM_DEPTH, ROOM_HEIGHT = (3.0, 7.0), (3.5, 8.0), (2.4, 3.2)
ROOM_YAW_DEG = 35.0
#: Free floor the view must have: straight ahead, and along the image's left and right borders (metres).
MIN_FREE_AHEAD, MIN_FREE_SIDES = 2.8, 1.3
#: Rooms drawn before accepting one that misses the free-view limits.
ROOM_TRIES = 20


def _free_distance(room: Room, angle: float) -> float:
    """Horizontal distance from the camera to the walls in direction ``angle`` (radians from L's z)."""
    dx, dz = room.to_room(math.sin(angle), math.cos(angle))
    ts = [b / d for b, d in ((room.x0, dx), (room.x1, dx), (room.z0, dz), (room.z1, dz)) if abs(d) > 1e-9 and b / d > 0]
    return min(ts)


def sample_room(rng: np.random.Generator, camera: Camera) -> Room:
    """A room that contains the camera, which stands near the back wall looking in with free view ahead."""
    half_fov = math.atan2(camera.width / 2, camera.K[0, 0])
    for _ in range(ROOM_TRIES):
        W, D = rng.uniform(*ROOM_WIDTH), rng.uniform(*ROOM_DEPTH)
        height = max(rng.uniform(*ROOM_HEIGHT), camera.elevation + 0.5)
        xc = rng.uniform(0.25, 0.75) * W
        zc = rng.uniform(0.3, min(1.5, D - 2.5))
        yaw = math.radians(rng.uniform(-ROOM_YAW_DEG, ROOM_YAW_DEG))
        room = Room(yaw=yaw, x0=-xc, x1=W - xc, z0=-zc, z1=D - zc, floor=camera.elevation,
                    ceiling=camera.elevation - height)
        if (_free_distance(room, 0.0) >= MIN_FREE_AHEAD and _free_distance(room, half_fov) >= MIN_FREE_SIDES
                and _free_distance(room, -half_fov) >= MIN_FREE_SIDES):
            break
    return room


def sample_look(rng: np.random.Generator) -> RoomLook:
    """Wall paint (sometimes one accent wall), floor covering and ceiling."""
    wall = P.pick_colour(rng, "wall", 0.04)
    walls = [wall] * 4
    if rng.random() < 0.25:
        walls[int(rng.integers(4))] = P.pick_colour(rng, "wall", 0.1)
    kind = int(rng.integers(3))
    floor_mat = (P.FLOOR_TILES, P.FLOOR_PARQUET, P.FLOOR_CARPET)[kind]
    floor_col = P.pick_colour(rng, ("floor_tiles", "floor_wood", "carpet")[kind])
    ceiling = np.array([0.93, 0.93, 0.92], dtype=np.float32)
    colours = np.stack([*walls, floor_col, ceiling]).astype(np.float32)
    return RoomLook(colours=colours, materials=(P.WALL,) * 4 + (floor_mat, P.CEILING),
                    phase=float(rng.uniform(0, 100)))
