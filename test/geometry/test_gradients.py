"""Gradients: finite for every public function (also at yaw = pitch = roll = 0 and on the
image border), and correct (``gradcheck`` in float64) for the functions the losses use.
"""
import inspect

import numpy as np
import pytest
import torch
from torch.autograd import gradcheck

from geometry_cases import cases
from perspectivenet_core import geometry as G

#: Every public function is differentiable almost everywhere (wrap_angle jumps only at ±π).
DIFFERENTIABLE = sorted(n for n in G.__all__ if inspect.isfunction(getattr(G, n)))
#: Arguments that only select (orders of symmetry; the prediction that picks the nearest labelling).
SELECTING_ARGS = {"relabellings": {2}, "relabel_points": {1}, "symmetric_yaw_error": {2},
                  "best_relabelled_points": {0, 2}}


def _leaves(args):
    return [torch.from_numpy(a.copy()).requires_grad_() for a in args]


@pytest.mark.parametrize("degenerate", [False, True], ids=["generic", "yaw0_pitch0_roll0_border"])
@pytest.mark.parametrize("name", DIFFERENTIABLE)
def test_gradients_are_finite(name, degenerate):
    leaves = _leaves(cases(degenerate)[name])
    out = getattr(G, name)(*leaves)
    outs = out if isinstance(out, tuple) else (out,)
    torch.stack([o.sum() for o in outs]).sum().backward()
    for i, leaf in enumerate(leaves):
        if i in SELECTING_ARGS.get(name, ()):
            continue
        assert leaf.grad is not None, f"{name}: argument {i} gets no gradient"
        assert torch.isfinite(leaf.grad).all(), f"{name}: non-finite gradient for argument {i}: {leaf.grad}"


def _f64(*arrays):
    return tuple(torch.tensor(np.asarray(a), dtype=torch.float64, requires_grad=True) for a in arrays)


def test_gradcheck_box_corners():
    for degenerate in (False, True):
        (boxes,) = _f64(cases(degenerate)["box_corners"][0])
        assert gradcheck(G.box_corners, (boxes,))


def test_gradcheck_perspective_points():
    for degenerate in (False, True):
        args = _f64(*cases(degenerate)["perspective_points"])
        assert gradcheck(G.perspective_points, args)


def test_gradcheck_backproject():
    for degenerate in (False, True):
        args = _f64(*cases(degenerate)["backproject"])
        assert gradcheck(G.backproject, args)


def test_gradcheck_normalize_points():
    args = _f64(*cases()["normalize_points"])
    assert gradcheck(G.normalize_points, args)
    assert gradcheck(G.denormalize_points, _f64(*cases()["denormalize_points"]))


def test_gradcheck_matrix_to_quaternion_away_from_branch_switches():
    # A generic rotation per Shepperd branch (largest of |x|, |y|, |z|, |w|), none near a tie.
    qs = torch.tensor([[0.9, 0.2, 0.3, 0.25], [0.1, -0.8, 0.3, 0.5], [0.2, 0.3, 0.85, -0.3], [0.1, 0.2, -0.1, 0.95]],
                      dtype=torch.float64)
    R = G.quaternion_to_matrix(qs / qs.norm(dim=-1, keepdim=True)).detach().requires_grad_()
    assert gradcheck(G.matrix_to_quaternion, (R,))


def test_gradcheck_yaw_quaternion_round_trip():
    yaw, pitch, roll = _f64([0.3, -2.0], [0.2, -0.1], [-0.15, 0.05])
    assert gradcheck(G.yaw_to_quaternion, (yaw, pitch, roll))
    q = G.yaw_to_quaternion(yaw, pitch, roll).detach().requires_grad_()
    assert gradcheck(G.quaternion_to_yaw_pitch_roll, (q,))
