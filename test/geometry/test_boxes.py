"""The corner order of the contract (docs/design.md, "3D boxes and corner order"), checked literally."""
import math

import numpy as np
import pytest
import torch
from hypothesis import given

from geometry_strategies import FAST, R_y_by_hand, boxes, floats
from perspectivenet_core import geometry as G


def test_corner_table_literally():
    assert G.CORNER_ORDER == ("a", "b", "c", "d", "e", "f", "g", "h")
    #                 a           b          c          d           e          f          g          h
    assert G.CORNER_SIGNS == ((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1),
                              (-1, 1, -1), (1, 1, -1), (1, 1, 1), (-1, 1, 1))
    a, b, c, d, e, f, g, h = range(8)
    assert G.TOP_FACE == (a, b, c, d) and G.BOTTOM_FACE == (e, f, g, h)
    assert G.VERTICAL_EDGES == ((a, e), (b, f), (c, g), (d, h))
    assert set(G.Z_EDGES) == {(a, d), (b, c), (e, h), (f, g)}
    assert set(G.X_EDGES) == {(a, b), (d, c), (e, f), (h, g)}
    assert len(set(G.EDGES)) == 12 and set(G.EDGES) == set(G.X_EDGES + G.Z_EDGES + G.VERTICAL_EDGES)
    assert sorted(np.bincount(np.ravel(G.EDGES))) == [3] * 8  # a cube: three edges at every corner
    assert G.NUM_PERSPECTIVE_POINTS == 9 and G.BOX_DIM == 7


def test_axis_aligned_box_corners_literally():
    box = np.array([1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0])  # centre (1, 2, 3), extents (2, 4, 6)
    expected = np.array([
        [0, 0, 0],  # a  − − −
        [2, 0, 0],  # b  + − −
        [2, 0, 6],  # c  + − +
        [0, 0, 6],  # d  − − +
        [0, 4, 0],  # e  − + −
        [2, 4, 0],  # f  + + −
        [2, 4, 6],  # g  + + +
        [0, 4, 6],  # h  − + +
    ], dtype=float)
    corners = G.box_corners(box)
    np.testing.assert_allclose(corners, expected, atol=1e-15)
    # The top face a b c d has y = cy − dy/2 (y points down), the bottom y = cy + dy/2.
    np.testing.assert_allclose(corners[list(G.TOP_FACE), 1], 2.0 - 4.0 / 2)
    np.testing.assert_allclose(corners[list(G.BOTTOM_FACE), 1], 2.0 + 4.0 / 2)
    np.testing.assert_allclose(G.box_points(box), np.vstack([box[:3], expected]), atol=1e-15)


@FAST
@given(b=boxes(n=1))
def test_edges_follow_the_object_axes_for_any_yaw(b):
    box = b[0]
    dx, dy, dz = box[3:6]
    R = R_y_by_hand(box[6])
    corners = G.box_corners(box)

    def edge(pair):
        return corners[pair[1]] - corners[pair[0]]

    for pair in G.VERTICAL_EDGES:  # ae bf cg dh: parallel to y (gravity), pointing down
        np.testing.assert_allclose(edge(pair), [0.0, dy, 0.0], atol=1e-12)
    for pair in G.Z_EDGES:  # ad bc eh fg: along the object's z axis
        np.testing.assert_allclose(edge(pair), dz * R[:, 2], atol=1e-12)
    for pair in G.X_EDGES:  # ab dc ef hg: along the object's x axis
        np.testing.assert_allclose(edge(pair), dx * R[:, 0], atol=1e-12)
    np.testing.assert_allclose(corners.mean(0), box[:3], atol=1e-12)
    top, bottom = corners[list(G.TOP_FACE)], corners[list(G.BOTTOM_FACE)]
    np.testing.assert_allclose(top[:, 1], box[1] - dy / 2, atol=1e-12)
    np.testing.assert_allclose(bottom[:, 1], box[1] + dy / 2, atol=1e-12)
    for face in (G.TOP_FACE, G.BOTTOM_FACE):  # faces listed in cyclic order: consecutive corners share an edge
        for i, j in zip(face, face[1:] + face[:1]):
            assert (i, j) in G.EDGES or (j, i) in G.EDGES
    # A corner is c + R_y(yaw)·(sx·dx/2, sy·dy/2, sz·dz/2), for every corner.
    signs = np.array(G.CORNER_SIGNS, dtype=float)
    np.testing.assert_allclose(corners, box[:3] + (signs * box[3:6] / 2) @ R.T, atol=1e-12)


def test_yaw_turns_object_x_towards_minus_z():
    corners = G.box_corners(np.array([0.0, 0.0, 5.0, 2.0, 1.0, 1.0, math.pi / 2]))
    ab = corners[1] - corners[0]
    np.testing.assert_allclose(ab, [0.0, 0.0, -2.0], atol=1e-12)


@FAST
@given(angle=floats(-50.0, 50.0))
def test_wrap_angle(angle):
    w = G.wrap_angle(np.array(angle))
    assert -math.pi <= w < math.pi
    turns = (angle - w) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-9


def test_bad_box_shape_names_boxes():
    with pytest.raises(ValueError, match=r"boxes .*\(3, 6\)"):
        G.box_corners(torch.zeros(3, 6))
