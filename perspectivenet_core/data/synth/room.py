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
ROOM_YAW_DEG = 40.0


def sample_room(rng: np.random.Generator, camera: Camera) -> Room:
    """A room that contains the camera, which stands near the back wall looking in."""
    W, D = rng.uniform(*ROOM_WIDTH), rng.uniform(*ROOM_DEPTH)
    height = max(rng.uniform(*ROOM_HEIGHT), camera.elevation + 0.5)
    xc = rng.uniform(0.25, 0.75) * W
    zc = rng.uniform(0.3, min(1.5, D - 2.5))
    yaw = math.radians(rng.uniform(-ROOM_YAW_DEG, ROOM_YAW_DEG))
    return Room(yaw=yaw, x0=-xc, x1=W - xc, z0=-zc, z1=D - zc, floor=camera.elevation,
                ceiling=camera.elevation - height)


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
