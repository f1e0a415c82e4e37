"""Losses: exact projections give zero, perturbations grow, degenerate inputs stay finite."""
import math

import pytest
import torch

from perspectivenet_core.geometry import normalize_points, perspective_points
from perspectivenet_core.model import losses as L

K = torch.tensor([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]], dtype=torch.float64)


def _scene(n=16, seed=0, pitch=None, roll=None):
    """Random gravity-aligned boxes in front of the camera, their points (px) and tight RoIs."""
    g = torch.Generator().manual_seed(seed)

    def u(lo, hi):
        return lo + (hi - lo) * torch.rand(n, generator=g, dtype=torch.float64)

    boxes = torch.stack([u(-1.5, 1.5), u(-0.5, 1.0), u(3.0, 7.0), u(0.3, 2.0), u(0.3, 2.0), u(0.3, 2.0),
                         u(-math.pi, math.pi)], -1)
    pitch = u(-0.5, 0.5) if pitch is None else torch.full((n,), pitch, dtype=torch.float64)
    roll = u(-0.3, 0.3) if roll is None else torch.full((n,), roll, dtype=torch.float64)
    Kn = K.expand(n, 3, 3)
    pts = perspective_points(boxes, Kn, pitch, roll)
    rois = torch.cat([pts.amin(1), pts.amax(1)], -1)
    return boxes, pts, rois, Kn, pitch, roll


@pytest.mark.parametrize("pitch, roll", [(None, None), (0.0, 0.0), (0.45, -0.25)])
def test_consistency_zero_for_exact_cuboid_projection(pitch, roll):
    boxes, pts, rois, Kn, p, r = _scene(pitch=pitch, roll=roll)
    d1, d2, grav = L.perspective_consistency_losses(normalize_points(pts, rois), rois, Kn, p, r)
    for value in (d1, d2, grav):
        assert value < 1e-9
    # float32, as in training
    d1, d2, grav = L.perspective_consistency_losses(normalize_points(pts, rois).float(), rois.float(),
                                                    Kn.float(), p.float(), r.float())
    assert max(d1, d2, grav) < 1e-5


def test_gravity_loss_exact_where_slope_parallelism_is_not():
    """At pitch 0.45 the vertical edges converge in the image; concurrency at K·g is still exact."""
    boxes, pts, rois, Kn, p, r = _scene(pitch=0.45, roll=0.0)
    v = pts[:, 5:9] - pts[:, 1:5]  # vertical edges ae bf cg dh
    slopes = torch.atan2(v[..., 0], v[..., 1])
    assert slopes.std(1).max() > 1e-3  # not parallel in the image
    assert L.gravity_loss(normalize_points(pts, rois), L.vertical_vanishing_point(rois, Kn, p, r)) < 1e-9


@pytest.mark.parametrize("index", [1, 3, 6, 8])
def test_consistency_grows_when_one_point_moves(index):
    boxes, pts, rois, Kn, p, r = _scene()
    norm = normalize_points(pts, rois)
    moved = norm.clone()
    moved[:, index] += torch.tensor([0.04, -0.03], dtype=torch.float64)
    base = sum(L.perspective_consistency_losses(norm, rois, Kn, p, r))
    after = sum(L.perspective_consistency_losses(moved, rois, Kn, p, r))
    assert after > base + 1e-4


def test_projection_loss_zero_for_ground_truth_box():
    boxes, pts, rois, Kn, p, r = _scene()
    assert L.projection_loss(boxes, pts, rois, Kn, p, r) < 1e-20
    shifted = boxes.clone()
    shifted[:, 0] += 0.1
    assert L.projection_loss(shifted, pts, rois, Kn, p, r) > 1e-5


def test_corner_and_point_losses_zero_at_ground_truth():
    boxes, pts, rois, *_ = _scene()
    assert L.corner_loss(boxes, boxes) == 0
    norm = normalize_points(pts, rois)
    assert L.perspective_point_loss(norm, norm) == 0


def _assert_finite_with_grads(fn, *leaves):
    value = fn()
    assert torch.isfinite(value).all(), value
    value.backward()
    for leaf in leaves:
        assert leaf.grad is not None and torch.isfinite(leaf.grad).all()


def test_degenerate_inputs_are_finite():
    n = 4
    Kn, p, r = K.float().expand(n, 3, 3), torch.zeros(n), torch.zeros(n)
    # all points on one spot (zero-length edges), parallel edges (a flat square), inf and NaN points
    pts = torch.full((n, 9, 2), 0.5)
    pts[1, 1:, 0] = torch.tensor([0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0])
    pts[1, 1:, 1] = torch.tensor([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0])
    pts[2, 3] = float("inf")
    pts[3, 4] = float("nan")
    pts.requires_grad_(True)
    rois = torch.tensor([[10.0, 10.0, 10.0, 10.0], [0.0, 0.0, 50.0, 50.0], [5.0, 5.0, 5.0, 9.0], [1.0, 1.0, 2.0, 2.0]])
    gt_px = torch.full((n, 9, 2), 1e30)
    gt_px[0] = float("inf")
    _assert_finite_with_grads(lambda: sum(L.perspective_consistency_losses(pts, rois, Kn, p, r)), pts)
    pts.grad = None
    _assert_finite_with_grads(lambda: L.perspective_point_loss(pts, normalize_points(gt_px, rois)), pts)
    boxes = torch.tensor([[0.0, 0.0, 1e-6, 1.0, 1.0, 1.0, 0.0], [0.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0],
                          [1e6, 0.0, 1.0, 1.0, 1.0, 1.0, 3.0], [0.0, 0.0, 3.0, 1.0, 1.0, 1.0, 0.0]], requires_grad=True)
    _assert_finite_with_grads(lambda: L.projection_loss(boxes, gt_px, rois, Kn, p, r), boxes)
    off = torch.zeros(n, 2, requires_grad=True)
    _assert_finite_with_grads(lambda: L.center_offset_loss(off, gt_px[:, 0], rois), off)


def test_vertical_vanishing_point_at_infinity():
    """Zero pitch and roll: K·g has w = 0 (parallel vertical edges); the loss is still exact and finite."""
    boxes, pts, rois, Kn, p, r = _scene(pitch=0.0, roll=0.0)
    vp = L.vertical_vanishing_point(rois, Kn, p, r)
    assert vp[:, 2].abs().max() == 0 and torch.isfinite(vp).all()
    assert L.gravity_loss(normalize_points(pts, rois), vp) < 1e-9


def test_empty_inputs_give_connected_zero():
    x = torch.zeros(0, 9, 2, requires_grad=True)
    b = torch.zeros(0, 7, requires_grad=True)
    logits = torch.zeros(0, 5, requires_grad=True)
    rois, Kn, e = torch.zeros(0, 4), torch.zeros(0, 3, 3), torch.zeros(0)
    values = [*L.perspective_consistency_losses(x, rois, Kn, e, e), L.perspective_point_loss(x, x),
              L.corner_loss(b, b), L.projection_loss(b, x, rois, Kn, e, e), L.size_loss(b[:, :3], b[:, :3]),
              L.bin_residual_loss(logits, logits, torch.zeros(0, dtype=torch.int64), e)]
    for v in values:
        assert v.shape == () and v == 0 and v.requires_grad
    sum(values).backward()


def test_concurrency_loss_gradcheck():
    boxes, pts, rois, *_ = _scene(n=3)
    norm = (normalize_points(pts, rois) + 0.01 * torch.randn(3, 9, 2, dtype=torch.float64)).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda q: L.concurrency_loss(q, L.X_EDGES), (norm,))
