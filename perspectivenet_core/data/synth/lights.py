"""The lights of a scene: sky light from a window or above, point lamps, colour temperatures.

Convention: directions and positions in L (y down); a light direction points from the
surface towards the light. Colours are linear RGB with unit luminance (Rec. 709
weights), so a light's strength is its scalar ``power`` and its colour only tints.
Colour temperatures in Kelvin: warm bulbs 2700–3300 K, white LEDs 4000–5000 K,
daylight 5500–8000 K (overcast sky the bluest).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .placement import Placed, Room

#: The ceiling light hangs this far below the ceiling and at least this far from the walls (metres).
LAMP_BELOW_CEILING, LAMP_WALL_MARGIN = 0.08, 0.4
#: Luminance weights of linear RGB (Rec. 709).
LUMA = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
#: Probability of a daytime scene with a window in view / without one.
DAY_PROB_WINDOW, DAY_PROB = 0.75, 0.45
#: Probability that the sun shines straight through a window of a daytime scene (a bright patch).
SUN_PATCH_PROB = 0.5
#: Probability that a lamp (the object) is switched on, by day and by night.
LAMP_ON_PROB = (0.35, 0.9)


def kelvin_rgb(kelvin: float) -> np.ndarray:
    """Linear RGB (3,) float32 of a black body at ``kelvin``, with unit luminance.

    Convention: Tanner Helland's fit of the CIE black-body colours (display-encoded, 1000–40000 K),
    squared to linear light (the renderer's gamma 2), divided by its luminance.

    >>> [round(float(c), 2) for c in kelvin_rgb(6600.0)]
    [1.0, 1.0, 1.0]
    """
    t = float(np.clip(kelvin, 1000.0, 40000.0)) / 100.0
    r = 1.0 if t <= 66 else 1.292936186 * (t - 60) ** -0.1332047592
    g = 0.390081579 * math.log(t) - 0.631841444 if t <= 66 else 1.129890861 * (t - 60) ** -0.0755148492
    b = 1.0 if t >= 66 else (0.0 if t <= 19 else 0.543206789 * math.log(t - 10) - 1.196254089)
    rgb = np.clip(np.array([r, g, b], dtype=np.float32), 0.0, 1.0) ** 2
    return (rgb / float(LUMA @ rgb)).astype(np.float32)


@dataclass
class WindowPatch:
    """The sun shining through a window: the window's rectangle in L, where the patch comes from."""

    centre: np.ndarray  # (3,) window centre in L
    right: np.ndarray  # (3,) unit, along the window's width
    up: np.ndarray  # (3,) unit, along its height
    normal: np.ndarray  # (3,) unit, out of the room
    half: tuple[float, float]  # half width, half height (metres)
    power: float


@dataclass
class Lights:
    """Ambient sky light, a directional light (daylight or a fill), point lamps, a sun patch."""

    ambient: float
    ambient_colour: np.ndarray  # (3,)
    sun_dir: np.ndarray  # (3,) unit, towards the light
    sun: float
    sun_colour: np.ndarray  # (3,)
    lamp_pos: np.ndarray  # (M, 3) point lamps, the ceiling light first
    lamp_power: np.ndarray  # (M,)
    lamp_colour: np.ndarray  # (M, 3)
    patch: WindowPatch | None = None

    @staticmethod
    def sample(rng: np.random.Generator, room: Room, objects: list[Placed]) -> "Lights":
        """Day or evening light for ``room`` and the lamps, windows among ``objects``."""
        windows = [o for o in objects if o.model.category == "window"]
        day = rng.random() < (DAY_PROB_WINDOW if windows else DAY_PROB)
        dim = rng.uniform(0.45, 1.0) if rng.random() < 0.3 else 1.0
        if day:
            sky = kelvin_rgb(rng.uniform(5500.0, 8500.0))
            ambient, sun = rng.uniform(0.3, 0.45), rng.uniform(0.45, 0.8)
        else:
            sky = kelvin_rgb(rng.uniform(3000.0, 4500.0))
            ambient, sun = rng.uniform(0.2, 0.32), rng.uniform(0.1, 0.3)
        el = rng.uniform(0.35, 1.0)
        patch = None
        if day and windows:
            w = windows[int(rng.integers(len(windows)))]
            out = w.to_level(np.array([0.0, 0.0, 1.0])) - w.centre  # the window's back faces outside
            az = math.atan2(out[0], out[2]) + rng.uniform(-0.7, 0.7)
            sun_dir = _direction(az, el)
            if rng.random() < SUN_PATCH_PROB:
                right = w.to_level(np.array([1.0, 0.0, 0.0])) - w.centre
                patch = WindowPatch(
                    centre=w.centre.astype(np.float32), right=right.astype(np.float32),
                    up=np.array([0.0, -1.0, 0.0], np.float32), normal=out.astype(np.float32),
                    half=(float(w.model.extents[0] / 2 - 0.05), float(w.model.extents[1] / 2 - 0.05)),
                    power=float(rng.uniform(0.8, 1.6)))
        else:
            sun_dir = _direction(rng.uniform(-math.pi, math.pi), el)
        pos, power, colour = [_ceiling_lamp(rng, room)], [rng.uniform(0.2, 0.5) if day else rng.uniform(0.5, 0.9)], []
        colour.append(kelvin_rgb(rng.uniform(2700.0, 3300.0) if rng.random() < 0.6 else rng.uniform(4000.0, 5000.0)))
        for o in objects:
            if o.model.category == "lamp" and rng.random() < LAMP_ON_PROB[0 if day else 1]:
                top = o.centre[1] - o.model.extents[1] / 2
                pos.append(np.array([o.centre[0], top + 0.25 * o.model.extents[1], o.centre[2]]))
                power.append(rng.uniform(0.15, 0.35))
                colour.append(kelvin_rgb(rng.uniform(2600.0, 3200.0)))
        return Lights(float(ambient * dim), sky, sun_dir, float(sun * dim), sky,
                      np.asarray(pos, np.float32), np.asarray(power, np.float32) * np.float32(dim),
                      np.asarray(colour, np.float32), patch)


def white_balance(lights: Lights, rng: np.random.Generator, correction: tuple[float, float], error: float
                  ) -> np.ndarray:
    """Camera white-balance gains (3,): undo ``correction`` (a share drawn from the range) of the lights' colour.

    The lights' colour is the power-weighted mean of their colours (ambient, directional, lamps at
    their power); the gains divide by it to that power, with a per-channel error, normalised to
    unit luminance so the exposure is untouched.
    """
    cols = np.vstack([lights.ambient_colour, lights.sun_colour, lights.lamp_colour])
    weights = np.concatenate([[lights.ambient, lights.sun], lights.lamp_power]).astype(np.float32)
    mean = (weights[:, None] * cols).sum(0) / max(float(weights.sum()), 1e-6)
    gains = mean ** -np.float32(rng.uniform(*correction)) * (1.0 + rng.normal(0.0, error, 3)).astype(np.float32)
    return (gains / float(LUMA @ (gains * mean)) * float(LUMA @ mean)).astype(np.float32)


def _direction(azimuth: float, elevation: float) -> np.ndarray:
    """Unit vector (3,) at ``azimuth`` (radians from L's z towards x) and ``elevation`` above the horizon."""
    return np.array([math.cos(elevation) * math.sin(azimuth), -math.sin(elevation),
                     math.cos(elevation) * math.cos(azimuth)], dtype=np.float32)


def _ceiling_lamp(rng: np.random.Generator, room: Room) -> np.ndarray:
    """Position (3,) of the ceiling light: somewhere in front of the camera, away from the walls."""
    rx, rz = room.to_room(rng.uniform(-1.5, 1.5), rng.uniform(1.0, 4.0))
    m = LAMP_WALL_MARGIN
    x, z = room.from_room(float(np.clip(rx, room.x0 + m, room.x1 - m)), float(np.clip(rz, room.z0 + m, room.z1 - m)))
    return np.array([x, room.ceiling + LAMP_BELOW_CEILING, z], dtype=np.float32)
