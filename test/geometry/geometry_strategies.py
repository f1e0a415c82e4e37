"""Hypothesis strategies and helpers shared by the geometry tests: random cameras and boxes.

Cameras: a 640×480 pinhole with random focal lengths, principal point and pitch/roll.
Boxes: gravity-aligned boxes in the level frame L, a few metres in front of the camera.
Everything is float64 numpy; tests convert to torch where they need to.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, settings
from hypothesis import strategies as st

from perspectivenet_core import geometry as G

WIDTH, HEIGHT = 640, 480
#: Settings every property test uses: fast (whole directory well under 30 s), no deadline.
FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


pitches = floats(-0.6, 0.6)
rolls = floats(-0.5, 0.5)
yaws = floats(-math.pi, math.pi)


@st.composite
def intrinsics(draw) -> np.ndarray:
    """A plausible K for a 640×480 image (skew 0 or small)."""
    fx = draw(floats(200.0, 1200.0))
    fy = fx * draw(floats(0.9, 1.1))
    cx, cy = draw(floats(250.0, 390.0)), draw(floats(180.0, 300.0))
    skew = draw(st.sampled_from([0.0, 0.0, draw(floats(-2.0, 2.0))]))
    return np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


@st.composite
def boxes(draw, n: int | None = None) -> np.ndarray:
    """(N, 7) boxes in L: centres 2–12 m ahead, sizes 0.2–2 m, any yaw."""
    n = draw(st.integers(1, 4)) if n is None else n
    rows = []
    for _ in range(n):
        c = [draw(floats(-2.5, 2.5)), draw(floats(-1.0, 1.5)), draw(floats(2.0, 12.0))]
        d = [draw(floats(0.2, 2.0)) for _ in range(3)]
        rows.append(c + d + [draw(yaws)])
    return np.array(rows)


@st.composite
def scenes(draw, n: int | None = None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(boxes (N, 7), K, pitch, roll) with every box point at least 0.5 m in front of the camera."""
    b, K, pitch, roll = draw(boxes(n)), draw(intrinsics()), draw(pitches), draw(rolls)
    depth = G.level_to_camera(G.box_points(b), np.array(pitch), np.array(roll))[..., 2]
    assume(depth.min() > 0.5)
    return b, K, pitch, roll


def R_y_by_hand(yaw: float) -> np.ndarray:
    """docs/design.md's object rotation, written out."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def angle_diff(a, b) -> np.ndarray:
    """Signed difference a − b modulo 2π, in [−π, π)."""
    return (np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi
