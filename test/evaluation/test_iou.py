"""3D and 2D IoU: hand-computed values, invariances, and an independent check with shapely."""
import math

import numpy as np
import pytest
import shapely
import torch
import torchvision

from perspectivenet_core.evaluation.iou import footprint_intersection, iou2d, iou2d_paired, iou3d, iou3d_paired
from perspectivenet_core.geometry import BOTTOM_FACE, box_corners


def random_boxes(rng, n, spread=1.5):
    centre = rng.uniform(-spread, spread, (n, 3))
    size = rng.uniform(0.2, 2.0, (n, 3))
    yaw = rng.uniform(-math.pi, math.pi, (n, 1))
    return np.concatenate([centre, size, yaw], 1)


def shapely_iou(a, b):
    """Independent reference: shapely polygons of the footprints × vertical overlap."""
    fa = box_corners(a)[:, list(BOTTOM_FACE)][..., [0, 2]]
    fb = box_corners(b)[:, list(BOTTOM_FACE)][..., [0, 2]]
    area = shapely.area(shapely.intersection(shapely.polygons(fa), shapely.polygons(fb)))
    h = np.minimum(a[:, 1] + a[:, 4] / 2, b[:, 1] + b[:, 4] / 2) - \
        np.maximum(a[:, 1] - a[:, 4] / 2, b[:, 1] - b[:, 4] / 2)
    inter = area * np.clip(h, 0, None)
    return inter / (a[:, 3:6].prod(1) + b[:, 3:6].prod(1) - inter)


def test_identical_boxes_give_one():
    boxes = random_boxes(np.random.default_rng(1), 50)
    np.testing.assert_allclose(np.diag(iou3d(boxes, boxes)), 1.0, atol=1e-12)


def test_hand_computed_values():
    cube = np.array([[0.0, 0.0, 4.0, 1.0, 1.0, 1.0, 0.0]])
    # Same cube turned by 45°: the footprints meet in a regular octagon of area 2(√2 − 1),
    # so IoU = 2(√2 − 1) / (2 − 2(√2 − 1)) = 1/√2.
    turned = cube + [0, 0, 0, 0, 0, 0, math.pi / 4]
    assert iou3d(cube, turned)[0, 0] == pytest.approx(1 / math.sqrt(2), abs=1e-12)
    # Shifted by half its height: intersection ½, union 1.5.
    assert iou3d(cube, cube + [0, 0.5, 0, 0, 0, 0, 0])[0, 0] == pytest.approx(1 / 3, abs=1e-12)
    # A box inside a bigger one: ratio of volumes.
    big = np.array([[0.0, 0.0, 4.0, 2.0, 2.0, 2.0, 0.3]])
    assert iou3d(cube, big)[0, 0] == pytest.approx(1 / 8, abs=1e-12)


def test_disjoint_and_touching_boxes_give_zero():
    a = np.array([[1.0, 0.0, 5.0, 2.0, 1.0, 1.0, 0.0]])
    far = a + [10, 0, 0, 0, 0, 0, 0]
    side = a + [2, 0, 0, 0, 0, 0, 0]  # shares the face x = 2
    side_flipped = side + [0, 0, 0, 0, 0, 0, math.pi]  # same box, edges running the other way
    above = a + [0, 1, 0, 0, 0, 0, 0]  # shares the face y = 0.5
    for b in (far, side, side_flipped, above):
        assert iou3d(a, b)[0, 0] == 0.0
        assert iou3d(b, a)[0, 0] == 0.0


def test_symmetric():
    rng = np.random.default_rng(2)
    a, b = random_boxes(rng, 80), random_boxes(rng, 60)
    np.testing.assert_allclose(iou3d(a, b), iou3d(b, a).T, atol=1e-12)


def test_invariant_to_common_rotation_and_translation():
    rng = np.random.default_rng(3)
    a, b = random_boxes(rng, 60), random_boxes(rng, 60)
    base = iou3d(a, b)
    for theta in (0.3, math.pi / 2, -2.0):
        c, s = math.cos(theta), math.sin(theta)
        shift = np.array([3.0, -1.0, 7.0])

        def move(boxes):
            out = boxes.copy()
            x, z = boxes[:, 0], boxes[:, 2]
            out[:, 0], out[:, 2] = c * x + s * z, -s * x + c * z  # R_y(θ) about the origin
            out[:, :3] += shift
            out[:, 6] += theta
            return out

        np.testing.assert_allclose(iou3d(move(a), move(b)), base, atol=1e-9)


def test_invariant_to_quarter_turn_with_swapped_extents():
    rng = np.random.default_rng(4)
    a, b = random_boxes(rng, 60), random_boxes(rng, 60)
    a2 = a.copy()
    a2[:, 3], a2[:, 5] = a[:, 5], a[:, 3]
    a2[:, 6] += math.pi / 2
    np.testing.assert_allclose(iou3d(a2, b), iou3d(a, b), atol=1e-9)
    np.testing.assert_allclose(np.diag(iou3d(a, a2)), 1.0, atol=1e-9)


def test_matches_shapely_on_thousands_of_pairs():
    rng = np.random.default_rng(5)
    a, b = random_boxes(rng, 4000, spread=0.7), random_boxes(rng, 4000, spread=0.7)
    ref = shapely_iou(a, b)
    assert (ref > 0.05).mean() > 0.3  # the sample really overlaps
    np.testing.assert_allclose(iou3d_paired(a, b), ref, atol=1e-6)
    # The N × M version agrees with the paired one.
    M = iou3d(a[:70], b[:90])
    np.testing.assert_allclose(M, shapely_iou(np.repeat(a[:70], 90, 0), np.tile(b[:90], (70, 1))).reshape(70, 90),
                               atol=1e-6)


def test_footprint_area_matches_shapely_for_near_degenerate_pairs():
    rng = np.random.default_rng(6)
    a = random_boxes(rng, 500)
    b = a.copy()
    b[:, 6] += rng.choice([0.0, math.pi / 2, math.pi, 1e-12], 500)  # same or nearly same footprint
    b[:, 0] += rng.choice([0.0, 0.1, 1e-12], 500)
    fa = box_corners(a)[:, list(BOTTOM_FACE)][..., [0, 2]]
    fb = box_corners(b)[:, list(BOTTOM_FACE)][..., [0, 2]]
    ref = shapely.area(shapely.intersection(shapely.polygons(fa), shapely.polygons(fb)))
    np.testing.assert_allclose(footprint_intersection(a, b), ref, atol=1e-6)


def test_monte_carlo_volume():
    rng = np.random.default_rng(7)
    a, b = random_boxes(rng, 6, spread=0.5), random_boxes(rng, 6, spread=0.5)
    got = iou3d_paired(a, b)
    n = 200_000
    for k in range(6):
        lo = np.minimum(box_corners(a[k]).min(0), box_corners(b[k]).min(0))
        hi = np.maximum(box_corners(a[k]).max(0), box_corners(b[k]).max(0))
        p = rng.uniform(lo, hi, (n, 3))

        def inside(box):
            c, s = math.cos(box[6]), math.sin(box[6])
            d = p - box[:3]
            lx, lz = c * d[:, 0] - s * d[:, 2], s * d[:, 0] + c * d[:, 2]  # R_y(yaw)ᵀ
            return (np.abs(lx) <= box[3] / 2) & (np.abs(d[:, 1]) <= box[4] / 2) & (np.abs(lz) <= box[5] / 2)

        ia, ib = inside(a[k]), inside(b[k])
        mc = (ia & ib).sum() / max((ia | ib).sum(), 1)
        assert got[k] == pytest.approx(mc, abs=0.01)


def test_empty_and_bad_inputs():
    assert iou3d(np.zeros((0, 7)), random_boxes(np.random.default_rng(0), 3)).shape == (0, 3)
    with pytest.raises(ValueError, match=r"boxes_a.*\(N, 7\)"):
        iou3d(np.zeros((2, 6)), np.zeros((1, 7)))
    with pytest.raises(ValueError, match="NaN"):
        iou3d(np.full((1, 7), np.nan), np.zeros((1, 7)))


def test_iou2d_by_hand_and_against_torchvision():
    a = np.array([[0.0, 0, 2, 2], [0, 0, 1, 1]])
    b = np.array([[1.0, 1, 3, 3], [5, 5, 6, 6]])
    np.testing.assert_allclose(iou2d(a, b), [[1 / 7, 0], [0, 0]])
    rng = np.random.default_rng(8)
    xy = rng.uniform(0, 100, (200, 2))
    boxes = np.concatenate([xy, xy + rng.uniform(1, 50, (200, 2))], 1)
    ref = torchvision.ops.box_iou(torch.from_numpy(boxes[:100]), torch.from_numpy(boxes[100:])).numpy()
    np.testing.assert_allclose(iou2d(boxes[:100], boxes[100:]), ref, atol=1e-12)
    np.testing.assert_allclose(iou2d_paired(boxes[:100], boxes[100:]), np.diag(ref), atol=1e-12)
