"""Camera sampling: real depth-camera intrinsics, SUN RGB-D-like height, pitch and roll.

Convention: the camera centre is the origin of both C and L (docs/design.md); the floor
is the plane ``y = height`` in L (y points down). Pitch > 0 looks down.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...geometry import R_cl, scale_intrinsics
from .config import SynthConfig


@dataclass(frozen=True)
class Sensor:
    """Intrinsics of one real RGB-D sensor at its native resolution."""

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


#: Sensors of SUN RGB-D (and NYU v2) with their published colour-camera intrinsics.
SENSORS: tuple[Sensor, ...] = (
    Sensor("kinect_v1", 640, 480, 518.857, 519.470, 325.582, 253.736),  # NYU Depth v2
    Sensor("kinect_v2", 730, 530, 529.5, 529.5, 365.0, 265.0),  # SUN RGB-D kv2 (data/sunrgbd_samples)
    Sensor("xtion", 640, 480, 570.342, 570.342, 320.0, 240.0),  # SUN RGB-D xtion (B3DO / SUN3D)
    Sensor("realsense", 681, 531, 691.584, 691.584, 362.777, 264.750),  # SUN RGB-D realsense
)
#: Sampling weights of the sensors (SUN RGB-D has most kv2 and kv1 frames).
SENSOR_WEIGHTS: tuple[float, ...] = (0.35, 0.35, 0.2, 0.1)


@dataclass(frozen=True)
class Camera:
    """A sampled camera: intrinsics at the output size and its pose above the floor."""

    sensor: str
    width: int
    height: int
    K: np.ndarray  # (3, 3) float64 at (width, height)
    pitch: float  # radians
    roll: float  # radians
    elevation: float  # camera height above the floor, metres
    R: np.ndarray  # (3, 3) R_cl(pitch, roll): p_C = R · p_L

    def ray_directions(self) -> np.ndarray:
        """Per-pixel ray directions in L, scaled so that depth along C's z is the ray parameter.

        Returns:
            np.ndarray[3, H, W] float32: ``d_L = R_clᵀ K⁻¹ (u, v, 1)``; a point at ray
            parameter t is ``t·d_L`` and has depth t.
        """
        Kinv = np.linalg.inv(self.K)
        M = (self.R.T @ Kinv).astype(np.float32)  # (3, 3): pixel (u, v, 1) → d_L
        u = np.arange(self.width, dtype=np.float32)
        v = np.arange(self.height, dtype=np.float32)
        d = M[:, 0, None, None] * u[None, None, :] + M[:, 1, None, None] * v[None, :, None] + M[:, 2, None, None]
        return np.ascontiguousarray(d, dtype=np.float32)

    def to_camera(self, points_l: np.ndarray) -> np.ndarray:
        """Points (..., 3) in L → C."""
        return points_l @ self.R.T

    def project(self, points_l: np.ndarray) -> np.ndarray:
        """Points (..., 3) in L → (pixels (..., 2), depth (...)). Depth may be ≤ 0."""
        p = self.to_camera(points_l) @ self.K.T
        z = p[..., 2]
        return p[..., :2] / np.where(np.abs(z) < 1e-9, 1e-9, z)[..., None], z


def sample_camera(rng: np.random.Generator, config: SynthConfig) -> Camera:
    """Draw a sensor, height, pitch and roll; rescale K to ``config.size`` if given."""
    sensor = SENSORS[int(rng.choice(len(SENSORS), p=np.asarray(SENSOR_WEIGHTS)))]
    K = np.array([[sensor.fx, 0.0, sensor.cx], [0.0, sensor.fy, sensor.cy], [0.0, 0.0, 1.0]])
    width, height = sensor.width, sensor.height
    if config.size is not None:
        width, height = int(config.size[0]), int(config.size[1])
        K = scale_intrinsics(K, np.float64(width / sensor.width), np.float64(height / sensor.height))
    lo, hi = config.pitch_range_deg
    pitch = float(np.clip(rng.normal(config.pitch_mean_deg, config.pitch_std_deg), lo, hi))
    roll = float(np.clip(rng.normal(0.0, config.roll_std_deg), -config.roll_max_deg, config.roll_max_deg))
    elevation = float(rng.uniform(*config.camera_height))
    pitch, roll = float(np.deg2rad(pitch)), float(np.deg2rad(roll))
    R = np.asarray(R_cl(np.array(pitch), np.array(roll)), dtype=np.float64)
    return Camera(sensor.name, width, height, np.asarray(K, dtype=np.float64), pitch, roll, elevation, R)
