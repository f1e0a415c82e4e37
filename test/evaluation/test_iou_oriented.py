"""Exact IoU of oriented boxes: a Monte-Carlo estimate, today's gravity-aligned IoU, invariances."""
import math

import numpy as np
import pytest

from perspectivenet_core.evaluation.iou import iou3d
from perspectivenet_core.evaluation.iou_oriented import OrientedBoxes, iou3d_oriented, iou3d_oriented_paired
from perspectivenet_core.geometry import rot_x, rot_y, rot_z

#: Reference values (by hand, Monte-Carlo): `make test-kernels` reruns them under other kernels.
pytestmark = pytest.mark.numerics


def random_rotations(rng, n, max_tilt=math.pi):
    """Yaw anywhere, then a tilt of up to ``max_tilt`` about a random horizontal direction."""
    yaw, tilt, axis = rng.uniform(-math.pi, math.pi, n), rng.uniform(0, max_tilt, n), rng.uniform(-math.pi, math.pi, n)
    return np.asarray(rot_y(axis) @ rot_x(tilt) @ rot_y(yaw - axis), dtype=np.float64)


def random_oriented(rng, n, spread, max_tilt=math.pi):
    return OrientedBoxes(rng.uniform(-spread, spread, (n, 3)), rng.uniform(0.3, 2.0, (n, 3)),
                         random_rotations(rng, n, max_tilt))


def monte_carlo_iou(a: OrientedBoxes, b: OrientedBoxes, rng, samples: int) -> np.ndarray:
    """The IoU of pairs from points drawn uniformly in each A: vol(A ∩ B) ≈ vol(A) · P(point in B)."""
    out = []
    for i in range(len(a)):
        local = (rng.random((samples, 3)) - 0.5) * a.size[i]
        world = a.center[i] + local @ a.rotation[i].T
        in_b = (np.abs((world - b.center[i]) @ b.rotation[i]) <= b.size[i] / 2).all(1)
        inter = a.size[i].prod() * in_b.mean()
        out.append(inter / (a.size[i].prod() + b.size[i].prod() - inter))
    return np.array(out)


def test_matches_monte_carlo_on_random_tilted_pairs():
    rng = np.random.default_rng(7)
    a, b = random_oriented(rng, 400, 0.6), random_oriented(rng, 400, 0.6)
    exact = iou3d_oriented_paired(a, b)
    keep = np.nonzero(exact > 0.05)[0][:24]
    assert len(keep) == 24
    mc = monte_carlo_iou(a[keep], b[keep], rng, 400_000)
    np.testing.assert_allclose(exact[keep], mc, rtol=0.01)


@pytest.mark.parametrize("degrees", [5.0, 10.0, 30.0])
def test_tilted_copy_matches_monte_carlo(degrees):
    """A box against itself tilted about its centre: the case the gravity-aligned IoU calls 1.0."""
    rng = np.random.default_rng(int(degrees))
    base = OrientedBoxes(np.array([[0.0, 0.5, 4.0]]), np.array([[0.6, 1.2, 0.9]]), np.eye(3)[None])
    tilted = OrientedBoxes(base.center, base.size, np.asarray(rot_x(np.radians([degrees])), dtype=np.float64))
    exact = iou3d_oriented(base, tilted)[0, 0]
    assert exact < 1.0 - 1e-3
    assert exact == pytest.approx(monte_carlo_iou(base, tilted, rng, 1_000_000)[0], rel=0.01)


def test_equals_gravity_aligned_iou3d():
    """Same-gravity boxes, including shared faces, touching faces, nested and identical boxes."""
    rng = np.random.default_rng(3)
    n = 120
    a = np.concatenate([rng.uniform(-1, 1, (n, 3)), rng.uniform(0.2, 2.0, (n, 3)),
                        rng.uniform(-math.pi, math.pi, (n, 1))], 1)
    b = a[rng.permutation(n)] + rng.normal(0, 0.3, (n, 7)) * [1, 1, 1, 0, 0, 0, 1]
    b[: n // 3, 1], b[: n // 3, 4] = a[: n // 3, 1], a[: n // 3, 4]  # coplanar tops and bottoms
    cube = np.array([0.0, 0.5, 4.0, 1.0, 1.0, 1.0, 0.0])
    special = np.array([cube, cube + [1, 0, 0, 0, 0, 0, 0], cube + [1, 0, 0, 0, 0, 0, math.pi],
                        cube + [0, 1, 0, 0, 0, 0, 0], cube + [0.5, 0, 0, 0, 0, 0, 0],
                        cube + [0, 0, 0, 1, 1, 1, 0.3], cube + [0, 0, 0, 0, 0, 0, math.pi / 2]])
    a = np.concatenate([a, np.repeat(cube[None], len(special), 0)])
    b = np.concatenate([b, special])
    b[:, 3:6] = np.abs(b[:, 3:6])
    expected = iou3d(a, b)
    got = iou3d_oriented(OrientedBoxes.from_level(a), OrientedBoxes.from_level(b))
    np.testing.assert_allclose(got, expected, atol=1e-9)
    assert (expected > 0).mean() > 0.05


def test_paired_equals_all_pairs_and_is_symmetric():
    rng = np.random.default_rng(5)
    a, b = random_oriented(rng, 30, 0.8), random_oriented(rng, 20, 0.8)
    full = iou3d_oriented(a, b)
    ii, jj = np.meshgrid(np.arange(30), np.arange(20), indexing="ij")
    np.testing.assert_allclose(iou3d_oriented_paired(a[ii.ravel()], b[jj.ravel()]).reshape(30, 20), full, atol=0)
    np.testing.assert_allclose(iou3d_oriented(b, a), full.T, atol=1e-10)
    assert (full > 0).mean() > 0.2


def test_invariant_under_a_common_rigid_motion():
    rng = np.random.default_rng(11)
    a, b = random_oriented(rng, 50, 0.7), random_oriented(rng, 50, 0.7)
    R = np.asarray(rot_z(np.array(0.7)) @ rot_x(np.array(-1.1)) @ rot_y(np.array(2.3)), dtype=np.float64)
    t = np.array([3.0, -1.0, 7.0])

    def move(x):
        return OrientedBoxes(x.center @ R.T + t, x.size, R[None] @ x.rotation)

    np.testing.assert_allclose(iou3d_oriented_paired(move(a), move(b)), iou3d_oriented_paired(a, b), atol=1e-10)


def test_identical_nested_disjoint_and_invalid():
    rng = np.random.default_rng(2)
    a = random_oriented(rng, 20, 2.0)
    np.testing.assert_allclose(iou3d_oriented_paired(a, a), 1.0, atol=1e-12)
    bigger = OrientedBoxes(a.center, 2 * a.size, a.rotation)
    np.testing.assert_allclose(iou3d_oriented_paired(a, bigger), 1 / 8, atol=1e-12)
    far = OrientedBoxes(a.center + 10.0, a.size, a.rotation)
    assert (iou3d_oriented_paired(a, far) == 0).all()
    flat = OrientedBoxes(a.center, a.size * [1, 0, 1], a.rotation)  # zero volume
    sheared = OrientedBoxes(a.center, a.size, a.rotation * [1.0, 1.0, 1.1])  # not a rotation
    assert (iou3d_oriented_paired(a, flat) == 0).all() and (iou3d_oriented_paired(sheared, a) == 0).all()
    assert iou3d_oriented(a[:0], a).shape == (0, 20)
    rounded = OrientedBoxes(a.center, a.size, np.round(a.rotation, 4))  # R_cam as a file with 4 decimals has it
    np.testing.assert_allclose(iou3d_oriented_paired(a, rounded), 1.0, atol=2e-3)


def test_rejects_bad_shapes_and_values():
    with pytest.raises(ValueError, match=r"rotation \(N, 3, 3\)"):
        OrientedBoxes(np.zeros((2, 3)), np.ones((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        OrientedBoxes(np.full((1, 3), np.nan), np.ones((1, 3)), np.eye(3)[None])
    with pytest.raises(ValueError, match="negative"):
        OrientedBoxes(np.zeros((1, 3)), -np.ones((1, 3)), np.eye(3)[None])
