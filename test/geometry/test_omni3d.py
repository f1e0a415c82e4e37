"""Box3D in L ↔ Omni3D's camera-frame fields (center_cam, dimensions, R_cam, bbox3D_cam)."""
import math

import numpy as np
import pytest
from hypothesis import given

from geometry_strategies import FAST, R_y_by_hand, angle_diff, boxes, floats, pitches, rolls
from perspectivenet_core import geometry as G

# Omni3D's cube in its own object frame (Cube R-CNN's get_cuboid_verts_faces), for
# dimensions [w, h, l]: x spans the length, y the height, z the width.
OMNI3D_SIGNS = np.array([
    [-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
    [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1],
], dtype=float)  # v0 … v7


def omni3d_vertices(center_cam, dimensions, R_cam):
    w, h, length = dimensions
    return center_cam + (OMNI3D_SIGNS * [length / 2, h / 2, w / 2]) @ R_cam.T


@FAST
@given(b=boxes(), pitch=pitches, roll=rolls)
def test_fields_follow_the_design(b, pitch, roll):
    center_cam, dims, R_cam, verts = G.box3d_to_omni3d(b, np.array(pitch), np.array(roll))
    Rcl = G.R_cl(np.array(pitch), np.array(roll))
    np.testing.assert_allclose(center_cam, b[:, :3] @ Rcl.T, atol=1e-12)
    np.testing.assert_allclose(dims, b[:, [5, 4, 3]], atol=0)  # [dz, dy, dx] = (width, height, length)
    for i in range(len(b)):
        np.testing.assert_allclose(R_cam[i], Rcl @ R_y_by_hand(b[i, 6]), atol=1e-12)
        np.testing.assert_allclose(R_cam[i, :, 1], G.gravity_from_pitch_roll(np.array(pitch), np.array(roll)),
                                   atol=1e-12)
        # bbox3D_cam follows Omni3D's own vertex order ...
        np.testing.assert_allclose(verts[i], omni3d_vertices(center_cam[i], dims[i], R_cam[i]), atol=1e-12)
    # ... and is our corner list, re-ordered: ours[i] = omni3d[OMNI3D_CORNER_INDEX[i]].
    ours = G.level_to_camera(G.box_corners(b), np.array(pitch), np.array(roll))
    np.testing.assert_allclose(verts[:, list(G.OMNI3D_CORNER_INDEX)], ours, atol=1e-12)
    np.testing.assert_allclose(verts, ours[:, list(G.OMNI3D_CORNER_INDEX)], atol=1e-12)  # its own inverse


def test_corner_map_literally():
    # a, b, c, d, e, f, g, h = v0, v1, v5, v4, v3, v2, v6, v7
    assert G.OMNI3D_CORNER_INDEX == (0, 1, 5, 4, 3, 2, 6, 7)
    ours = np.array(G.CORNER_SIGNS, dtype=float)
    np.testing.assert_array_equal(OMNI3D_SIGNS[list(G.OMNI3D_CORNER_INDEX)], ours)


@FAST
@given(b=boxes(), pitch=pitches, roll=rolls)
def test_round_trip(b, pitch, roll):
    center_cam, dims, R_cam, _ = G.box3d_to_omni3d(b, np.array(pitch), np.array(roll))
    g = G.gravity_from_pitch_roll(np.array(pitch), np.array(roll))
    for gravity in (None, g):
        b2, p2, r2 = G.omni3d_to_box3d(center_cam, dims, R_cam, gravity)
        np.testing.assert_allclose(b2[:, :6], b[:, :6], atol=1e-9)
        np.testing.assert_allclose(angle_diff(b2[:, 6], b[:, 6]), 0.0, atol=1e-9)
        np.testing.assert_allclose(p2, np.full(len(b), pitch), atol=1e-9)
        np.testing.assert_allclose(angle_diff(r2, roll), 0.0, atol=1e-9)


def _one_box(pitch=0.2, roll=-0.1):
    b = np.array([[0.5, 0.3, 4.0, 1.0, 0.8, 0.6, 0.7]])
    center_cam, dims, R_cam, _ = G.box3d_to_omni3d(b, np.array(pitch), np.array(roll))
    return center_cam, dims, R_cam, G.gravity_from_pitch_roll(np.array(pitch), np.array(roll))


@FAST
@given(tilt=floats(math.radians(2.0), math.radians(60.0)), sign=floats(-1, 1).filter(lambda s: abs(s) > 0.1))
def test_rotation_tilted_away_from_gravity_raises(tilt, sign):
    center_cam, dims, R_cam, g = _one_box()
    tilted = R_cam @ G.rot_x(np.array(np.sign(sign) * tilt))  # an extra tilt about the object's x axis
    with pytest.raises(G.NotGravityAlignedError, match="away from gravity"):
        G.omni3d_to_box3d(center_cam, dims, tilted, g)


def test_small_tilt_within_tolerance_is_accepted_and_snapped_to_gravity():
    center_cam, dims, R_cam, g = _one_box()
    b, p, r = G.omni3d_to_box3d(center_cam, dims, R_cam @ G.rot_x(np.array(math.radians(0.3))), g)
    np.testing.assert_allclose([p[0], r[0]], [0.2, -0.1], atol=1e-12)  # the given gravity wins


@pytest.mark.parametrize("bad", ["scaled", "sheared", "reflected"])
def test_non_rotation_raises(bad):
    center_cam, dims, R_cam, g = _one_box()
    if bad == "scaled":
        R = 1.1 * R_cam
    elif bad == "sheared":
        R = R_cam.copy()
        R[..., 0, 1] += 0.2
    else:
        R = R_cam @ np.diag([-1.0, 1.0, 1.0])  # det = −1: a mirror, not a rotation
    for gravity in (None, g):
        with pytest.raises(G.NotGravityAlignedError, match="not a rotation"):
            G.omni3d_to_box3d(center_cam, dims, R, gravity)


def test_error_is_a_value_error():
    assert issubclass(G.NotGravityAlignedError, ValueError)
