"""Projection, back-projection, extended-RoI normalisation and image resizing."""

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from geometry_strategies import FAST, HEIGHT, WIDTH, floats, intrinsics, pitches, rolls, scenes
from perspectivenet_core import geometry as G


def test_project_by_hand():
    K = np.array([[400.0, 0.0, 300.0], [0.0, 500.0, 200.0], [0.0, 0.0, 1.0]])
    uv = G.project(np.array([[1.0, -0.5, 4.0], [0.0, 0.0, 2.0]]), K)
    np.testing.assert_allclose(uv, [[300 + 400 * 1 / 4, 200 - 500 * 0.5 / 4], [300, 200]])


def test_perspective_points_are_projected_centre_then_corners():
    box = np.array([0.5, 0.2, 6.0, 1.0, 0.8, 2.0, 0.4])
    K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    pts = G.perspective_points(box, K, 0.1, -0.05)
    assert pts.shape == (9, 2)
    p3 = G.level_to_camera(G.box_points(box), np.array(0.1), np.array(-0.05))
    by_hand = (p3 @ K.T)[:, :2] / (p3 @ K.T)[:, 2:]
    np.testing.assert_allclose(pts, by_hand, atol=1e-10)


@FAST
@given(scene=scenes())
def test_backproject_projected_centre_at_its_distance_returns_the_centre(scene):
    b, K, pitch, roll = scene
    uv = G.perspective_points(b, K, pitch, roll)[:, 0]
    distance = np.linalg.norm(b[:, :3], axis=-1)  # from the camera centre, not depth
    centre = G.backproject(uv, distance, K, np.array(pitch), np.array(roll))
    np.testing.assert_allclose(centre, b[:, :3], atol=1e-9)


@FAST
@given(K=intrinsics(), pitch=pitches, roll=rolls, u=floats(-0.5, WIDTH - 0.5), v=floats(-0.5, HEIGHT - 0.5),
       distance=floats(0.1, 50.0))
def test_backproject_then_project_returns_the_pixel(K, pitch, roll, u, v, distance):
    p_l = G.backproject(np.array([u, v]), np.array(distance), K, np.array(pitch), np.array(roll))
    np.testing.assert_allclose(np.linalg.norm(p_l), distance, rtol=1e-12)
    uv = G.project(G.level_to_camera(p_l[None], np.array(pitch), np.array(roll)), K)[0]
    np.testing.assert_allclose(uv, [u, v], atol=1e-8)


rois = st.tuples(floats(-50, 600), floats(-50, 450), floats(1, 300), floats(1, 300)).map(
    lambda t: np.array([t[0], t[1], t[0] + t[2], t[1] + t[3]])
)


@FAST
@given(roi=rois, pts=st.lists(st.tuples(floats(-800, 1500), floats(-800, 1500)), min_size=1, max_size=9))
def test_normalize_denormalize_round_trip(roi, pts):
    p = np.array(pts)
    n = G.normalize_points(p, roi)
    np.testing.assert_allclose(G.denormalize_points(n, roi), p, atol=1e-9)
    x1, y1, x2, y2 = roi
    w, h = x2 - x1, y2 - y1
    np.testing.assert_allclose(n, np.stack([(p[:, 0] - x1 + w / 2) / (2 * w), (p[:, 1] - y1 + h / 2) / (2 * h)], -1),
                               atol=1e-12)  # docs/design.md's formula


def test_roi_corners_map_to_quarter_and_three_quarters():
    roi = np.array([10.0, 20.0, 30.0, 60.0])
    n = G.normalize_points(np.array([[10.0, 20.0], [30.0, 60.0], [20.0, 40.0], [0.0, 0.0], [40.0, 80.0]]), roi)
    np.testing.assert_allclose(n, [[0.25, 0.25], [0.75, 0.75], [0.5, 0.5], [0.0, 0.0], [1.0, 1.0]])


@FAST
@given(scene=scenes(), sx=floats(0.2, 3.0), sy=floats(0.2, 3.0))
def test_projection_then_scaling_equals_projection_with_scaled_K(scene, sx, sy):
    b, K, pitch, roll = scene
    pts = G.perspective_points(b, K, pitch, roll)
    K2 = G.scale_intrinsics(K, np.array(sx), np.array(sy))
    np.testing.assert_allclose(G.perspective_points(b, K2, pitch, roll),
                               G.scale_points(pts, np.array(sx), np.array(sy)), atol=1e-8)


def test_resizing_maps_the_image_extent_to_the_new_extent():
    # Pixel centres at integers: an image spans [−½, W − ½]; resizing W → s·W keeps the edges.
    s = 0.5
    edges = np.array([[-0.5, -0.5], [WIDTH - 0.5, HEIGHT - 0.5]])
    np.testing.assert_allclose(G.scale_points(edges, np.array(s), np.array(s)),
                               [[-0.5, -0.5], [s * WIDTH - 0.5, s * HEIGHT - 0.5]])
    box = np.array([10.0, 20.0, 50.0, 60.0])  # boxes (x1, y1, x2, y2) scale corner by corner
    np.testing.assert_allclose(G.scale_points(box, np.array(2.0), np.array(3.0)),
                               [2 * 10.5 - 0.5, 3 * 20.5 - 0.5, 2 * 50.5 - 0.5, 3 * 60.5 - 0.5])


def test_points_behind_the_camera_give_finite_pixels():
    uv = G.project(torch.tensor([[0.5, 0.5, -1.0], [0.5, 0.5, 0.0]]), torch.eye(3))
    assert torch.isfinite(uv).all()


def test_bad_shapes_name_the_argument():
    with pytest.raises(ValueError, match=r"K .*\(3, 4\)"):
        G.project(torch.zeros(2, 3), torch.zeros(3, 4))
    with pytest.raises(ValueError, match=r"uv .*\(3,\)"):
        G.backproject(torch.zeros(3), torch.tensor(1.0), torch.eye(3), 0.0, 0.0)
    with pytest.raises(ValueError, match=r"rois .*\(3,\)"):
        G.normalize_points(torch.zeros(4, 2), torch.zeros(3))
