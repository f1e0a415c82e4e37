"""Symmetry-aware targets: a GT box and its equivalent relabelling give the same 3D-side losses
and the same symmetry-aware errors for a symmetric class, and different ones for a chair.
"""
import math

import numpy as np
import pytest
import torch

from perspectivenet_core.categories import CLASS_TO_ID, SYMMETRY_TURNS, class_turns, symmetry_turns
from perspectivenet_core.evaluation.errors import summarize_matches
from perspectivenet_core.geometry import perspective_points, relabellings
from perspectivenet_core.model import ModelConfig, build_model

K = torch.tensor([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
PITCH, ROLL = torch.tensor(0.2), torch.tensor(0.03)


def _scene(category: str, turns: int, k: int):
    """One object of ``category`` and its k-th relabelling (k quarter-steps of its symmetry)."""
    box = torch.tensor([[0.2, 0.4, 3.0, 1.2, 0.75, 0.8, 0.5]])
    pts = perspective_points(box, K[None], PITCH[None], ROLL[None])
    rb, rp = relabellings(box, pts, torch.tensor([turns]))
    roi = torch.cat([pts[0].min(0).values, pts[0].max(0).values])[None]
    label = torch.tensor([CLASS_TO_ID[category] + 1])
    return roi, label, (box, pts), (rb[:, k], rp[:, k])


def _losses(model, roi, label, gt):
    heads = model.roi_heads
    torch.manual_seed(1)
    pooled = torch.rand(1, model.backbone.out_channels, 7, 7)
    classes = label - 1
    mean = model.class_mean_sizes[classes]
    n = torch.ones(1)
    out = heads.forward_3d({}, pooled, [roi], [(240, 320)], classes, K[None], PITCH * n, ROLL * n, mean)
    heads.consistency_enabled = True
    return heads.losses_3d(out, [roi], {"boxes3d": gt[0], "points": gt[1], "labels": label}, K[None],
                           PITCH * n, ROLL * n, mean, None)


@pytest.mark.parametrize("category, k, same", [("table", 1, True), ("stool", 1, True), ("stool", 2, True),
                                               ("chair", 0, True)])
def test_equivalent_labellings_give_the_same_losses(category, k, same):
    model = build_model(ModelConfig.tiny(symmetry_aware=True)).eval()
    turns = SYMMETRY_TURNS.get(category, 1)
    roi, label, gt, relabelled = _scene(category, turns, k)
    a, b = _losses(model, roi, label, gt), _losses(model, roi, label, relabelled)
    assert set(a) == set(b) and {"loss_pp", "loss_ori", "loss_box3d", "loss_proj", "loss_size"} <= set(a)
    for key in a:
        torch.testing.assert_close(a[key], b[key], msg=key)


def test_a_chairs_half_turn_is_another_object():
    """The chair has a front: its 'half-turn relabelling' is a different target, symmetry-aware or not."""
    for aware in (True, False):
        model = build_model(ModelConfig.tiny(symmetry_aware=aware)).eval()
        roi, label, gt, turned = _scene("chair", 2, 1)  # a half turn forced onto a chair
        a, b = _losses(model, roi, label, gt), _losses(model, roi, label, turned)
        assert not torch.isclose(a["loss_pp"], b["loss_pp"]) and not torch.isclose(a["loss_ori"], b["loss_ori"])


def test_the_paper_switch_keeps_the_fixed_order():
    model = build_model(ModelConfig.tiny(symmetry_aware=False)).eval()
    roi, label, gt, turned = _scene("table", 2, 1)
    a, b = _losses(model, roi, label, gt), _losses(model, roi, label, turned)
    assert not torch.isclose(a["loss_pp"], b["loss_pp"]) and not torch.isclose(a["loss_ori"], b["loss_ori"])


def test_symmetry_aware_errors_follow_the_class():
    box = np.array([[0.2, 0.4, 3.0, 1.2, 0.75, 0.8, 0.5]])
    pts = perspective_points(box, K.double().numpy()[None], np.array([0.2]), np.array([0.03]))
    rb, rp = relabellings(box, pts, np.array([2.0]))
    pred_pts, pred_box = rp[:, 1] + 1.0, rb[:, 1]  # the half-turn labelling, 1 px off in both axes
    for turns, sym_pp in ((2, math.sqrt(2)), (1, None)):
        e = summarize_matches(pred_pts, pts, pred_box, box, np.array([turns]), np.array([[0.0, 0.0, 30.0, 40.0]]))
        assert e["pp_px"]["mean"] > 20 and e["yaw_deg"]["mean"] == pytest.approx(180.0)
        if sym_pp is None:  # a chair: the half turn is a 180° error either way
            assert e["pp_px_sym"]["mean"] == pytest.approx(e["pp_px"]["mean"])
            assert e["yaw_deg_sym"]["mean"] == pytest.approx(180.0)
        else:
            assert e["pp_px_sym"]["mean"] == pytest.approx(sym_pp) and e["yaw_deg_sym"]["mean"] == pytest.approx(0.0)
        assert e["pp_rel_diag"]["mean"] == pytest.approx(e["pp_px"]["mean"] / 50.0)


def test_one_symmetry_table_by_class():
    turns = symmetry_turns()
    assert turns.shape == (30,) and set(turns.tolist()) == {1, 2, 4}
    assert turns[CLASS_TO_ID["chair"]] == 1 and turns[CLASS_TO_ID["table"]] == 2 and turns[CLASS_TO_ID["lamp"]] == 4
    assert class_turns("bin") == 4 and class_turns("sofa") == 1
