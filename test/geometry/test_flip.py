"""Horizontal flip: 3D-consistent, an involution, and the same as mirroring the pixel array."""
import numpy as np
from hypothesis import given

from geometry_strategies import FAST, WIDTH, angle_diff, scenes
from perspectivenet_core import geometry as G

MIRROR = np.diag([-1.0, 1.0, 1.0])  # x → −x, in C and in L


def _annotation(b, K, pitch, roll):
    pts = G.perspective_points(b, K, pitch, roll)
    boxes2d = np.concatenate([pts.min(-2), pts.max(-2)], -1)
    return pts, boxes2d


@FAST
@given(scene=scenes())
def test_flip_twice_is_identity(scene):
    b, K, pitch, roll = scene
    pts, boxes2d = _annotation(b, K, pitch, roll)
    once = G.flip_annotation(np.array(WIDTH), K, roll, b, boxes2d, pts)
    twice = G.flip_annotation(np.array(WIDTH), *once)
    K2, roll2, b2, boxes2d2, pts2 = twice
    for got, want in ((K2, K), (roll2, roll), (b2[:, :6], b[:, :6]), (boxes2d2, boxes2d), (pts2, pts)):
        np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(angle_diff(b2[:, 6], b[:, 6]), 0.0, atol=1e-12)  # yaw comes back wrapped


@FAST
@given(scene=scenes())
def test_flipped_points_are_the_projection_of_the_flipped_boxes(scene):
    b, K, pitch, roll = scene
    pts, boxes2d = _annotation(b, K, pitch, roll)
    K2, roll2, b2, boxes2d2, pts2 = G.flip_annotation(np.array(WIDTH), K, roll, b, boxes2d, pts)
    np.testing.assert_allclose(pts2, G.perspective_points(b2, K2, pitch, roll2), atol=1e-8)
    np.testing.assert_allclose(boxes2d2, np.concatenate([pts2.min(-2), pts2.max(-2)], -1), atol=1e-8)
    # The flipped box still follows the corner contract: its corner i is the mirror image of
    # the old corner FLIP_POINT_ORDER[i + 1] − 1 (a↔b, c↔d, e↔f, g↔h).
    order = [i - 1 for i in G.FLIP_POINT_ORDER[1:]]
    np.testing.assert_allclose(G.box_corners(b2), G.box_corners(b)[:, order] @ MIRROR, atol=1e-12)
    # The image's gravity is mirrored too: the flipped roll is its roll.
    np.testing.assert_allclose(G.gravity_from_pitch_roll(np.array(pitch), roll2),
                               MIRROR @ G.gravity_from_pitch_roll(np.array(pitch), np.array(roll)), atol=1e-12)


def test_flip_point_order_literally():
    # centre stays; a↔b, c↔d, e↔f, g↔h (perspective point i + 1 is corner i)
    assert G.FLIP_POINT_ORDER == (0, 2, 1, 4, 3, 6, 5, 8, 7)
    signs = np.array(G.CORNER_SIGNS)
    for i, j in enumerate(G.FLIP_POINT_ORDER[1:]):
        np.testing.assert_array_equal(signs[i], signs[j - 1] * [-1, 1, 1])


def test_mirrored_pixels_land_at_W_minus_1_minus_u():
    W, H = 64, 48
    K = np.array([[40.0, 0.0, 30.0], [0.0, 40.0, 22.0], [0.0, 0.0, 1.0]])
    p_c = np.array([[0.5, 0.25, 2.0]])  # projects to the pixel centre (40, 27)
    u, v = G.project(p_c, K)[0]
    assert (u, v) == (40.0, 27.0)
    image = np.zeros((H, W), np.uint8)
    image[int(v), int(u)] = 255
    mirrored = image[:, ::-1]
    u2, v2 = G.project(p_c @ MIRROR, G.flip_intrinsics(K, np.array(W)))[0]
    np.testing.assert_allclose([u2, v2], [W - 1 - u, v])
    assert mirrored[int(v2), int(u2)] == 255 and mirrored.sum() == 255
    np.testing.assert_allclose(G.flip_points(np.array([[u, v]]), np.array(W)), [[u2, v2]])


def test_flipped_tight_box_matches_the_mirrored_mask():
    W, H = 20, 10
    mask = np.zeros((H, W), bool)
    mask[2:5, 3:9] = True  # visible pixels u = 3..8, v = 2..4

    def tight(m):  # the pixel convention: [min − ½, max + ½]
        vs, us = np.nonzero(m)
        return np.array([us.min() - 0.5, vs.min() - 0.5, us.max() + 0.5, vs.max() + 0.5])

    np.testing.assert_allclose(G.flip_boxes2d(tight(mask), np.array(W)), tight(mask[:, ::-1]))
