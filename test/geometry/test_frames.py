"""Frames: R_cl written out by hand, the pitch/roll signs, and L↔C / gravity / quaternion round trips."""
import math

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from geometry_strategies import FAST, R_y_by_hand, angle_diff, floats, pitches, rolls, yaws
from perspectivenet_core import geometry as G

K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])


def test_elementary_rotations_by_hand():
    a = 0.3
    c, s = math.cos(a), math.sin(a)
    np.testing.assert_allclose(G.rot_x(np.array(a)), [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-15)
    np.testing.assert_allclose(G.rot_y(np.array(a)), R_y_by_hand(a), atol=1e-15)
    np.testing.assert_allclose(G.rot_z(np.array(a)), [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)


@FAST
@given(pitch=pitches, roll=rolls)
def test_R_cl_is_Rz_roll_times_Rx_pitch_and_its_y_column_is_gravity(pitch, roll):
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    Rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    R = G.R_cl(np.array(pitch), np.array(roll))
    np.testing.assert_allclose(R, Rz @ Rx, atol=1e-14)
    gravity_by_hand = np.array([-sr * cp, cr * cp, sp])  # docs/design.md, "Coordinate frames"
    np.testing.assert_allclose(R @ np.array([0.0, 1.0, 0.0]), gravity_by_hand, atol=1e-14)
    np.testing.assert_allclose(G.gravity_from_pitch_roll(np.array(pitch), np.array(roll)), gravity_by_hand, atol=1e-14)


def test_positive_pitch_looks_down():
    pitch = 0.3
    # A point at the camera's height far ahead in L appears ABOVE the principal point.
    ahead = G.level_to_camera(np.array([[0.0, 0.0, 10.0]]), np.array(pitch), np.array(0.0))
    u, v = G.project(ahead, K)[0]
    assert abs(u - 320.0) < 1e-9 and v < 240.0
    np.testing.assert_allclose(v, 240.0 - 500.0 * math.tan(pitch), atol=1e-9)
    # The optical axis points below the horizon: it has a component along gravity.
    axis_in_l = G.camera_to_level(np.array([[0.0, 0.0, 1.0]]), np.array(pitch), np.array(0.0))[0]
    assert axis_in_l[1] > 0 and axis_in_l[2] > 0
    # And the floor straight ahead (y = +1.5 m below the camera) comes into view below the centre.
    floor = G.level_to_camera(np.array([[0.0, 1.5, 3.0]]), np.array(pitch), np.array(0.0))
    assert G.project(floor, K)[0, 1] > 240.0


def test_positive_roll_turns_image_content_clockwise():
    # A level point to the right of the camera moves down in the image (v grows): clockwise on screen.
    p = G.level_to_camera(np.array([[1.0, 0.0, 5.0]]), np.array(0.0), np.array(0.2))
    u, v = G.project(p, K)[0]
    assert u > 320.0 and v > 240.0


@FAST
@given(pitch=pitches, roll=rolls, pts=st.lists(st.tuples(*[floats(-5, 5)] * 3), min_size=1, max_size=5))
def test_level_camera_round_trip(pitch, roll, pts):
    p_l = np.array(pts)
    p_c = G.level_to_camera(p_l, np.array(pitch), np.array(roll))
    np.testing.assert_allclose(np.linalg.norm(p_c, axis=-1), np.linalg.norm(p_l, axis=-1), atol=1e-12)
    np.testing.assert_allclose(G.camera_to_level(p_c, np.array(pitch), np.array(roll)), p_l, atol=1e-12)


@FAST
@given(pitch=floats(-1.5, 1.5), roll=floats(-3.1, 3.1), scale=floats(0.01, 100.0))
def test_gravity_round_trip_any_length(pitch, roll, scale):
    g = G.gravity_from_pitch_roll(np.array(pitch), np.array(roll))
    np.testing.assert_allclose(np.linalg.norm(g), 1.0, atol=1e-14)
    p, r = G.pitch_roll_from_gravity(scale * g)
    np.testing.assert_allclose(p, pitch, atol=1e-9)
    np.testing.assert_allclose(angle_diff(r, roll), 0.0, atol=1e-9)


def test_accelerometer_reading_gives_pitch_roll():
    pitch, roll = 0.2, -0.1
    accel = -9.81 * G.gravity_from_pitch_roll(np.array(pitch), np.array(roll))  # an IMU at rest
    p, r = G.pitch_roll_from_gravity(-accel)
    np.testing.assert_allclose([p, r], [pitch, roll], atol=1e-12)


def test_yaw_quaternion_by_hand_is_ros_order():
    # Pure yaw: rotation about y by yaw → (x, y, z, w) = (0, sin(yaw/2), 0, cos(yaw/2)).
    q = G.yaw_to_quaternion(np.array(0.8), np.array(0.0), np.array(0.0))
    np.testing.assert_allclose(q, [0.0, math.sin(0.4), 0.0, math.cos(0.4)], atol=1e-14)


@FAST
@given(yaw=yaws, pitch=pitches, roll=rolls)
def test_quaternion_yaw_round_trip(yaw, pitch, roll):
    q = G.yaw_to_quaternion(np.array(yaw), np.array(pitch), np.array(roll))
    assert abs(np.linalg.norm(q) - 1) < 1e-12 and q[3] >= 0
    R = G.R_cl(np.array(pitch), np.array(roll)) @ R_y_by_hand(yaw)
    np.testing.assert_allclose(G.quaternion_to_matrix(q), R, atol=1e-12)
    y, p, r = G.quaternion_to_yaw_pitch_roll(q)
    np.testing.assert_allclose([angle_diff(y, yaw), p - pitch, r - roll], 0.0, atol=1e-9)
    assert abs(y) <= math.pi  # atan2's range; yaw = −π may come back as −π (sin(−π) = −1e-16)


@FAST
@given(q=st.tuples(*[floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_matrix_quaternion_round_trip(q):
    q = np.array(q) / np.linalg.norm(q)
    R = G.quaternion_to_matrix(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1) < 1e-12
    q2 = G.matrix_to_quaternion(R)
    assert q2[3] >= 0
    # q and −q are the same rotation; at w = 0 both signs satisfy w ≥ 0.
    np.testing.assert_allclose(q2, q * np.sign(q2 @ q), atol=1e-9)


@pytest.mark.parametrize("axis", range(3))
def test_half_turns_keep_their_axis(axis):
    # 180° rotations are where a naive trace-based conversion breaks (w = 0).
    R = np.diag([-1.0, -1.0, -1.0])
    R[axis, axis] = 1.0
    q = G.matrix_to_quaternion(R)
    expected = np.zeros(4)
    expected[axis] = 1.0
    np.testing.assert_allclose(np.abs(q), expected, atol=1e-12)
    np.testing.assert_allclose(G.quaternion_to_matrix(q), R, atol=1e-12)


def test_float32_torch_stays_float32():
    q = G.yaw_to_quaternion(torch.tensor([0.1, 2.0]), torch.tensor(0.2), torch.tensor(-0.1))
    assert q.dtype == torch.float32 and q.shape == (2, 4)


def test_bad_shapes_name_the_argument():
    with pytest.raises(ValueError, match=r"g .*\(2,\)"):
        G.pitch_roll_from_gravity(torch.zeros(2))
    with pytest.raises(ValueError, match=r"R .*\(3, 4\)"):
        G.matrix_to_quaternion(torch.zeros(3, 4))
